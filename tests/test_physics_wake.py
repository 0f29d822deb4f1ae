"""Wake and turbine physics against numbers measured with FLORIS 4.7 and PyWake 2.6
(shared/reference/wake-validation.md), plus invariants over random layouts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_wsis.physics import Farm, TurbineModel, overlap_fraction, pair_geometry, wake_coefficients
from sb3_wsis.physics.wake import wake_deficit, waked_speed

# The reference's disk: no power scale, no rating, no cut-in/out in the way.
DISK = TurbineModel(diameter=100.0, air_density=1.2, power_scale=1.0, yaw=0.0, cut_in=0.0, cut_out=100.0)


def row(n: int, spacing_d: float) -> tuple[list[float], list[float]]:
    return [k * spacing_d * 100.0 for k in range(n)], [0.0] * n


@pytest.mark.parametrize(
    ("combination", "expected"),
    [
        ("rss", [8.00000, 6.35391, 6.17461]),
        ("linear", [8.00000, 6.35391, 5.56495]),
        ("max", [8.00000, 6.35391, 6.35391]),
    ],
)
def test_t1_three_in_a_row(combination: str, expected: list[float]) -> None:
    farm = Farm.build(*row(3, 5.0), DISK, k=0.08, combination=combination)  # type: ignore[arg-type]
    state = farm.evaluate([8.0], 270.0, [1 / 3] * 3)
    np.testing.assert_allclose(state.speed[0], expected, atol=1e-4)


def test_t1_powers_kw() -> None:
    farm = Farm.build(*row(3, 5.0), DISK, k=0.08)
    power_kw = farm.evaluate([8.0], 270.0, [1 / 3] * 3).power[0] * 1000.0
    assert power_kw[0] == pytest.approx(1429.77, abs=1e-2)
    np.testing.assert_allclose(power_kw[1:], [716.34, 657.39], atol=1e-2)


def test_t2_five_in_a_row_7d() -> None:
    farm = Farm.build(*row(5, 7.0), DISK, k=0.08)
    state = farm.evaluate([10.0], 270.0, [0.33, 0.25, 0.10, 0.40, 0.30])
    np.testing.assert_allclose(state.speed[0], [10, 8.53151, 8.72214, 9.26147, 8.17732], atol=1e-4)


@pytest.mark.parametrize(
    ("offset_d", "hub", "area"),
    [(0.5, 6.3539, 6.4720), (0.8, 6.3539, 7.0693), (1.0, 8.0000, 7.4700), (1.2, 8.0000, 7.8057)],
)
def test_lateral_offset_hub_and_area(offset_d: float, hub: float, area: float) -> None:
    xy = ([0.0, 500.0], [0.0, offset_d * 100.0])
    for overlap, expected in (("hub", hub), ("area", area)):
        farm = Farm.build(*xy, DISK, overlap=overlap)  # type: ignore[arg-type]
        assert farm.evaluate([8.0], 270.0, [1 / 3, 1 / 3]).speed[0, 1] == pytest.approx(expected, abs=1e-4)


def test_direction_rotates_the_layout() -> None:
    # A row along north-south waked by northerly wind equals the east-west row in westerly wind.
    ns = Farm.build([0.0, 0.0, 0.0], [1000.0, 500.0, 0.0], DISK)
    ew = Farm.build(*row(3, 5.0), DISK)
    np.testing.assert_allclose(
        ns.evaluate([8.0], 0.0, [1 / 3] * 3).speed, ew.evaluate([8.0], 270.0, [1 / 3] * 3).speed, atol=1e-12
    )
    # Wind from the other end: turbine 2 is now first and unwaked.
    reverse = ew.evaluate([8.0], 90.0, [1 / 3] * 3).speed[0]
    np.testing.assert_allclose(reverse, [6.17461, 6.35391, 8.0], atol=1e-4)
    # Crosswind: nobody is waked.
    np.testing.assert_allclose(ew.evaluate([8.0], 0.0, [1 / 3] * 3).speed[0], 8.0)


def test_wake_off_and_zero_induction_cast_no_wake() -> None:
    off = Farm.build(*row(4, 5.0), DISK, wake=False)
    np.testing.assert_allclose(off.evaluate([9.0], 270.0, [1 / 3] * 4).speed, 9.0)
    on = Farm.build(*row(4, 5.0), DISK)
    np.testing.assert_allclose(on.evaluate([9.0], 270.0, [0.0] * 4).speed, 9.0)


def test_overlap_fraction_limits() -> None:
    assert overlap_fraction(0.0, 50.0, 90.0) == 1.0
    assert overlap_fraction(140.0, 50.0, 90.0) == 0.0
    # Equal disks at distance r share 2/3 - sqrt(3)/(2 pi) of their area (a textbook lens).
    assert overlap_fraction(50.0, 50.0, 50.0) == pytest.approx(2 / 3 - np.sqrt(3) / (2 * np.pi), rel=1e-12)


layouts = st.lists(
    st.tuples(st.floats(-2000, 2000), st.floats(-2000, 2000)), min_size=2, max_size=8, unique=True
).filter(
    lambda pts: all(np.hypot(a[0] - b[0], a[1] - b[1]) >= 100.0 for i, a in enumerate(pts) for b in pts[:i])
)


@settings(max_examples=60, deadline=None)
@given(
    pts=layouts,
    direction=st.floats(0, 359.9),
    speed=st.floats(3.5, 24.0),
    alpha_seed=st.integers(0, 2**31 - 1),
    overlap=st.sampled_from(["hub", "area"]),
    combination=st.sampled_from(["rss", "linear", "max"]),
)
def test_invariants_over_random_layouts(pts, direction, speed, alpha_seed, overlap, combination) -> None:
    x, y = zip(*pts, strict=True)
    alpha = np.random.default_rng(alpha_seed).uniform(0.0, 0.5, len(x))
    farm = Farm.build(x, y, DISK, overlap=overlap, combination=combination, resolution=0.1)
    state = farm.evaluate([speed], direction, alpha)
    # A wake only slows the flow, and the most upstream turbine sees the free stream.
    assert np.all(state.speed <= speed + 1e-12)
    assert np.all(state.speed >= 0.0)
    dx, _ = pair_geometry(x, y, farm.table.bin_of(direction) * farm.table.resolution)
    first = int(farm.table.order[farm.table.bin_of(direction), 0])
    assert state.speed[0, first] == pytest.approx(speed)
    # Nobody upstream of a turbine means no deficit there.
    unwaked = ~(dx[0] > 0).any(axis=0)
    np.testing.assert_allclose(state.speed[0, unwaked], speed)


def test_coefficients_only_downstream() -> None:
    dx, dy = pair_geometry([0.0, 500.0], [0.0, 0.0], [270.0])
    coef = wake_coefficients(dx, dy, 100.0, 0.08)
    assert coef[0, 0, 1] == pytest.approx((1 / 1.8) ** 2)
    assert coef[0, 1, 0] == 0.0
    assert coef[0, 0, 0] == 0.0


def test_vectorised_block_equals_minute_by_minute() -> None:
    rng = np.random.default_rng(3)
    farm = Farm.build(*row(6, 5.0), TurbineModel(100, 1.2, 0.95, 0.0, 3.0, 25.0, 2.5))
    speed = rng.uniform(0, 28, 50)
    direction = rng.uniform(0, 360, 50)
    alpha = rng.uniform(0, 0.5, 6)
    block = farm.evaluate(speed, direction, alpha)
    for t in range(50):
        one = farm.evaluate(speed[t : t + 1], direction[t], alpha)
        np.testing.assert_allclose(block.power[t], one.power[0], rtol=1e-12, atol=1e-15)


def test_the_deficit_and_the_waked_speed_by_hand() -> None:
    # T1's second turbine, 5 D behind the first (a = 1/3, k = 0.08): c = (D / (D + 2 k 5 D))^2
    # = 1 / 1.8^2, so the deficit is 2/3 / 3.24 = 0.2057613 (Eq. 6) and the speed
    # 8 (1 - 0.2057613) = 6.3539095 m/s (Eq. 5), the reference's 6.35391.
    coef = np.array([1 / 1.8**2])
    deficit = wake_deficit(np.array([1 / 3]), coef, "rss")
    assert float(deficit) == pytest.approx(2 / 3 / 3.24, rel=1e-12)
    assert waked_speed(8.0, float(deficit)) == pytest.approx(6.3539095, abs=1e-7)
    # Two equal deficits of 0.1: RSS sqrt(0.02) = 0.1414214, linear 0.2, max 0.1.
    alpha, both = np.array([0.25, 0.25]), np.array([0.2, 0.2])
    assert float(wake_deficit(alpha, both, "rss")) == pytest.approx(0.02**0.5, rel=1e-12)
    assert float(wake_deficit(alpha, both, "linear")) == pytest.approx(0.2, rel=1e-12)
    assert float(wake_deficit(alpha, both, "max")) == pytest.approx(0.1, rel=1e-12)
    np.testing.assert_array_equal(waked_speed(np.array([8.0, 10.0]), np.array([0.0, 0.5])), [8.0, 5.0])
