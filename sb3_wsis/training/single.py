"""The seed's single-agent DDPG baseline, trained by SB3's own ``learn()`` on ``sb3_wsis/WSIS-v0``.

One agent sets ``[inductions..., P_B]`` every ``f`` minutes (section 4.1, item 2). The model is
a :class:`~sb3_wsis.policies.PINNDDPG` with ``omega_f = 0``, which is SB3's DDPG update bit for
bit (``tests/test_pinn_ddpg.py``) and lets the actor have the seed's own learning rate. The
callback gives it what the bi-level trainer has: evaluation on the validation days through the
evaluation runner with the best model kept, atomic checkpoints (model, optionally its replay
buffer, the generator states), a clean stop on Ctrl-C/SIGTERM, and the rich progress bar.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import Logger, configure
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_wsis.controllers.base import Team
from sb3_wsis.controllers.learned import PolicyController
from sb3_wsis.hierarchical.agents import AgentSettings
from sb3_wsis.hierarchical.base_trainer import BaseTrainer, RunSettings, log_formats, set_rng_state
from sb3_wsis.hierarchical.checkpoints import (
    keep_monitor_rows,
    read_trainer_state,
)
from sb3_wsis.hierarchical.manual import episode_count
from sb3_wsis.hierarchical.noise import make_noise
from sb3_wsis.hierarchical.progress import TrainingProgress
from sb3_wsis.hierarchical.saved_policy.manifest import agent_entry, build_manifest, joint_action_layout
from sb3_wsis.hierarchical.saved_policy.saving import save_policy
from sb3_wsis.hierarchical.signals import GracefulStop
from sb3_wsis.policies.pinn_ddpg import PINNDDPG
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.spaces import JOINT_OBS


def joint_manifest(model: PINNDDPG, config: WSISConfig, algo: str = "ddpg") -> dict[str, Any]:
    """The manifest of a joint-level policy."""
    names, low, high = joint_action_layout(config)
    layout = {"local": list(JOINT_OBS), "global": [], "centralised": False}
    entry = agent_entry(model, "joint", layout, names, low, high, None)
    return build_manifest("joint", algo, config, {"joint": entry}, num_timesteps=int(model.num_timesteps))


def _vec_env(model: PINNDDPG) -> DummyVecEnv:
    """The model's environment: SB3 wraps the trainer's one Monitor in a DummyVecEnv."""
    env = model.env
    assert isinstance(env, DummyVecEnv)
    return env


class SingleAgentTrainer(BaseTrainer):
    """DDPG on the joint environment with evaluation, checkpoints and resume
    (:class:`~sb3_wsis.hierarchical.base_trainer.BaseTrainer`'s, as the bi-level trainer's).

    :param config: the resolved system config.
    :param settings: the agent's hyperparameters.
    :param seed: the seed.
    :param resume_from: a checkpoint folder to continue from.
    :param algo: the algorithm's name in manifests.
    :param run: the run's options, :class:`~sb3_wsis.hierarchical.base_trainer.RunSettings`.
    """

    clock: ClassVar[str] = "joint"

    def __init__(
        self,
        config: WSISConfig,
        settings: AgentSettings,
        seed: int = 0,
        resume_from: Path | None = None,
        algo: str = "ddpg",
        **run: Any,
    ) -> None:
        super().__init__(config, algo, seed, RunSettings.of(run))
        run_dir = self.run_dir
        monitor = str(run_dir / "0.monitor.csv") if run_dir else None
        if resume_from is not None and monitor is not None:
            keep_monitor_rows(Path(monitor), int(read_trainer_state(Path(resume_from))["lower_steps"]))
        # Through gymnasium.make, so the monitor records the environment id.
        env = Monitor(
            gym.make("sb3_wsis/WSIS-v0", config=config, days="train"),
            filename=monitor,
            override_existing=resume_from is None,
        )
        if resume_from is None:
            noise = make_noise(settings.noise_type, settings.noise_std, config.n_turbines + 1, [seed, 0])
            self.model = PINNDDPG(
                settings.policy, env, action_noise=noise, seed=seed, **settings.model_kwargs
            )
        else:
            self._load(Path(resume_from), env)

    def _load(self, checkpoint: Path, env: Monitor) -> None:
        state = read_trainer_state(checkpoint)
        model = PINNDDPG.load(checkpoint / "joint.zip", env=env, device="cpu")
        buffer = checkpoint / "joint_replay_buffer.pkl"
        if buffer.is_file():
            model.load_replay_buffer(buffer)
        # load() re-seeds everything with the original seed: put the generators where they were.
        set_rng_state(state["rng"])
        model.action_space.np_random.bit_generator.state = state["action_space_rng"]
        vec = _vec_env(model)
        vec._reset_seeds()
        inner = vec.envs[0].unwrapped
        inner.np_random = np.random.Generator(np.random.PCG64())
        inner.np_random.bit_generator.state = state["env_rng"]
        self.model = model
        self.seed = int(state["seed"])
        self.restore(state)

    def learn(
        self, total_timesteps: int, progress_bar: bool = False, callback: BaseCallback | None = None
    ) -> SingleAgentTrainer:
        """Train with ``learn()`` until the model has ``total_timesteps`` steps in all.

        :param total_timesteps: the run's budget in decisions (a resumed run counts its past).
        :param progress_bar: show the rich progress bar.
        :param callback: an SB3 callback, run after the trainer's own (so a step's evaluation is
            in :attr:`evaluator`'s history when it is called); ``on_step()`` returning ``False``
            stops the run, as in :meth:`BilevelTrainer.learn
            <sb3_wsis.hierarchical.trainer.BilevelTrainer.learn>`.
        """
        self.total_timesteps = int(total_timesteps)
        model = self.model
        if self.run_dir is not None:
            name = "joint" if self.session == 0 else f"joint_{self.session}"
            model.set_logger(configure(str(self.run_dir / "logs" / name), log_formats(self.verbose)))
        else:
            model.set_logger(Logger(folder=None, output_formats=[]))
        remaining = self.total_timesteps - model.num_timesteps
        if remaining > 0:
            with (
                GracefulStop() as stop,
                TrainingProgress(self.total_timesteps, model.num_timesteps, self.algo, progress_bar) as bar,
            ):
                self._progress = bar
                own = _TrainingCallback(self, stop, bar)
                model.learn(
                    remaining,
                    callback=own if callback is None else CallbackList([own, callback]),
                    log_interval=self.log_interval,
                    reset_num_timesteps=self.session == 0 and model.num_timesteps == 0,
                )
                self.interrupted = stop.requested
            self._progress = None
        if self.checkpoints is not None:
            self.save_checkpoint()
        model.logger.close()
        return self

    def team(self) -> Team:
        """The current actor as a joint controller."""
        return Team(joint=PolicyController(self.model, "joint", name=self.algo), name=self.algo)

    @property
    def models(self) -> dict[str, PINNDDPG]:
        """The one agent (its steps, f-minute decisions, are the run's clock)."""
        return {"joint": self.model}

    def finished_episodes(self) -> int:
        """Days played to their end."""
        return episode_count(self.model)

    def save(self, path: str | Path) -> Path:
        """Save the policy: an SB3 zip with the manifest inside (``DDPG.load`` reads it)."""
        return save_policy(path, {"joint": self.model}, joint_manifest(self.model, self.config, self.algo))

    def extra_state(self) -> dict[str, Any]:
        """The environment's and the action space's generators beside the common state."""
        inner = _vec_env(self.model).envs[0].unwrapped
        return {
            "env_rng": inner.np_random.bit_generator.state,
            "action_space_rng": self.model.action_space.np_random.bit_generator.state,
        }


class _TrainingCallback(BaseCallback):
    """Evaluation, checkpoints (after the step's transition is stored), stop and progress."""

    def __init__(self, trainer: SingleAgentTrainer, stop: GracefulStop, progress: TrainingProgress) -> None:
        super().__init__()
        self.trainer = trainer
        self.stop = stop
        self.progress = progress
        self._last_rollout_end = 0

    def _on_training_start(self) -> None:
        self._last_rollout_end = self.num_timesteps
        if self.trainer.eval_at_start and self.trainer.eval_freq > 0 and self.num_timesteps == 0:
            self.trainer.evaluate()

    def _on_step(self) -> bool:
        n = self.num_timesteps
        if self.trainer.eval_freq > 0 and n % self.trainer.eval_freq == 0:
            self.trainer.evaluate()
        self.progress.update(n)
        return not self.stop.requested

    def _on_rollout_end(self) -> None:
        # SB3 stores the transition after on_step: a checkpoint taken here holds it.
        n, freq = self.num_timesteps, self.trainer.save_freq
        if (
            self.trainer.checkpoints is not None
            and freq > 0
            and math.floor(n / freq) > math.floor(self._last_rollout_end / freq)
        ):
            self.trainer.save_checkpoint()
        self._last_rollout_end = n
