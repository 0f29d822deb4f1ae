"""Actuator disk (Eqs. 1-4), safety rule (Eq. 25) and rated power by effective induction."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_wsis.physics import (
    TurbineModel,
    clip_induction,
    disk_power,
    effective_induction,
    power_coefficient,
    rated_induction,
    turbine_power,
)
from sb3_wsis.physics.turbine import NOMINAL_SPEED, nominal_power

RATED = TurbineModel(100.0, 1.2, 0.95, 0.0, 3.0, 25.0, rated_power=2.5)
SEED = TurbineModel(100.0, 1.2, 0.95, 0.0, 3.0, 25.0)


def test_betz_optimum_at_one_third() -> None:
    a = np.linspace(0, 0.5, 5001)
    cp = power_coefficient(a)
    assert a[np.argmax(cp)] == pytest.approx(1 / 3, abs=1e-4)
    assert cp.max() == pytest.approx(16 / 27, rel=1e-8)
    # With yaw the optimum moves to cos(yaw)/3 and Cp* = 16 cos^3 / 27 (seed section 4.3).
    c = math.cos(math.radians(20))
    assert power_coefficient(c / 3, c) == pytest.approx(16 * c**3 / 27)


def test_power_formula_in_mw() -> None:
    # 0.95 * 0.5 * 1.2 * (pi 50^2) * 16/27 * 8^3 W
    expected = 0.95 * 0.5 * 1.2 * math.pi * 2500 * 16 / 27 * 512 / 1e6
    assert float(disk_power(8.0, 1 / 3, SEED)) == pytest.approx(expected, rel=1e-12)
    assert float(disk_power(8.0, 1 / 3, SEED)) == pytest.approx(0.95 * 1.42977, rel=1e-5)


def test_safety_rule_eq25() -> None:
    clipped, distance = clip_induction([-0.1, 0.2, 0.7, 0.5, 0.0])
    np.testing.assert_allclose(clipped, [0.0, 0.2, 0.5, 0.5, 0.0])
    assert distance == pytest.approx(0.1 + 0.2)


def test_cut_in_cut_out_park_the_turbine() -> None:
    u = np.array([2.99, 3.0, 25.0, 25.01])
    a = effective_induction(u, 1 / 3, SEED)
    np.testing.assert_allclose(a, [0.0, 1 / 3, 1 / 3, 0.0])
    assert turbine_power(2.5, 1 / 3, SEED) == 0.0


def test_rated_power_caps_and_lowers_induction() -> None:
    u = np.linspace(3, 25, 221)
    for a_cmd in (0.1, 1 / 3, 0.45, 0.5):
        p = turbine_power(u, a_cmd, RATED)
        assert np.all(p <= 2.5 + 1e-9)
        a_eff = effective_induction(u, a_cmd, RATED)
        assert np.all(a_eff <= a_cmd + 1e-12)
    # At 15 m/s the greedy rotor would make ~9 MW; rated it makes exactly 2.5 MW.
    assert float(disk_power(15.0, 1 / 3, RATED)) > 8.0
    assert float(turbine_power(15.0, 1 / 3, RATED)) == pytest.approx(2.5, rel=1e-10)


@settings(max_examples=200, deadline=None)
@given(st.floats(3.0, 30.0), st.floats(0.01, 0.6))
def test_rated_induction_solves_the_cubic(u: float, rated: float) -> None:
    model = TurbineModel(100.0, 1.2, 0.95, 0.0, 0.0, 100.0, rated_power=rated)
    a = float(rated_induction(u, model))
    if math.isinf(a):
        assert float(disk_power(u, 1 / 3, model)) <= rated * (1 + 1e-12)
    else:
        assert 0.0 <= a <= 1 / 3 + 1e-12
        assert float(disk_power(u, a, model)) == pytest.approx(rated, rel=1e-9)


def test_nominal_power_by_hand() -> None:
    # Seed disk: 0.95 * 0.5 * 1.2 * (pi 50^2) * 16/27 * 12^3 W = 4.584212 MW a turbine, and
    # 27.505272 MW for the six of Table 1; rated turbines: 6 x 2.5 = 15 MW.
    one = 0.95 * 0.5 * 1.2 * math.pi * 2500 * 16 / 27 * 1728 / 1e6
    assert nominal_power(SEED) == pytest.approx(one, rel=1e-12)
    assert nominal_power(SEED, 6) == pytest.approx(27.505272, abs=1e-6)
    assert nominal_power(RATED, 6) == 15.0


@settings(max_examples=200, deadline=None)
@given(
    st.floats(10.0, 200.0),
    st.floats(0.5, 2.9),
    st.floats(0.01, 1.5),
    st.floats(-45.0, 45.0),
    st.integers(1, 20),
)
def test_nominal_power_is_the_unwaked_disk_at_12_m_s_and_greedy_induction(
    diameter: float, rho: float, power_scale: float, yaw_deg: float, count: int
) -> None:
    model = TurbineModel(diameter, rho, power_scale, math.radians(yaw_deg), 3.0, 25.0)
    disk = count * float(disk_power(NOMINAL_SPEED, model.greedy_induction, model))
    assert nominal_power(model, count) == pytest.approx(disk, rel=1e-12)
