"""The controller interface shared by baselines and learned policies.

A controller acts for one level of the bi-level scheme (seed Fig. 2) on exactly the observation
the matching environment gives, and returns an action in that level's [-1, 1] box:

- ``upper``: ``sb3_wsis/WSISUpper-v0``'s observation, an induction vector, every ``f`` minutes;
- ``lower``: ``sb3_wsis/WSISLower-v0``'s observation, a battery power, every minute;
- ``joint``: ``sb3_wsis/WSIS-v0``'s observation, ``[inductions..., battery power]`` every ``f``
  minutes (the seed's single-agent baseline).

:meth:`BaseController.reset` hands over the episode's context: the config (every controller
may know the plant) and the episode's true inputs, which only oracles and perfect-forecast
baselines may read; a causal controller must not look ahead in them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.plant import turbine_model
from sb3_wsis.system.spaces import ActionScaling

Level = Literal["upper", "lower", "joint"]
#: Every level, in the order above (``role in LEVELS`` narrows a string to a :data:`Level`).
LEVELS: tuple[Level, ...] = ("upper", "lower", "joint")
#: An action in a level's [-1, 1] box: float32 as the environments' spaces are, or float64 where
#: a planned value must reach the plant unrounded (the MPC and oracle batteries).
Action = NDArray[np.float32] | NDArray[np.float64]


@dataclass(frozen=True)
class EpisodeContext:
    """What a controller learns at the start of an episode.

    :param config: the system config.
    :param series: the episode's one-minute inputs (true wind and price): the window of the day
        the plant plays (a day without a price of its own sells at the config's ``grid.price``,
        :meth:`~sb3_wsis.data.wind_day.WindDay.prices`).
    :param day: the day's name.
    """

    config: WSISConfig
    series: WindDay
    day: str = ""


class BaseController(ABC):
    """A controller of one level; subclasses implement :meth:`act`."""

    #: The level this controller acts for.
    level: Level
    #: Short name used on the command line and in reports.
    name: str = "controller"

    def __init__(self) -> None:
        self.context: EpisodeContext | None = None
        self.scaling: ActionScaling | None = None

    def reset(self, context: EpisodeContext) -> None:
        """Prepare for a new episode; subclasses extend it and call ``super().reset``."""
        self.context = context
        self.scaling = ActionScaling.from_config(context.config)

    @abstractmethod
    def act(self, obs: NDArray[np.float32]) -> Action:
        """Action for ``obs`` in the level's [-1, 1] box."""


class GreedyUpper(BaseController):
    """Every turbine at ``cos(yaw)/3``: the no-wake analytical optimum (seed section 4.3)."""

    level: Level = "upper"
    name: str = "greedy"

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        assert self.scaling is not None
        alpha = np.full(context.config.n_turbines, turbine_model(context.config).greedy_induction)
        self._action = self.scaling.induction_action(alpha)

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        return self._action


class IdleLower(BaseController):
    """The battery does nothing: ``P_B = 0`` every minute (the no-battery plant)."""

    level: Level = "lower"
    name: str = "idle"

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        assert self.scaling is not None
        self._action = np.array([self.scaling.battery_action(0.0)], dtype=np.float32)

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        return self._action


@dataclass
class Team:
    """The controllers that play an episode: an upper and a lower one, or one joint controller.

    :param upper: upper-level controller (default greedy inductions).
    :param lower: lower-level controller (default idle battery).
    :param joint: a joint controller; excludes ``upper`` and ``lower``.
    :param name: label of the team in reports.
    """

    upper: BaseController | None = None
    lower: BaseController | None = None
    joint: BaseController | None = None
    name: str = ""
    #: Free-form facts about the team (e.g. the policy file it was loaded from).
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.joint is not None and (self.upper is not None or self.lower is not None):
            raise ValueError("a team has either a joint controller or upper/lower controllers")
