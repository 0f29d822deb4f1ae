"""The battery schedule as a linear program: one builder shared by the MPC and the oracle.

Over a horizon of ``H`` minutes with a farm power forecast ``P_W,t`` (MW), the program chooses
per minute a charging power ``c_t`` in ``[0, P_ch_max]``, a discharging power ``d_t`` in
``[0, P_dis_max]`` (MW), the energy ``E_{t+1}`` in ``[E_min, E_max]`` (MWh) and two auxiliary
powers ``a_t >= |P_G,t - P_G,t-1|`` and ``s_t >= a_t - R`` (MW), with

- ``P_G,t = P_W,t - c_t + d_t`` (Eq. 17 with ``P_B = c - d``; the plant has no curtailment);
- ``E_{t+1} = E_t + (eta_ch c_t - d_t / eta_dis) dt`` (Eq. 7, ``dt = 1/60`` h);

and maximises the lower level's objective (Eq. 22 written as a maximisation, the seed's
``Pr (P_G) dt - C_deg - beta1 P_VG``)::

    sum_t  Pr_t dt P_G,t  -  K_deg dt d_t  -  beta1 (a_t + (nu - 1) s_t)   -  terminal term

``a + (nu - 1) max(a - R, 0)`` is exactly the piecewise penalty P_VG of Eqs. (23)-(24) (convex
for ``nu >= 1``), so the program's value is the sum of the environment's unscaled lower rewards
(``G_L = 0``: a plan never leaves the battery's limits). The battery model is the plant's
(:class:`~sb3_wsis.physics.battery.Battery`), so a plan replayed in the simulator gives the same
energies and the same objective.

**Simultaneous charging and discharging.** The environment applies only the net power
``P_B = c - d``; a plan with ``c_t, d_t > 0`` in the same minute stores ``eta_ch c - d / eta_dis``
while the net power would store more, so it would not do what was planned. Raising both ``c``
and ``d`` by ``e`` leaves ``P_G`` unchanged, loses ``(1/eta_dis - eta_ch) e dt`` of energy and costs
``K_deg e dt``: the program does it only when throwing stored energy away has value, e.g. a full
battery, no curtailment and a steep penalty on an up-ramp (it "burns" power in the losses), or at
no cost at all when ``K_deg = 0`` and the energy has no value (a degenerate tie). Every solution
is checked (``min(c, d) > 1e-9``); when it happens, :meth:`BatteryLP.solve` first tries the net
schedule (optimal too if it stays feasible and loses no value, the tie case) and otherwise
re-solves with a binary ``z_t`` per offending minute (``c_t <= P_ch_max z_t``,
``d_t <= P_dis_max (1 - z_t)``) by :func:`scipy.optimize.milp`, adding minutes until none is
left. Each such MILP relaxes the exact problem (complementarity on some minutes only); once its
optimum is complementary in every minute it is feasible for the exact problem, hence optimal
for it: the applied schedule is exact, not a heuristic (``tests/test_lp.py`` checks it against
brute force on constructed cases that trigger it).

**Terminal state** (:class:`Terminal`): ``free`` (the energy left has no value, as in the
episode objective: the oracle's default, see :mod:`sb3_wsis.controllers.oracle`), ``at-least``
(``E_H >= E_T``, e.g. the day must not end emptier than it started) or ``soft``
(``- w |E_H - E_ref|``, the MPC's receding horizon).

**Exact violation count** (``vo_weight > 0``): a binary ``v_t`` per minute with
``a_t <= R + M_t v_t`` and ``- vo_weight v_t`` in the objective, solved by
:func:`scipy.optimize.milp`; see :class:`~sb3_wsis.controllers.oracle.OracleLower`.

The constant structure (matrices and bounds) of a horizon length is built once with vectorised
:mod:`scipy.sparse` construction and cached; a decision only updates the right-hand sides, the
price and the terminal bounds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import Bounds, LinearConstraint, linprog, milp

from sb3_wsis.errors import ConfigError
from sb3_wsis.physics.battery import Battery
from sb3_wsis.physics.degradation import degradation_cost_array
from sb3_wsis.physics.grid import VO_TOLERANCE, fluctuations, grid_power_array, violation_penalty_array
from sb3_wsis.physics.rewards import lower_penalty, profit, revenue_array
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.plant import build_battery, k_deg

#: ``min(c_t, d_t)`` above this (MW) counts as simultaneous charging and discharging.
SIMULTANEOUS_TOL = 1e-9
#: Rounds of adding complementarity binaries before binaries are put on every minute.
_MAX_ROUNDS = 8

TerminalKind = Literal["free", "at-least", "soft"]


@dataclass(frozen=True)
class Terminal:
    """How a plan values the energy it leaves at its last minute.

    :param kind: ``free`` (no value, no constraint), ``at-least`` (``E_H >= energy``) or
        ``soft`` (a cost ``weight * |E_H - energy|`` in $).
    :param energy: the bound or the reference E_ref (MWh).
    :param weight: the soft term's weight ($/MWh); at least ``Pr + K_deg`` makes the plan
        return to E_ref rather than sell or keep the difference.
    """

    kind: TerminalKind = "free"
    energy: float = 0.0
    weight: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("free", "at-least", "soft"):
            raise ConfigError(f"terminal: must be one of 'free', 'at-least', 'soft', got {self.kind!r}")
        if self.kind == "soft" and not self.weight >= 0:
            raise ConfigError(f"terminal weight: must be >= 0 $/MWh, got {self.weight!r}")

    def cost(self, energy: float) -> float:
        """The terminal term ($) of a plan ending at ``energy`` (MWh)."""
        return self.weight * abs(energy - self.energy) if self.kind == "soft" else 0.0


@dataclass(frozen=True)
class LPPlan:
    """A battery schedule the environment can apply as it is (no simultaneous c and d).

    Arrays have one entry per minute of the horizon, ``energy`` one more (it starts at E_0).

    :param p_wind: the farm power the plan assumed (MW).
    :param price: the prices it assumed ($/MWh).
    :param charge: charging powers c_t (MW).
    :param discharge: discharging powers d_t (MW).
    :param energy: stored energy E_0 .. E_H (MWh).
    :param p_grid_prev: P_G before the first minute (MW).
    :param objective: the plan's lower objective, revenue minus degradation minus
        ``beta1 * sum P_VG`` ($), i.e. what the environment's unscaled rewards will sum to.
    :param terminal_cost: the soft terminal term ($, 0 otherwise).
    :param violations: minutes with ``P_FG > R + 1e-6`` (Eq. 42).
    :param value: what the solver maximised: objective minus terminal cost minus
        ``vo_weight * violations`` ($).
    :param simultaneous: minutes where the linear relaxation charged and discharged at once.
    :param method: ``lp``, ``lp+net`` (the relaxation's net schedule was optimal) or ``milp``.
    """

    p_wind: NDArray[np.float64]
    price: NDArray[np.float64]
    charge: NDArray[np.float64]
    discharge: NDArray[np.float64]
    energy: NDArray[np.float64]
    p_grid_prev: float
    objective: float
    terminal_cost: float
    violations: int
    value: float
    simultaneous: int
    method: str

    @property
    def p_battery(self) -> NDArray[np.float64]:
        """Net battery power ``P_B = c - d`` (MW, positive charges): what the plant applies."""
        return self.charge - self.discharge

    @property
    def p_grid(self) -> NDArray[np.float64]:
        """Grid power ``P_G = P_W - P_B`` (MW), Eq. (17)."""
        return grid_power_array(self.p_wind, self.p_battery)

    def __len__(self) -> int:
        return len(self.p_wind)


class _Structure:
    """Constant part of the program for one horizon length ``H`` (sparse, vectorised).

    Variables, in blocks of ``H``: ``c, d, E_1..E_H, a, s``, then ``z`` (the soft terminal's
    ``|E_H - E_ref|``). Inequalities ``A_ub x <= b_ub``: ``a_t >= +(P_G,t - P_G,t-1)``,
    ``a_t >= -(P_G,t - P_G,t-1)``, ``a_t - s_t <= R``, ``z >= +-(E_H - E_ref)``. Equalities:
    the energy balance of Eq. (7).
    """

    def __init__(self, horizon: int, battery: Battery) -> None:
        h = self.h = horizon
        self.n = 5 * h + 1
        cc, dd, ee, aa, ss = (k * h for k in range(5))
        self.z = zz = 5 * h
        t, tp = np.arange(h), np.arange(1, h)
        one = np.ones(h)
        dt, eta_c, eta_d = battery.dt, battery.eta_charge, battery.eta_discharge
        # Energy balance: E_{t+1} - E_t - eta_ch dt c_t + dt / eta_dis d_t = 0 (E_0 on the rhs).
        self.a_eq = _sparse(
            (h, self.n),
            (t, ee + t, one),
            (t, cc + t, -eta_c * dt * one),
            (t, dd + t, dt / eta_d * one),
            (tp, ee + tp - 1, -one[1:]),
        )
        # dP_G,t = dW_t - (c_t - d_t) + (c_{t-1} - d_{t-1}), dW on the rhs; rows +-dP_G - a <= 0.
        entries = []
        for sign, row0 in ((1.0, 0), (-1.0, h)):
            r = row0 + t
            entries += [
                (r, aa + t, -one),
                (r, cc + t, -sign * one),
                (r, dd + t, sign * one),
                (r[1:], cc + tp - 1, sign * one[1:]),
                (r[1:], dd + tp - 1, -sign * one[1:]),
            ]
        entries += [(2 * h + t, aa + t, one), (2 * h + t, ss + t, -one)]  # a_t - s_t <= R
        last = np.array([ee + h - 1])
        entries += [  # +-(E_H - E_ref) - z <= 0
            (np.array([3 * h]), last, np.array([1.0])),
            (np.array([3 * h + 1]), last, np.array([-1.0])),
            (np.array([3 * h, 3 * h + 1]), np.array([zz, zz]), np.array([-1.0, -1.0])),
        ]
        self.a_ub = _sparse((3 * h + 2, self.n), *entries)
        self.lb = np.zeros(self.n)
        self.ub = np.full(self.n, np.inf)
        self.ub[cc : cc + h] = battery.p_charge_max
        self.ub[dd : dd + h] = battery.p_discharge_max
        self.lb[ee : ee + h] = battery.e_min
        self.ub[ee : ee + h] = battery.e_max

    @cached_property
    def a_all(self) -> sp.csr_array:
        """Inequalities stacked over equalities, for :func:`scipy.optimize.milp`."""
        stacked: sp.csr_array = sp.vstack([self.a_ub, self.a_eq], format="csr")  # typed: the stubs' is Any
        return stacked


def _sparse(
    shape: tuple[int, int], *entries: tuple[NDArray[Any], NDArray[Any], NDArray[Any]]
) -> sp.csr_array:
    """A CSR matrix from blocks of ``(rows, cols, values)`` triplets."""
    rows, cols, vals = (np.concatenate(parts) for parts in zip(*entries, strict=True))
    return sp.csr_array((vals, (rows, cols)), shape=shape)


@dataclass(frozen=True)
class _Program:
    """One instance of the program: its structure and the data of the decision."""

    s: _Structure
    w: NDArray[np.float64]
    price: NDArray[np.float64]
    e0: float
    p_grid_prev: float
    terminal: Terminal
    vo_weight: float
    #: The threshold the program plans against: R less the caller's margin.
    ramp: float
    c: NDArray[np.float64]
    b_ub: NDArray[np.float64]
    b_eq: NDArray[np.float64]
    lb: NDArray[np.float64]
    ub: NDArray[np.float64]


class BatteryLP:
    """The battery scheduling program of the lower level (see the module docstring).

    :param battery: the plant's battery (:func:`~sb3_wsis.system.plant.build_battery`).
    :param k_deg: degradation coefficient K_deg ($/MWh), Eq. (12).
    :param beta1: weight of the violation penalty ($/MW), Eq. (28).
    :param nu: slope of the penalty above the threshold, Eq. (23).
    :param ramp_limit: the threshold R = P_FG,max (MW/min), Eq. (19).
    :param presolve: HiGHS presolve; off by default because it costs more than it saves on
        these programs (2.3 vs 3.2 ms at H = 60, 0.105 vs 0.118 s for a whole day).
    """

    def __init__(
        self,
        battery: Battery,
        k_deg: float,
        beta1: float,
        nu: float,
        ramp_limit: float,
        presolve: bool = False,
    ) -> None:
        self.battery = battery
        self.k_deg = float(k_deg)
        self.beta1 = float(beta1)
        self.nu = float(nu)
        self.ramp = float(ramp_limit)
        self.dt = battery.dt
        self._options = {"presolve": presolve}
        self._structures: dict[int, _Structure] = {}

    @classmethod
    def from_config(cls, config: WSISConfig, presolve: bool = False) -> BatteryLP:
        """The program of a config's plant, economics and rewards.

        :raises ConfigError: if the battery can neither charge nor discharge (nothing to plan).
        """
        require_battery(config, "an LP battery schedule")
        return cls(
            build_battery(config),
            k_deg(config),
            config.reward.beta1,
            config.grid.nu,
            config.grid.ramp_limit,
            presolve=presolve,
        )

    def structure(self, horizon: int) -> _Structure:
        """The cached constant part of the program for ``horizon`` minutes."""
        s = self._structures.get(horizon)
        if s is None:
            s = self._structures[horizon] = _Structure(horizon, self.battery)
        return s

    # -- solving ---------------------------------------------------------------------------------
    def solve(
        self,
        p_wind: ArrayLike,
        price: ArrayLike,
        energy: float,
        p_grid_prev: float,
        terminal: Terminal | None = None,
        vo_weight: float = 0.0,
        margin: float = 0.0,
    ) -> LPPlan:
        """Optimal schedule over ``len(p_wind)`` minutes.

        :param p_wind: farm power P_W,t (MW) per minute, minute 0 first.
        :param price: price Pr_t ($/MWh), one per minute or a scalar.
        :param energy: stored energy E_0 at the start of minute 0 (MWh).
        :param p_grid_prev: P_G of the minute before minute 0 (MW).
        :param terminal: the terminal rule (default :class:`Terminal` ``free``).
        :param vo_weight: cost ($) of each minute above the threshold; > 0 solves the exact
            violation count as a MILP.
        :param margin: plan against the threshold ``R - margin`` (MW/min), e.g. the error bound
            of a measured ``p_wind``, so that a plan at the threshold is one on the plant too;
            the plan's objective and violations are still those of Eqs. 22-24 at ``R``.
        :return: the schedule, free of simultaneous charging and discharging.
        """
        w = np.asarray(p_wind, dtype=np.float64).ravel()
        h = w.size
        if h == 0:
            raise ConfigError("LP horizon: must be at least 1 minute, got 0")
        pr = np.broadcast_to(np.asarray(price, dtype=np.float64), (h,)).copy()
        if not (np.isfinite(w).all() and np.isfinite(pr).all()):
            raise ValueError("p_wind and price must be finite")
        if not vo_weight >= 0:
            raise ConfigError(f"vo_weight: must be >= 0 $ per violation, got {vo_weight!r}")
        if not 0 <= margin < self.ramp:
            raise ConfigError(f"LP margin: must be in [0, {self.ramp}) MW/min, got {margin!r}")
        prog = self._program(
            w, pr, float(energy), float(p_grid_prev), terminal or Terminal(), float(vo_weight), float(margin)
        )
        no_binaries = np.zeros(0, dtype=np.intp)
        x = self._milp(prog, no_binaries) if prog.vo_weight > 0 else self._linprog(prog)
        plan = self._plan(prog, *self._split(prog, x), simultaneous=0, method="lp")
        both = np.flatnonzero(np.minimum(plan.charge, plan.discharge) > SIMULTANEOUS_TOL)
        plan = replace(plan, simultaneous=both.size, method="milp" if prog.vo_weight > 0 else "lp")
        if both.size == 0:
            return plan
        netted = self._net(prog, plan)
        return netted if netted is not None else self._complementary(prog, plan, both)

    def _program(
        self,
        w: NDArray[np.float64],
        pr: NDArray[np.float64],
        e0: float,
        pg0: float,
        term: Terminal,
        vo: float,
        margin: float = 0.0,
    ) -> _Program:
        s = self.structure(w.size)
        h, dt = s.h, self.dt
        c = np.empty(s.n)
        c[:h] = pr * dt  # charging withholds Pr dt per MW from the grid
        c[h : 2 * h] = (self.k_deg - pr) * dt  # discharging sells at Pr but wears at K_deg
        c[2 * h : 3 * h] = 0.0
        c[3 * h : 4 * h] = self.beta1
        c[4 * h : 5 * h] = self.beta1 * (self.nu - 1.0)
        dw = np.diff(w, prepend=pg0)
        b_ub = np.empty(3 * h + 2)
        b_ub[:h] = -dw
        b_ub[h : 2 * h] = dw
        ramp = self.ramp - margin
        b_ub[2 * h : 3 * h] = ramp
        b_eq = np.zeros(h)
        b_eq[0] = e0
        lb, ub = s.lb.copy(), s.ub.copy()
        if term.kind == "soft":
            c[s.z] = term.weight
            b_ub[3 * h], b_ub[3 * h + 1] = term.energy, -term.energy
        else:
            # z is unused: costless, and its rows hold for any E_H in the window.
            c[s.z] = 0.0
            b_ub[3 * h], b_ub[3 * h + 1] = self.battery.e_max, -self.battery.e_min
            if term.kind == "at-least":
                if term.energy > self.battery.e_max + 1e-12:
                    raise ConfigError(
                        f"terminal energy: must be <= e_max ({self.battery.e_max} MWh), got {term.energy}"
                    )
                lb[3 * h - 1] = max(lb[3 * h - 1], term.energy)
        return _Program(s, w, pr, e0, pg0, term, vo, ramp, c, b_ub, b_eq, lb, ub)

    def _linprog(self, prog: _Program) -> NDArray[np.float64]:
        # The stubs take A_ub and A_eq dense and the bounds as (min, max) pairs; HiGHS reads the
        # sparse matrices and the (n, 2) array of bounds as they are.
        res = linprog(  # type: ignore[call-overload]
            prog.c,
            A_ub=prog.s.a_ub,
            b_ub=prog.b_ub,
            A_eq=prog.s.a_eq,
            b_eq=prog.b_eq,
            bounds=np.column_stack([prog.lb, prog.ub]),
            method="highs",
            options=self._options,
        )
        if res.status != 0 or res.x is None:
            raise RuntimeError(f"battery LP failed (HiGHS status {res.status}): {res.message}")
        return np.asarray(res.x)

    def _milp(self, prog: _Program, binaries: NDArray[np.intp]) -> NDArray[np.float64]:
        """The program plus complementarity binaries on ``binaries`` and, if asked, VO binaries."""
        s, b = prog.s, self.battery
        h, n = s.h, s.n
        k = binaries.size
        n_vo = h if prog.vo_weight > 0 else 0
        width = n + k + n_vo
        blocks = [sp.hstack([s.a_all, sp.csr_array((s.a_all.shape[0], k + n_vo))], format="csr")]
        lo = [np.full(prog.b_ub.size, -np.inf), prog.b_eq]
        hi = [prog.b_ub, prog.b_eq]
        if k:
            # c_t <= P_ch z_j and d_t <= P_dis (1 - z_j): one of the two is zero in minute t.
            j, ones = np.arange(k), np.ones(k)
            blocks.append(
                _sparse(
                    (2 * k, width),
                    (j, binaries, ones),
                    (j, n + j, -b.p_charge_max * ones),
                    (k + j, h + binaries, ones),
                    (k + j, n + j, b.p_discharge_max * ones),
                )
            )
            lo.append(np.full(2 * k, -np.inf))
            hi.append(np.concatenate([np.zeros(k), b.p_discharge_max * ones]))
        if n_vo:
            # a_t <= R + M_t v_t, M_t the largest |dP_G| the minute allows (|dW| + both ratings).
            t = np.arange(h)
            big = np.abs(np.diff(prog.w, prepend=prog.p_grid_prev)) + b.p_charge_max + b.p_discharge_max
            blocks.append(_sparse((h, width), (t, 3 * h + t, np.ones(h)), (t, n + k + t, -big)))
            lo.append(np.full(h, -np.inf))
            hi.append(np.full(h, prog.ramp))
        cost = np.concatenate([prog.c, np.zeros(k), np.full(n_vo, prog.vo_weight)])
        integrality = np.concatenate([np.zeros(n), np.ones(k + n_vo)])
        bounds = Bounds(
            np.concatenate([prog.lb, np.zeros(k + n_vo)]), np.concatenate([prog.ub, np.ones(k + n_vo)])
        )
        constraints = LinearConstraint(
            sp.vstack(blocks, format="csr"), np.concatenate(lo), np.concatenate(hi)
        )
        res = milp(cost, integrality=integrality, bounds=bounds, constraints=constraints)
        if res.status != 0 or res.x is None:
            raise RuntimeError(f"battery MILP failed (HiGHS status {res.status}): {res.message}")
        return np.asarray(res.x)[:n]

    # -- solutions ---------------------------------------------------------------------------------
    def _split(
        self, prog: _Program, x: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Charge, discharge and energies E_0..E_H of a solution vector."""
        h, b = prog.s.h, self.battery
        charge = np.clip(x[:h], 0.0, b.p_charge_max)
        discharge = np.clip(x[h : 2 * h], 0.0, b.p_discharge_max)
        # Overlaps below the tolerance are solver noise: keep only the net power.
        tiny = np.minimum(charge, discharge)
        tiny[tiny > SIMULTANEOUS_TOL] = 0.0
        energies = np.concatenate([[prog.e0], np.clip(x[2 * h : 3 * h], b.e_min, b.e_max)])
        return charge - tiny, discharge - tiny, energies

    def _plan(
        self,
        prog: _Program,
        charge: NDArray[np.float64],
        discharge: NDArray[np.float64],
        energy: NDArray[np.float64],
        simultaneous: int,
        method: str,
    ) -> LPPlan:
        """A plan with its objective computed by the environment's formulas, not the LP's.

        The revenue, degradation and penalty of the metrics (:mod:`sb3_wsis.physics.rewards`,
        Eqs. 14, 13, 23-24 and 28), minute by minute, summed. Degradation is charged on the
        discharge leg ``d``, as the program charges it: a relaxation that charges and discharges
        at once must keep its own value, the bound :meth:`_net` compares the net schedule with.
        """
        dt = self.dt
        p_grid = grid_power_array(prog.w, charge - discharge)
        p_fg = fluctuations(p_grid, prog.p_grid_prev)
        revenue = float(np.sum(revenue_array(prog.price, p_grid, dt)))
        degradation = float(np.sum(degradation_cost_array(self.k_deg, -discharge, dt)))
        # G_L = 0: a plan stays inside the battery's limits, so its weight beta2 never acts.
        p_vg = float(np.sum(violation_penalty_array(p_fg, self.ramp, self.nu)))
        objective = profit(revenue, degradation) - lower_penalty(p_vg, 0.0, self.beta1, 0.0)
        violations = int(np.count_nonzero(p_fg > self.ramp + VO_TOLERANCE))
        terminal_cost = prog.terminal.cost(float(energy[-1]))
        return LPPlan(
            p_wind=prog.w,
            price=prog.price,
            charge=charge,
            discharge=discharge,
            energy=energy,
            p_grid_prev=prog.p_grid_prev,
            objective=objective,
            terminal_cost=terminal_cost,
            violations=violations,
            value=objective - terminal_cost - prog.vo_weight * violations,
            simultaneous=simultaneous,
            method=method,
        )

    def replay_energy(self, p_battery: ArrayLike, energy: float) -> NDArray[np.float64]:
        """Energies E_0..E_H (MWh) of net powers ``p_battery`` under Eq. (7), without clipping."""
        p = np.asarray(p_battery, dtype=np.float64)
        b = self.battery
        gain = np.where(p >= 0.0, b.eta_charge * p, p / b.eta_discharge) * b.dt
        return np.concatenate([[energy], energy + np.cumsum(gain)])

    def _net(self, prog: _Program, plan: LPPlan) -> LPPlan | None:
        """The net schedule of a plan if it is feasible and loses no value (then it is optimal)."""
        b = self.battery
        p = plan.p_battery
        energy = self.replay_energy(p, prog.e0)
        tol = 1e-9
        if energy.min() < b.e_min - tol or energy.max() > b.e_max + tol:
            return None
        if prog.terminal.kind == "at-least" and energy[-1] < prog.terminal.energy - tol:
            return None
        netted = self._plan(
            prog,
            np.maximum(p, 0.0),
            np.maximum(-p, 0.0),
            np.clip(energy, b.e_min, b.e_max),
            plan.simultaneous,
            "lp+net",
        )
        if netted.value < plan.value - 1e-9 * (1.0 + abs(plan.value)):
            return None
        return netted

    def _complementary(self, prog: _Program, plan: LPPlan, both: NDArray[np.intp]) -> LPPlan:
        """Re-solve with complementarity binaries on the offending minutes until none is left."""
        binaries = both
        for round_ in range(_MAX_ROUNDS + 1):
            if round_ == _MAX_ROUNDS:
                binaries = np.arange(prog.s.h)
            charge, discharge, energies = self._split(prog, self._milp(prog, binaries))
            again = np.flatnonzero(np.minimum(charge, discharge) > SIMULTANEOUS_TOL)
            if again.size == 0:
                return self._plan(prog, charge, discharge, energies, plan.simultaneous, "milp")
            binaries = np.union1d(binaries, again)
        raise RuntimeError("battery MILP kept charging and discharging at once")  # pragma: no cover


def require_battery(config: WSISConfig, what: str) -> None:
    """Raise :class:`ConfigError` if the config's battery can neither charge nor discharge.

    :param config: the system config.
    :param what: the controller or tool that needs the battery (for the message).
    """
    b = config.battery
    if not b.enabled:
        raise ConfigError(
            f"{what} needs a battery, but 'battery.enabled' is false; "
            "use the 'no-battery' or 'no-battery-wake' controller"
        )
    if b.p_charge_max <= 0 and b.p_discharge_max <= 0:
        raise ConfigError(
            f"{what} needs a battery that can charge or discharge, but 'battery.p_charge_max' and "
            f"'battery.p_discharge_max' are both 0 MW; set one > 0 MW or use 'no-battery'"
        )


__all__ = ["SIMULTANEOUS_TOL", "BatteryLP", "LPPlan", "Terminal", "require_battery"]
