"""Power to the grid and the fluctuation rule, seed Eqs. (17)-(18) and (23)-(24).

Powers in MW; a fluctuation is the change of the grid power over one minute (MW per minute).
The scalar functions take and return Python floats: they sit on the plant's hot path.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Tolerance (MW) of the violation count, Eq. (42): a plan that sits exactly on the threshold
#: (as an LP's optimum does) must not count as a violation through rounding.
VO_TOLERANCE = 1e-6


def grid_power(p_wind: float, p_battery: float) -> float:
    """Power to the grid ``P_G = P_W - P_B`` (MW), Eq. (17).

    :param p_wind: farm power P_W (MW).
    :param p_battery: battery power P_B (MW, positive charges).
    """
    return p_wind - p_battery


def grid_power_array(p_wind: ArrayLike, p_battery: ArrayLike) -> NDArray[np.float64]:
    """Vectorised :func:`grid_power` (the same expression, minute by minute).

    :param p_wind: P_W per minute (MW).
    :param p_battery: P_B per minute (MW, positive charges).
    """
    return np.asarray(p_wind, dtype=np.float64) - np.asarray(p_battery, dtype=np.float64)


def fluctuation(p_grid: float, p_grid_prev: float) -> float:
    """One minute's grid power fluctuation ``P_FG = |P_G(t) - P_G(t-1)|`` (MW), Eq. (18).

    :param p_grid: P_G of the minute (MW).
    :param p_grid_prev: P_G of the minute before (MW).
    """
    return abs(p_grid - p_grid_prev)


def violation_penalty(fluctuation: float, threshold: float, nu: float) -> float:
    """Piecewise violation penalty P_VG (MW), Eqs. (23)-(24).

    Below the threshold the fluctuation itself; above it the threshold plus ``nu`` times the
    excess ``P_D = P_FG - P_FG,max``. Continuous and, for ``nu >= 1``, convex.

    :param fluctuation: P_FG = |P_G(t) - P_G(t-1)| (MW).
    :param threshold: P_FG,max (MW per minute).
    :param nu: slope above the threshold.
    """
    excess = fluctuation - threshold
    return fluctuation if excess <= 0.0 else threshold + nu * excess


def violation_penalty_array(fluctuation: ArrayLike, threshold: float, nu: float) -> NDArray[np.float64]:
    """Vectorised :func:`violation_penalty`."""
    p = np.asarray(fluctuation, dtype=np.float64)
    return p + (nu - 1.0) * np.maximum(p - threshold, 0.0)


def fluctuations(p_grid: ArrayLike, p_grid_initial: float) -> NDArray[np.float64]:
    """P_FG of every minute, Eq. (18), given the grid power before the first minute
    (:func:`fluctuation` of a whole series).

    :param p_grid: P_G per minute (MW).
    :param p_grid_initial: P_G of the minute before the first one (MW).
    """
    p = np.asarray(p_grid, dtype=np.float64)
    return np.abs(np.diff(p, prepend=p_grid_initial))
