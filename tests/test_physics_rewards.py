"""The rewards, Eqs. (26)-(29), and the profit of Eq. (14): by hand from the seed's equations,
as invariants, and as what the environments return and the metrics report."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.envs.upper import WSISUpperEnv
from sb3_wsis.evaluation.metrics import episode_metrics, records_frame
from sb3_wsis.physics.battery import Battery
from sb3_wsis.physics.degradation import degradation_cost, degradation_cost_array
from sb3_wsis.physics.grid import grid_power, grid_power_array, violation_penalty
from sb3_wsis.physics.rewards import (
    battery_limit_penalty,
    farm_revenue,
    induction_penalty,
    lower_penalty,
    lower_reward,
    profit,
    revenue,
    revenue_array,
    upper_reward,
)

MONEY = st.floats(-1e4, 1e4, allow_nan=False)
POWER = st.floats(-50.0, 50.0, allow_nan=False)
WEIGHT = st.floats(0.0, 100.0, allow_nan=False)
SCALE = st.floats(1e-4, 10.0, allow_nan=False)
SEED_WEIGHTS = {"beta1": 5.0, "beta2": 10.0}  # Table 1


def test_one_minute_of_the_seed_by_hand() -> None:
    # Pr = 300 $/MWh; the farm makes P_W = 10 MW and the battery discharges 2 MW (P_B = -2), so
    # P_G = 12 MW (Eq. 17): the revenue is 300 * 12 / 60 = $60 (Eq. 14).
    assert revenue(300.0, 12.0) == pytest.approx(60.0, rel=1e-12)
    assert farm_revenue(300.0, 10.0) == pytest.approx(50.0, rel=1e-12)
    # K_deg = 752.4 $/MWh (Table 1): 2 MW for a minute cost 752.4 * 2 / 60 = $25.08 (Eq. 13);
    # the profit is 60 - 25.08 = $34.92.
    assert profit(60.0, 25.08) == pytest.approx(34.92, rel=1e-12)
    # A 4 MW ramp over R = 3 MW/min with nu = 10: P_VG = 3 + 10 * (4 - 3) = 13 MW (Eqs. 23-24);
    # inside the power limits G_L = 0. Eq. (28) as written, with the price term per minute:
    # -[25.08 + 300 * (-2 - 10) / 60] - 5 * 13 - 10 * 0 = -[25.08 - 60] - 65 = -30.08.
    assert violation_penalty(4.0, 3.0, 10.0) == 13.0
    grid = lower_reward(60.0, 25.08, 13.0, 0.0, **SEED_WEIGHTS)
    assert grid == pytest.approx(-30.08, rel=1e-12)
    # reward.lower_revenue: battery drops the farm's 300 * 10 / 60 = $50:
    # -Pr P_B dt - C_deg - penalty = 300 * 2 / 60 - 25.08 - 65 = -80.08.
    battery = lower_reward(
        60.0, 25.08, 13.0, 0.0, **SEED_WEIGHTS, lower_revenue="battery", price=300.0, p_wind=10.0
    )
    assert battery == pytest.approx(-80.08, rel=1e-12)
    # reward.scale: 0.01 turns dollars into hundreds of dollars.
    assert lower_reward(60.0, 25.08, 13.0, 0.0, **SEED_WEIGHTS, scale=0.01) == pytest.approx(-0.3008)
    # The penalty of the metrics: 5 * 13 + 10 * 4 = $105.
    assert lower_penalty(13.0, 4.0, 5.0, 10.0) == 105.0


def test_the_battery_safety_penalty_is_eq_29_by_hand() -> None:
    # A 5 MW request with 3 MW limits: |5 + 3| + |5 - 3| - 3 - 3 = 4 (Eq. 29); the projection
    # applies 3 MW, 2 MW less than asked.
    bat = Battery(e_min=0.0, e_max=100.0, p_charge_max=3.0, p_discharge_max=3.0)
    applied, violation = bat.project(50.0, 5.0)
    assert (applied, violation) == (3.0, 2.0)
    assert battery_limit_penalty(violation) == 4.0


def test_the_upper_reward_by_hand() -> None:
    # Pr = 300 $/MWh, P_W = 10 MW, inductions clipped by 0.2 in all, kappa = 10 (Table 1):
    # 300 * 10 / 60 - 10 * 0.2 = 50 - 2 = $48 (Eqs. 26-27), 0.48 at reward.scale 0.01.
    assert induction_penalty(0.2, 10.0) == pytest.approx(2.0, rel=1e-12)
    assert upper_reward(300.0, 10.0, 0.2, 10.0) == pytest.approx(48.0, rel=1e-12)
    assert upper_reward(300.0, 10.0, 0.2, 10.0, scale=0.01) == pytest.approx(0.48, rel=1e-12)


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 50.0, allow_nan=False), st.floats(0.1, 10.0), st.floats(1.0, 50.0))
def test_the_violation_penalty_exceeds_the_fluctuation_iff_the_ramp_exceeds_the_threshold(
    p_fg: float, threshold: float, nu: float
) -> None:
    """Eq. (23) charges the fluctuation itself up to the threshold, and nu per MW beyond it."""
    p_vg = violation_penalty(p_fg, threshold, nu)
    assert p_vg >= p_fg
    if nu > 1.0:
        assert (p_vg == p_fg) == (p_fg <= threshold)
    assert (p_vg == 0.0) == (p_fg == 0.0)


@settings(max_examples=300, deadline=None)
@given(POWER, st.floats(0.0, 10.0), st.floats(0.0, 10.0))
def test_g_l_is_zero_iff_the_request_is_feasible_and_eq_29_when_a_power_limit_binds(
    request: float, p_charge: float, p_discharge: float
) -> None:
    # An energy window too wide to bind in one minute: only the power limits (Eq. 8) act.
    bat = Battery(e_min=0.0, e_max=1e6, p_charge_max=p_charge, p_discharge_max=p_discharge)
    g_l = battery_limit_penalty(bat.project(5e5, request).violation)
    eq29 = abs(request + p_discharge) + abs(request - p_charge) - p_charge - p_discharge
    assert g_l == pytest.approx(eq29, abs=1e-9)
    assert (g_l == 0.0) == (-p_discharge <= request <= p_charge)


@settings(max_examples=300, deadline=None)
@given(MONEY, st.floats(0.0, 1e3), st.floats(0.0, 100.0), st.floats(0.0, 100.0), WEIGHT, WEIGHT, SCALE)
def test_the_scale_is_linear_and_the_penalties_only_lower_the_lower_reward(
    rev: float, c_deg: float, p_vg: float, g_l: float, beta1: float, beta2: float, scale: float
) -> None:
    weights = {"beta1": beta1, "beta2": beta2}
    unscaled = lower_reward(rev, c_deg, p_vg, g_l, **weights)
    # The scale multiplies the dollars of the minute and nothing else: exactly, bit for bit.
    assert lower_reward(rev, c_deg, p_vg, g_l, **weights, scale=scale) == scale * unscaled
    # The reward is the profit minus the penalty (up to rounding: they are summed apart).
    assert unscaled == pytest.approx(profit(rev, c_deg) - lower_penalty(p_vg, g_l, beta1, beta2), abs=1e-6)
    assert unscaled <= lower_reward(rev, c_deg, 0.0, 0.0, **weights)
    assert lower_reward(rev, c_deg + 1.0, p_vg, g_l, **weights) < unscaled


@settings(max_examples=300, deadline=None)
@given(MONEY, st.floats(0.0, 1e3), st.floats(0.0, 1e3), POWER, st.floats(0.0, 1e3), POWER, SCALE)
def test_battery_revenue_drops_exactly_the_farm_revenue(
    rev: float, c_deg: float, p_vg: float, p_wind: float, price: float, p_grid: float, scale: float
) -> None:
    grid = lower_reward(rev, c_deg, p_vg, 0.0, **SEED_WEIGHTS, scale=scale, price=price, p_wind=p_wind)
    battery = lower_reward(
        rev,
        c_deg,
        p_vg,
        0.0,
        **SEED_WEIGHTS,
        scale=scale,
        lower_revenue="battery",
        price=price,
        p_wind=p_wind,
    )
    assert grid - battery == pytest.approx(scale * farm_revenue(price, p_wind), rel=1e-9, abs=1e-9)
    # What is left of the revenue is the battery's share: Pr P_G dt - Pr P_W dt = -Pr P_B dt.
    p_battery = p_wind - p_grid
    share = revenue(price, p_grid) - farm_revenue(price, p_wind)
    assert share == pytest.approx(-price * p_battery / 60.0, rel=1e-9, abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0.0, 1e3), POWER), min_size=1, max_size=10), st.floats(0, 5), WEIGHT, SCALE
)
def test_the_upper_rewards_of_a_decision_sum_to_eq_26(
    minutes: list[tuple[float, float]], distance: float, kappa: float, scale: float
) -> None:
    # The plant charges the clipping distance on the decision's first minute only.
    charged = [distance] + [0.0] * (len(minutes) - 1)
    total = sum(upper_reward(pr, pw, d, kappa, scale) for (pr, pw), d in zip(minutes, charged, strict=True))
    eq26 = sum(pr * pw / 60.0 for pr, pw in minutes) - kappa * distance
    assert total == pytest.approx(scale * eq26, rel=1e-9, abs=1e-9)
    assert upper_reward(*minutes[0], 0.0, kappa, scale) == scale * upper_reward(*minutes[0], 0.0, kappa)
    assert induction_penalty(distance, kappa, scale) == pytest.approx(scale * kappa * distance)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0.0, 1e3), POWER, POWER), min_size=1, max_size=30),
    st.floats(0.0, 1e3),
)
def test_the_vectorised_formulas_are_the_minutes_ones_bit_for_bit(
    minutes: list[tuple[float, float, float]], k_deg: float
) -> None:
    # What the LP's plan objective is computed with: each entry equals the plant's scalar.
    price, p_wind, p_battery = (np.array(column) for column in zip(*minutes, strict=True))
    p_grid = grid_power_array(p_wind, p_battery)
    assert p_grid.tolist() == [grid_power(w, b) for w, b in zip(p_wind, p_battery, strict=True)]
    assert revenue_array(price, p_grid).tolist() == [
        revenue(pr, g) for pr, g in zip(price.tolist(), p_grid.tolist(), strict=True)
    ]
    dt = 1.0 / 60.0
    assert degradation_cost_array(k_deg, p_battery, dt).tolist() == [
        degradation_cost(k_deg, b, dt) for b in p_battery.tolist()
    ]


def test_unknown_lower_revenue_is_refused() -> None:
    with pytest.raises(ValueError, match="'grid' or 'battery', got 'farm'"):
        lower_reward(1.0, 0.0, 0.0, 0.0, **SEED_WEIGHTS, lower_revenue="farm")  # type: ignore[arg-type]


SHORT = {"episode.minutes": 90}


@pytest.mark.parametrize("lower_revenue", ["grid", "battery"])
def test_the_environment_returns_what_the_metrics_report(lower_revenue: str) -> None:
    """The battery agent's return is the metrics' objective (minus the farm's revenue for
    ``battery``), times the scale: the same formulas on both sides."""
    overrides = {**SHORT, "reward.scale": 0.01, "reward.lower_revenue": lower_revenue}
    env = WSISLowerEnv("seed", days="test", config_overrides=overrides)
    env.reset(seed=0, options={"day": "high"})
    rng = np.random.default_rng(1)
    rewards, records, done = [], [], False
    while not done:
        # Discharge flat out for the first hour, so the empty battery's projection binds (G_L).
        action = -1.0 if env.plant.t < 60 else rng.uniform(-1.0, 1.0)
        _, reward, _, done, record = env.step(np.array([action], dtype=np.float32))
        rewards.append(reward)
        records.append(record)
    frame = records_frame(records)
    metrics = episode_metrics(frame, env.config)
    expected = metrics["objective"]
    if lower_revenue == "battery":
        expected -= float((frame["price"] * frame["P_W"]).sum() / 60.0)
    assert sum(rewards) == pytest.approx(0.01 * expected, rel=1e-9)
    assert metrics["penalty"] > 0 and frame["G_L"].sum() > 0  # both penalty terms were exercised


def test_the_upper_environment_earns_eq_26() -> None:
    env = WSISUpperEnv("seed", days="test", config_overrides=SHORT)
    env.reset(seed=0, options={"day": "high"})
    n, kappa = env.n_turbines, env.config.reward.kappa
    action = np.ones(n, dtype=np.float32)  # a = (1 + m) / 2: clipped to 1/2, and charged
    _, reward, _, _, info = env.step(action)
    distance = n * env.config.episode.induction_margin / 2
    records = info["records"]
    eq26 = sum(r["price"] * r["P_W"] / 60.0 for r in records) - kappa * distance
    assert reward == pytest.approx(eq26, rel=1e-12)
    assert all(r["P_W"] > 0 for r in records) and info["records"][0]["G_U"] == pytest.approx(distance)
