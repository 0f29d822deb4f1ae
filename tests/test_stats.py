"""Bootstrap intervals over seeds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_wsis.reproduce.stats import bootstrap_mean


def test_single_value_has_no_interval() -> None:
    e = bootstrap_mean([3.0])
    assert e == (3.0, 3.0, 3.0, 1)
    assert e.format() == "3"


def test_coverage_of_a_normal_mean() -> None:
    # 95 % intervals from 20 samples of N(0, 1) should hold 0 about 95 % of the time (the
    # percentile bootstrap undercovers slightly at this size: accept 88-99 %).
    rng = np.random.default_rng(1)
    hits = 0
    trials = 300
    for k in range(trials):
        e = bootstrap_mean(rng.normal(size=20), resamples=2000, seed=k)
        hits += e.low <= 0.0 <= e.high
    assert 0.88 <= hits / trials <= 0.99


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=2, max_size=12))
def test_interval_brackets_the_mean_and_is_reproducible(values: list[float]) -> None:
    e = bootstrap_mean(values, resamples=500)
    assert e.low <= e.mean + 1e-6 * (1 + abs(e.mean))
    assert e.mean <= e.high + 1e-6 * (1 + abs(e.mean))
    assert min(values) - 1e-9 <= e.low and e.high <= max(values) + 1e-9
    assert bootstrap_mean(values, resamples=500) == e
    assert e.mean == pytest.approx(float(np.mean(values)))


def test_the_interval_is_the_hand_written_percentile_bootstrap() -> None:
    # What bootstrap_mean computed before it called scipy.stats.bootstrap, on the same draws.
    values = np.array([0.939, 0.941, 0.937, 0.940, 0.938])
    rng = np.random.default_rng(0)
    means = values[rng.integers(0, values.size, size=(10_000, values.size))].mean(axis=1)
    low, high = np.quantile(means, [0.025, 0.975])
    got = bootstrap_mean(values)
    assert (got.low, got.high) == pytest.approx((low, high), abs=1e-15)
    assert bootstrap_mean([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0, 3)
