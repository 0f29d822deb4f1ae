"""Observation layouts, their normalisation constants, and the action scaling of the agents.

Actions are float32 boxes in [-1, 1] (what SB3's DDPG squashes to) and are rescaled here:

- battery: ``[-1, 1] -> [-P_dis_max, P_ch_max]`` (MW), linear;
- inductions: ``[-1, 1] -> [-m/2, (1 + m)/2]`` with the config's ``induction_margin`` ``m``,
  so that the safety rule of Eq. (25) and its kappa penalty are reachable.

Observations are divided by documented constants (:class:`ObservationScales`): speeds by the
cut-out speed, direction mapped to [-1, 1] by ``phi / 180 - 1``, prices by the config's price
(1 when the price is constant), powers by the farm's capacity (:attr:`WSISConfig.capacity`),
and the state of charge kept as a fraction of capacity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_wsis.errors import ActionError
from sb3_wsis.physics.turbine import NOMINAL_SPEED
from sb3_wsis.system.config import WSISConfig

#: Lower (battery) agent: the seed's ``[U, phi, Pr, P_G(t-1), P_W(t)]`` (section 3.2.2) plus the
#: state of charge, without which the battery's safety limits make the problem non-Markov.
LOWER_OBS = ("wind_speed", "wind_direction", "price", "P_G_prev", "P_W", "soc")
#: Upper (farm) agent: the seed's ``[U, phi, Pr]`` (section 3.2.1).
UPPER_OBS = ("wind_speed", "wind_direction", "price")
#: Joint single-agent baseline: the lower layout, with ``P_W`` of the previous minute because
#: the farm power of the decision minute depends on the action itself.
JOINT_OBS = ("wind_speed", "wind_direction", "price", "P_G_prev", "P_W_prev", "soc")


class LowerState(NamedTuple):
    """A lower observation in physical units (:meth:`ObservationScales.decode_lower`).

    :param wind_speed: free-stream speed (m/s).
    :param wind_direction: direction (deg).
    :param price: price ($/MWh).
    :param p_grid_prev: P_G of the previous minute (MW).
    :param p_wind: farm power of this minute (MW).
    :param soc: state of charge (fraction of capacity).
    """

    wind_speed: float
    wind_direction: float
    price: float
    p_grid_prev: float
    p_wind: float
    soc: float


@dataclass(frozen=True)
class ObservationScales:
    """Normalisation constants of the observations.

    :param wind: speed scale (m/s), the cut-out speed.
    :param price: price scale ($/MWh).
    :param power: power scale (MW), the farm's capacity.
    :param power_bound: bound of the normalised powers in the observation box.
    """

    wind: float
    price: float
    power: float
    power_bound: float

    @classmethod
    def from_config(cls, config: WSISConfig) -> ObservationScales:
        """Scales of a config (see the module docstring)."""
        power = config.capacity
        # The uncapped seed disk can exceed its 12 m/s "capacity" up to (cut_out/12)^3 times.
        uncapped = (config.turbine.cut_out / NOMINAL_SPEED) ** 3
        peak = 1.0 if config.turbine.rated_power is not None else uncapped
        bat = (config.battery.p_charge_max + config.battery.p_discharge_max) / power
        return cls(
            wind=config.turbine.cut_out,
            price=config.grid.price if config.grid.price > 0 else 1.0,
            power=power,
            power_bound=float(np.ceil(1.2 * peak + bat + 1.0)),
        )

    def direction(self, phi: Any) -> Any:
        """Normalised direction ``phi / 180 - 1`` in [-1, 1] (scalars or arrays).

        A known limit of the seed's scalar direction: it jumps from about +1 to -1 as the wind
        crosses north. The shipped site rarely blows from there (docs/configuration.md).
        """
        return phi / 180.0 - 1.0

    def upper(self, speed: float, phi: float, price: float) -> NDArray[np.float32]:
        """The normalised upper observation ``[U, phi, Pr]`` (:data:`UPPER_OBS`)."""
        return np.array([speed / self.wind, self.direction(phi), price / self.price], dtype=np.float32)

    def upper_many(self, speed: ArrayLike, phi: ArrayLike, price: ArrayLike) -> NDArray[np.float32]:
        """:meth:`upper` for every minute at once (the same float64 arithmetic, then float32)."""
        cols = [
            np.asarray(speed) / self.wind,
            self.direction(np.asarray(phi)),
            np.asarray(price) / self.price,
        ]
        return np.column_stack(cols).astype(np.float32)

    def lower(
        self, speed: float, phi: float, price: float, p_grid_prev: float, p_wind: float, soc: float
    ) -> NDArray[np.float32]:
        """The normalised lower observation (:data:`LOWER_OBS`; the joint one has the same scales)."""
        power = self.power
        return np.array(
            [
                speed / self.wind,
                phi / 180.0 - 1.0,
                price / self.price,
                p_grid_prev / power,
                p_wind / power,
                soc,
            ],
            dtype=np.float32,
        )

    def decode_lower(self, obs: ArrayLike) -> LowerState:
        """Physical values of a lower (or joint) observation; obs are float32, so ~1e-7 relative."""
        o = np.asarray(obs, dtype=np.float64)
        return LowerState(
            float(o[0] * self.wind),
            float((o[1] + 1.0) * 180.0),
            float(o[2] * self.price),
            float(o[3] * self.power),
            float(o[4] * self.power),
            float(o[5]),
        )

    def decode_upper(self, obs: ArrayLike) -> tuple[float, float, float]:
        """``(U, phi, Pr)`` in m/s, deg and $/MWh of an upper observation."""
        o = np.asarray(obs, dtype=np.float64)
        return float(o[0] * self.wind), float((o[1] + 1.0) * 180.0), float(o[2] * self.price)


def checked_vector(values: Any, size: int, what: str) -> NDArray[np.float64]:
    """``values`` as ``size`` finite float64 numbers, or one :class:`ActionError`.

    NumPy turns ``None`` into NaN and broadcasts a wrong length silently, and a NaN set point
    would make P_W, the revenue and the reward NaN without a word: refuse them here, before any
    state changes. Values outside the box are fine (they are clipped later).

    :param values: a sequence or array of ``size`` numbers (a scalar when ``size`` is 1).
    :param size: the expected number of values.
    :param what: what the values are, for the message (``"WSISLowerEnv action"``).
    :raise ActionError: ``None``, not numbers, another shape, or a NaN or infinite value.
    """
    if type(values) is np.ndarray and values.shape == (size,):
        # The common case, an agent's array, takes the shortest path: this runs every minute.
        array = values.astype(np.float64)
        if all(map(math.isfinite, array.tolist())):
            return array
    expected = f"{what}: expected {size} finite number(s), shape ({size},)"
    if values is None:
        raise ActionError(f"{expected}, got None")
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ActionError(f"{expected}, got {str(values)[:100]}") from None
    if array.ndim > 1 or array.size != size:
        raise ActionError(f"{expected}, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ActionError(f"{what}: every value must be a finite number, got {array.reshape(-1).tolist()}")
    return array.reshape(size)


@dataclass(frozen=True)
class ActionScaling:
    """Maps between the agents' [-1, 1] actions and physical set points.

    :param p_low: battery power at action -1 (MW, ``-P_dis_max``).
    :param p_high: battery power at action +1 (MW, ``P_ch_max``).
    :param a_low: induction at action -1.
    :param a_high: induction at action +1.
    """

    p_low: float
    p_high: float
    a_low: float
    a_high: float

    @classmethod
    def from_config(cls, config: WSISConfig) -> ActionScaling:
        """Scaling of a config."""
        b = config.battery
        m = config.episode.induction_margin
        on = b.enabled
        return cls(
            p_low=-b.p_discharge_max if on else 0.0,
            p_high=b.p_charge_max if on else 0.0,
            a_low=-0.5 * m,
            a_high=0.5 * (1.0 + m),
        )

    def battery_power(self, action: float) -> float:
        """Physical battery power (MW) of a [-1, 1] action (clipped to the box first).

        Powers within 1e-6 MW of zero are zero: the idle action of asymmetric limits is not a
        float32 number, and its rounding would otherwise trickle-charge an idle battery.
        """
        x = min(max(float(action), -1.0), 1.0)
        p = self.p_low + 0.5 * (x + 1.0) * (self.p_high - self.p_low)
        return 0.0 if abs(p) < 1e-6 else p

    def battery_action(self, power: float) -> float:
        """The [-1, 1] action that requests ``power`` (MW), clipped to the box."""
        span = self.p_high - self.p_low
        if span <= 0:
            return 0.0
        return min(max(2.0 * (power - self.p_low) / span - 1.0, -1.0), 1.0)

    def inductions(self, action: ArrayLike) -> NDArray[np.float64]:
        """Requested inductions of a [-1, 1] action vector (before the safety rule)."""
        x = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return self.a_low + 0.5 * (x + 1.0) * (self.a_high - self.a_low)

    def induction_action(self, alpha: ArrayLike) -> NDArray[np.float32]:
        """The [-1, 1] action vector that requests ``alpha``."""
        a = np.asarray(alpha, dtype=np.float64)
        x = 2.0 * (a - self.a_low) / (self.a_high - self.a_low) - 1.0
        return np.clip(x, -1.0, 1.0).astype(np.float32)
