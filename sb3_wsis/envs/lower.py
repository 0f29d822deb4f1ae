"""``sb3_wsis/WSISLower-v0``: the battery agent of the bi-level scheme (seed section 3.2.2)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.controllers.base import Action, BaseController, EpisodeContext, GreedyUpper
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.envs.base import ConfigLike, WSISEnv, step_info
from sb3_wsis.system.plant import MinuteRecord
from sb3_wsis.system.spaces import LOWER_OBS


class WSISLowerEnv(WSISEnv):
    """One step is one minute; the action is the battery power.

    Observation (normalised, :mod:`sb3_wsis.system.spaces`): ``[U, phi, Pr, P_G(t-1), P_W(t), soc]``.
    Action: one value in [-1, 1] mapped to ``[-P_dis_max, P_ch_max]`` MW, then projected onto the
    battery's power and energy limits. Reward: Eqs. (28)-(29) (:meth:`WSISEnv.lower_reward`), with
    ``reward.lower_revenue: battery`` without the farm's revenue.
    The inductions come from ``upper`` (default greedy ``cos(yaw)/3``), which decides every ``f``
    minutes on the upper observation, before the battery acts in that minute.

    Episode end and starting state: :class:`~sb3_wsis.envs.base.WSISEnv`.

    :param upper: the upper-level controller (or a wrapped learned upper policy).
    """

    observation_names = LOWER_OBS

    def __init__(
        self,
        config: ConfigLike = None,
        days: str | Sequence[WindDay] = "train",
        upper: BaseController | None = None,
        config_overrides: Mapping[str, Any] | None = None,
        learning_defaults: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(config, days, config_overrides, learning_defaults, render_mode)
        self.upper = self._inner(upper, GreedyUpper, "upper")
        self._lower_revenue = self.config.reward.lower_revenue
        self.observation_space = self._obs_space(len(LOWER_OBS))
        self.action_space = self._box(1, 1.0)

    def _start(self, context: EpisodeContext) -> NDArray[np.float32]:
        self.upper.reset(context)
        self._decide_upper()
        return self.lower_observation()

    def _decide_upper(self) -> None:
        action = self.upper.act(self.upper_observation())
        self.plant.command_inductions(self.scaling.inductions(action))

    def step(self, action: Action) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Simulate one minute with the battery power ``action``.

        :raise ActionError: ``action`` is not one finite number (nothing is simulated).
        """
        record = self._minute(self.scaling.battery_power(self._checked_action(action)[0]))
        reward = self.lower_reward(record)
        truncated = self.plant.done
        if truncated:
            obs = self._final_observation(record)
        else:
            if self.plant.t % self.f == 0:
                self._decide_upper()
            obs = self.lower_observation()
        return obs, reward, False, truncated, step_info(record)

    def _final_observation(self, record: MinuteRecord) -> NDArray[np.float32]:
        # After the last minute there is no next wind: repeat the last minute's wind with the
        # new P_G(t-1) and state of charge (only bootstrapping on truncation reads it).
        r = record
        return self.scales.lower(
            r["wind_speed"], r["wind_direction"], r["price"], r["P_G"], r["P_W"], r["soc"]
        )

    def physics_spec(self) -> dict[str, float | int]:
        """What the PINN actor loss needs to read physical units from the observation.

        :return: column indices of ``P_W`` and ``P_G(t-1)``, their power scale (MW), the battery
            action's range (MW), and the fluctuation threshold (MW/min).
        """
        return {
            "p_w_index": LOWER_OBS.index("P_W"),
            "p_g_prev_index": LOWER_OBS.index("P_G_prev"),
            "power_scale": self.scales.power,
            "p_low": self.scaling.p_low,
            "p_high": self.scaling.p_high,
            "ramp_limit": self.config.grid.ramp_limit,
        }
