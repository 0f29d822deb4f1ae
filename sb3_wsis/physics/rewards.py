"""The agents' rewards, seed Eqs. (26)-(29), with the profit they are built from, Eq. (14).

Money in dollars, powers in MW, one step is one minute (``dt`` = :data:`DT_HOURS` h). These are
the only formulas of the rewards: the plant writes each minute's revenue and ``G_L`` with them,
the environments compute every reward they return with them, and the metrics compute a day's
profit and penalty with them. The scalar functions take and return Python floats (they sit on
the environments' hot path); each is a single expression that works elementwise on NumPy
arrays too.

- Profit, Eq. (14): the revenue ``Pr P_G dt`` (:func:`revenue`) minus the degradation cost
  ``C_deg`` of Eq. (13) (:func:`~sb3_wsis.physics.degradation.degradation_cost`).
- Upper reward, Eqs. (26)-(27): ``r_U = sum over the f minutes of Pr P_W dt - G_U`` with
  ``G_U = kappa ||a_U - clip(a_U)||_1``, the distance of the safety rule of Eq. (25)
  (:func:`~sb3_wsis.physics.turbine.clip_induction`). :func:`upper_reward` is one minute's share:
  its sum over a decision's minutes is Eq. (26) when the distance is charged on the decision's
  first minute, as the plant does.
- Lower reward, Eqs. (28)-(29): ``r_L = -[C_deg + Pr (P_B - P_W)] - beta1 P_VG - beta2 G_L``.
  The seed writes the price term without ``dt``; here it is in dollars of the minute,
  ``-Pr (P_B - P_W) dt = Pr P_G dt`` by Eq. (17), the revenue. ``P_VG`` is the violation penalty
  of Eqs. (23)-(24) (:func:`~sb3_wsis.physics.grid.violation_penalty`) and ``G_L`` the battery's
  safety penalty, Eq. (29) (:func:`battery_limit_penalty`).

Two options of the project's config (``reward.*``) act here and nowhere else: ``scale``
multiplies every reward an environment returns (the metrics stay in dollars), and
``lower_revenue: battery`` drops the farm's revenue ``Pr P_W dt`` from the lower reward, leaving
the battery's share ``-Pr P_B dt`` (docs/design-notes.md, "Learning").

The order of the operations in each expression is the one the shipped policies were trained
with; reordering them would move rewards in their last bit.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_wsis.physics.battery import DT_HOURS

#: The revenue term of the lower reward (``reward.lower_revenue``): ``grid`` is the seed's
#: ``Pr P_G dt``; ``battery`` keeps only the battery's share ``-Pr P_B dt``.
LowerRevenue = Literal["grid", "battery"]


def revenue(price: float, p_grid: float, dt: float = DT_HOURS) -> float:
    """Revenue of the power sold to the grid, ``Pr P_G dt`` ($), the summand of Eq. (14).

    :param price: electricity price Pr ($/MWh).
    :param p_grid: grid power P_G (MW).
    :param dt: step length (h).
    """
    return price * p_grid * dt


def revenue_array(price: ArrayLike, p_grid: ArrayLike, dt: float = DT_HOURS) -> NDArray[np.float64]:
    """Vectorised :func:`revenue`, ``Pr P_G dt`` ($) of every minute (the same expression).

    :param price: Pr per minute ($/MWh).
    :param p_grid: P_G per minute (MW).
    :param dt: step length (h).
    """
    return np.asarray(price, dtype=np.float64) * np.asarray(p_grid, dtype=np.float64) * dt


def farm_revenue(price: float, p_wind: float, dt: float = DT_HOURS) -> float:
    """Value of the farm's power, ``Pr P_W dt`` ($), the summand of Eq. (26).

    :param price: electricity price Pr ($/MWh).
    :param p_wind: farm power P_W (MW).
    :param dt: step length (h).
    """
    return price * p_wind * dt


def profit(revenue: float, c_deg: float) -> float:
    """Profit ``Pr P_G dt - C_deg`` ($), Eq. (14), of a minute or summed over many.

    :param revenue: :func:`revenue` ($).
    :param c_deg: degradation cost C_deg, Eq. (13) ($).
    """
    return revenue - c_deg


def battery_limit_penalty(violation: float) -> float:
    """The battery's safety penalty G_L (MW), Eq. (29), from the projection's distance.

    ``G_L = |P_B + P_dis,max| + |P_B - P_ch,max| - P_ch,max - P_dis,max`` is 0 inside the power
    limits and twice the excess outside them: twice ``|requested - applied|``
    (:meth:`~sb3_wsis.physics.battery.Battery.project`). The plant's projection also keeps the
    energy window, whose excess is charged the same way; when only a power limit binds this is
    Eq. (29) exactly.

    :param violation: ``|requested - applied|`` battery power (MW).
    """
    return 2.0 * violation


def induction_penalty(distance: float, kappa: float, scale: float = 1.0) -> float:
    """The farm's safety penalty ``G_U = kappa ||a_U - clip(a_U)||_1``, Eq. (27), times ``scale``.

    :param distance: Manhattan distance of the requested inductions from the clipped ones (the
        record's ``G_U``, dimensionless).
    :param kappa: weight of the penalty (``reward.kappa``, $ per unit of induction).
    :param scale: ``reward.scale``.
    """
    return scale * kappa * distance


def lower_penalty(p_vg: float, g_l: float, beta1: float, beta2: float) -> float:
    """The lower reward's penalty ``beta1 P_VG + beta2 G_L`` ($), Eq. (28).

    :param p_vg: violation penalty P_VG, Eqs. (23)-(24) (MW), of a minute or summed.
    :param g_l: battery safety penalty G_L, Eq. (29) (MW), likewise.
    :param beta1: weight of P_VG (``reward.beta1``, $/MW).
    :param beta2: weight of G_L (``reward.beta2``, $/MW).
    """
    return beta1 * p_vg + beta2 * g_l


def upper_reward(price: float, p_wind: float, distance: float, kappa: float, scale: float = 1.0) -> float:
    """One minute's share of the farm agent's reward, Eqs. (26)-(27), times ``scale``.

    ``scale (Pr P_W dt - kappa distance)``: :func:`farm_revenue` minus :func:`induction_penalty`.

    :param price: electricity price Pr ($/MWh).
    :param p_wind: farm power P_W (MW).
    :param distance: the induction clipping distance charged in this minute (the record's
        ``G_U``; non-zero only on a decision's first minute).
    :param kappa: ``reward.kappa``.
    :param scale: ``reward.scale``.
    """
    return scale * (farm_revenue(price, p_wind) - induction_penalty(distance, kappa))


def lower_reward(
    revenue: float,
    c_deg: float,
    p_vg: float,
    g_l: float,
    *,
    beta1: float,
    beta2: float,
    scale: float = 1.0,
    lower_revenue: LowerRevenue = "grid",
    price: float = 0.0,
    p_wind: float = 0.0,
) -> float:
    """The battery agent's reward of one minute, Eqs. (28)-(29), times ``scale``.

    ``scale (Pr P_G dt - C_deg - beta1 P_VG - beta2 G_L)``; with ``lower_revenue="battery"``
    the farm's revenue ``scale Pr P_W dt`` is then subtracted, leaving ``-Pr P_B dt``.

    :param revenue: :func:`revenue` of the minute ($).
    :param c_deg: degradation cost C_deg, Eq. (13) ($).
    :param p_vg: violation penalty P_VG, Eqs. (23)-(24) (MW).
    :param g_l: battery safety penalty G_L, Eq. (29) (MW).
    :param beta1: ``reward.beta1`` ($/MW).
    :param beta2: ``reward.beta2`` ($/MW).
    :param scale: ``reward.scale``.
    :param lower_revenue: ``reward.lower_revenue``, :data:`LowerRevenue`.
    :param price: electricity price Pr ($/MWh); read only for ``battery``.
    :param p_wind: farm power P_W (MW); read only for ``battery``.
    :raise ValueError: ``lower_revenue`` is neither ``grid`` nor ``battery``.
    """
    reward = scale * (revenue - c_deg - beta1 * p_vg - beta2 * g_l)
    if lower_revenue == "battery":
        reward -= scale * price * p_wind * DT_HOURS
    elif lower_revenue != "grid":
        raise ValueError(f"lower_revenue must be 'grid' or 'battery', got {lower_revenue!r}")
    return reward
