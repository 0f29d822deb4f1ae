"""Evaluation during training on the validation days (never the test days).

Both training paths (the bi-level trainer and the single-agent DDPG's ``learn()``) evaluate the
same way: the current actors, deterministic, play the first ``n_days`` validation days through
the evaluation runner (:func:`~sb3_wsis.evaluation.runner.play_day`), the one path that plays
every controller. The score of a day is ``metrics["objective"] * reward.scale``: revenue minus
degradation minus penalty (the sum of Eq. 28-29's lower reward with the farm's revenue, whatever
``reward.lower_revenue`` the agent trains with), the same quantity for every algorithm, so best
models compare. Results go to ``evaluations.npz`` in the layout of SB3's
``EvalCallback`` (``timesteps``, ``results``, ``ep_lengths``) plus the seed's metrics per day
(``FS``, ``VO``, ``total_profit``) and the day's sums of the two penalised quantities
(``P_VG_sum``, ``G_L_sum``), from which :meth:`EvaluationResult.objective_with` scores the same
evaluation at other penalty weights (``wsis tune`` compares trials whose rewards weigh them
differently at the weights of one reference config).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_wsis.common.io import atomic_write
from sb3_wsis.controllers.base import Team
from sb3_wsis.envs.days import DaySource
from sb3_wsis.errors import ConfigError
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.system.config import WSISConfig

#: Per-day metrics kept in ``evaluations.npz`` besides the reward.
EXTRA_METRICS = ("FS", "VO", "total_profit", "objective", "P_VG_sum", "G_L_sum")
#: Record columns whose day sums are kept as ``<column>_sum`` (the penalty's terms, Eq. 28-29).
PENALTY_COLUMNS = ("P_VG", "G_L")


@dataclass
class EvaluationResult:
    """One evaluation.

    :param timesteps: training steps when it ran.
    :param rewards: score per day.
    :param lengths: minutes per day.
    :param metrics: per-day values of :data:`EXTRA_METRICS`.
    :param is_best: whether the mean score is the best so far.
    """

    timesteps: int
    rewards: list[float]
    lengths: list[int]
    metrics: dict[str, list[float]]
    is_best: bool = False

    @property
    def mean_reward(self) -> float:
        """Mean score over the days."""
        return float(np.mean(self.rewards))

    def objective_with(self, beta1: float, beta2: float) -> list[float]:
        """Each day's objective ($) had the penalty weighed ``beta1 P_VG + beta2 G_L``.

        ``total_profit - beta1 sum P_VG - beta2 sum G_L`` (Eqs. 28-29): at the config's own
        weights it is ``metrics["objective"]``.

        :raise ValueError: the result predates the penalty sums (an old checkpoint's history).
        """
        for key in ("P_VG_sum", "G_L_sum"):
            if key not in self.metrics:
                raise ValueError(f"this evaluation has no {key}: it was made before they were recorded")
        profit, p_vg, g_l = (self.metrics[k] for k in ("total_profit", "P_VG_sum", "G_L_sum"))
        return [float(p - beta1 * v - beta2 * g) for p, v, g in zip(profit, p_vg, g_l, strict=True)]


@dataclass
class ValidationEvaluator:
    """Plays a team on validation days and keeps the history and the best score.

    :param config: the config the policies train on (episode length included).
    :param n_days: how many validation days (the first ones of ``data.validation``).
    :param log_path: where to write ``evaluations.npz`` (``None``: nowhere).
    """

    config: WSISConfig
    n_days: int = 1
    log_path: Path | None = None
    history: list[EvaluationResult] = field(default_factory=list)
    best_mean_reward: float = -np.inf

    def __post_init__(self) -> None:
        self._source = DaySource(self.config, "validation")
        names = self._source.names
        if not 1 <= self.n_days <= len(names):
            raise ConfigError(
                f"n_eval_episodes: must be in [1, {len(names)}] validation days, got {self.n_days}"
            )
        self.days = names[: self.n_days]

    def evaluate(self, team: Team, timesteps: int) -> EvaluationResult:
        """Play the days, record the result, and write ``evaluations.npz``."""
        scale = self.config.reward.scale
        rewards, lengths = [], []
        metrics: dict[str, list[float]] = {k: [] for k in EXTRA_METRICS}
        for name in self.days:
            played = play_day(self.config, self._source.get(name), team)
            m = dict(played.metrics)
            for column in PENALTY_COLUMNS:
                m[f"{column}_sum"] = float(played.frame[column].sum())
            rewards.append(float(m["objective"]) * scale)
            lengths.append(int(m["minutes"]))
            for k in EXTRA_METRICS:
                metrics[k].append(float(m[k]))
        result = EvaluationResult(timesteps, rewards, lengths, metrics)
        if result.mean_reward > self.best_mean_reward:
            self.best_mean_reward = result.mean_reward
            result.is_best = True
        self.history.append(result)
        if self.log_path is not None:
            self.write(self.log_path)
        return result

    def evaluate_and_keep_best(
        self, team: Team, timesteps: int, logger: Any, save: Callable[[Path], Any], run_dir: Path | None
    ) -> EvaluationResult:
        """:meth:`evaluate`, log it under ``eval/``, and save ``best_model.zip`` on a new best.

        The one rule both trainers follow, as SB3's ``EvalCallback`` with ``best_model_save_path``.
        """
        result = self.evaluate(team, timesteps)
        log_evaluation(logger, result)
        if result.is_best and run_dir is not None:
            save(run_dir / "best_model.zip")
        return result

    def write(self, path: Path) -> None:
        """Write the history as ``evaluations.npz`` (atomically)."""
        arrays: dict[str, Any] = {
            "timesteps": np.array([r.timesteps for r in self.history], dtype=np.int64),
            "results": np.array([r.rewards for r in self.history], dtype=np.float64),
            "ep_lengths": np.array([r.lengths for r in self.history], dtype=np.int64),
        }
        for k in EXTRA_METRICS:
            # A run resumed from a checkpoint of an older version has no penalty sums before it.
            arrays[k] = np.array(
                [r.metrics.get(k, [np.nan] * len(r.rewards)) for r in self.history], dtype=np.float64
            )

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as fh:  # a file object: np.savez would append ".npz" to a name
                np.savez(fh, **arrays)

        atomic_write(Path(path), write)

    def state_dict(self) -> dict[str, Any]:
        """JSON state for checkpoints."""
        return {
            "best_mean_reward": None if not np.isfinite(self.best_mean_reward) else self.best_mean_reward,
            "history": [
                {"timesteps": r.timesteps, "rewards": r.rewards, "lengths": r.lengths, "metrics": r.metrics}
                for r in self.history
            ],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`'s output."""
        best = state.get("best_mean_reward")
        self.best_mean_reward = -np.inf if best is None else float(best)
        self.history = [EvaluationResult(**h) for h in state.get("history", [])]


def log_evaluation(logger: Any, result: EvaluationResult) -> None:
    """Record an evaluation in an SB3 logger under ``eval/`` (as ``EvalCallback`` names them)."""
    logger.record("eval/mean_reward", result.mean_reward)
    logger.record("eval/mean_ep_length", float(np.mean(result.lengths)))
    for key in ("FS", "VO", "total_profit"):
        logger.record(f"eval/{key}", float(np.mean(result.metrics[key])))
    logger.record("time/total_timesteps", result.timesteps, exclude="tensorboard")
    logger.dump(result.timesteps)
