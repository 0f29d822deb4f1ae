"""Model predictive control of the battery, the seed's baseline (section 4.1, method 1).

Every minute the controller forecasts the farm power over a horizon (default 60 minutes,
:mod:`sb3_wsis.controllers.forecast`), solves the battery schedule as a linear program
(:class:`~sb3_wsis.controllers.lp.BatteryLP`: Eq. 22 with the penalty of Eqs. 23-24 written
exactly, the battery of Eqs. 7-9) and applies the schedule's first minute: receding horizon,
re-solved every minute.

Terminal rule: while the horizon ends before the episode does, a soft term
``- w |E_H - E_ref|`` with ``w >= Pr + K_deg`` ($/MWh) makes every plan come back to the
reference energy, so the battery stays ready for ramps in both directions (the program would
otherwise never recharge, since charging withholds revenue). Once the horizon reaches the end
of the episode there is nothing after it to keep energy for: the episode's own rule applies
(``free`` by default, as the oracle's), so that with a perfect forecast and a horizon of the
whole episode the MPC is the oracle.

State: the controller counts its calls since :meth:`MPCLower.reset` (the minute index it needs
to read a perfect forecast) and tracks the stored energy and the last grid power in float64 by
replaying what it requested through the plant's battery model (projection and Eq. 7, the same
arithmetic as the plant): the float32 observation rounds the energy by up to ~4e-7 MWh, enough
for a plan that fills the battery to be clipped by the safety projection. The tracked values
are checked against every observation and replaced by it when they disagree by more than
float32 rounding (e.g. a plant started at another energy).

Measurement resolution: a causal forecast's P_W(t) is the float32 observation, rounded by up to
~1e-6 MW, so a plan that holds the grid's ramp exactly at the threshold could exceed it on the
plant by a few 1e-6 MW and be counted as a violation (VO's tolerance is 1e-6 MW). The program
plans against the threshold less that bound (:meth:`Forecast.rounding
<sb3_wsis.controllers.forecast.Forecast.rounding>`; 0 for forecasts that read the exact
powers), while its objective is still Eqs. 22-24's at the threshold itself.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.controllers.base import BaseController, EpisodeContext, Level
from sb3_wsis.controllers.forecast import MEASUREMENT_TOL, Forecast, ForecastKind, make_forecast
from sb3_wsis.controllers.lp import BatteryLP, LPPlan, Terminal
from sb3_wsis.controllers.wake_steering import WakeSteeringUpper
from sb3_wsis.errors import ConfigError
from sb3_wsis.system.spaces import LowerState, ObservationScales

EndRule = Literal["free", "at-least"]


def check_horizon(horizon: object, minutes: int) -> int:
    """Validate an MPC horizon against an episode length.

    :param horizon: the requested horizon (minutes).
    :param minutes: the episode's length (minutes).
    :return: the horizon as an int.
    :raises ConfigError: unless ``1 <= horizon <= minutes``.
    """
    if (
        isinstance(horizon, bool)
        or not isinstance(horizon, int | np.integer)
        or not 1 <= int(horizon) <= minutes
    ):
        raise ConfigError(
            f"MPC horizon: must be an integer number of minutes in [1, {minutes}] "
            f"(the episode's length), got {horizon!r}"
        )
    return int(horizon)


def check_end_rule(end: object) -> EndRule:
    """Validate an episode-end rule (``free`` or ``at-least``)."""
    if end not in ("free", "at-least"):
        raise ConfigError(f"terminal rule at the episode's end: must be 'free' or 'at-least', got {end!r}")
    return end


class MPCLower(BaseController):
    """Receding-horizon LP control of the battery (see the module docstring).

    :param horizon: planning horizon H (minutes, including the current one), default 60.
    :param forecast: ``persistence`` (default), ``noisy``, ``perfect`` or a
        :class:`~sb3_wsis.controllers.forecast.Forecast`.
    :param upper: model of the upper level the plant follows, used to map speed to farm
        power (default :class:`~sb3_wsis.controllers.wake_steering.WakeSteeringUpper`; pair the
        MPC with the same upper in the team).
    :param terminal_weight: weight w of the soft terminal term ($/MWh); default
        ``max(Pr) + K_deg`` of the horizon.
    :param soc_ref: reference state of charge of the soft terminal term (fraction of
        capacity), default 0.5, clipped into the energy window.
    :param end: rule once the horizon reaches the episode's end: ``free`` (default, the
        episode objective values no leftover energy) or ``at-least`` (end no emptier than the
        episode started).
    :param noise_std: the noisy forecast's speed error (m/s), see
        :class:`~sb3_wsis.controllers.forecast.NoisyForecast`.
    :param noise_rho: the noisy forecast's lag-one autocorrelation.
    :param rng: the noisy forecast's generator (or seed).
    """

    level: Level = "lower"
    name: str = "mpc"

    def __init__(
        self,
        horizon: int = 60,
        forecast: ForecastKind | Forecast = "persistence",
        upper: BaseController | None = None,
        terminal_weight: float | None = None,
        soc_ref: float = 0.5,
        end: EndRule = "free",
        noise_std: float = 0.5,
        noise_rho: float = 0.98,
        rng: np.random.Generator | int | None = 0,
    ) -> None:
        super().__init__()
        self.horizon = check_horizon(horizon, 1440)
        self.forecast = make_forecast(forecast, std=noise_std, rho=noise_rho, rng=rng)
        if upper is not None and upper.level != "upper":
            raise ConfigError(f"MPC upper model: must be an upper-level controller, got {upper!r}")
        self.upper = upper
        if terminal_weight is not None and not terminal_weight >= 0:
            raise ConfigError(f"MPC terminal_weight: must be >= 0 $/MWh, got {terminal_weight!r}")
        self.terminal_weight = terminal_weight
        if not 0 <= soc_ref <= 1:
            raise ConfigError(f"MPC soc_ref: must be in [0, 1] (fraction of capacity), got {soc_ref!r}")
        self.soc_ref = float(soc_ref)
        self.end = check_end_rule(end)
        #: The last plan solved (for inspection).
        self.last_plan: LPPlan | None = None
        #: Number of decisions whose relaxation charged and discharged at once / needed the MILP.
        self.simultaneous_decisions = 0
        self.milp_decisions = 0

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        config = context.config
        self.minutes = len(context.series)
        check_horizon(self.horizon, self.minutes)
        self.lp = BatteryLP.from_config(config)
        self.battery = self.lp.battery
        self.scales = ObservationScales.from_config(config)
        self.capacity = config.battery.capacity
        self.forecast.reset(context, self.upper or WakeSteeringUpper())
        b = config.battery
        self.e_ref = min(max(self.soc_ref * b.capacity, b.e_min), b.e_max)
        self.e_start = b.e_initial
        self.t = 0
        self._energy: float | None = b.e_initial
        self._p_grid_prev: float | None = None
        self.last_plan = None
        self.simultaneous_decisions = 0
        self.milp_decisions = 0

    # -- state -------------------------------------------------------------------------------------
    def _state(self, m: LowerState) -> tuple[float, float]:
        """Energy (MWh) and P_G(t-1) (MW): the tracked values unless the observation disagrees."""
        e_obs = m.soc * self.capacity
        energy = self._energy
        if energy is None or abs(energy - e_obs) > MEASUREMENT_TOL * self.capacity:
            energy = e_obs
        pg = self.forecast.initial_grid_power(m) if self.t == 0 else self._p_grid_prev
        if pg is None or abs(pg - m.p_grid_prev) > MEASUREMENT_TOL * self.scales.power:
            pg = m.p_grid_prev
        return energy, pg

    def _terminal(self, t: int, horizon: int, price: NDArray[np.float64]) -> Terminal:
        if t + horizon >= self.minutes:
            return Terminal("at-least", self.e_start) if self.end == "at-least" else Terminal("free")
        w = self.terminal_weight if self.terminal_weight is not None else float(price.max()) + self.lp.k_deg
        return Terminal("soft", self.e_ref, w)

    # -- decisions ---------------------------------------------------------------------------------
    def plan(self, obs: NDArray[np.float32]) -> LPPlan:
        """Solve the program of the current minute without acting (the benchmark times this)."""
        t = self.t
        if t >= self.minutes:
            raise RuntimeError(f"the episode has {self.minutes} minutes: call reset()")
        m = self.scales.decode_lower(obs)
        horizon = min(self.horizon, self.minutes - t)
        p_wind = self.forecast.predict(t, horizon, obs, m)
        price = self.forecast.price(t, horizon, m)
        energy, pg = self._state(m)
        # Plan inside the threshold by what the measurements cannot resolve, so that a counted
        # violation is one of the physics, not of float32 rounding.
        margin = self.forecast.rounding()
        return self.lp.solve(p_wind, price, energy, pg, self._terminal(t, horizon, price), margin=margin)

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """The first minute of the optimal plan.

        The action is float64: a float32 action would round the planned power by ~2e-7 MW and
        the plan would no longer be replayed exactly.
        """
        assert self.scaling is not None, "call reset() first"
        plan = self.plan(obs)
        self.last_plan = plan
        self.simultaneous_decisions += plan.simultaneous > 0
        self.milp_decisions += plan.method == "milp"
        action = np.array([self.scaling.battery_action(float(plan.p_battery[0]))], dtype=np.float64)
        # Track what the plant will do with this request (its projection and Eq. 7).
        energy = float(plan.energy[0])
        applied = self.battery.project(energy, self.scaling.battery_power(action[0])).power
        self._energy = self.battery.next_energy(energy, applied)
        self._p_grid_prev = float(plan.p_wind[0]) - applied
        self.t += 1
        return action


__all__ = ["MPCLower", "check_end_rule", "check_horizon"]
