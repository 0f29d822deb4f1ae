"""The plant simulator: the physics of one minute of the wind storage integrated system.

:class:`Plant` is the only place where turbines, wakes, the battery, degradation and the grid
rule are composed; the Gymnasium environments, the baselines' replay and the metrics are views
over the records it writes. Each minute ``t``:

1. the farm runs at the commanded inductions (held since the last upper decision) in the
   minute's free stream: per-turbine speed, effective induction and power, P_W (Eqs. 1-6, 16);
2. the requested battery power is projected onto the power limits and the energy window
   (Eqs. 8-9), the energy is updated (Eq. 7) and discharge is charged K_deg (Eq. 13);
3. ``P_G = P_W - P_B`` (Eq. 17), ``P_FG = |P_G(t) - P_G(t-1)|`` (Eq. 18) and the violation
   penalty P_VG (Eqs. 23-24), from :mod:`sb3_wsis.physics.grid`; the revenue ``Pr * P_G * dt``
   (Eq. 14) and the battery's safety penalty G_L (Eq. 29), from :mod:`sb3_wsis.physics.rewards`.

Before the first minute the plant is assumed in steady operation with an idle battery at the
inductions commanded for minute 0: ``P_G(-1) = P_W(0)``.

Farm power is computed in vectorised blocks of minutes while the inductions hold (the wake
coefficients are tabulated per direction bin), so a step costs microseconds. A block starts at
``f`` minutes and doubles while the inductions stay unchanged. The farm is the config's
``plant.engine`` (:func:`build_farm`); an engine with a memo (PyWake, milliseconds per call)
is asked for ``f + 1`` minutes of inductions new to the series (a decision period and the
next decision's minute) and for its memo's ``lookahead`` minutes of inductions the series has
held before, and its blocks are reused whenever the
series and the held inductions repeat. PyWake also reads the ambient turbulence intensity of
each minute: the config's number, or with ``plant.ambient_ti: record`` the day's own
(:attr:`~sb3_wsis.data.wind_day.WindDay.turbulence_intensity`, clipped by
:func:`~sb3_wsis.system.engines.plant_turbulence_intensity`).
"""

from __future__ import annotations

import math
import warnings
from typing import TypedDict, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.errors import ActionError, DataError
from sb3_wsis.physics.battery import DT_HOURS, Battery
from sb3_wsis.physics.degradation import degradation_coefficient, degradation_cost, lifetime_throughput
from sb3_wsis.physics.engines import BlockMemo, FarmEngine, MemoEngine
from sb3_wsis.physics.farm import Farm, FarmState
from sb3_wsis.physics.grid import fluctuation, grid_power, violation_penalty
from sb3_wsis.physics.rewards import battery_limit_penalty, revenue
from sb3_wsis.physics.turbine import TurbineModel, clip_induction
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.engines import plant_turbulence_intensity, pywake_farm
from sb3_wsis.system.spaces import checked_vector


class MinuteRecord(TypedDict):
    """What :meth:`Plant.step` reports of one minute; every environment's ``info`` is one.

    A plain ``dict`` at run time (Gymnasium's ``info`` type; a user may keep or change it): the
    type only names its keys and their values. Per-turbine values are arrays of ``n`` floats,
    copies that the plant never touches again.

    :param minute: the minute of the episode (0 first).
    :param wind_speed: free-stream speed U_inf (m/s).
    :param wind_direction: wind direction (deg).
    :param wake_direction: the direction (deg) the plant's wakes were evaluated at: the centre
        of the wake table's bin (``wake.direction_resolution``) on the Jensen engine, the true
        direction on PyWake.
    :param price: electricity price Pr ($/MWh).
    :param alpha: effective induction of each turbine (what its rotor ran at: parked outside
        cut-in and cut-out, lowered at rated power; Eqs. 2-4).
    :param turbine_speed: incoming rotor speed of each turbine (m/s, Eqs. 5-6).
    :param turbine_power: power of each turbine (MW, Eq. 1).
    :param P_W: farm power (MW), Eq. (16).
    :param P_B: battery power after the safety projection (MW, positive charges), Eqs. (8)-(9).
    :param P_G: grid power ``P_W - P_B`` (MW), Eq. (17).
    :param P_FG: grid power fluctuation ``|P_G(t) - P_G(t-1)|`` (MW), Eq. (18).
    :param E_B: stored energy at the end of the minute (MWh), Eq. (7).
    :param soc: state of charge, ``E_B`` over the nameplate capacity.
    :param revenue: ``Pr P_G dt`` ($), the summand of Eq. (14).
    :param C_deg: degradation cost ($), Eq. (13).
    :param P_VG: violation penalty (MW), Eqs. (23)-(24).
    :param P_B_request: the battery power requested before the projection (MW).
    :param G_L: the battery's safety penalty (MW), Eq. (29).
    :param G_U: induction clipping distance commanded since the previous minute (Eq. 27
        without kappa): non-zero only on a decision's minute.
    :param alpha_command: the inductions commanded and held this minute, after Eq. (25)'s clip.
    """

    minute: int
    wind_speed: float
    wind_direction: float
    wake_direction: float
    price: float
    alpha: NDArray[np.float64]
    turbine_speed: NDArray[np.float64]
    turbine_power: NDArray[np.float64]
    P_W: float
    P_B: float
    P_G: float
    P_FG: float
    E_B: float
    soc: float
    revenue: float
    C_deg: float
    P_VG: float
    P_B_request: float
    G_L: float
    G_U: float
    alpha_command: NDArray[np.float64]


#: Names of the per-minute record every environment puts in ``info`` (a public contract), in
#: :class:`MinuteRecord`'s order.
RECORD_KEYS: tuple[str, ...] = tuple(MinuteRecord.__annotations__)
#: Keys of :data:`RECORD_KEYS` that hold one value per turbine.
PER_TURBINE_KEYS = ("alpha", "turbine_speed", "turbine_power", "alpha_command")


class WindSeries(WindDay):
    """Deprecated: an episode's inputs are a :class:`~sb3_wsis.data.wind_day.WindDay` (usually a
    :meth:`~sb3_wsis.data.wind_day.WindDay.window` of the day an environment plays).

    ``WindSeries(speed, direction, price, name)`` still builds that day (no date, source
    ``"WindSeries"``) and warns.

    :param speed: free-stream speed U_inf (m/s) per minute.
    :param direction: wind direction (deg) per minute.
    :param price: price ($/MWh) per minute.
    :param name: label of the series (the day's name).
    """

    def __init__(self, speed: ArrayLike, direction: ArrayLike, price: ArrayLike, name: str = "") -> None:
        warnings.warn(
            "WindSeries is deprecated: build a sb3_wsis.data.days.WindDay(name, date, speed, direction, "
            "price, source), the one day type the plant reads",
            DeprecationWarning,
            stacklevel=2,
        )
        arrays = (np.asarray(speed), np.asarray(direction), np.asarray(price))
        super().__init__(name, None, *arrays, "WindSeries")


def turbine_model(config: WSISConfig) -> TurbineModel:
    """The turbine constants of a config (yaw converted to radians)."""
    return config.turbine.model()


def build_farm(config: WSISConfig) -> FarmEngine:
    """The farm the plant simulates, on the config's ``plant.engine``.

    ``jensen`` is :func:`planning_farm`'s model itself; ``pywake`` is
    :class:`~sb3_wsis.physics.engines.pywake.PyWakeFarm` (see :mod:`sb3_wsis.system.engines`).
    Controllers that plan with a model use :func:`planning_farm`, never this.
    """
    if config.plant.engine == "jensen":
        return planning_farm(config)
    return pywake_farm(config, turbine_model(config))


def planning_farm(config: WSISConfig) -> Farm:
    """The Jensen farm of a config (Eqs. 5-6), whatever engine the plant runs on.

    What every model-based controller plans with: layout, turbines and wake settings.
    """
    xs, ys = config.farm.coordinates(config.turbine.diameter)
    w = config.wake
    return Farm.build(
        xs,
        ys,
        turbine_model(config),
        k=w.k,
        combination=w.combination,
        overlap=w.overlap,
        resolution=w.direction_resolution,
        wake=w.enabled,
    )


def build_battery(config: WSISConfig) -> Battery:
    """The battery of a config; a disabled battery has zero power limits."""
    b = config.battery
    on = b.enabled
    return Battery(
        e_min=b.e_min,
        e_max=b.e_max,
        p_charge_max=b.p_charge_max if on else 0.0,
        p_discharge_max=b.p_discharge_max if on else 0.0,
        eta_charge=b.eta_charge,
        eta_discharge=b.eta_discharge,
        dt=DT_HOURS,
    )


def k_deg(config: WSISConfig) -> float:
    """Degradation coefficient K_deg ($/MWh) of a config, Eqs. (10)-(12)."""
    d = config.degradation
    if not d.enabled:
        return 0.0
    if d.method == "table":
        throughput = lifetime_throughput(config.battery.capacity, d.dod, d.cycles)
    else:
        throughput = d.lifetime_throughput
    return degradation_coefficient(d.replacement_cost, throughput, d.round_trip_sqrt)


class Plant:
    """Minute-by-minute simulator of the farm, the battery and the grid connection.

    :param config: the validated system config.
    """

    def __init__(self, config: WSISConfig) -> None:
        self.config = config
        self.farm = build_farm(config)
        self.battery = build_battery(config)
        self.k_deg = k_deg(config)
        self.n = self.farm.n
        self.greedy_alpha = np.full(self.n, self.farm.turbine.greedy_induction)
        self._capacity = config.battery.capacity
        self._ramp = config.grid.ramp_limit
        self._nu = config.grid.nu
        self._delay = config.wake.advection_delay
        self._f = config.episode.f
        # Engines with a fixed cost per call (PyWake) evaluate ahead and reuse blocks.
        memo = getattr(self.farm, "memo", None)
        self._engine = cast(MemoEngine, self.farm) if isinstance(memo, BlockMemo) else None
        self._memo = memo if isinstance(memo, BlockMemo) else None
        # Only an engine reads turbulence (the Jensen model has none).
        self._record_ti = config.plant.ambient_ti == "record" and self._engine is not None
        self._ti: NDArray[np.float64] | None = None
        self._series_key = b""
        self.series: WindDay | None = None

    # -- episode --------------------------------------------------------------------------------
    def reset(
        self,
        series: WindDay,
        alpha: ArrayLike | None = None,
        energy: float | None = None,
    ) -> None:
        """Start an episode on ``series``, every minute of it.

        :param series: the episode's one-minute wind and price (an environment passes the
            :meth:`~sb3_wsis.data.wind_day.WindDay.window` of its day; a day without a price of its
            own sells at the config's ``grid.price``).
        :param alpha: initial commanded inductions (default greedy ``cos(yaw)/3``).
        :param energy: initial stored energy (MWh, default the config's ``e_initial``).
        """
        if len(series) == 0:
            raise ValueError("an episode needs at least one minute")
        self.series = series
        self.minutes = len(series)
        self._speed = series.speed.tolist()
        self._direction = series.direction.tolist()
        self._wake_direction = self.farm.wake_direction(series.direction).tolist()
        self._price = series.prices(self.config.grid.price).tolist()
        self.t = 0
        self.energy = float(self.config.battery.e_initial if energy is None else energy)
        self.alpha_command = self.greedy_alpha.copy() if alpha is None else clip_induction(alpha)[0]
        self._pending_gu = 0.0
        self._chunk = self._f
        self._block: FarmState | None = None
        self._block_start = 0
        self._block_pw: list[float] = []
        if self._delay:
            self._alpha_history = np.zeros((self.minutes, self.n))
        self._ti = self._turbulence(series)
        if self._memo is not None:
            self._series_key = self._memo.series_key(series.speed, series.direction, self._ti)
        # Until the first step, P_G(-1) follows the inductions commanded for minute 0.
        self._p_grid_prev: float | None = None

    def _turbulence(self, series: WindDay) -> NDArray[np.float64] | None:
        """The ambient turbulence intensity of each minute for the engine, or ``None`` (its own)."""
        if not self._record_ti:
            return None
        if series.turbulence_intensity is None:
            raise DataError(
                f"config key 'plant.ambient_ti': 'record' takes each minute's turbulence intensity "
                f"from the day's record, and series '{series.name}' has none (not a day of a record, "
                "e.g. the seed's fixed sequence): set plant.ambient_ti to a number for it"
            )
        return plant_turbulence_intensity(series.turbulence_intensity)

    def hold_grid_power(self) -> None:
        """Fix P_G(-1) now, at the held inductions, instead of at the first decision's.

        For an agent whose first decision sets the inductions and the battery together (the
        joint environment): its observation already showed P_G(-1), so it must stay that.
        """
        if self.t == 0:
            self._p_grid_prev = self.farm_power()

    @property
    def p_grid_prev(self) -> float:
        """P_G of the previous minute (MW); before the first minute, P_W(0) at the held inductions."""
        return self.farm_power() if self._p_grid_prev is None else self._p_grid_prev

    @property
    def done(self) -> bool:
        """Whether every minute of the episode has been simulated."""
        return self.t >= self.minutes

    def command_inductions(self, alpha: ArrayLike) -> float:
        """Apply the safety rule (Eq. 25) and hold the inductions from this minute on.

        :param alpha: requested inductions, one per turbine.
        :return: the clipping distance (Manhattan norm, Eq. 27 without kappa).
        :raise ActionError: not ``n`` finite numbers (the held inductions stay as they were).
        """
        clipped, distance = clip_induction(checked_vector(alpha, self.n, "inductions"))
        if not np.array_equal(clipped, self.alpha_command):
            self.alpha_command = clipped
            self._block = None
            self._chunk = self._f
        self._pending_gu += distance
        return distance

    # -- the farm ------------------------------------------------------------------------------
    def _state_row(self) -> tuple[FarmState, int]:
        """The block holding the current minute and the row of the minute in it."""
        t = self.t
        block = self._block
        if block is None or t >= self._block_start + len(self._block_pw) or t < self._block_start:
            block = self._compute_block(t)
        return block, t - self._block_start

    def _compute_block(self, t: int) -> FarmState:
        if self._memo is not None:
            return self._memo_block(t)
        if self._delay:
            hist = self._alpha_history[:t]
            # The config allows the advection delay on the Jensen farm only.
            assert isinstance(self.farm, Farm)
            block = (
                self.farm.evaluate_delayed(self._speed[t], self._direction[t], self.alpha_command, hist)
                if t > 0
                else self.farm.evaluate(self._speed[t : t + 1], self._direction[t], self.alpha_command)
            )
        else:
            if self._block is not None:
                # The inductions held over the whole previous block: look further ahead.
                self._chunk = min(self._chunk * 2, self.minutes)
            stop = min(t + self._chunk, self.minutes)
            assert self.series is not None
            block = self.farm.evaluate(
                self.series.speed[t:stop], self.series.direction[t:stop], self.alpha_command
            )
        self._block = block
        self._block_start = t
        self._block_pw = block.total.tolist()
        return block

    def _memo_block(self, t: int) -> FarmState:
        """The block holding minute ``t`` from the engine's memo, or computed (:meth:`BlockMemo.span`)."""
        memo, engine = self._memo, self._engine
        assert memo is not None and engine is not None and self.series is not None
        key, alpha = self._series_key, self.alpha_command
        entry = memo.get(key, alpha, t)
        if entry is None:
            # A first block spans the decision period and the next decision's minute, which a
            # learning upper agent's observation reads at the inductions still held (the
            # bi-level trainer's): one call per new vector, none wasted on the old one.
            stop = min(t + memo.span(key, alpha, self._f + 1), self.minutes)
            ti = None if self._ti is None else self._ti[t:stop]
            block = engine.evaluate(self.series.speed[t:stop], self.series.direction[t:stop], alpha, ti)
            entry = memo.put(key, alpha, t, block)
        self._block_start, self._block, self._block_pw = entry
        return self._block

    def farm_power(self) -> float:
        """P_W (MW) of the current minute at the held inductions."""
        _, row = self._state_row()
        return self._block_pw[row]

    def wind(self) -> tuple[float, float, float]:
        """``(U_inf, direction, price)`` of the current minute."""
        t = self.t
        return self._speed[t], self._direction[t], self._price[t]

    # -- one minute ----------------------------------------------------------------------------
    def step(self, p_request: float) -> MinuteRecord:
        """Simulate the current minute with the requested battery power.

        :param p_request: requested battery power (MW, positive charges).
        :return: the minute's record.
        """
        if self.done:
            raise RuntimeError("the episode is over: call reset()")
        t = self.t
        block, row = self._state_row()
        p_w = self._block_pw[row]
        try:
            p_req = float(p_request)
        except (TypeError, ValueError):
            raise ActionError(f"battery power request must be a finite number, got {p_request!r}") from None
        if not math.isfinite(p_req):
            raise ActionError(f"battery power request must be finite, got {p_request!r}")
        p_b, violation = self.battery.project(self.energy, p_req)
        self.energy = self.battery.next_energy(self.energy, p_b)
        p_g = grid_power(p_w, p_b)
        p_fg = fluctuation(p_g, self.p_grid_prev)
        price = self._price[t]
        # Copies: a user may keep or modify every record (Gymnasium's checker insists).
        alpha = block.alpha[row].copy()
        if self._delay:
            self._alpha_history[t] = alpha
        record: MinuteRecord = {
            "minute": t,
            "wind_speed": self._speed[t],
            "wind_direction": self._direction[t],
            "wake_direction": self._wake_direction[t],
            "price": price,
            "alpha": alpha,
            "turbine_speed": block.speed[row].copy(),
            "turbine_power": block.power[row].copy(),
            "P_W": p_w,
            "P_B": p_b,
            "P_G": p_g,
            "P_FG": p_fg,
            "E_B": self.energy,
            "soc": self.energy / self._capacity,
            "revenue": revenue(price, p_g),
            "C_deg": degradation_cost(self.k_deg, p_b, DT_HOURS),
            "P_VG": violation_penalty(p_fg, self._ramp, self._nu),
            "P_B_request": p_req,
            "G_L": battery_limit_penalty(violation),
            "G_U": self._pending_gu,
            "alpha_command": self.alpha_command.copy(),
        }
        self._pending_gu = 0.0
        self._p_grid_prev = p_g
        self.t = t + 1
        return record
