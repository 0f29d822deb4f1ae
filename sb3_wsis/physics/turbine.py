"""Actuator-disk turbine, seed Eqs. (1)-(4) and the induction safety rule, Eq. (25).

All functions are pure NumPy and broadcast over turbines and time. Powers are in MW, speeds
in m/s, inductions dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Feasible range of the axial induction factor (seed, after Eq. 4).
INDUCTION_MIN = 0.0
INDUCTION_MAX = 0.5
#: Free-stream speed (m/s) at which the seed's uncapped disk is given its nominal power.
NOMINAL_SPEED = 12.0


@dataclass(frozen=True)
class TurbineModel:
    """Constants of one turbine type in the units the formulas need.

    :param diameter: rotor diameter D (m).
    :param air_density: rho (kg/m^3).
    :param power_scale: multiplier on the disk power (Table 1 "Powerscale").
    :param yaw: yaw angle (rad).
    :param cut_in: cut-in speed (m/s), Eq. (2).
    :param cut_out: cut-out speed (m/s), Eq. (2).
    :param rated_power: rated power (MW) or ``None`` for the seed's uncapped disk.
    """

    diameter: float
    air_density: float
    power_scale: float
    yaw: float
    cut_in: float
    cut_out: float
    rated_power: float | None = None

    @property
    def cos_yaw(self) -> float:
        """cos(yaw), the induction that bounds Cp's growth (Eq. 3)."""
        return math.cos(self.yaw)

    @property
    def area(self) -> float:
        """Swept rotor area A_r (m^2), Eq. (1)."""
        return math.pi * self.diameter**2 / 4.0

    @property
    def disk_constant(self) -> float:
        """``power_scale * 0.5 * rho * A / 1e6``: power (MW) per unit Cp per (m/s)^3."""
        return self.power_scale * 0.5 * self.air_density * self.area / 1e6

    @property
    def greedy_induction(self) -> float:
        """``cos(yaw) / 3``, the induction of maximal power without wakes (seed section 4.3)."""
        return self.cos_yaw / 3.0


def clip_induction(alpha: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """Safety rule of Eq. (25) and the distance charged by the kappa penalty of Eq. (27).

    :param alpha: requested inductions, one per turbine.
    :return: the inductions clipped to [0, 1/2] and the Manhattan distance between request and
        clipped action (``G_U / kappa``).
    """
    a = np.asarray(alpha, dtype=np.float64)
    clipped = np.clip(a, INDUCTION_MIN, INDUCTION_MAX)
    return clipped, float(np.abs(a - clipped).sum())


def power_coefficient(alpha: ArrayLike, cos_yaw: float = 1.0) -> NDArray[np.float64]:
    """``Cp = 4 a (cos(yaw) - a)^2``, Eq. (3).

    :param alpha: axial induction factors.
    :param cos_yaw: cosine of the yaw angle.
    """
    a = np.asarray(alpha, dtype=np.float64)
    return 4.0 * a * (cos_yaw - a) ** 2


def disk_power(speed: ArrayLike, alpha: ArrayLike, model: TurbineModel) -> NDArray[np.float64]:
    """Actuator-disk power ``power_scale * 0.5 rho A Cp U^3`` (MW), Eqs. (1) and (3).

    No cut-in, cut-out or rating is applied here; :func:`effective_induction` does that.

    :param speed: speed at the rotor's upstream side (m/s): the free stream for an unwaked
        turbine, the waked speed of Eq. (5) otherwise.
    :param alpha: axial induction factors.
    :param model: turbine constants.
    """
    u = np.asarray(speed, dtype=np.float64)
    return model.disk_constant * power_coefficient(alpha, model.cos_yaw) * u**3


def nominal_power(model: TurbineModel, count: int = 1) -> float:
    """Nominal power (MW) of ``count`` turbines, the farm's capacity.

    ``count`` times the rated power; for the seed's uncapped disk, the power of ``count``
    unwaked disks at :data:`NOMINAL_SPEED` and the greedy induction ``cos(yaw)/3``, where
    ``Cp = 16 cos(yaw)^3 / 27`` is Eq. (3) at its maximum: ``power_scale 0.5 rho A Cp U^3``
    (Eq. 1).

    :param model: turbine constants.
    :param count: number of turbines.
    """
    if model.rated_power is not None:
        return count * model.rated_power
    # Cp's maximum in closed form and the products in this order, not :func:`disk_power`'s: the
    # capacity scales every power of the observations, and trained policies hold its last bit.
    cp = 16.0 * model.cos_yaw**3 / 27.0
    return count * model.power_scale * 0.5 * model.air_density * model.area * cp * NOMINAL_SPEED**3 / 1e6


def rated_induction(speed: ArrayLike, model: TurbineModel) -> NDArray[np.float64]:
    """Induction at which the disk makes exactly its rated power, on the low-thrust branch.

    Solves ``power_scale * 0.5 rho A 4a(c - a)^2 U^3 = P_rated`` for ``a`` in ``[0, c/3]``
    (``c = cos(yaw)``) in closed form (trigonometric root of the cubic ``x(1 - x)^2 = r`` with
    ``a = c x``). Where even ``a = c/3`` stays below rating, the result is ``+inf`` (no limit).

    :param speed: rotor speeds (m/s).
    :param model: turbine constants; ``rated_power`` must be set.
    :return: the rated induction per element.
    """
    if model.rated_power is None:
        raise ValueError("rated_induction needs a turbine with rated_power")
    u = np.asarray(speed, dtype=np.float64)
    c = model.cos_yaw
    with np.errstate(divide="ignore"):
        r = model.rated_power / (model.disk_constant * 4.0 * c**3 * u**3)
    below = ~(r < 4.0 / 27.0)
    arg = np.clip(13.5 * np.where(below, 0.0, r) - 1.0, -1.0, 1.0)
    # Smallest of the three real roots of x^3 - 2x^2 + x - r = 0.
    x = 2.0 / 3.0 + (2.0 / 3.0) * np.cos(np.arccos(arg) / 3.0 - 4.0 * math.pi / 3.0)
    return np.where(below, np.inf, c * x)


def effective_induction(speed: ArrayLike, alpha: ArrayLike, model: TurbineModel) -> NDArray[np.float64]:
    """Induction a turbine actually runs at, for power and for its wake.

    Outside ``[cut_in, cut_out]`` (Eq. 2, tested at the turbine's own incoming speed) the
    turbine is parked: ``a = 0``, no power, no wake. With a rating, a command that would exceed
    the rated power is replaced by the rated induction (region 3: the rotor sheds power by
    lowering its thrust, so its wake weakens too); reference/wake-validation.md.

    :param speed: incoming rotor speeds (m/s).
    :param alpha: commanded inductions after the safety rule.
    :param model: turbine constants.
    """
    u = np.asarray(speed, dtype=np.float64)
    a = np.asarray(alpha, dtype=np.float64)
    running = (u >= model.cut_in) & (u <= model.cut_out)
    if model.rated_power is not None:
        # Cp grows on [0, c/3], so any command above rating (even one beyond c/3) is answered
        # by the rated induction on the low-thrust branch.
        over = disk_power(u, a, model) > model.rated_power
        a = np.where(over, rated_induction(u, model), a)
    return np.where(running, a, 0.0)


def turbine_power(speed: ArrayLike, alpha: ArrayLike, model: TurbineModel) -> NDArray[np.float64]:
    """Power (MW) of turbines with incoming ``speed`` and commanded ``alpha``.

    :param speed: incoming rotor speeds (m/s).
    :param alpha: commanded inductions after the safety rule.
    :param model: turbine constants.
    """
    a_eff = effective_induction(speed, alpha, model)
    return disk_power(speed, a_eff, model)
