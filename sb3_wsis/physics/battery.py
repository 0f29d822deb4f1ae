"""Battery energy storage: dynamics (Eq. 7), power limits (Eq. 8), energy window (Eq. 9).

Conventions: ``P_B > 0`` charges, ``P_B < 0`` discharges (MW); energy in MWh; one step is one
minute. The safety projection maps any requested power onto the set of powers that respect
BOTH the power limits and the energy window over the coming minute (the seed clips only the
power; here the stored energy can never leave ``[E_min, E_max]``).

The methods take and return Python floats: they sit on the environment's hot path, where
NumPy's per-call overhead on scalars would dominate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

#: One simulation step in hours (one minute): the package's only definition of it.
DT_HOURS = 1.0 / 60.0


class Projection(NamedTuple):
    """Result of :meth:`Battery.project`.

    :param power: the applied power (MW).
    :param violation: ``|requested - applied|`` (MW); the G_L penalty of Eq. (29) is twice this
        (Eq. 29 counts the excess once in each of its two absolute values), see
        :func:`sb3_wsis.physics.rewards.battery_limit_penalty`.
    """

    power: float
    violation: float


@dataclass(frozen=True)
class Battery:
    """Battery constants.

    :param e_min: lowest allowed energy (MWh).
    :param e_max: highest allowed energy (MWh).
    :param p_charge_max: charging limit (MW).
    :param p_discharge_max: discharging limit (MW).
    :param eta_charge: charging efficiency.
    :param eta_discharge: discharging efficiency.
    :param dt: step length (h).
    """

    e_min: float
    e_max: float
    p_charge_max: float
    p_discharge_max: float
    eta_charge: float = 0.98
    eta_discharge: float = 0.98
    dt: float = DT_HOURS

    def bounds(self, energy: float) -> tuple[float, float]:
        """Feasible power interval ``[low, high]`` (MW) at stored ``energy`` (MWh).

        ``high`` fills the battery at most to ``E_max`` in one step, ``low`` empties it at most to
        ``E_min``; both are further limited by the power ratings. The interval always holds 0.
        """
        room = max(self.e_max - energy, 0.0)
        stock = max(energy - self.e_min, 0.0)
        high = min(self.p_charge_max, room / (self.eta_charge * self.dt))
        low = -min(self.p_discharge_max, stock * self.eta_discharge / self.dt)
        return low, high

    def project(self, energy: float, power: float) -> Projection:
        """Safety projection of a requested power onto :meth:`bounds` (idempotent).

        :param energy: stored energy (MWh).
        :param power: requested power (MW).
        """
        low, high = self.bounds(energy)
        applied = min(max(power, low), high)
        return Projection(applied, abs(power - applied))

    def next_energy(self, energy: float, power: float) -> float:
        """Energy after one step at ``power`` (Eq. 7), with efficiencies on both sides.

        :param energy: stored energy (MWh).
        :param power: applied power (MW), inside :meth:`bounds`.
        :return: the new energy (MWh), guarded into the window against rounding.
        """
        if power >= 0.0:
            e = energy + self.eta_charge * power * self.dt
        else:
            e = energy + power / self.eta_discharge * self.dt
        # Rounding of room/(eta*dt)*eta*dt can overshoot the window by an ulp.
        return min(max(e, self.e_min), self.e_max)
