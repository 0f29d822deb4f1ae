"""The battery LP shared by the MPC and the oracle: its numbers, its replay, its edge cases."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_wsis.controllers.lp import SIMULTANEOUS_TOL, BatteryLP, LPPlan, Terminal
from sb3_wsis.errors import ConfigError
from sb3_wsis.physics.battery import Battery
from sb3_wsis.physics.grid import violation_penalty, violation_penalty_array
from sb3_wsis.system.config import preset
from sb3_wsis.system.plant import build_battery, k_deg

DT = 1.0 / 60.0
CONFIG = preset("realistic")


def lp_of(**overrides: float) -> BatteryLP:
    return BatteryLP.from_config(CONFIG.replace(**overrides) if overrides else CONFIG)


def replay(lp: BatteryLP, plan: LPPlan) -> tuple[np.ndarray, float, float]:
    """Play the plan minute by minute with the plant's own battery and reward formulas.

    :return: energies after each minute, the objective, and the total projection distance.
    """
    b = lp.battery
    energy, pg_prev = float(plan.energy[0]), plan.p_grid_prev
    energies, objective, clipped = [], 0.0, 0.0
    for t, p in enumerate(plan.p_battery):
        applied, violation = b.project(energy, float(p))
        clipped += violation
        energy = b.next_energy(energy, applied)
        p_g = plan.p_wind[t] - applied
        p_fg = abs(p_g - pg_prev)
        objective += plan.price[t] * p_g * DT - lp.k_deg * max(-applied, 0.0) * DT
        objective -= lp.beta1 * violation_penalty(p_fg, lp.ramp, lp.nu)
        energies.append(energy)
        pg_prev = p_g
    return np.asarray(energies), objective, clipped


def wind(seed: int, minutes: int, scale: float = 2.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(8.0 + np.cumsum(rng.normal(0.0, scale, minutes)), 0.0, 15.0)


def test_seed_degradation_coefficient_in_dollars_per_mwh() -> None:
    # The unit trap of reference/bess-mpc.md: 900 / (1.344 * 0.89) = 752.4 $/MWh, not 0.752.
    assert lp_of().k_deg == pytest.approx(752.4, abs=0.1)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    minutes=st.integers(1, 90),
    e0=st.floats(0.6, 5.4),
    kind=st.sampled_from(["free", "at-least", "soft"]),
    k_deg_on=st.booleans(),
)
def test_plan_replayed_in_the_plant_model_reproduces_energy_and_objective(
    seed: int, minutes: int, e0: float, kind: str, k_deg_on: bool
) -> None:
    lp = lp_of(**{"degradation.enabled": k_deg_on})
    w = wind(seed, minutes)
    terminal = Terminal(kind, min(e0, 5.4) if kind == "at-least" else 3.0, 1052.4)  # type: ignore[arg-type]
    plan = lp.solve(w, 300.0, e0, float(w[0]) + 1.0, terminal)
    energies, objective, clipped = replay(lp, plan)
    assert np.abs(energies - plan.energy[1:]).max() <= 1e-6
    assert objective == pytest.approx(plan.objective, abs=1e-6)
    assert clipped <= 1e-6  # the safety projection never had to act (G_L = 0)
    assert np.minimum(plan.charge, plan.discharge).max() <= SIMULTANEOUS_TOL
    if kind == "at-least":
        assert plan.energy[-1] >= e0 - 1e-7
    assert plan.value == pytest.approx(plan.objective - plan.terminal_cost, abs=1e-9)


def test_lp_value_is_the_optimum_over_a_grid_of_realisable_schedules() -> None:
    # Brute force over net powers of a 3-minute problem: the LP is at least the best grid point
    # (it optimises over a superset) and within the grid's resolution of it.
    lp = lp_of()
    b = lp.battery
    w = np.array([9.0, 4.0, 4.5])
    plan = lp.solve(w, 300.0, 3.0, 9.0)
    grid = np.linspace(-b.p_discharge_max, b.p_charge_max, 61)
    # Three minutes at <= 3 MW cannot leave the energy window from 3 MWh.
    p = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    p_g = w - p
    fg = np.abs(np.diff(p_g, axis=1, prepend=9.0))
    values = 300.0 * p_g.sum(axis=1) * DT - lp.k_deg * np.maximum(-p, 0.0).sum(axis=1) * DT
    values -= lp.beta1 * violation_penalty_array(fg, lp.ramp, lp.nu).sum(axis=1)
    best = values.max()
    assert plan.objective >= best - 1e-9
    assert plan.objective - best < 1.0  # the grid step is 0.1 MW


def test_penalty_is_the_exact_piecewise_function() -> None:
    # A 6 MW drop with no battery power allowed: P_VG = R + nu (6 - R) = 3 + 10 * 3 = 33 MW.
    lp = BatteryLP(Battery(0.6, 5.4, 0.0, 0.0), 752.4, 5.0, 10.0, 3.0)
    plan = lp.solve([4.0], 300.0, 3.0, 10.0)
    assert plan.objective == pytest.approx(300.0 * 4.0 * DT - 5.0 * 33.0)
    assert plan.violations == 1


def test_soft_terminal_brings_the_energy_back_to_the_reference() -> None:
    # Steady wind: nothing to smooth, so the plan only recovers E_ref within R and the limits.
    lp = lp_of()
    w = np.full(60, 10.0)
    plan = lp.solve(w, 300.0, 2.0, 10.0, Terminal("soft", 3.0, 300.0 + lp.k_deg))
    assert plan.energy[-1] == pytest.approx(3.0, abs=1e-6)
    free = lp.solve(w, 300.0, 2.0, 10.0, Terminal("free"))
    assert free.energy[-1] == pytest.approx(2.0, abs=1e-9)  # charging would only lose revenue


def burn_lp() -> BatteryLP:
    # No degradation cost: throwing stored energy away in the losses is free.
    return BatteryLP(build_battery(CONFIG), 0.0, 5.0, 10.0, 3.0)


def test_full_battery_on_a_steep_up_ramp_makes_the_relaxation_burn_energy() -> None:
    # Full battery, P_W 5 MW above P_G(-1): the relaxation charges 3 MW and discharges
    # 3 eta^2 MW at once to absorb a net 0.12 MW without storing anything. The environment
    # would apply only the net +0.12 MW, which the full battery cannot take.
    lp = burn_lp()
    b = lp.battery
    plan = lp.solve([15.0], 300.0, b.e_max, 10.0)
    assert plan.simultaneous == 1
    assert plan.method == "milp"
    # With one direction only, a full battery can only stay idle or discharge (a steeper ramp).
    assert plan.charge[0] == pytest.approx(0.0, abs=1e-9)
    assert plan.discharge[0] == pytest.approx(0.0, abs=1e-9)
    assert plan.objective == pytest.approx(300.0 * 15.0 * DT - 5.0 * (3.0 + 10.0 * 2.0))
    _, objective, clipped = replay(lp, plan)
    assert clipped <= 1e-9 and objective == pytest.approx(plan.objective, abs=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_complementarity_milp_is_the_optimum_of_realisable_schedules(seed: int) -> None:
    # A tight energy window and a full battery on steep up-ramps: the relaxation burns; the
    # exact answer is checked by brute force over net powers (3 minutes, 0.25 MW grid).
    b = Battery(5.3, 5.4, 3.0, 3.0)
    lp = BatteryLP(b, 0.0, 5.0, 30.0, 3.0)
    rng = np.random.default_rng(seed)
    w = 10.0 + np.cumsum(rng.uniform(3.0, 6.0, 3))
    plan = lp.solve(w, 300.0, b.e_max, 10.0)
    assert plan.simultaneous > 0 and plan.method == "milp"
    assert np.minimum(plan.charge, plan.discharge).max() <= SIMULTANEOUS_TOL
    _, objective, clipped = replay(lp, plan)
    assert clipped <= 1e-9 and objective == pytest.approx(plan.objective, abs=1e-6)
    grid = np.linspace(-3.0, 3.0, 25)
    best = -np.inf
    for powers in itertools.product(grid, repeat=3):
        energy, value, pg, ok = b.e_max, 0.0, 10.0, True
        for t, p in enumerate(powers):
            low, high = b.bounds(energy)
            if not low - 1e-12 <= p <= high + 1e-12:
                ok = False
                break
            energy = b.next_energy(energy, p)
            p_g = w[t] - p
            value += 300.0 * p_g * DT - lp.beta1 * violation_penalty(abs(p_g - pg), 3.0, 30.0)
            pg = p_g
        if ok:
            best = max(best, value)
    assert plan.objective >= best - 1e-6


def test_net_schedule_is_kept_when_it_is_feasible_and_loses_nothing() -> None:
    # A degenerate tie: lossless battery and no degradation, so c = d = 1 MW changes nothing;
    # the net (idle) schedule is exactly as good and is what the environment does.
    lp = BatteryLP(Battery(0.6, 5.4, 3.0, 3.0, 1.0, 1.0), 0.0, 5.0, 10.0, 3.0)
    w = np.array([10.0, 10.0])
    both = LPPlan(
        p_wind=w,
        price=np.full(2, 300.0),
        charge=np.array([1.0, 0.0]),
        discharge=np.array([1.0, 0.0]),
        energy=np.full(3, 3.0),
        p_grid_prev=10.0,
        objective=2 * 300.0 * 10.0 * DT,
        terminal_cost=0.0,
        violations=0,
        value=2 * 300.0 * 10.0 * DT,
        simultaneous=1,
        method="lp",
    )
    netted = lp._net(lp._program(w, both.price, 3.0, 10.0, Terminal(), 0.0), both)
    assert netted is not None and netted.method == "lp+net"
    assert netted.charge.tolist() == [0.0, 0.0] and netted.discharge.tolist() == [0.0, 0.0]
    # With losses the same pair stores less than the net power would: infeasible when full.
    lossy = BatteryLP(Battery(0.6, 5.4, 3.0, 3.0), 0.0, 5.0, 10.0, 3.0)
    full = LPPlan(**{**both.__dict__, "charge": np.array([3.0, 0.0]), "discharge": np.array([2.9, 0.0]),
                     "energy": np.full(3, 5.4)})  # fmt: skip
    assert lossy._net(lossy._program(w, full.price, 5.4, 10.0, Terminal(), 0.0), full) is None


def test_exact_violation_milp_never_violates_more_than_the_lp() -> None:
    lp = lp_of()
    w = wind(7, 120, scale=2.5)
    plan = lp.solve(w, 300.0, 3.0, float(w[0]))
    exact = lp.solve(w, 300.0, 3.0, float(w[0]), vo_weight=1e4)
    assert exact.method == "milp"
    assert exact.violations <= plan.violations
    assert exact.objective <= plan.objective + 1e-6
    assert exact.value >= plan.objective - 1e4 * plan.violations - 1e-6
    _, objective, clipped = replay(lp, exact)
    assert clipped <= 1e-6 and objective == pytest.approx(exact.objective, abs=1e-6)


def test_structure_is_cached_per_horizon() -> None:
    lp = lp_of()
    w = wind(1, 60)
    lp.solve(w, 300.0, 3.0, 8.0)
    s = lp.structure(60)
    lp.solve(w[::-1].copy(), 310.0, 2.0, 9.0, Terminal("soft", 3.0, 1000.0))
    assert lp.structure(60) is s


def test_bad_input_is_answered_clearly() -> None:
    lp = lp_of()
    with pytest.raises(ConfigError, match="at least 1 minute"):
        lp.solve([], 300.0, 3.0, 8.0)
    with pytest.raises(ConfigError, match="terminal"):
        Terminal("hard")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="<= e_max"):
        lp.solve([8.0], 300.0, 3.0, 8.0, Terminal("at-least", 9.0))
    with pytest.raises(ConfigError, match="vo_weight"):
        lp.solve([8.0], 300.0, 3.0, 8.0, vo_weight=-1.0)
    with pytest.raises(ValueError, match="finite"):
        lp.solve([np.nan], 300.0, 3.0, 8.0)
    for overrides in (
        {"battery.p_charge_max": 0.0, "battery.p_discharge_max": 0.0},
        {"battery.enabled": False},
    ):
        with pytest.raises(ConfigError, match="needs a battery"):
            BatteryLP.from_config(CONFIG.replace(**overrides))


def test_lp_uses_the_configs_constants() -> None:
    config = CONFIG.replace(**{"reward.beta1": 2.0, "grid.nu": 4.0, "grid.ramp_limit": 2.5})
    lp = BatteryLP.from_config(config)
    assert (lp.beta1, lp.nu, lp.ramp, lp.k_deg) == (2.0, 4.0, 2.5, k_deg(config))
    assert lp.battery == build_battery(config)
