"""From block statistics (10-minute means and standard deviations) to a one-minute wind series.

Baselines (``method``):

- ``linear``, the seed's: each block mean is placed at the block's centre and the minutes in
  between are interpolated linearly; before the first and after the last centre the value is held
  flat. The block means of the result are *not* the measured ones wherever the wind curves.
- ``mean_preserving``: the node values at the block centres are solved for (a tridiagonal system,
  :func:`scipy.linalg.solve_banded`) so that the minutes of every block of the same piecewise-linear
  interpolant average exactly to the measured mean.

Turbulence (``turbulence``):

- ``none``: the baseline only (below 10 minutes it has no variability at all).
- ``ar1``: an AR(1) fluctuation ``u'[k+1] = rho u'[k] + s[k+1] sqrt(1 - rho^2) eps[k]`` with
  standard normal ``eps`` drawn from the generator passed in, ``s`` constant within a block, then
  each block's mean fluctuation is subtracted so that the block means are kept. Removing the block
  means also removes part of the variance: the expected within-block variance is
  ``s^2 (1 - v)``, with ``v`` the variance of a block mean of a unit AR(1) process
  (:func:`ar1_block_mean_variance`; 0.224 for ``rho`` = 0.43 and 10-minute blocks). ``s`` is scaled
  by ``1 / sqrt(1 - v)`` so that ``sigma_ratio`` is what it is documented to be: the standard
  deviation of the one-minute values about their block mean over the block's measured standard
  deviation (0.59-0.68 from the IEC Kaimal spectrum, reference/wind-data.md). ``rho`` is the
  lag-one-minute autocorrelation of the turbulent process; the series about its block means shows
  less (0.251 for 0.43 and 10-minute blocks, :func:`demeaned_ar1_lag1`), as does a real wind record
  whose 10-minute means have been removed.

Finally speeds are clipped at zero. Clipping raises the mean of any block whose one-minute values
went negative, so block means are exact only where no minute is clipped: calm blocks whose mean is
within about two one-minute standard deviations of zero, or ``mean_preserving`` nodes that
overshoot below zero next to a sudden calm (``docs/data.md`` gives how often on the shipped record).

Directions are interpolated circularly (unwrapped, the short way round) with the ``linear``
baseline, without turbulence, and returned in [0, 360) degrees.

With ``block_minutes=1`` the means pass through unchanged: a one-minute block has no sub-block
variability to add, so ``ar1`` turbulence is ignored (no number is drawn).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.linalg import solve_banded
from scipy.signal import lfilter

from sb3_wsis.errors import ConfigError, DataError

Method = Literal["linear", "mean_preserving"]
Turbulence = Literal["none", "ar1"]

#: Baseline methods accepted by :func:`to_minutes`.
METHODS = ("linear", "mean_preserving")
#: Turbulence models accepted by :func:`to_minutes`.
TURBULENCE_MODELS = ("none", "ar1")
#: Default lag-one-minute autocorrelation of the turbulence (IEC Kaimal at 8 m/s).
DEFAULT_RHO = 0.43
#: Default standard deviation of one-minute values within a block over the block's standard deviation.
DEFAULT_SIGMA_RATIO = 0.65


def block_centres(n_blocks: int, block_minutes: int) -> np.ndarray:
    """Positions of the block centres on the minute axis (minute ``j`` sits at ``j``).

    :param n_blocks: number of blocks
    :param block_minutes: minutes per block
    :return: ``n_blocks`` positions, minutes
    """
    return np.arange(n_blocks) * block_minutes + (block_minutes - 1) / 2.0


def _neighbour_weight(block_minutes: int) -> float:
    """Weight of each neighbouring node in the block mean of the linear interpolant.

    The minutes of a block sit at offsets ``s = j - (k - 1) / 2`` from its centre and nodes are
    ``k`` minutes apart, so a minute at ``s > 0`` takes ``s / k`` of the right node; averaging over
    the block gives ``sum(s > 0) s / k^2`` (1/8 for even ``k``), and the same on the left.
    """
    offsets = np.arange(block_minutes) - (block_minutes - 1) / 2.0
    return float(offsets[offsets > 0].sum() / block_minutes**2)


def mean_preserving_nodes(means: np.ndarray, block_minutes: int) -> np.ndarray:
    """Node values at the block centres whose linear interpolant has exactly the given block means.

    The interpolant is held flat beyond the first and last centres, so the end blocks give the
    weight of their missing neighbour to their own node. The matrix is strictly diagonally
    dominant (diagonal 3/4 or more, off-diagonals 1/8 or less), hence always solvable and well
    conditioned.

    :param means: block means, m/s
    :param block_minutes: minutes per block
    :return: node values, m/s (may be negative next to a sudden calm)
    """
    n = means.size
    weight = _neighbour_weight(block_minutes)
    if n == 1 or weight == 0.0:
        return means.astype(float).copy()
    banded = np.zeros((3, n))
    banded[0, 1:] = weight  # superdiagonal
    banded[1, :] = 1.0 - 2.0 * weight
    banded[1, [0, -1]] = 1.0 - weight
    banded[2, :-1] = weight  # subdiagonal
    return solve_banded((1, 1), banded, means.astype(float))


def interpolate_nodes(nodes: np.ndarray, block_minutes: int) -> np.ndarray:
    """Piecewise-linear interpolation of block-centre nodes to every minute, flat at the ends.

    :param nodes: one value per block
    :param block_minutes: minutes per block
    :return: ``nodes.size * block_minutes`` values
    """
    minutes = np.arange(nodes.size * block_minutes, dtype=float)
    values: np.ndarray = np.interp(minutes, block_centres(nodes.size, block_minutes), nodes)
    return values


def block_means(values: np.ndarray, block_minutes: int) -> np.ndarray:
    """Mean of each consecutive block of ``block_minutes`` values.

    :param values: a series whose length is a multiple of ``block_minutes``
    :param block_minutes: minutes per block
    :return: one mean per block
    """
    means: np.ndarray = values.reshape(-1, block_minutes).mean(axis=1)  # typed: NumPy's is Any
    return means


def ar1_block_mean_variance(rho: float, block_minutes: int) -> float:
    """Variance of the mean of ``block_minutes`` consecutive values of a unit-variance AR(1) process.

    ``v = (1 / k) [1 + 2 sum_{h=1}^{k-1} (1 - h / k) rho^h]``.

    :param rho: lag-one autocorrelation, in [0, 1)
    :param block_minutes: block length ``k``, minutes
    :return: ``v`` in (0, 1], dimensionless (1 for ``k`` = 1)
    """
    k = block_minutes
    lags = np.arange(1, k)
    return float((1.0 + 2.0 * np.sum((1.0 - lags / k) * rho**lags)) / k)


def demeaned_ar1_lag1(rho: float, block_minutes: int) -> float:
    """Expected lag-one autocorrelation within blocks of a stationary AR(1) after removing block means.

    Ratio of the mean within-block lag-one covariance to the mean within-block variance of
    ``P C P`` (``C[i, j] = rho^|i-j|``, ``P`` the block-centring matrix); used to check
    :func:`to_minutes` and to read ``rho`` back from a synthesised series.

    :param rho: lag-one autocorrelation of the process, in [0, 1)
    :param block_minutes: block length (at least 2), minutes
    :return: the within-block lag-one autocorrelation of the demeaned process
    """
    k = block_minutes
    lags = np.abs(np.subtract.outer(np.arange(k), np.arange(k)))
    centring = np.eye(k) - 1.0 / k
    demeaned = centring @ rho**lags @ centring
    return float(np.mean(np.diag(demeaned, 1)) / np.mean(np.diag(demeaned)))


def ar1_turbulence(
    stds: np.ndarray,
    block_minutes: int,
    *,
    rho: float,
    sigma_ratio: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """One-minute AR(1) fluctuations whose block means are zero.

    :param stds: standard deviation of each block, m/s
    :param block_minutes: minutes per block (at least 2)
    :param rho: lag-one-minute autocorrelation of the process, in [0, 1)
    :param sigma_ratio: target standard deviation of the minutes about their block mean over the
        block's standard deviation
    :param rng: source of every random draw (``stds.size * block_minutes`` standard normals)
    :return: fluctuations, m/s, ``stds.size * block_minutes`` values
    """
    # Scale up so that the variance left after removing block means is the target.
    scale = sigma_ratio / np.sqrt(1.0 - ar1_block_mean_variance(rho, block_minutes))
    sigma = np.repeat(stds * scale, block_minutes)
    innovations = rng.standard_normal(sigma.size) * sigma
    innovations[1:] *= np.sqrt(1.0 - rho**2)  # the first value is drawn from the stationary law
    fluctuation: np.ndarray = lfilter([1.0], [1.0, -rho], innovations)
    demeaned: np.ndarray = fluctuation - np.repeat(block_means(fluctuation, block_minutes), block_minutes)
    return demeaned


def circular_to_minutes(directions: np.ndarray, block_minutes: int) -> np.ndarray:
    """Directions at block centres to every minute, interpolated the short way round.

    :param directions: one direction per block, degrees (all NaN gives all NaN)
    :param block_minutes: minutes per block
    :return: ``directions.size * block_minutes`` directions in [0, 360), degrees
    """
    if np.isnan(directions).all():
        return np.full(directions.size * block_minutes, np.nan)
    unwrapped = np.unwrap(np.asarray(directions, dtype=float), period=360.0)
    return wrap_degrees(interpolate_nodes(unwrapped, block_minutes))


def wrap_degrees(values: np.ndarray) -> np.ndarray:
    """Map angles to [0, 360) degrees.

    ``np.mod`` of a tiny negative number rounds to 360.0, which is folded back to 0.

    :param values: angles, degrees
    :return: the same angles in [0, 360), degrees
    """
    wrapped = np.mod(values, 360.0)
    return np.where(wrapped >= 360.0, 0.0, wrapped)


def _as_series(values: object, name: str, n: int | None) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim != 1:
        raise DataError(f"{name} must be a 1-D sequence, got shape {array.shape}")
    if n is not None and array.size != n:
        raise DataError(f"{name} must have one value per block ({n}), got {array.size}")
    return array


def _check_settings(method: str, turbulence: str, block_minutes: int, rho: float, sigma_ratio: float) -> None:
    if method not in METHODS:
        raise ConfigError(f"method: unknown interpolation '{method}'; allowed: {', '.join(METHODS)}")
    if turbulence not in TURBULENCE_MODELS:
        raise ConfigError(
            f"turbulence: unknown model '{turbulence}'; allowed: {', '.join(TURBULENCE_MODELS)}"
        )
    if (
        isinstance(block_minutes, bool)
        or not isinstance(block_minutes, int | np.integer)
        or block_minutes < 1
    ):
        raise ConfigError(
            f"block_minutes: must be a positive integer number of minutes, got {block_minutes!r}"
        )
    if not 0.0 <= rho < 1.0:
        raise ConfigError(f"rho: the lag-one autocorrelation must be in [0, 1), got {rho}")
    if not 0.0 <= sigma_ratio <= 2.0:
        raise ConfigError(f"sigma_ratio: must be in [0, 2], got {sigma_ratio}")


def to_minutes(
    means: np.ndarray,
    stds: np.ndarray,
    directions: np.ndarray,
    *,
    block_minutes: int = 10,
    method: Method = "linear",
    turbulence: Turbulence = "none",
    rho: float = DEFAULT_RHO,
    sigma_ratio: float = DEFAULT_SIGMA_RATIO,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Synthesise one-minute speed and direction from block statistics.

    :param means: mean speed of each block, m/s (finite, non-negative)
    :param stds: standard deviation of the speed within each block, m/s (finite, non-negative;
        used by ``ar1`` only)
    :param directions: mean direction of each block, degrees (all NaN when unknown)
    :param block_minutes: minutes per block (10 for the met mast)
    :param method: baseline, ``linear`` (the seed's) or ``mean_preserving``
    :param turbulence: ``none`` or ``ar1``
    :param rho: lag-one-minute autocorrelation of the ``ar1`` process, in [0, 1)
    :param sigma_ratio: standard deviation of the minutes about their block mean over the block's
        standard deviation, for ``ar1``
    :param rng: generator of every random draw; required for ``ar1``
    :return: speed (m/s, non-negative) and direction (degrees in [0, 360)), each
        ``len(means) * block_minutes`` values
    :raises ConfigError: unknown method or turbulence model, parameter out of range, ``ar1``
        without a generator
    :raises DataError: inputs of the wrong shape, negative or non-finite
    """
    _check_settings(method, turbulence, block_minutes, rho, sigma_ratio)
    means = _as_series(means, "means", None)
    stds = _as_series(stds, "stds", means.size)
    directions = _as_series(directions, "directions", means.size)
    if means.size == 0:
        raise DataError("means: at least one block is needed")
    if not (np.isfinite(means).all() and (means >= 0).all()):
        raise DataError("means: every block mean must be a finite, non-negative speed in m/s")
    if turbulence == "ar1" and not (np.isfinite(stds).all() and (stds >= 0).all()):
        raise DataError("stds: every block standard deviation must be finite and non-negative (m/s)")
    if np.isnan(directions).any() and not np.isnan(directions).all():
        raise DataError("directions: either every block has a finite direction or none has (all NaN)")
    if turbulence == "ar1" and rng is None:
        raise ConfigError("turbulence 'ar1' needs a numpy.random.Generator (rng) for its draws")

    nodes = mean_preserving_nodes(means, block_minutes) if method == "mean_preserving" else means
    speed = interpolate_nodes(nodes, block_minutes)
    if turbulence == "ar1" and block_minutes > 1:
        assert rng is not None  # refused above
        speed = speed + ar1_turbulence(stds, block_minutes, rho=rho, sigma_ratio=sigma_ratio, rng=rng)
    return np.maximum(speed, 0.0), circular_to_minutes(directions, block_minutes)
