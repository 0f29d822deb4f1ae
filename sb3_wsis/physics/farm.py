"""The wind farm: turbines and their wakes composed, seed Eqs. (1)-(6) and (16).

:meth:`Farm.evaluate` computes, for a block of minutes at once, every turbine's incoming
speed, effective induction and power. Turbines are swept from upstream to downstream because a
turbine's effective induction (parked outside cut-in/cut-out, lowered above rating) depends on
its own waked speed and sets the wake it casts on the turbines behind it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_wsis.physics.turbine import TurbineModel, disk_power, effective_induction
from sb3_wsis.physics.wake import Combination, Overlap, WakeTable, wake_deficit, waked_speed


@dataclass(frozen=True)
class FarmState:
    """Per-minute, per-turbine state of the farm; arrays of shape (T, n).

    :param alpha: effective inductions (what each rotor runs at, for power and wake).
    :param speed: incoming rotor speeds (m/s).
    :param power: turbine powers (MW).
    """

    alpha: NDArray[np.float64]
    speed: NDArray[np.float64]
    power: NDArray[np.float64]

    @property
    def total(self) -> NDArray[np.float64]:
        """Farm power P_W (MW) per minute, Eq. (16)."""
        total: NDArray[np.float64] = self.power.sum(axis=1)  # typed: NumPy's axis sum is Any
        return total


class Farm:
    """A layout of identical turbines with Jensen wakes.

    :param turbine: turbine constants.
    :param table: the layout's tabulated wake geometry.
    :param combination: how deficits combine (``rss``, ``linear`` or ``max``).
    """

    def __init__(self, turbine: TurbineModel, table: WakeTable, combination: Combination = "rss") -> None:
        self.turbine = turbine
        self.table = table
        self.combination: Combination = combination
        self.n = table.n

    @classmethod
    def build(
        cls,
        x: ArrayLike,
        y: ArrayLike,
        turbine: TurbineModel,
        k: float = 0.08,
        combination: Combination = "rss",
        overlap: Overlap = "hub",
        resolution: float = 1.0,
        wake: bool = True,
    ) -> Farm:
        """Farm from coordinates (m) and wake settings; see :class:`WakeTable`."""
        table = WakeTable(x, y, turbine.diameter, k, overlap, resolution, enabled=wake)
        return cls(turbine, table, combination)

    def wake_direction(self, direction: ArrayLike) -> NDArray[np.float64]:
        """The direction (deg) the wake geometry is evaluated at: the centre of its bin.

        :param direction: wind directions (deg).
        """
        return self.table.bin_of(direction).astype(np.float64) * self.table.resolution

    def evaluate(self, speed: ArrayLike, direction: ArrayLike, alpha: ArrayLike) -> FarmState:
        """Steady-state farm for each minute of a block.

        :param speed: free-stream speeds U_inf (m/s), shape (T,).
        :param direction: wind directions (deg), shape (T,) or scalar.
        :param alpha: commanded inductions after the safety rule, shape (n,) or (T, n).
        :return: the farm state of every minute.
        """
        u_inf = np.atleast_1d(np.asarray(speed, dtype=np.float64))
        n_t = u_inf.shape[0]
        bins = np.broadcast_to(self.table.bin_of(direction), (n_t,))
        cmd = np.broadcast_to(np.asarray(alpha, dtype=np.float64), (n_t, self.n))
        a_eff = np.zeros((n_t, self.n))
        u_rot = np.empty((n_t, self.n))
        rows = np.arange(n_t)
        single = bool((bins == bins[0]).all())
        for rank in range(self.n):
            if single:
                j = int(self.table.order[bins[0], rank])
                coef = self.table.coef[bins[0], :, j]  # (n,)
                u_j = waked_speed(u_inf, wake_deficit(a_eff, coef, self.combination, axis=1))
                a_eff[:, j] = effective_induction(u_j, cmd[:, j], self.turbine)
                u_rot[:, j] = u_j
            else:
                j_t = self.table.order[bins, rank]  # (T,)
                coef = self.table.coef[bins, :, j_t]  # (T, n)
                u_j = waked_speed(u_inf, wake_deficit(a_eff, coef, self.combination, axis=1))
                a_eff[rows, j_t] = effective_induction(u_j, cmd[rows, j_t], self.turbine)
                u_rot[rows, j_t] = u_j
        return FarmState(alpha=a_eff, speed=u_rot, power=disk_power(u_rot, a_eff, self.turbine))

    def evaluate_delayed(
        self, speed: float, direction: float, alpha: ArrayLike, history: NDArray[np.float64]
    ) -> FarmState:
        """One minute with wake advection: ``i``'s induction reaches ``j`` after ``x_ij / U``.

        :param speed: free-stream speed (m/s).
        :param direction: wind direction (deg).
        :param alpha: commanded inductions of this minute after the safety rule, shape (n,).
        :param history: effective inductions of the previous minutes, shape (H, n), oldest
            first; delays longer than ``H`` minutes use the oldest row (a steady start).
        :return: the farm state of this minute, shape (1, n).
        """
        b = int(self.table.bin_of(direction))
        cmd = np.asarray(alpha, dtype=np.float64)
        delay = self._delay_minutes(speed, b)
        n_hist = history.shape[0]
        a_eff = np.zeros(self.n)
        u_rot = np.empty(self.n)
        for j in self.table.order[b]:
            coef = self.table.coef[b, :, j]
            upstream = np.nonzero(coef)[0]
            if upstream.size:
                lag = delay[upstream, j] if n_hist else np.zeros(upstream.size, dtype=np.intp)
                idx = np.clip(n_hist - lag, 0, n_hist)
                # lag 0 is this minute's induction, already swept because i is upstream of j.
                a_up = np.where(
                    lag == 0,
                    a_eff[upstream],
                    history[np.minimum(idx, max(n_hist - 1, 0)), upstream] if n_hist else a_eff[upstream],
                )
                deficit = float(wake_deficit(a_up, coef[upstream], self.combination))
            else:
                deficit = 0.0
            u_rot[j] = waked_speed(speed, deficit)
            a_eff[j] = float(effective_induction(u_rot[j], cmd[j], self.turbine))
        power = disk_power(u_rot, a_eff, self.turbine)
        return FarmState(alpha=a_eff[None], speed=u_rot[None], power=power[None])

    def _delay_minutes(self, speed: float, b: int) -> NDArray[np.intp]:
        """Advection delay (whole minutes) of every pair at free-stream ``speed``."""
        dx: NDArray[np.float64] = np.maximum(self.table.downstream[b], 0.0)
        if speed <= 0 or not math.isfinite(speed):
            return np.zeros_like(dx, dtype=np.intp)
        return np.rint(dx / (speed * 60.0)).astype(np.intp)
