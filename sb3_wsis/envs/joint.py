"""``sb3_wsis/WSIS-v0``: the seed's single-agent DDPG baseline (section 4.1, item 2)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.controllers.base import Action, EpisodeContext
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.envs.base import ConfigLike, WSISEnv
from sb3_wsis.physics.rewards import induction_penalty
from sb3_wsis.system.plant import MinuteRecord
from sb3_wsis.system.spaces import JOINT_OBS


class WSISJointEnv(WSISEnv):
    """One agent sets ``[a_1..a_n, P_B]`` every ``f`` minutes and holds both for ``f`` minutes.

    Observation: ``[U, phi, Pr, P_G(t-1), P_W(t-1), soc]`` at the decision minute, normalised.
    Reward: the ``f`` minutes' lower rewards (Eqs. 28-29) minus the induction penalty (Eq. 27),
    scaled. The held battery request is projected every minute. ``info`` is the last minute's
    record, with all records under ``records``.

    Episode end and starting state: :class:`~sb3_wsis.envs.base.WSISEnv`.
    """

    observation_names = JOINT_OBS

    def __init__(
        self,
        config: ConfigLike = None,
        days: str | Sequence[WindDay] = "train",
        config_overrides: Mapping[str, Any] | None = None,
        learning_defaults: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(config, days, config_overrides, learning_defaults, render_mode)
        self.observation_space = self._obs_space(len(JOINT_OBS))
        self.action_space = self._box(self.n_turbines + 1, 1.0)

    def _start(self, context: EpisodeContext) -> NDArray[np.float32]:
        # The plant ran at greedy inductions before the episode; the agent's first inductions
        # may then ramp the farm at minute 0, and that ramp is its own.
        self.plant.hold_grid_power()
        self._p_w_prev = self.plant.farm_power()
        return self._observe()

    def _observe(self) -> NDArray[np.float32]:
        plant = self.plant
        wind = self._last_wind if plant.done else plant.wind()
        soc = plant.energy / self.config.battery.capacity
        return self.scales.lower(*wind, plant.p_grid_prev, self._p_w_prev, soc)

    def step(self, action: Action) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Hold ``action`` for ``f`` minutes (fewer at the episode's end).

        :raise ActionError: ``action`` is not ``n + 1`` finite numbers (nothing is simulated).
        """
        plant = self.plant
        n = self.n_turbines
        # Checked whole before the inductions are commanded: a NaN battery request must not
        # leave new inductions behind.
        checked = self._checked_action(action)
        distance = plant.command_inductions(self.scaling.inductions(checked[:n]))
        p_b = self.scaling.battery_power(checked[n])
        reward = 0.0
        records: list[MinuteRecord] = []
        for _ in range(self.f):
            record = self._minute(p_b)
            reward += self.lower_reward(record)
            records.append(record)
            if plant.done:
                break
        reward -= induction_penalty(distance, self._kappa, self._scale)
        last = records[-1]
        self._p_w_prev = last["P_W"]
        self._last_wind = (last["wind_speed"], last["wind_direction"], last["price"])
        info: dict[str, Any] = dict(last)
        info["records"] = records
        return self._observe(), reward, False, plant.done, info
