"""The one path that plays any controller on any day.

A bi-level pair (upper and lower controllers) plays through ``sb3_wsis/WSISLower-v0`` with
the upper controller inside; a joint controller plays through ``sb3_wsis/WSIS-v0``. Learned
policies and baselines implement the same :class:`~sb3_wsis.controllers.base.BaseController`,
so the very same loop, records and metrics serve all of them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from sb3_wsis.controllers.base import Action, BaseController, EpisodeContext, GreedyUpper, IdleLower, Team
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.envs.base import minute_record
from sb3_wsis.envs.joint import WSISJointEnv
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.evaluation.metrics import episode_metrics, records_frame
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.plant import MinuteRecord


class TimedController(BaseController):
    """Wraps a controller and records the wall-clock time of each decision."""

    def __init__(self, inner: BaseController) -> None:
        super().__init__()
        self.inner = inner
        self.level = inner.level
        self.name = inner.name
        self.seconds: list[float] = []

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        self.inner.reset(context)

    def act(self, obs: NDArray[np.float32]) -> Action:
        t0 = time.perf_counter()
        action = self.inner.act(obs)
        self.seconds.append(time.perf_counter() - t0)
        return action


@dataclass
class EpisodeResult:
    """What one played day leaves behind.

    :param day: the day's name.
    :param frame: the per-minute records (:func:`~sb3_wsis.evaluation.metrics.records_frame`).
    :param metrics: the episode's metrics.
    """

    day: str
    frame: pd.DataFrame
    metrics: dict[str, float]


def play_day(config: WSISConfig, day: WindDay, team: Team) -> EpisodeResult:
    """Play one day with a team and measure it.

    :param config: the system config.
    :param day: the day (synthesised wind, as the environments would play it).
    :param team: the controllers.
    :return: records and metrics; ``decision_ms_*`` time the controllers' decisions.
    """
    records: list[MinuteRecord] = []
    if team.joint is not None:
        joint = TimedController(team.joint)
        env: WSISJointEnv | WSISLowerEnv = WSISJointEnv(config, days=[day])
        obs, _ = env.reset(options={"day": 0})
        assert env.context is not None
        joint.reset(env.context)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(joint.act(obs))
            records.extend(info["records"])
            done = terminated or truncated
        seconds = joint.seconds
    else:
        upper = TimedController(team.upper or GreedyUpper())
        lower = TimedController(team.lower or IdleLower())
        env = WSISLowerEnv(config, days=[day], upper=upper)
        obs, _ = env.reset(options={"day": 0})
        assert env.context is not None
        lower.reset(env.context)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(lower.act(obs))
            records.append(minute_record(info))
            done = terminated or truncated
        seconds = upper.seconds + lower.seconds
    frame = records_frame(records)
    return EpisodeResult(day=day.name, frame=frame, metrics=episode_metrics(frame, config, seconds))
