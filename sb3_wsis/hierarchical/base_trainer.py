"""What the two trainers share: validation with the best model kept, checkpoints, resume state.

:class:`~sb3_wsis.hierarchical.trainer.BilevelTrainer` (two agents, the seed's Algorithm 1) and
:class:`~sb3_wsis.training.single.SingleAgentTrainer` (one DDPG agent through SB3's ``learn()``)
loop differently, and everything around the loop is this base's template:

- :meth:`BaseTrainer.evaluate` plays the validation days with :meth:`team` and keeps the best
  model through :meth:`save` (as SB3's ``EvalCallback``);
- :meth:`BaseTrainer.save_checkpoint` writes a checkpoint atomically: the policy
  (:meth:`save`), each model's replay buffer if asked, then ``trainer.json``
  (:meth:`state`: the common counters and generator states plus :meth:`extra_state`);
- :meth:`BaseTrainer.restore` reads the common part back when a run resumes.

A subclass gives :attr:`models` (role -> model, the clock's model under :attr:`clock`),
:meth:`team`, :meth:`save` and :meth:`extra_state`.
"""

from __future__ import annotations

import importlib.util
import random
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.logger import Logger

from sb3_wsis.common.io import atomic_write_json
from sb3_wsis.controllers.base import Team
from sb3_wsis.hierarchical.checkpoints import TRAINER_STATE, CheckpointStore
from sb3_wsis.hierarchical.evaluation import EvaluationResult, ValidationEvaluator
from sb3_wsis.hierarchical.progress import TrainingProgress
from sb3_wsis.policies.pinn_ddpg import PINNDDPG
from sb3_wsis.system.config import WSISConfig


def log_formats(verbose: int) -> list[str]:
    """SB3 logger formats of a run folder: CSV always, TensorBoard when installed, stdout when verbose."""
    formats = ["csv"]
    # SB3's TensorBoard writer needs the tensorboard package; CSV alone otherwise.
    if importlib.util.find_spec("tensorboard") is not None:
        formats.append("tensorboard")
    if verbose > 0:
        formats.append("stdout")
    return formats


def rng_state() -> dict[str, Any]:
    """The global generators SB3 uses (replay sampling, torch init and target noise) as JSON."""
    np_state = np.random.get_state(legacy=True)  # noqa: NPY002  (SB3's replay sampling uses the legacy one)
    assert isinstance(np_state, tuple)  # legacy=True, the default, is the tuple form
    return {
        "numpy": [np_state[0], np_state[1].tolist(), *np_state[2:]],
        "torch": th.get_rng_state().tolist(),
        "python": [random.getstate()[0], list(random.getstate()[1]), random.getstate()[2]],
    }


def set_rng_state(state: Mapping[str, Any]) -> None:
    """Restore :func:`rng_state`'s output."""
    kind, keys, pos, has_gauss, cached = state["numpy"]
    legacy = (kind, np.asarray(keys, dtype=np.uint32), pos, has_gauss, cached)
    np.random.set_state(legacy)  # noqa: NPY002
    th.set_rng_state(th.tensor(state["torch"], dtype=th.uint8))
    version, internal, gauss = state["python"]
    random.setstate((version, tuple(internal), gauss))


@dataclass(frozen=True)
class RunSettings:
    """How a training run is watched and kept, whatever its loop (the trainers' keyword options).

    :param run_dir: the run folder (``None``: nothing is written).
    :param eval_freq: evaluate every this many steps of the trainer's clock (0: never).
    :param n_eval_episodes: validation days per evaluation.
    :param save_freq: checkpoint every this many steps (0: only at the end or on a stop).
    :param save_replay_buffer: put the replay buffers in checkpoints (needed to resume them).
    :param keep_checkpoints: how many checkpoints to keep (``None``: all).
    :param log_interval: dump the SB3 logs every this many episodes.
    :param verbose: 1 adds SB3's stdout log.
    :param eval_at_start: also evaluate the untrained agents before the first step.
    """

    run_dir: Path | None = None
    eval_freq: int = 0
    n_eval_episodes: int = 1
    save_freq: int = 0
    save_replay_buffer: bool = False
    keep_checkpoints: int | None = None
    log_interval: int = 1
    verbose: int = 0
    eval_at_start: bool = False

    @classmethod
    def of(cls, options: Mapping[str, Any]) -> RunSettings:
        """From a trainer's keyword options (a ``TypeError`` names one it does not know)."""
        unknown = sorted(set(options) - set(cls.__dataclass_fields__))
        if unknown:
            raise TypeError(f"unknown run option {unknown[0]!r}; allowed: {sorted(cls.__dataclass_fields__)}")
        run_dir = options.get("run_dir")
        return cls(**{**options, "run_dir": Path(run_dir) if run_dir is not None else None})


class BaseTrainer:
    """The run around a training loop (module docstring).

    :param config: the resolved system config.
    :param algo: the algorithm's name in manifests and state.
    :param seed: the run's seed.
    :param run: how the run is watched and kept.
    """

    #: The role whose model's steps are the run's clock (evaluation, checkpoints, budget).
    clock: ClassVar[str] = "lower"

    def __init__(self, config: WSISConfig, algo: str, seed: int, run: RunSettings) -> None:
        run_dir = run.run_dir
        self.config = config
        self.algo = algo
        self.seed = int(seed)
        self.run_dir = run_dir
        self.eval_freq = int(run.eval_freq)
        self.save_freq = int(run.save_freq)
        self.save_replay_buffer = bool(run.save_replay_buffer)
        self.log_interval = int(run.log_interval)
        self.verbose = run.verbose
        self.eval_at_start = bool(run.eval_at_start)
        self.evaluator = ValidationEvaluator(
            config, run.n_eval_episodes, run_dir / "evaluations.npz" if run_dir is not None else None
        )
        self.checkpoints = CheckpointStore(run_dir / "checkpoints", run.keep_checkpoints) if run_dir else None
        self.session = 0
        self.total_timesteps = 0
        self.interrupted = False
        self._progress: TrainingProgress | None = None

    # -- what a subclass gives -----------------------------------------------------------------
    @property
    def models(self) -> dict[str, PINNDDPG]:
        """The models by role (their replay buffers are checkpointed under these names)."""
        raise NotImplementedError

    def team(self) -> Team:
        """The current actors as controllers (deterministic, decentralised)."""
        raise NotImplementedError

    def save(self, path: str | Path) -> Path:
        """Save the policy (a ``.zip`` or a folder), atomically."""
        raise NotImplementedError

    def extra_state(self) -> dict[str, Any]:
        """The subclass's part of ``trainer.json`` (its loop's counters and generators)."""
        raise NotImplementedError

    def finished_episodes(self) -> int:
        """Episodes finished so far."""
        raise NotImplementedError

    # -- shared ----------------------------------------------------------------------------------
    @property
    def steps(self) -> int:
        """Steps of the clock's model so far."""
        return int(self.models[self.clock].num_timesteps)

    @property
    def logger(self) -> Logger:
        """The clock's model's logger (evaluations are recorded there)."""
        return self.models[self.clock].logger

    def evaluate(self) -> EvaluationResult:
        """Play the validation days; keep the best model (as SB3's ``EvalCallback``)."""
        result = self.evaluator.evaluate_and_keep_best(
            self.team(), self.steps, self.logger, self.save, self.run_dir
        )
        if self._progress is not None:
            self._progress.set_eval(result.mean_reward)
        return result

    def state(self) -> dict[str, Any]:
        """The run's counters and generator states (a checkpoint's ``trainer.json``)."""
        return {
            "algo": self.algo,
            "lower_steps": self.steps,
            "episodes": int(self.finished_episodes()),
            "session": self.session,
            "total_timesteps": self.total_timesteps,
            "seed": self.seed,
            "interrupted": self.interrupted,
            "evaluator": self.evaluator.state_dict(),
            "rng": rng_state(),
            **self.extra_state(),
        }

    def restore(self, state: Mapping[str, Any]) -> None:
        """The common part of a checkpoint's state, for a resumed run (a new session)."""
        self.session = int(state["session"]) + 1
        self.total_timesteps = int(state["total_timesteps"])
        self.evaluator.load_state_dict(state["evaluator"])

    def write_checkpoint(self, folder: Path) -> None:
        """Write the checkpoint's files into ``folder``: the policy, the buffers, the state last."""
        self.save(folder)
        if self.save_replay_buffer:
            for role, model in self.models.items():
                model.save_replay_buffer(folder / f"{role}_replay_buffer.pkl")
        atomic_write_json(folder / TRAINER_STATE, self.state())

    def save_checkpoint(self) -> Path:
        """Write a checkpoint now (see :mod:`sb3_wsis.hierarchical.checkpoints`)."""
        assert self.checkpoints is not None, "no run_dir: nowhere to write checkpoints"
        return self.checkpoints.save(self.steps, self.write_checkpoint)


__all__ = ["BaseTrainer", "RunSettings", "log_formats", "rng_state", "set_rng_state"]
