"""From block statistics to one-minute wind."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from sb3_wsis.data.synthesis import (
    ar1_block_mean_variance,
    block_centres,
    block_means,
    demeaned_ar1_lag1,
    interpolate_nodes,
    mean_preserving_nodes,
    to_minutes,
)
from sb3_wsis.errors import ConfigError, DataError

MEANS = np.array([6.0, 9.5, 12.0, 8.0, 7.5, 11.0, 14.0, 10.0])


def _synth(means, *, stds=None, directions=None, **kwargs):
    stds = np.full(len(means), 0.8) if stds is None else stds
    directions = np.full(len(means), 270.0) if directions is None else directions
    return to_minutes(np.asarray(means, dtype=float), stds, directions, **kwargs)


# --- baselines ----------------------------------------------------------------------------------


def test_linear_places_means_at_block_centres_and_holds_the_ends():
    speed, _ = _synth(MEANS)
    assert speed.size == MEANS.size * 10
    # The centre of a 10-minute block lies half a minute before its minute 5 and after its minute 4,
    # on the segments towards the next and the previous centre, 10 minutes away.
    np.testing.assert_allclose(
        speed[15::10], MEANS[1:] + 0.05 * (np.append(MEANS[2:], MEANS[-1]) - MEANS[1:])
    )
    np.testing.assert_allclose(speed[14::10], MEANS[1:] - 0.05 * (MEANS[1:] - MEANS[:-1]))
    np.testing.assert_array_equal(speed[:5], MEANS[0])
    np.testing.assert_array_equal(speed[-5:], MEANS[-1])
    # Linear between centres: constant slope from one centre to the next.
    between = speed[5:15]
    assert np.allclose(np.diff(between), (MEANS[1] - MEANS[0]) / 10)


def test_linear_does_not_keep_block_means_where_the_wind_curves():
    speed, _ = _synth(np.array([5.0, 15.0, 5.0]))
    assert block_means(speed, 10)[1] == pytest.approx(12.5)


@pytest.mark.parametrize("block_minutes", [1, 2, 3, 5, 10, 15])
def test_mean_preserving_nodes_solve_the_dense_system(block_minutes):
    rng = np.random.default_rng(3)
    means = rng.uniform(2.0, 20.0, 12)
    # Dense reference: column j of the matrix is the block means of the interpolant of unit node j.
    matrix = np.column_stack(
        [block_means(interpolate_nodes(np.eye(12)[j], block_minutes), block_minutes) for j in range(12)]
    )
    expected = np.linalg.solve(matrix, means)
    np.testing.assert_allclose(mean_preserving_nodes(means, block_minutes), expected, rtol=1e-12)


def test_mean_preserving_keeps_every_block_mean():
    rng = np.random.default_rng(5)
    means = rng.uniform(5.0, 15.0, 144)
    speed, _ = _synth(means, method="mean_preserving")
    assert speed.min() > 0  # no clipping, so the means must be exact
    np.testing.assert_allclose(block_means(speed, 10), means, atol=1e-9)
    assert np.abs(block_means(_synth(means)[0], 10) - means).max() > 0.1  # linear does not


def test_mean_preserving_with_turbulence_keeps_every_block_mean():
    rng = np.random.default_rng(6)
    means = rng.uniform(6.0, 15.0, 144)
    stds = rng.uniform(0.2, 1.0, 144)
    speed, _ = _synth(means, stds=stds, method="mean_preserving", turbulence="ar1", rng=rng)
    assert speed.min() > 0
    np.testing.assert_allclose(block_means(speed, 10), means, atol=1e-9)
    assert np.std(speed - interpolate_nodes(mean_preserving_nodes(means, 10), 10)) > 0.1


def test_clipping_at_zero_can_only_raise_block_means():
    rng = np.random.default_rng(7)
    means = np.array([0.2, 0.1, 0.5, 3.0, 0.0, 0.3])
    speed, _ = _synth(means, stds=np.full(6, 2.0), method="mean_preserving", turbulence="ar1", rng=rng)
    assert speed.min() == 0.0
    assert (block_means(speed, 10) >= means - 1e-12).all()
    assert (block_means(speed, 10) > means + 1e-3).any()


# --- turbulence statistics ----------------------------------------------------------------------


def test_block_mean_variance_matches_the_covariance_matrix():
    for rho, k in [(0.43, 10), (0.0, 10), (0.8, 5), (0.43, 1)]:
        lags = np.abs(np.subtract.outer(np.arange(k), np.arange(k)))
        assert ar1_block_mean_variance(rho, k) == pytest.approx(np.mean(rho**lags), rel=1e-12)
    assert ar1_block_mean_variance(0.43, 10) == pytest.approx(0.2244, abs=1e-4)
    assert demeaned_ar1_lag1(0.43, 10) == pytest.approx(0.2510, abs=1e-4)


@pytest.fixture(scope="module")
def long_constant_series() -> np.ndarray:
    """200,000 minutes of 8 m/s means with a 1 m/s block standard deviation, minus the mean."""
    n = 20_000
    speed, _ = to_minutes(
        np.full(n, 8.0),
        np.full(n, 1.0),
        np.full(n, 270.0),
        method="mean_preserving",
        turbulence="ar1",
        rng=np.random.default_rng(2024),
    )
    return (speed - 8.0).reshape(n, 10)


def test_within_block_std_is_sigma_ratio_times_block_std(long_constant_series):
    # 200,000 correlated minutes: over 20 seeds the ratio scatters by 0.0009 (1 SD), so 0.005 is
    # about 6 SD, while the uncompensated recipe would give 0.65 * sqrt(1 - 0.224) = 0.573.
    ratio = np.sqrt(np.mean(long_constant_series**2)) / 1.0
    assert ratio == pytest.approx(0.65, abs=0.005)


def test_lag_one_autocorrelation_of_the_process_is_rho(long_constant_series):
    x = long_constant_series
    within = np.mean(x[:, :-1] * x[:, 1:]) / np.mean(x**2)
    # About the block means the lag-one autocorrelation is that of a demeaned AR(1) process.
    assert within == pytest.approx(demeaned_ar1_lag1(0.43, 10), abs=0.01)
    # Read rho back by inverting that relation: over 20 seeds rho_hat scatters by 0.002 (1 SD).
    rho_hat = brentq(lambda rho: demeaned_ar1_lag1(rho, 10) - within, 0.0, 0.99)
    assert rho_hat == pytest.approx(0.43, abs=0.012)


def test_same_seed_same_day_and_different_seed_different_day():
    def run(seed):
        return _synth(MEANS, turbulence="ar1", method="mean_preserving", rng=np.random.default_rng(seed))

    first, again, other = run(11), run(11), run(12)
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1], again[1])
    assert not np.array_equal(first[0], other[0])


# --- directions and one-minute blocks -----------------------------------------------------------


def test_direction_is_interpolated_circularly_without_turbulence():
    _, direction = _synth(np.full(3, 8.0), directions=np.array([350.0, 10.0, 30.0]), turbulence="none")
    assert ((direction >= 0) & (direction < 360)).all()
    crossing = direction[4:15]  # from the first centre to the second
    assert np.all((crossing >= 350) | (crossing <= 10))  # never through 180
    assert 0.5 * (direction[14] + direction[15]) == pytest.approx(10.0)


def test_one_minute_blocks_pass_through_and_ignore_turbulence():
    rng = np.random.default_rng(1)
    state = rng.bit_generator.state
    means = np.array([3.0, 4.5, 6.25])
    speed, direction = _synth(
        means, directions=np.array([10.0, 20.0, 360.0]), block_minutes=1, turbulence="ar1", rng=rng
    )
    np.testing.assert_array_equal(speed, means)
    np.testing.assert_array_equal(direction, [10.0, 20.0, 0.0])
    assert rng.bit_generator.state == state  # nothing drawn
    np.testing.assert_array_equal(_synth(means, block_minutes=1, method="mean_preserving")[0], means)


def test_unknown_direction_stays_unknown():
    _, direction = _synth(MEANS, directions=np.full(MEANS.size, np.nan))
    assert np.isnan(direction).all()


def test_block_centres_are_in_minute_coordinates():
    np.testing.assert_allclose(block_centres(3, 10), [4.5, 14.5, 24.5])


# --- errors -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"turbulence": "ar1"}, ConfigError, "needs a numpy.random.Generator"),
        ({"method": "cubic"}, ConfigError, "allowed: linear, mean_preserving"),
        ({"turbulence": "kaimal"}, ConfigError, "allowed: none, ar1"),
        ({"block_minutes": 0}, ConfigError, "block_minutes"),
        ({"rho": 1.0}, ConfigError, r"\[0, 1\)"),
        ({"sigma_ratio": -0.1}, ConfigError, "sigma_ratio"),
    ],
)
def test_bad_settings_raise(kwargs, error, message):
    with pytest.raises(error, match=message):
        _synth(MEANS, **kwargs)


@pytest.mark.parametrize(
    ("means", "stds", "directions", "message"),
    [
        ([1.0, np.nan], [1.0, 1.0], [0.0, 0.0], "finite, non-negative"),
        ([1.0, -2.0], [1.0, 1.0], [0.0, 0.0], "finite, non-negative"),
        ([1.0, 2.0], [1.0], [0.0, 0.0], "one value per block"),
        ([1.0, 2.0], [1.0, 1.0], [0.0, np.nan], "either every block"),
        ([], [], [], "at least one block"),
    ],
)
def test_bad_inputs_raise(means, stds, directions, message):
    with pytest.raises(DataError, match=message):
        to_minutes(np.array(means), np.array(stds), np.array(directions))


def test_ar1_rejects_a_negative_std():
    with pytest.raises(DataError, match="standard deviation"):
        to_minutes([5.0, 6.0], [1.0, -1.0], [0.0, 0.0], turbulence="ar1", rng=np.random.default_rng(0))


# --- properties ---------------------------------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(
    blocks=st.lists(
        st.tuples(
            st.floats(0.0, 40.0),
            st.floats(0.0, 6.0),
            st.floats(0.0, 360.0),
        ),
        min_size=1,
        max_size=40,
    ),
    block_minutes=st.sampled_from([1, 2, 5, 10, 15, 60]),
    method=st.sampled_from(["linear", "mean_preserving"]),
    turbulence=st.sampled_from(["none", "ar1"]),
    rho=st.floats(0.0, 0.95),
    sigma_ratio=st.floats(0.0, 2.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_synthesis_properties(*, blocks, block_minutes, method, turbulence, rho, sigma_ratio, seed):
    means, stds, directions = (np.array(column) for column in zip(*blocks, strict=True))
    speed, direction = to_minutes(
        means,
        stds,
        directions,
        block_minutes=block_minutes,
        method=method,
        turbulence=turbulence,
        rho=rho,
        sigma_ratio=sigma_ratio,
        rng=np.random.default_rng(seed),
    )
    assert speed.shape == direction.shape == (means.size * block_minutes,)
    assert np.isfinite(speed).all()
    assert (speed >= 0).all()
    assert ((direction >= 0) & (direction < 360)).all()
    if method == "mean_preserving" and speed.min() > 0:
        np.testing.assert_allclose(block_means(speed, block_minutes), means, atol=1e-8 * (1 + means.max()))
