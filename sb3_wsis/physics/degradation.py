"""Linearised battery degradation cost (Bordin et al. 2017), seed Eqs. (10)-(13).

``L_T,n = E * g_n * f_n`` is the lifetime throughput at depth of discharge ``g_n`` with ``f_n``
cycles to failure; ``L_T`` their mean (Eq. 11); ``K_deg = C_R / (L_T * RE)`` (Eq. 12), in $/MWh
when ``L_T`` is in MWh; the cost of a step is ``K_deg * max(-P_B, 0) * dt`` (Eq. 13).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray


def lifetime_throughput(capacity: float, dod: Sequence[float], cycles: Sequence[float]) -> float:
    """Mean lifetime throughput ``L_T`` (MWh) from a cycles-to-failure table, Eqs. (10)-(11).

    :param capacity: battery energy E (MWh) the depths refer to.
    :param dod: depths of discharge g_n (fractions).
    :param cycles: cycles to failure f_n at each depth.
    """
    g = np.asarray(dod, dtype=np.float64)
    f = np.asarray(cycles, dtype=np.float64)
    if g.shape != f.shape or g.size == 0:
        raise ValueError("dod and cycles must be non-empty and of the same length")
    return float(np.mean(capacity * g * f))


def degradation_coefficient(replacement_cost: float, throughput: float, round_trip_sqrt: float) -> float:
    """``K_deg = C_R / (L_T * RE)`` ($/MWh), Eq. (12).

    :param replacement_cost: C_R ($).
    :param throughput: L_T (MWh).
    :param round_trip_sqrt: RE, square root of the round-trip efficiency.
    """
    return replacement_cost / (throughput * round_trip_sqrt)


def degradation_cost(k_deg: float, power: float, dt: float) -> float:
    """Cost ($) of one step, Eq. (13): only discharge wears the battery in this model.

    :param k_deg: K_deg ($/MWh).
    :param power: applied battery power (MW, positive charges).
    :param dt: step length (h).
    """
    return k_deg * max(-power, 0.0) * dt


def degradation_cost_array(k_deg: float, power: ArrayLike, dt: float) -> NDArray[np.float64]:
    """Vectorised :func:`degradation_cost` of every step (the same expression).

    :param k_deg: K_deg ($/MWh).
    :param power: battery power per step (MW, positive charges).
    :param dt: step length (h).
    """
    return k_deg * np.maximum(-np.asarray(power, dtype=np.float64), 0.0) * dt
