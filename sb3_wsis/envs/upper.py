"""``sb3_wsis/WSISUpper-v0``: the farm agent of the bi-level scheme (seed section 3.2.1)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.controllers.base import Action, BaseController, EpisodeContext, IdleLower
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.envs.base import ConfigLike, WSISEnv
from sb3_wsis.system.plant import MinuteRecord
from sb3_wsis.system.spaces import UPPER_OBS


class WSISUpperEnv(WSISEnv):
    """One step is ``f`` minutes (a semi-Markov step); the action is the induction vector.

    Observation: ``[U, phi, Pr]`` at the decision minute, normalised. Action: one value per
    turbine in [-1, 1] mapped to ``[-m/2, (1+m)/2]`` (:class:`~sb3_wsis.system.spaces.ActionScaling`),
    then clipped to [0, 1/2] by the safety rule (Eq. 25). Reward, Eqs. (26)-(27):
    ``sum over the f minutes of Pr * sum_i P_i * dt  -  kappa * ||a - clip(a)||_1``, scaled.
    The battery inside is driven by ``lower`` (default idle) every minute.
    ``info`` is the last minute's record, with all ``f`` records under ``records``.

    Episode end and starting state: :class:`~sb3_wsis.envs.base.WSISEnv`.

    :param lower: the lower-level controller (or a wrapped learned lower policy).
    """

    observation_names = UPPER_OBS

    def __init__(
        self,
        config: ConfigLike = None,
        days: str | Sequence[WindDay] = "train",
        lower: BaseController | None = None,
        config_overrides: Mapping[str, Any] | None = None,
        learning_defaults: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(config, days, config_overrides, learning_defaults, render_mode)
        self.lower = self._inner(lower, IdleLower, "lower")
        self.observation_space = self._obs_space(len(UPPER_OBS))
        self.action_space = self._box(self.n_turbines, 1.0)

    def _start(self, context: EpisodeContext) -> NDArray[np.float32]:
        self.lower.reset(context)
        return self.upper_observation()

    def step(self, action: Action) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Hold the inductions ``action`` for ``f`` minutes (fewer at the episode's end).

        :raise ActionError: ``action`` is not one finite number per turbine (nothing is simulated).
        """
        plant = self.plant
        plant.command_inductions(self.scaling.inductions(self._checked_action(action)))
        reward = 0.0
        records: list[MinuteRecord] = []
        for _ in range(self.f):
            p_b = self.scaling.battery_power(self.lower.act(self.lower_observation())[0])
            record = self._minute(p_b)
            reward += self.upper_reward(record)
            records.append(record)
            if plant.done:
                break
        truncated = plant.done
        obs = self.upper_observation() if not truncated else self._last_upper(records[-1])
        info: dict[str, Any] = dict(records[-1])
        info["records"] = records
        return obs, reward, False, truncated, info

    def _last_upper(self, record: MinuteRecord) -> NDArray[np.float32]:
        return self.scales.upper(record["wind_speed"], record["wind_direction"], record["price"])
