"""Statistics over seeds: means with percentile-bootstrap confidence intervals."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import scipy.stats


class Estimate(NamedTuple):
    """A mean over independent runs with its confidence interval.

    :param mean: sample mean.
    :param low: lower end of the interval.
    :param high: upper end of the interval.
    :param n: number of runs.
    """

    mean: float
    low: float
    high: float
    n: int

    def format(self, spec: str = ".3g") -> str:
        """``mean [low, high]`` (a single run has no interval)."""
        if self.n < 2:
            return f"{self.mean:{spec}}"
        return f"{self.mean:{spec}} [{self.low:{spec}}, {self.high:{spec}}]"


def bootstrap_mean(
    values: Sequence[float], confidence: float = 0.95, resamples: int = 10_000, seed: int = 0
) -> Estimate:
    """Mean and percentile-bootstrap interval of ``values`` (``scipy.stats.bootstrap``).

    With few runs (5 seeds) the percentile bootstrap is a little narrow; it is what the field
    reports (e.g. rliable, Agarwal et al. 2021), and the seed count is printed beside it.

    :param values: one value per independent run (seed).
    :param confidence: coverage of the interval.
    :param resamples: bootstrap resamples.
    :param seed: seed of the resampling generator (the same values give the same interval).
    """
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        raise ValueError("no values")
    mean = float(x.mean())
    if x.size == 1:
        return Estimate(mean, mean, mean, 1)
    if np.all(x == x[0]):
        return Estimate(mean, mean, mean, int(x.size))  # scipy warns on a degenerate sample
    result = scipy.stats.bootstrap(
        (x,),
        np.mean,
        confidence_level=confidence,
        n_resamples=resamples,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    low, high = result.confidence_interval
    return Estimate(mean, float(low), float(high), int(x.size))
