"""Rule-based power smoothing: what a utility deploys first (reference/bess-mpc.md).

Three lower-level controllers that turn the farm power into a smoother grid target and let the
battery make up the difference, all with the same state-of-charge feedback and the plant's
safety projection:

- :class:`RampLimiterLower`: the grid power follows the farm power at most ``R_set`` per minute
  (``R_set = 0.95 R`` by default, a margin under the threshold of Eq. 19);
- :class:`MovingAverageLower`: the grid target is the mean farm power of the last ``N`` minutes;
- :class:`LowPassLower`: the grid target is a first-order low-pass filter of the farm power with
  time constant ``tau``.

Every minute (the observation in physical units, :meth:`ObservationScales.decode_lower`)::

    P_soc  = clip(k_soc (E - E_ref), -P_soc_max, +P_soc_max)      # MW; k_soc in 1/h
    target = smooth(P_W) + P_soc                                   # grid target (MW)
    P_B    = project(P_W - target)                                 # Eqs. (8)-(9)

The feedback term exports a little more while the battery is above its reference energy and a
little less below it, so the battery drifts back towards ``E_ref`` between events instead of
staying full or empty. The filters' phase lag makes them move much more energy through the
battery than the ramp limiter, which only acts on ramps steeper than ``R_set``.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections import deque

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.controllers.base import BaseController, EpisodeContext, Level
from sb3_wsis.errors import ConfigError
from sb3_wsis.system.plant import build_battery
from sb3_wsis.system.spaces import LowerState, ObservationScales


class SocFeedbackLower(BaseController):
    """Base of the smoothing rules: state-of-charge feedback and the battery's projection.

    Subclasses implement :meth:`grid_power`, the grid power they aim at this minute.

    :param k_soc: feedback gain (1/h: MW per MWh above the reference), default 1.
    :param soc_ref: reference state of charge (fraction of capacity), default 0.5, clipped into
        the energy window.
    :param soc_power_max: largest feedback power (MW); default a third of the smaller power
        rating of the battery.
    """

    level: Level = "lower"

    def __init__(self, k_soc: float = 1.0, soc_ref: float = 0.5, soc_power_max: float | None = None) -> None:
        super().__init__()
        _positive(k_soc, "k_soc", "1/h", strict=False)
        if not 0 <= soc_ref <= 1:
            raise ConfigError(
                f"{self.name} soc_ref: must be in [0, 1] (fraction of capacity), got {soc_ref!r}"
            )
        if soc_power_max is not None:
            _positive(soc_power_max, "soc_power_max", "MW", strict=False)
        self.k_soc = float(k_soc)
        self.soc_ref = float(soc_ref)
        self.soc_power_max = soc_power_max

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        config = context.config
        b = config.battery
        self.battery = build_battery(config)
        self.scales = ObservationScales.from_config(config)
        self.capacity = b.capacity
        self.e_ref = min(max(self.soc_ref * b.capacity, b.e_min), b.e_max)
        limit = min(self.battery.p_charge_max, self.battery.p_discharge_max) / 3.0
        self.p_soc_max = limit if self.soc_power_max is None else float(self.soc_power_max)
        self.ramp = config.grid.ramp_limit

    def soc_power(self, energy: float) -> float:
        """Feedback power ``clip(k_soc (E - E_ref), +-P_soc_max)`` (MW) at ``energy`` (MWh)."""
        return min(max(self.k_soc * (energy - self.e_ref), -self.p_soc_max), self.p_soc_max)

    @abstractmethod
    def grid_power(self, state: LowerState, soc_power: float) -> float:
        """Grid power (MW) the rule aims at this minute.

        :param state: the observation in physical units.
        :param soc_power: the feedback power of this minute (MW).
        """

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        assert self.scaling is not None, "call reset() first"
        state = self.scales.decode_lower(obs)
        energy = state.soc * self.capacity
        target = self.grid_power(state, self.soc_power(energy))
        # P_B = P_W - P_G, projected as the plant would (the battery may not be able to follow).
        power = self.battery.project(energy, state.p_wind - target).power
        return np.array([self.scaling.battery_action(power)], dtype=np.float32)


class RampLimiterLower(SocFeedbackLower):
    """Ramp-rate limiter with state-of-charge recovery, the industry default.

    ``P_G = P_G(t-1) + clip(P_W + P_soc - P_G(t-1), -R_set, +R_set)`` with ``R_set = ramp_fraction * R``.

    :param ramp_fraction: ``R_set / R``, default 0.95.
    :param k_soc: see :class:`SocFeedbackLower`.
    :param soc_ref: see :class:`SocFeedbackLower`.
    :param soc_power_max: see :class:`SocFeedbackLower`.
    """

    name: str = "ramp-limiter"

    def __init__(
        self,
        ramp_fraction: float = 0.95,
        k_soc: float = 1.0,
        soc_ref: float = 0.5,
        soc_power_max: float | None = None,
    ) -> None:
        super().__init__(k_soc, soc_ref, soc_power_max)
        if not 0 < ramp_fraction <= 1:
            raise ConfigError(f"ramp-limiter ramp_fraction: must be in (0, 1], got {ramp_fraction!r}")
        self.ramp_fraction = float(ramp_fraction)

    def grid_power(self, state: LowerState, soc_power: float) -> float:
        # The feedback enters before the rate limit, so the recovery itself never breaks R_set.
        r_set = self.ramp_fraction * self.ramp
        step = state.p_wind + soc_power - state.p_grid_prev
        return state.p_grid_prev + min(max(step, -r_set), r_set)


class MovingAverageLower(SocFeedbackLower):
    """Grid target: the mean farm power of the last ``window`` minutes (this one included).

    :param window: N (minutes), default 15 (10..30 is usual); shorter at the episode's start.
    :param k_soc: see :class:`SocFeedbackLower`.
    :param soc_ref: see :class:`SocFeedbackLower`.
    :param soc_power_max: see :class:`SocFeedbackLower`.
    """

    name: str = "moving-average"

    def __init__(
        self, window: int = 15, k_soc: float = 1.0, soc_ref: float = 0.5, soc_power_max: float | None = None
    ) -> None:
        super().__init__(k_soc, soc_ref, soc_power_max)
        if not (isinstance(window, int) and not isinstance(window, bool) and 1 <= window <= 1440):
            raise ConfigError(
                f"moving-average window: must be an integer in [1, 1440] minutes, got {window!r}"
            )
        self.window = window

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        self._history: deque[float] = deque(maxlen=self.window)
        self._sum = 0.0

    def grid_power(self, state: LowerState, soc_power: float) -> float:
        if len(self._history) == self.window:
            self._sum -= self._history[0]
        self._history.append(state.p_wind)
        self._sum += state.p_wind
        return self._sum / len(self._history) + soc_power


class LowPassLower(SocFeedbackLower):
    """Grid target: ``y_t = y_{t-1} + (1 - exp(-1/tau)) (P_W,t - y_{t-1})``, ``y_{-1} = P_W(0)``.

    The exact discretisation of ``tau dy/dt = P_W - y`` over one minute with ``P_W`` held.

    :param tau: time constant (minutes), default 10 (5..30 is usual).
    :param k_soc: see :class:`SocFeedbackLower`.
    :param soc_ref: see :class:`SocFeedbackLower`.
    :param soc_power_max: see :class:`SocFeedbackLower`.
    """

    name: str = "low-pass"

    def __init__(
        self, tau: float = 10.0, k_soc: float = 1.0, soc_ref: float = 0.5, soc_power_max: float | None = None
    ) -> None:
        super().__init__(k_soc, soc_ref, soc_power_max)
        _positive(tau, "tau", "minutes", strict=True)
        self.tau = float(tau)
        self.gain = 1.0 - math.exp(-1.0 / self.tau)

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        self._y: float | None = None

    def grid_power(self, state: LowerState, soc_power: float) -> float:
        y = state.p_wind if self._y is None else self._y
        self._y = y + self.gain * (state.p_wind - y)
        return self._y + soc_power


def _positive(value: object, key: str, unit: str, strict: bool) -> None:
    ok = (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and (value > 0 if strict else value >= 0)
    )
    if not ok:
        raise ConfigError(f"smoothing {key}: must be {'>' if strict else '>='} 0 {unit}, got {value!r}")


__all__ = ["LowPassLower", "MovingAverageLower", "RampLimiterLower", "SocFeedbackLower"]
