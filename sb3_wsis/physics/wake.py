"""Jensen (Park) top-hat wake, seed Eqs. (5)-(6), over arbitrary layouts and wind directions.

A turbine ``i`` with induction ``a_i`` removes the fraction ``d_ij = 2 a_i c_ij`` of the free
stream at a turbine ``j`` downstream (:func:`wake_deficit`), which then sees
``U_j = U_inf (1 - d_j)`` (:func:`waked_speed`), where ``c_ij = (D / (D + 2 k x_ij))^2`` times the share of
``j``'s rotor inside the wake (1 or 0 at the hub point, the seed's rule, or the exact area
fraction). Deficits are relative to the free stream, as in Eq. (5) and in FLORIS's and
PyWake's NOJ; several deficits combine by root sum of squares (Katic et al. 1986), linear sum
or maximum.

The geometry (downstream and crosswind distance of every pair) depends only on the direction,
so the coefficients are tabulated once per direction bin: a direction change costs a lookup.
"""

from __future__ import annotations

import math
from typing import Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

Combination = Literal["rss", "linear", "max"]
Overlap = Literal["hub", "area"]
#: A speed or deficit: one number, or an array of them.
Value = TypeVar("Value", float, NDArray[np.float64])


def downstream_vector(direction_deg: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit vector along which wind coming from ``direction_deg`` blows (east, north).

    :param direction_deg: meteorological direction (deg, where the wind comes from).
    """
    theta = np.radians(np.asarray(direction_deg, dtype=np.float64))
    return -np.sin(theta), -np.cos(theta)


def pair_geometry(
    x: ArrayLike, y: ArrayLike, direction_deg: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Downstream and crosswind distance of every pair in the wind frame.

    :param x: east coordinates (m), shape (n,).
    :param y: north coordinates (m), shape (n,).
    :param direction_deg: wind directions (deg), shape (B,).
    :return: ``(dx, dy)`` of shape (B, n, n): ``dx[b, i, j]`` is how far ``j`` lies downstream
        of ``i`` (negative upstream), ``dy[b, i, j] >= 0`` the crosswind distance.
    """
    px, py = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    ex, ey = downstream_vector(np.atleast_1d(direction_deg))
    rel_x = px[None, :] - px[:, None]  # rel[i, j] = p_j - p_i
    rel_y = py[None, :] - py[:, None]
    dx = rel_x[None] * ex[:, None, None] + rel_y[None] * ey[:, None, None]
    dy = np.abs(rel_x[None] * ey[:, None, None] - rel_y[None] * ex[:, None, None])
    return dx, dy


def overlap_fraction(d: ArrayLike, r_rotor: float, r_wake: ArrayLike) -> NDArray[np.float64]:
    """Share of a rotor disk (radius ``r_rotor``) inside a wake disk (radius ``r_wake``).

    The centres are ``d`` apart; the result is the exact area of the lens over the rotor's area.

    :param d: centre distances (m).
    :param r_rotor: rotor radius (m).
    :param r_wake: wake radii (m), at least ``r_rotor``.
    """
    d = np.asarray(d, dtype=np.float64)
    big = np.asarray(r_wake, dtype=np.float64)
    r = r_rotor
    inside = d <= big - r
    outside = d >= big + r
    ds = np.where(inside | outside, 1.0, d)  # placeholder where the lens formula is not used
    c1 = np.clip((ds**2 + r**2 - big**2) / (2 * ds * r), -1.0, 1.0)
    c2 = np.clip((ds**2 + big**2 - r**2) / (2 * ds * big), -1.0, 1.0)
    k = (-ds + r + big) * (ds + r - big) * (ds - r + big) * (ds + r + big)
    lens = r**2 * np.arccos(c1) + big**2 * np.arccos(c2) - 0.5 * np.sqrt(np.maximum(k, 0.0))
    frac = lens / (math.pi * r**2)
    return np.where(inside, 1.0, np.where(outside, 0.0, np.clip(frac, 0.0, 1.0)))


def wake_coefficients(
    dx: NDArray[np.float64], dy: NDArray[np.float64], diameter: float, k: float, overlap: Overlap = "hub"
) -> NDArray[np.float64]:
    """Coefficients ``c_ij`` with ``deficit_ij = 2 a_i c_ij`` (Eq. 6).

    :param dx: downstream distances (m); only ``dx > 0`` casts a wake.
    :param dy: crosswind distances (m).
    :param diameter: rotor diameter D (m).
    :param k: wake expansion coefficient.
    :param overlap: ``hub`` (hub point inside the top hat ``dy <= (D + 2 k dx) / 2``, the seed)
        or ``area`` (exact share of the rotor inside the wake).
    """
    down = dx > 0
    xs = np.where(down, dx, 0.0)
    decay = (diameter / (diameter + 2.0 * k * xs)) ** 2
    r_wake = 0.5 * diameter + k * xs
    if overlap == "hub":
        share = (dy <= r_wake).astype(np.float64)
    elif overlap == "area":
        share = overlap_fraction(dy, 0.5 * diameter, r_wake)
    else:
        raise ValueError(f"overlap must be 'hub' or 'area', got {overlap!r}")
    return np.where(down, decay * share, 0.0)


def combine_deficits(deficits: NDArray[np.float64], how: Combination, axis: int = -1) -> NDArray[np.float64]:
    """Total deficit from the individual upstream deficits.

    :param deficits: non-negative deficits (fractions of the free stream).
    :param how: ``rss`` (root sum of squares), ``linear`` (sum, capped at 1) or ``max``.
    :param axis: axis over upstream turbines.
    """
    # Typed locals: NumPy types a reduction along an axis as Any.
    total: NDArray[np.float64]
    if how == "rss":
        total = np.sqrt(np.square(deficits).sum(axis=axis))
    elif how == "linear":
        total = np.minimum(deficits.sum(axis=axis), 1.0)
    elif how == "max":
        total = deficits.max(axis=axis)
    else:
        raise ValueError(f"combination must be 'rss', 'linear' or 'max', got {how!r}")
    return total


def wake_deficit(
    alpha: NDArray[np.float64], coef: NDArray[np.float64], how: Combination, axis: int = -1
) -> NDArray[np.float64]:
    """Deficit at a turbine, a fraction of the free stream: its upstream turbines' deficits
    ``2 a_i c_ij`` (Eq. 6) combined (:func:`combine_deficits`).

    :param alpha: effective inductions of the upstream turbines.
    :param coef: their coefficients ``c_ij`` at the turbine (:func:`wake_coefficients`),
        broadcast against ``alpha``.
    :param how: ``rss``, ``linear`` or ``max``.
    :param axis: axis over upstream turbines.
    """
    return combine_deficits(2.0 * alpha * coef, how, axis=axis)


def waked_speed(u_inf: Value, deficit: Value) -> Value:
    """Speed at a rotor in the wakes, ``U = U_inf (1 - u_deficit)`` (m/s), Eq. (5).

    :param u_inf: free-stream speed U_inf (m/s).
    :param deficit: the rotor's combined deficit (:func:`wake_deficit`).
    """
    return u_inf * (1.0 - deficit)


class WakeTable:
    """Wake coefficients and turbine order of a layout, tabulated per direction bin.

    :param x: east coordinates (m).
    :param y: north coordinates (m).
    :param diameter: rotor diameter D (m).
    :param k: wake expansion coefficient.
    :param overlap: ``hub`` or ``area``, see :func:`wake_coefficients`.
    :param resolution: bin width (deg); a divisor of 360.
    :param enabled: ``False`` tabulates zeros (no wake at all).
    """

    def __init__(
        self,
        x: ArrayLike,
        y: ArrayLike,
        diameter: float,
        k: float,
        overlap: Overlap = "hub",
        resolution: float = 1.0,
        enabled: bool = True,
    ) -> None:
        self.x = np.asarray(x, dtype=np.float64)
        self.y = np.asarray(y, dtype=np.float64)
        self.n = len(self.x)
        self.resolution = float(resolution)
        self.n_bins = round(360.0 / self.resolution)
        directions = np.arange(self.n_bins) * self.resolution
        dx, dy = pair_geometry(self.x, self.y, directions)
        coef = wake_coefficients(dx, dy, diameter, k, overlap)
        #: ``coef[b, i, j]``: coefficient of the wake of ``i`` at ``j`` for direction bin ``b``.
        self.coef = coef if enabled else np.zeros_like(coef)
        #: ``downstream[b, i, j]``: distance (m) ``j`` lies downstream of ``i``.
        self.downstream = dx
        ex, ey = downstream_vector(directions)
        along = self.x[None, :] * ex[:, None] + self.y[None, :] * ey[:, None]
        #: ``order[b]``: turbines from the most upstream to the most downstream.
        self.order = np.argsort(along, axis=1, kind="stable")

    def bin_of(self, direction_deg: ArrayLike) -> NDArray[np.intp]:
        """Bin index of each direction (nearest bin centre, wrapping at 360 deg).

        :param direction_deg: directions (deg).
        """
        d = np.asarray(direction_deg, dtype=np.float64)
        return (np.rint(d / self.resolution).astype(np.intp)) % self.n_bins
