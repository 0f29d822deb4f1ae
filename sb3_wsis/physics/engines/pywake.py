"""The farm simulated by DTU's PyWake (2.6.20): our turbines, PyWake's wakes.

:class:`PyWakeFarm` has the interface the plant uses of :class:`~sb3_wsis.physics.farm.Farm`
(``n``, ``turbine``, :meth:`PyWakeFarm.evaluate` over a block of minutes with the inductions
held). One source of turbine physics: PyWake's turbine is a
:class:`~py_wake.wind_turbines.power_ct_functions.PowerCtFunction` with the extra input
``induction`` whose power and thrust are computed by :mod:`sb3_wsis.physics.turbine` at the
rotor's own waked speed, exactly as the Jensen farm does: the effective induction (parked
outside cut-in/cut-out, lowered to the rated induction in region 3) gives the actuator-disk
power ``P = power_scale 0.5 rho A 4a(1-a)^2 U^3`` (Eqs. 1-4) and the thrust
``Ct = 4a(1-a)``, which PyWake's deficits read back through ``ct2a_mom1d`` (so ``a`` itself).
PyWake supplies only the wake: the deficit, its superposition, the rotor average and the added
turbulence, swept from upstream to downstream by ``PropagateDownwind``.

The farm is steady state per minute (no advection delay) and unyawed: no keyword containing
``yaw`` is ever passed, so PyWake's yaw models stay out. The ambient turbulence intensity is
one number or one value per minute (:meth:`PyWakeFarm.evaluate`'s ``ti``).

Two shortcuts make a call cheaper, both bit for bit PyWake's numbers
(``tests/test_plant_engine.py``) and both taken with the pinned release only (any other takes
PyWake's own code): a call goes straight to PyWake's wake propagation
(:meth:`PyWakeFarm.run`), skipping the inputs PyWake's public call rebuilds every time (a
uniform site's local wind, defaults and checks, the same for every call of our farm); and the
Gaussian rotor overlap reads PyWake's own overlap table through :class:`RegularBilinear`, the
same bilinear interpolation as PyWake's general grid interpolator with its per-call set-up
left out (it saves about a sixth of a short call's CPU time). docs/benchmarks.md has the
measurements.

py_wake is imported when a farm is built, so the package works without it (the ``hifi`` extra).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_wsis.physics.engines import BlockMemo
from sb3_wsis.physics.farm import FarmState
from sb3_wsis.physics.turbine import (
    INDUCTION_MAX,
    INDUCTION_MIN,
    TurbineModel,
    disk_power,
    effective_induction,
)

Deficit = Literal["niayifar", "bastankhah", "turbopark", "jensen"]
Turbulence = Literal["crespo-hernandez", "none"]
Superposition = Literal["rss", "linear", "max"]
RotorAverage = Literal["hub", "area"]

#: Hub height (m) handed to PyWake. The uniform site has no shear, so it matters only to
#: TurbOPark's ground mirror; 80 m for the 100 m rotor, as in the wake validation.
HUB_HEIGHT = 80.0
#: The PyWake release the engine is tested with (the ``hifi`` extra pins it).
PYWAKE_VERSION = "2.6.20"


def thrust_coefficient(alpha: ArrayLike) -> NDArray[np.float64]:
    """``Ct = 4a(1 - a)``, the actuator disk's thrust (momentum theory, valid for ``a <= 1/2``)."""
    a = np.asarray(alpha, dtype=np.float64)
    return 4.0 * a * (1.0 - a)


def power_ct_function(turbine: TurbineModel) -> Any:
    """PyWake's power/thrust function of our turbine with the per-turbine input ``induction``.

    PyWake calls it with the effective speed ``ws`` at each rotor and the commanded
    ``induction`` broadcast to the same shape; ``run_only`` 0 asks for power (W), 1 for Ct.
    """
    from py_wake.wind_turbines.power_ct_functions import PowerCtFunction

    def power_ct(
        ws: NDArray[np.float64], induction: NDArray[np.float64], run_only: int
    ) -> NDArray[np.float64]:
        a_eff = effective_induction(ws, induction, turbine)
        if run_only == 0:
            return disk_power(ws, a_eff, turbine) * 1e6
        return thrust_coefficient(a_eff)

    return PowerCtFunction(
        input_keys=["ws", "induction"], power_ct_func=power_ct, power_unit="w", additional_models=[]
    )


class RegularBilinear:
    """PyWake's ``GridInterpolator`` on a regular 2-D grid, linear, ``bounds='limit'``, leaner.

    The same arithmetic in the same order (index and fraction of each coordinate, clipped to the
    grid; the four corners' weights as products of the two fractions; their weighted values
    summed corner by corner as PyWake's reduction does), without the general interpolator's
    per-call set-up (method and bound checks, mesh of corner offsets, axis moves), which cost
    more than the interpolation of the few points of one wake. Equal to PyWake's to the last
    bit (``tests/test_plant_engine.py``).

    :param grid: the PyWake interpolator to read (its grid origin ``x0``, steps ``dx``, sizes
        ``n`` and values ``V``).
    """

    def __init__(self, grid: Any) -> None:
        self.grid = grid
        self.x0 = np.asarray(grid.x0, dtype=np.float64)
        self.dx = np.asarray(grid.dx, dtype=np.float64)
        self.last = np.asarray(grid.n, dtype=np.int64) - 1
        self.values = np.asarray(grid.V)

    @staticmethod
    def applies(grid: Any) -> bool:
        """Whether ``grid`` is the case this class reproduces (else use ``grid`` itself)."""
        return bool(
            len(grid.n) == 2
            and len(grid.irregular_axes_indexes) == 0
            and np.all(np.asarray(grid.method) == "linear")
            and grid.bounds == "limit"
            and np.asarray(grid.V).ndim == 2
        )

    def __call__(self, xp: NDArray[np.float64]) -> NDArray[np.float64]:
        """Interpolated values at the points ``xp``, shape (P, 2)."""
        position = np.minimum(np.maximum((xp - self.x0) / self.dx, 0), self.last)
        low = position.astype(int)
        frac = position - low
        high = np.minimum(low + 1, self.last)
        a, b, a1, b1 = low[:, 0], low[:, 1], high[:, 0], high[:, 1]
        f0, f1 = frac[:, 0], frac[:, 1]
        g0, g1 = 1 - f0, 1 - f1
        v = self.values
        out: NDArray[np.float64] = ((g0 * g1 * v[a, b] + g0 * f1 * v[a, b1]) + f0 * g1 * v[a1, b]) + (
            f0 * f1 * v[a1, b1]
        )
        return out


def gaussian_overlap(lean: bool) -> Any:
    """PyWake's ``GaussianOverlapAvgModel``, reading its table by :class:`RegularBilinear` while
    its ``lean`` is true (PyWake's own interpolator otherwise)."""
    from py_wake.rotor_avg_models import GaussianOverlapAvgModel

    class LeanGaussianOverlap(GaussianOverlapAvgModel):  # type: ignore[misc]
        """PyWake's Gaussian overlap model; ``lean``: its table read by :class:`RegularBilinear`."""

        def __init__(self) -> None:
            super().__init__()
            self.lean = lean

        @property
        def overlap_interpolator(self) -> Any:
            grid = super().overlap_interpolator
            if not self.lean or not RegularBilinear.applies(grid):
                return grid
            if getattr(self, "_lean_interpolator", None) is None:
                self._lean_interpolator = RegularBilinear(grid)
            return self._lean_interpolator

    return LeanGaussianOverlap()


def wind_farm_model(
    turbine: TurbineModel,
    deficit: Deficit = "niayifar",
    turbulence: Turbulence = "crespo-hernandez",
    ambient_ti: float | None = 0.1,
    k: float = 0.08,
    superposition: Superposition = "rss",
    rotor_average: RotorAverage = "area",
    wake: bool = True,
    lean: bool = False,
) -> Any:
    """The PyWake ``PropagateDownwind`` model of the plant (see :class:`PyWakeFarm`).

    ``ambient_ti`` is the site's turbulence intensity (``None``: the site has none; every call
    then passes its own, as :class:`PyWakeFarm` always does). ``lean``: the Gaussian overlap
    reads its table through :class:`RegularBilinear` (the same numbers).
    """
    from py_wake.deficit_models.gaussian import (
        BastankhahGaussianDeficit,
        NiayifarGaussianDeficit,
        TurboGaussianDeficit,
    )
    from py_wake.deficit_models.no_wake import NoWakeDeficit
    from py_wake.deficit_models.noj import NOJDeficit
    from py_wake.deficit_models.utils import ct2a_mom1d
    from py_wake.rotor_avg_models import AreaOverlapAvgModel, RotorCenter
    from py_wake.site import UniformSite
    from py_wake.superposition_models import LinearSum, MaxSum, SqrMaxSum, SquaredSum
    from py_wake.turbulence_models import CrespoHernandez
    from py_wake.wind_farm_models import PropagateDownwind
    from py_wake.wind_turbines import WindTurbine

    if deficit == "jensen":
        # Top hat relative to the free stream, deficit 2 ct2a_mom1d(4a(1-a)) = 2a (Eq. 6).
        avg = AreaOverlapAvgModel() if rotor_average == "area" else RotorCenter()
        wake_deficit: Any = NOJDeficit(k=k, ct2a=ct2a_mom1d, rotorAvgModel=avg)
    else:
        avg = gaussian_overlap(lean) if rotor_average == "area" else RotorCenter()
        gaussian = {
            "niayifar": NiayifarGaussianDeficit,
            "bastankhah": BastankhahGaussianDeficit,
            "turbopark": TurboGaussianDeficit,
        }[deficit]
        options: dict[str, Any] = {}
        if deficit == "niayifar":
            # Its expansion reads the local (added) turbulence; without a turbulence model
            # PyWake refuses it, so it reads the ambient one instead.
            options["use_effective_ti"] = turbulence != "none"
        wake_deficit = gaussian(ct2a=ct2a_mom1d, rotorAvgModel=avg, **options)
    if not wake:
        wake_deficit = NoWakeDeficit()
    added = (
        CrespoHernandez(ct2a=ct2a_mom1d, addedTurbulenceSuperpositionModel=SqrMaxSum())
        if turbulence == "crespo-hernandez"
        else None
    )
    sum_model = {"rss": SquaredSum, "linear": LinearSum, "max": MaxSum}[superposition]()
    disk = WindTurbine(
        name="actuator-disk",
        diameter=turbine.diameter,
        hub_height=HUB_HEIGHT,
        powerCtFunction=power_ct_function(turbine),
    )
    return PropagateDownwind(UniformSite(ti=ambient_ti), disk, wake_deficit, sum_model, turbulenceModel=added)


class PyWakeFarm:
    """A layout of identical actuator-disk turbines whose wakes PyWake computes.

    :param x: east coordinates (m), one per turbine.
    :param y: north coordinates (m).
    :param turbine: turbine constants; ``yaw`` must be 0.
    :param deficit: ``niayifar``, ``bastankhah``, ``turbopark`` (Gaussian) or ``jensen``
        (PyWake's top-hat NOJ with expansion ``k``: reproduces our Jensen farm).
    :param turbulence: ``crespo-hernandez`` added wake turbulence or ``none``.
    :param ambient_ti: ambient turbulence intensity of every minute, or ``None``: every
        :meth:`evaluate` passes one per minute (``plant.ambient_ti: record``).
    :param k: expansion coefficient of the ``jensen`` deficit.
    :param superposition: ``rss`` (PyWake's ``SquaredSum``), ``linear`` or ``max``.
    :param rotor_average: ``hub`` (rotor centre) or ``area`` (area overlap for ``jensen``,
        Gaussian overlap for the Gaussian deficits).
    :param wake: ``False``: no wake (PyWake's ``NoWakeDeficit``).
    :raise ImportError: py_wake is not installed.
    """

    def __init__(
        self,
        x: ArrayLike,
        y: ArrayLike,
        turbine: TurbineModel,
        deficit: Deficit = "niayifar",
        turbulence: Turbulence = "crespo-hernandez",
        ambient_ti: float | None = 0.1,
        k: float = 0.08,
        superposition: Superposition = "rss",
        rotor_average: RotorAverage = "area",
        wake: bool = True,
    ) -> None:
        import py_wake

        if turbine.yaw != 0:
            raise ValueError("PyWakeFarm models unyawed turbines only (turbine.yaw = 0)")
        self.x = np.asarray(x, dtype=np.float64)
        self.y = np.asarray(y, dtype=np.float64)
        self.n = len(self.x)
        self.turbine = turbine
        self.ambient_ti = None if ambient_ti is None else float(ambient_ti)
        pinned = py_wake.__version__ == PYWAKE_VERSION
        self.model = wind_farm_model(
            turbine, deficit, turbulence, self.ambient_ti, k, superposition, rotor_average, wake, lean=pinned
        )
        # The Gaussian overlap the shortcuts switch (None for the hub and top-hat averages).
        overlap = getattr(self.model.wake_deficitModel, "rotorAvgModel", None)
        self._overlap: Any = overlap if hasattr(overlap, "lean") else None
        self.direct = pinned
        # What PyWake's call would rebuild every time: per-turbine positions, heights, types
        # and diameters in PyWake's (turbine, time, speed) layout.
        self._h_i = np.full(self.n, HUB_HEIGHT)
        self._inputs = {
            "x_ilk": self.x[:, None, None],
            "y_ilk": self.y[:, None, None],
            "h_ilk": self._h_i[:, None, None],
            "h_i": self._h_i,
            "type_i": np.zeros(self.n),
            "D_i": np.full(self.n, turbine.diameter),
        }
        #: Blocks already computed; the plant evaluates ahead and reuses them.
        self.memo = BlockMemo()

    @property
    def direct(self) -> bool:
        """Whether the shortcuts are on (the pinned release; off: PyWake's own code throughout).

        On, :meth:`run` calls PyWake's propagation directly and the Gaussian overlap reads its
        table by :class:`RegularBilinear`; off, :meth:`run` is :meth:`run_public` on PyWake's
        own interpolator. Settable, to measure one against the other (``benchmarks/``).
        """
        return self._direct

    @direct.setter
    def direct(self, on: bool) -> None:
        self._direct = bool(on)
        if self._overlap is not None:
            self._overlap.lean = self._direct

    def run(
        self,
        speed: NDArray[np.float64],
        direction: NDArray[np.float64],
        alpha: NDArray[np.float64],
        ti: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One PyWake evaluation: effective speeds and powers (W), shape (n, T).

        :param speed: free-stream speeds (m/s), shape (T,).
        :param direction: directions (deg), shape (T,).
        :param alpha: commanded inductions, shape (n, T).
        :param ti: ambient turbulence intensities, shape (T,).
        """
        if not self.direct:
            return self.run_public(speed, direction, alpha, ti)
        n_t = speed.shape[0]
        # The inputs PyWake's calc_wt_interaction hands its propagation for a uniform site in
        # time mode (one flow case per minute, K = 1): the site's local wind is the free stream.
        column = (1, n_t, 1)
        induction = alpha[:, :, None]
        ws_eff, _, _, _ = self.model._calc_wt_interaction(
            wd=direction,
            ws=speed,
            time=np.arange(n_t),
            WD_ilk=direction.reshape(column),
            WS_ilk=speed.reshape(column),
            WS_eff_ilk=None,
            TI_ilk=ti.reshape(column),
            TI_eff_ilk=ti.reshape(column) + 0.0,
            induction_ilk=induction,
            I=self.n,
            L=n_t,
            K=1,
            **self._inputs,
        )
        power = self.model.windTurbines.power(ws=ws_eff, induction=induction)
        return np.asarray(ws_eff)[:, :, 0], np.asarray(power)[:, :, 0]

    def run_public(
        self,
        speed: NDArray[np.float64],
        direction: NDArray[np.float64],
        alpha: NDArray[np.float64],
        ti: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`run` through PyWake's public call (``wfm(x, y, ...)``), for any release."""
        # Time-only arrays as (1, T): PyWake tests a leading axis of length n as per turbine.
        ws_eff, _, power, *_ = self.model(
            self.x,
            self.y,
            ws=speed,
            wd=direction,
            time=True,
            induction=alpha,
            TI=ti[None, :],
            return_simulationResult=False,
        )
        return np.asarray(ws_eff)[:, :, 0], np.asarray(power)[:, :, 0]

    def wake_direction(self, direction: ArrayLike) -> NDArray[np.float64]:
        """The direction (deg) the wakes are evaluated at: the true one (PyWake takes any).

        :param direction: wind directions (deg).
        """
        return np.asarray(direction, dtype=np.float64) % 360.0

    def evaluate(
        self, speed: ArrayLike, direction: ArrayLike, alpha: ArrayLike, ti: ArrayLike | None = None
    ) -> FarmState:
        """Steady-state farm for each minute of a block, in one PyWake evaluation.

        :param speed: free-stream speeds U_inf (m/s), shape (T,).
        :param direction: wind directions (deg), shape (T,) or scalar (not binned: PyWake
            takes any direction).
        :param alpha: commanded inductions after the safety rule, shape (n,) or (T, n); values
            outside the disk's ``[0, 1/2]`` are clamped to it.
        :param ti: ambient turbulence intensity, shape (T,) or scalar; default the farm's
            ``ambient_ti``.
        :return: the farm state of every minute, arrays of shape (T, n).
        :raise ValueError: no ``ti`` for a farm without an ``ambient_ti``.
        """
        u_inf = np.atleast_1d(np.asarray(speed, dtype=np.float64))
        n_t = u_inf.shape[0]
        wd = np.broadcast_to(np.asarray(direction, dtype=np.float64), (n_t,)).copy()
        if ti is None:
            if self.ambient_ti is None:
                raise ValueError("this farm takes the ambient turbulence intensity per call: pass ti")
            ti = self.ambient_ti
        intensity = np.broadcast_to(np.asarray(ti, dtype=np.float64), (n_t,)).copy()
        # A finite-difference step at a bound leaves the disk's range; a negative thrust would
        # cast a speed-up, which PyWake's squared-sum superposition refuses (an assertion).
        cmd = np.clip(
            np.broadcast_to(np.asarray(alpha, dtype=np.float64), (n_t, self.n)), INDUCTION_MIN, INDUCTION_MAX
        )
        ws_eff, power = self.run(u_inf, wd, np.ascontiguousarray(cmd.T), intensity)
        u_rot = ws_eff.T.copy()
        return FarmState(
            alpha=effective_induction(u_rot, cmd, self.turbine), speed=u_rot, power=power.T / 1e6
        )
