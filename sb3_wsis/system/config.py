"""Validated configuration of the wind storage integrated system.

Every quantity of the plant, the economics, the rewards and the episodes lives in one of the
frozen dataclasses below, grouped under :class:`WSISConfig`. Configs are built from presets
(:func:`preset`), from YAML (:func:`load_config`) or from nested mappings
(:meth:`WSISConfig.from_dict`); every path validates at the boundary. The sections are pydantic
dataclasses (:mod:`sb3_wsis.common.validation`): types and bounds are declared with the fields,
the checks across fields are each section's ``validate``, which a :class:`WSISConfig` runs
when it is made. An unknown key, a wrong type, an out-of-range value or an inconsistent
combination raises :class:`~sb3_wsis.errors.ConfigError` with one message naming the dotted key
and what is allowed.

Units: MW, MWh, minutes, m, m/s, degrees, $ and $/MWh. The time step is one minute
(``dt = 1/60`` h) throughout, as in the seed.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import field
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import TypeAdapter, ValidationError
from pydantic.dataclasses import dataclass

from sb3_wsis.common.csv_columns import parse_columns
from sb3_wsis.common.io import atomic_write_text
from sb3_wsis.common.validation import (
    CONFIG,
    Allowed,
    Flag,
    Integer,
    Number,
    Problem,
    Text,
    first_problem,
    type_words,
)
from sb3_wsis.common.yaml_io import brief, load_yaml_file
from sb3_wsis.errors import ConfigError, DataError
from sb3_wsis.physics.rewards import LowerRevenue
from sb3_wsis.physics.turbine import TurbineModel, nominal_power


def _check(ok: bool, key: str, allowed: str, value: Any) -> None:
    if not ok:
        raise ConfigError(f"config key '{key}': must be {allowed}, got {brief(value)}")


class _Section:
    """Mixin of the config dataclasses: the checks across fields, after pydantic's of each field."""

    def validate(self, prefix: str) -> None:
        """Raise :class:`ConfigError` if the fields disagree; ``prefix`` is the dotted path."""


@dataclass(frozen=True, config=CONFIG)
class TurbineConfig(_Section):
    """One turbine type, actuator-disk model (seed Eqs. 1-4).

    :param diameter: rotor diameter D (m), seed 100.
    :param air_density: rho (kg/m^3), seed 1.2.
    :param power_scale: multiplier on the actuator-disk power ("Powerscale" of Table 1), seed 0.95.
    :param yaw: yaw angle (deg) in ``Cp = 4a(cos(yaw) - a)^2``; 0 in all experiments.
    :param cut_in: cut-in speed U_min (m/s), Eq. (2), tested at each turbine's own incoming
        (waked) speed.
    :param cut_out: cut-out speed U_max (m/s), Eq. (2), tested likewise.
    :param rated_power: rated power of one turbine (MW); ``None`` is the seed's uncapped disk.
        With a rating, the turbine sheds power in region 3 by lowering its effective induction
        (``a_eff``), which also weakens its wake.
    """

    diameter: Annotated[Number, Allowed(gt=0, unit="m")] = 100.0
    air_density: Annotated[Number, Allowed(gt=0, lt=3, unit="kg/m^3")] = 1.2
    power_scale: Annotated[Number, Allowed(gt=0, le=1.5)] = 0.95
    yaw: Annotated[Number, Allowed(ge=-45, le=45, unit="degrees")] = 0.0
    cut_in: Annotated[Number, Allowed(ge=0, unit="m/s")] = 3.0
    cut_out: Number = 25.0
    rated_power: Annotated[Number, Allowed(gt=0, unit="MW or null")] | None = None

    def validate(self, prefix: str) -> None:
        _check(
            self.cut_out > self.cut_in,
            f"{prefix}.cut_out",
            f"> cut_in ({self.cut_in} m/s)",
            self.cut_out,
        )

    def model(self) -> TurbineModel:
        """The physics' turbine constants of this section (yaw converted to radians)."""
        return TurbineModel(
            diameter=self.diameter,
            air_density=self.air_density,
            power_scale=self.power_scale,
            yaw=math.radians(self.yaw),
            cut_in=self.cut_in,
            cut_out=self.cut_out,
            rated_power=self.rated_power,
        )


@dataclass(frozen=True, config=CONFIG)
class FarmConfig(_Section):
    """Layout of the farm.

    Either a straight row (``n_turbines`` at ``spacing`` rotor diameters, aligned with wind
    coming from ``orientation``), or explicit coordinates ``x``/``y`` in metres (east, north).

    :param n_turbines: number of turbines of the generated row (ignored when ``x`` is given).
    :param spacing: spacing of the generated row, in rotor diameters.
    :param orientation: direction (deg, meteorological: where the wind comes from) along which
        the generated row is aligned; turbine 0 is the most upstream one for that direction.
    :param x: explicit east coordinates (m), one per turbine.
    :param y: explicit north coordinates (m), one per turbine.
    """

    n_turbines: Annotated[Integer, Allowed(ge=1, le=200, noun="an integer")] = 6
    spacing: Annotated[Number, Allowed(gt=0, unit="rotor diameters")] = 5.0
    orientation: Annotated[Number, Allowed(ge=0, le=360, unit="degrees")] = 270.0
    x: tuple[Number, ...] | None = None
    y: tuple[Number, ...] | None = None

    def validate(self, prefix: str) -> None:
        if (self.x is None) != (self.y is None):
            raise ConfigError(f"config key '{prefix}.x'/'{prefix}.y': give both coordinate lists or neither")
        if self.x is not None and self.y is not None:
            _check(
                len(self.x) == len(self.y) and len(self.x) >= 1,
                f"{prefix}.y",
                f"a list as long as {prefix}.x ({len(self.x)})",
                list(self.y),
            )

    def coordinates(self, diameter: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Turbine coordinates (m): the explicit ones, or those of the generated row.

        :param diameter: rotor diameter (m), the unit of ``spacing``.
        :return: ``(x, y)`` east and north coordinates.
        """
        if self.x is not None and self.y is not None:
            return tuple(self.x), tuple(self.y)
        theta = math.radians(self.orientation)
        # The wind from `orientation` blows towards (-sin, -cos): place turbines downstream.
        ux, uy = -math.sin(theta), -math.cos(theta)
        step = self.spacing * diameter
        xs = tuple(round(k * step * ux, 9) + 0.0 for k in range(self.n_turbines))
        ys = tuple(round(k * step * uy, 9) + 0.0 for k in range(self.n_turbines))
        return xs, ys

    def count(self) -> int:
        """Number of turbines."""
        return len(self.x) if self.x is not None else self.n_turbines


@dataclass(frozen=True, config=CONFIG)
class WakeConfig(_Section):
    """Jensen (Park) top-hat wake, seed Eqs. (5)-(6).

    :param k: wake expansion coefficient, seed 0.08.
    :param combination: how deficits of several upstream turbines combine: ``rss`` (root sum of
        squares, Katic et al. 1986, default), ``linear`` or ``max``.
    :param overlap: ``hub`` (the seed's top-hat test at the downstream hub point) or ``area``
        (exact fraction of the downstream rotor inside the wake).
    :param advection_delay: a change of induction at turbine i reaches turbine j only after
        ``x_ij / U`` (rounded to whole minutes).
    :param direction_resolution: bin width (deg) of the wake geometry; coefficients are
        precomputed per bin so a direction change costs a table lookup.
    :param enabled: ``False`` switches the wake effect off (each turbine sees the free stream).
    """

    k: Annotated[Number, Allowed(gt=0, lt=1)] = 0.08
    combination: Literal["rss", "linear", "max"] = "rss"
    overlap: Literal["hub", "area"] = "hub"
    advection_delay: Flag = False
    direction_resolution: Number = 1.0
    enabled: Flag = True

    def validate(self, prefix: str) -> None:
        _check(
            0.01 <= self.direction_resolution <= 30 and (360 / self.direction_resolution).is_integer(),
            f"{prefix}.direction_resolution",
            "a divisor of 360 in [0.01, 30] degrees",
            self.direction_resolution,
        )


#: Wake deficits of the PyWake plant engine (``plant.deficit``).
PlantDeficit = Literal["niayifar", "bastankhah", "turbopark", "jensen"]


@dataclass(frozen=True, config=CONFIG)
class PlantConfig(_Section):
    """The engine that simulates the plant's farm (issue 11: a plant the controllers do not model).

    Only the plant uses it: every controller that plans with a model (the wake-aware upper
    level, the MPC's causal and noisy forecasts) keeps the Jensen model of Eqs. (5)-(6), so with
    ``engine: pywake`` they plan with a model that is not the plant. The turbine is ours in
    both engines (actuator disk, Eqs. 1-4, rated power and cut-in/out by effective
    induction): PyWake supplies only the wake. ``wake.combination`` chooses PyWake's
    superposition and ``wake.overlap`` its rotor average (``hub``: rotor centre; ``area``:
    area overlap for ``jensen``, Gaussian overlap for the Gaussian deficits).

    :param engine: ``jensen`` (our model: the one the controllers plan with) or ``pywake``
        (DTU's PyWake 2.6.20, the ``hifi`` extra; steady state per minute, so it refuses
        ``wake.advection_delay``, and it needs ``turbine.yaw: 0``).
    :param deficit: PyWake's wake deficit: ``niayifar`` (Niayifar and Porte-Agel 2016,
        Gaussian, expansion from the local turbulence), ``bastankhah`` (Bastankhah and
        Porte-Agel 2014, Gaussian), ``turbopark`` (Orsted's TurbOPark, Gaussian with a ground
        mirror at an 80 m hub) or ``jensen`` (PyWake's top-hat NOJ with ``wake.k``: reproduces
        our Jensen plant, the engine's validation backend). Ignored by ``engine: jensen``.
    :param turbulence: added wake turbulence in PyWake: ``crespo-hernandez`` (Crespo and
        Hernandez 1996, superposed by the square root of the summed squares of the largest
        additions) or ``none`` (the Niayifar expansion then reads the ambient turbulence).
        Ignored by ``engine: jensen``.
    :param ambient_ti: ambient turbulence intensity of the free stream, the same at every
        turbine: a number in (0, 0.5] for every minute, or ``record``: each minute's from the
        day's record (speed standard deviation over mean speed of its 10-minute period,
        clipped to [0.02, 0.5]; docs/physics.md); read by the Niayifar and TurbOPark deficits
        and the added turbulence. Ignored by ``engine: jensen``.
    """

    engine: Literal["jensen", "pywake"] = "jensen"
    deficit: PlantDeficit = "niayifar"
    turbulence: Literal["crespo-hernandez", "none"] = "crespo-hernandez"
    ambient_ti: Number | Literal["record"] = 0.1

    def validate(self, prefix: str) -> None:
        if not isinstance(self.ambient_ti, str):  # a number; the type check admits only 'record'
            _check(
                0 < self.ambient_ti <= 0.5, f"{prefix}.ambient_ti", "in (0, 0.5] or 'record'", self.ambient_ti
            )


@dataclass(frozen=True, config=CONFIG)
class BatteryConfig(_Section):
    """Battery energy storage, seed Eqs. (7)-(9).

    :param capacity: nameplate energy (MWh), seed 6.
    :param e_min: lowest allowed stored energy E_min (MWh).
    :param e_max: highest allowed stored energy E_max (MWh).
    :param e_initial: stored energy at the start of an episode (MWh).
    :param p_charge_max: charging power limit P_ch_max (MW).
    :param p_discharge_max: discharging power limit P_dis_max (MW).
    :param eta_charge: charging efficiency eta_ch, seed 0.98.
    :param eta_discharge: discharging efficiency eta_dis, seed 0.98.
    :param enabled: ``False`` removes the battery (P_B = 0 always).
    """

    capacity: Annotated[Number, Allowed(gt=0, unit="MWh")] = 6.0
    e_min: Annotated[Number, Allowed(ge=0, unit="MWh")] = 0.6
    e_max: Number = 5.4
    e_initial: Number = 3.0
    p_charge_max: Annotated[Number, Allowed(ge=0, unit="MW")] = 3.0
    p_discharge_max: Annotated[Number, Allowed(ge=0, unit="MW")] = 3.0
    eta_charge: Annotated[Number, Allowed(gt=0, le=1)] = 0.98
    eta_discharge: Annotated[Number, Allowed(gt=0, le=1)] = 0.98
    enabled: Flag = True

    def validate(self, prefix: str) -> None:
        _check(
            self.e_max <= self.capacity,
            f"{prefix}.e_max",
            f"<= capacity ({self.capacity} MWh)",
            self.e_max,
        )
        _check(self.e_min < self.e_max, f"{prefix}.e_min", f"< e_max ({self.e_max} MWh)", self.e_min)
        _check(
            self.e_min <= self.e_initial <= self.e_max,
            f"{prefix}.e_initial",
            f"in [e_min, e_max] = [{self.e_min}, {self.e_max}] MWh",
            self.e_initial,
        )

    @property
    def soc_range(self) -> tuple[float, float]:
        """Energy window as a share of capacity."""
        return self.e_min / self.capacity, self.e_max / self.capacity


@dataclass(frozen=True, config=CONFIG)
class DegradationConfig(_Section):
    """Linearised degradation cost (Bordin et al. 2017), seed Eqs. (10)-(13).

    ``K_deg = C_R / (L_T * RE)`` in $/MWh, charged on discharged energy (Eq. 13).

    :param method: ``throughput`` (the lifetime throughput ``lifetime_throughput`` is given)
        or ``table`` (``L_T = mean_n capacity * g_n * f_n`` from ``dod`` and ``cycles``).
    :param replacement_cost: battery replacement cost C_R ($), seed 900.
    :param lifetime_throughput: L_T (MWh) for ``method=throughput``; the seed's 1344 kWh.
    :param round_trip_sqrt: RE, the square root of the round-trip efficiency, seed 0.89.
    :param dod: depths of discharge g_n (fractions in (0, 1]) for ``method=table``.
    :param cycles: cycles to failure f_n at each depth, for ``method=table``.
    :param enabled: ``False`` sets K_deg to 0 (the seed's ablation "without degradation").
    """

    method: Literal["throughput", "table"] = "throughput"
    replacement_cost: Annotated[Number, Allowed(ge=0, unit="$")] = 900.0
    lifetime_throughput: Number = 1.344
    round_trip_sqrt: Annotated[Number, Allowed(gt=0, le=1)] = 0.89
    dod: tuple[Number, ...] = ()
    cycles: tuple[Number, ...] = ()
    enabled: Flag = True

    def validate(self, prefix: str) -> None:
        # The lifetime's inputs are checked only for the method that reads them.
        if self.method == "throughput":
            _check(
                self.lifetime_throughput > 0,
                f"{prefix}.lifetime_throughput",
                "> 0 MWh",
                self.lifetime_throughput,
            )
        else:
            _check(
                len(self.dod) == len(self.cycles) and len(self.dod) > 0,
                f"{prefix}.cycles",
                f"a non-empty list as long as {prefix}.dod ({len(self.dod)})",
                list(self.cycles),
            )
            for g in self.dod:
                _check(0 < g <= 1, f"{prefix}.dod", "fractions in (0, 1]", g)
            for c in self.cycles:
                _check(c > 0, f"{prefix}.cycles", "positive cycle counts", c)


@dataclass(frozen=True, config=CONFIG)
class GridConfig(_Section):
    """Grid connection, price and the fluctuation rule (seed Eqs. 14, 17-18, 21, 23-24).

    :param price: constant on-grid price Pr ($/MWh), seed 300; a day's own price series
        (from a user's CSV) replaces it.
    :param ramp_limit: threshold P_FG,max on the one-minute change of P_G (MW/min), seed 3.
    :param nu: slope of the violation penalty above the threshold (Eq. 23); the seed calls it
        "relatively large" without a value: 10 is our choice.
    :param window_minutes: length of the rolling window of the max-minus-min rule (minutes).
    :param window_limit: limit of the max-minus-min of P_G in that window (MW), GB/T 19963 for
        farms below 30 MW: 10 MW per 10 minutes.
    """

    price: Annotated[Number, Allowed(ge=0, unit="$/MWh")] = 300.0
    ramp_limit: Annotated[Number, Allowed(gt=0, unit="MW/min")] = 3.0
    nu: Annotated[Number, Allowed(ge=1, unit="(the penalty must stay convex)")] = 10.0
    window_minutes: Annotated[Integer, Allowed(ge=1, le=120)] = 10
    window_limit: Annotated[Number, Allowed(gt=0, unit="MW")] = 10.0


@dataclass(frozen=True, config=CONFIG)
class RewardConfig(_Section):
    """Weights of the agents' rewards (seed Eqs. 26-29, Table 1), which
    :mod:`sb3_wsis.physics.rewards` computes.

    :param beta1: weight of the violation penalty P_VG in the lower reward ($/MW), seed 5.
    :param beta2: weight of the battery safety penalty G_L ($/MW), seed 10.
    :param kappa: weight of the induction safety penalty G_U (per unit of induction), seed 10.
    :param scale: factor applied to every reward the environments return (not to metrics);
        1 keeps the seed's dollars.
    :param lower_revenue: the revenue term of the battery agent's reward (Eq. 28): ``grid``
        is the seed's ``Pr * P_G * dt``; ``battery`` keeps only the battery's share
        ``-Pr * P_B * dt``. The dropped ``Pr * P_W * dt`` does not depend on any battery action
        (the battery cannot change the wind or the farm), so every battery policy's return
        moves by the same amount and the optimal policy is unchanged, while the critic no longer
        has to predict the farm's future revenue. Only the lower environment reads it; the
        joint and upper agents control P_W and keep the farm's revenue.
    """

    beta1: Annotated[Number, Allowed(ge=0)] = 5.0
    beta2: Annotated[Number, Allowed(ge=0)] = 10.0
    kappa: Annotated[Number, Allowed(ge=0)] = 10.0
    scale: Annotated[Number, Allowed(gt=0)] = 1.0
    lower_revenue: LowerRevenue = "grid"


@dataclass(frozen=True, config=CONFIG)
class DataConfig(_Section):
    """Where wind days come from and how 10-minute statistics become one-minute wind.

    :param interpolation: ``linear`` (the seed's) or ``mean_preserving`` (keeps each
        10-minute mean exactly).
    :param turbulence: ``none`` (the seed's) or ``ar1`` (one-minute turbulence from the
        measured 10-minute standard deviation, reference/wind-data.md).
    :param rho: lag-one-minute autocorrelation of the AR(1) turbulence.
    :param sigma_ratio: standard deviation of one-minute means over the 10-minute standard
        deviation.
    :param direction: ``measured`` (the record's direction) or ``fixed`` (``fixed_direction``
        every minute, the seed's assumption).
    :param fixed_direction: the direction (deg) used when ``direction=fixed``.
    :param seed: base seed of the evaluation days' turbulence: every controller sees the same
        test day.
    :param columns: which header of a user's CSV is which column, ``speed=Spd_50m,direction=Dir_50m``
        (columns ``timestamp``, ``speed``, ``speed_std``, ``direction``, ``price``; empty: by name).
    :param record: a user's wind CSV that replaces the shipped record (empty: the shipped one):
        its valid days are split into test, validation and training days by the shipped record's
        rule, so ``train``, ``validation``, ``test`` and dates name its days (docs/data.md).
    """

    interpolation: Literal["linear", "mean_preserving"] = "linear"
    turbulence: Literal["none", "ar1"] = "none"
    rho: Annotated[Number, Allowed(ge=0, lt=1)] = 0.43
    sigma_ratio: Annotated[Number, Allowed(ge=0, le=2)] = 0.65
    direction: Literal["measured", "fixed"] = "fixed"
    fixed_direction: Annotated[Number, Allowed(ge=0, le=360, unit="degrees")] = 270.0
    seed: Annotated[Integer, Allowed(ge=0, text="a non-negative integer")] = 0
    columns: Text = ""
    record: Text = ""

    def validate(self, prefix: str) -> None:
        try:
            parse_columns(self.columns, f"{prefix}.columns")
        except DataError as exc:
            raise ConfigError(str(exc)) from None


@dataclass(frozen=True, config=CONFIG)
class EpisodeConfig(_Section):
    """Episodes and the agents' timing.

    :param f: period of the upper level's decisions (minutes), seed 5.
    :param minutes: length of an episode (minutes); one day by default.
    :param random_start: when training, start at a random minute of the day drawn from the
        training pool, such that the episode fits in the day (so only episodes shorter than a
        day start anywhere but midnight).
    :param induction_margin: the upper action box [-1, 1] maps to
        ``[-m * 0.5, 0.5 * (1 + m)]``: a margin ``m > 0`` lets the agent ask for infeasible
        inductions, which the safety rule (Eq. 25) clips and the kappa penalty (Eq. 27) charges.
    """

    f: Annotated[Integer, Allowed(ge=1, le=120, noun="an integer", unit="minutes")] = 5
    minutes: Integer = 1440
    random_start: Flag = False
    induction_margin: Annotated[Number, Allowed(ge=0, le=1)] = 0.1

    def validate(self, prefix: str) -> None:
        _check(
            self.f <= self.minutes <= 1440,
            f"{prefix}.minutes",
            f"an integer in [f, 1440] = [{self.f}, 1440]",
            self.minutes,
        )


@dataclass(frozen=True, config=CONFIG)
class WSISConfig(_Section):
    """The whole system: plant, economics, rewards, data and episodes.

    :param name: the preset this config started from (``seed``, ``realistic``,
        ``realistic-hifi`` or ``custom``): every result names it.
    """

    name: Text = "custom"
    turbine: TurbineConfig = field(default_factory=TurbineConfig)
    farm: FarmConfig = field(default_factory=FarmConfig)
    wake: WakeConfig = field(default_factory=WakeConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    degradation: DegradationConfig = field(default_factory=DegradationConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    data: DataConfig = field(default_factory=DataConfig)
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)

    def __post_init__(self) -> None:
        # pydantic has checked each field; what remains is how they fit together.
        self.validate()

    def validate(self, prefix: str = "") -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, _Section):
                value.validate(f.name)
        self._validate_layout()
        self._validate_engine()

    def _validate_engine(self) -> None:
        if self.plant.engine == "jensen":
            return
        # PyWake's farm is steady state per minute and its yaw keywords bring yaw models in.
        engine = f"plant.engine {self.plant.engine!r}"
        _check(
            not self.wake.advection_delay,
            "wake.advection_delay",
            f"false with {engine} (its plant is steady state per minute)",
            self.wake.advection_delay,
        )
        _check(self.turbine.yaw == 0, "turbine.yaw", f"0 with {engine}", self.turbine.yaw)

    def _validate_layout(self) -> None:
        xs, ys = self.farm.coordinates(self.turbine.diameter)
        d = self.turbine.diameter
        for i in range(len(xs)):
            for j in range(i):
                dist = math.hypot(xs[i] - xs[j], ys[i] - ys[j])
                if dist < d:
                    raise ConfigError(
                        f"config key 'farm': turbines {j} and {i} are {dist:.1f} m apart, inside one "
                        f"rotor diameter ({d} m); turbines must be at least one diameter apart"
                    )

    # -- conversion ---------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base: WSISConfig | None = None) -> WSISConfig:
        """Build a validated config from a nested mapping.

        :param data: nested mapping (as read from YAML); a key ``preset`` names the preset it
            overrides (default: ``base`` or the dataclass defaults).
        :param base: config whose values the mapping overrides.
        :return: the validated config.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"config: must be a mapping of sections, got {type(data).__name__}")
        data = dict(data)
        if "preset" in data:
            name = data.pop("preset")
            if not isinstance(name, str) or name not in PRESETS:
                raise ConfigError(f"config key 'preset': must be one of {sorted(PRESETS)}, got {brief(name)}")
            base = preset(name)
        base = base if base is not None else cls()
        try:
            return _ADAPTER.validate_python(_merged(_ADAPTER.dump_python(base, mode="json"), data))
        except ValidationError as exc:
            raise _refusal(first_problem(exc, WSISConfig, data)) from None

    def to_dict(self, resolved: bool = True) -> dict[str, Any]:
        """Nested plain-Python mapping, suitable for YAML.

        :param resolved: write the turbine coordinates explicitly (the run folder's config then
            needs nothing else to rebuild the farm).
        """
        out: dict[str, Any] = _ADAPTER.dump_python(self, mode="json")  # tuples become lists
        if resolved:
            xs, ys = self.farm.coordinates(self.turbine.diameter)
            out["farm"]["x"], out["farm"]["y"] = list(xs), list(ys)
            out["farm"]["n_turbines"] = len(xs)
        return out

    def replace(self, **overrides: Any) -> WSISConfig:
        """A copy with dotted-key overrides, e.g. ``replace(**{"battery.e_max": 5.0})``.

        :return: the validated copy.
        """
        nested: dict[str, Any] = {}
        for dotted, value in overrides.items():
            node = nested
            parts = dotted.split(".")
            for part in parts[:-1]:
                node = node.setdefault(part, {})
            node[parts[-1]] = value
        return WSISConfig.from_dict(nested, base=self)

    # -- derived quantities --------------------------------------------------------------------
    @property
    def n_turbines(self) -> int:
        """Number of turbines."""
        return self.farm.count()

    @property
    def capacity(self) -> float:
        """Power scale of the farm (MW), used to normalise observations.

        The nameplate capacity (n x rated power) when turbines are rated; for the seed's
        uncapped actuator disk, the farm's no-wake power at 12 m/s with ``a = cos(yaw)/3``
        (:func:`~sb3_wsis.physics.turbine.nominal_power`).
        """
        return nominal_power(self.turbine.model(), self.n_turbines)


_ADAPTER = TypeAdapter(WSISConfig)


def _merged(base: dict[str, Any], data: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with the keys of ``data`` replaced, section by section."""
    out = dict(base)
    for key, value in data.items():
        current = out.get(key)
        out[key] = (
            _merged(current, value) if isinstance(current, dict) and isinstance(value, Mapping) else value
        )
    return out


def _refusal(problem: Problem) -> ConfigError:
    """The one message of a problem pydantic found (the names a key may have when it is unknown)."""
    if problem.error is not None:
        return ConfigError(str(problem.error))
    key = problem.key
    if problem.kind == "unknown":
        close = difflib.get_close_matches(key.rsplit(".", 1)[-1], problem.names, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        return ConfigError(
            f"config key '{key}': unknown key{hint}; allowed keys here: {', '.join(problem.names)}"
        )
    if problem.kind == "range" and problem.allowed is not None:
        return ConfigError(
            f"config key '{key}': must be {problem.allowed.words()}, got {brief(problem.held)}"
        )
    allowed = type_words(problem.annotation)
    if problem.kind == "finite" and allowed == "a number":
        allowed = "a finite number"
    return ConfigError(f"config key '{key}': must be {allowed}, got {brief(problem.value)}")


# -- presets ----------------------------------------------------------------------------------
#: Direction (deg) the wind most often brings energy from in the shipped met-mast record
#: (bin of the cube-weighted direction histogram); the realistic row is aligned with it so that
#: the wake matters as much as in the seed's aligned row. See docs/configuration.md.
PREVAILING_DIRECTION = 205.0


def _seed() -> WSISConfig:
    # Every value the seed gives (Table 1, section 4.1) plus documented choices for what it
    # leaves open: six turbines at 5D in a row aligned with the fixed wind direction, a 3 MW
    # battery with a 10-90 % energy window, cut-in 3 and cut-out 25 m/s.
    return WSISConfig(
        name="seed",
        farm=FarmConfig(n_turbines=6, spacing=5.0, orientation=270.0),
        data=DataConfig(interpolation="linear", turbulence="none", direction="fixed", fixed_direction=270.0),
    )


def _realistic() -> WSISConfig:
    # The seed's economics with a real plant: 2.5 MW rated turbines (region 3 by effective
    # induction), exact rotor-wake area overlap (no on/off jump of a whole wake as the measured
    # direction drifts across a hub), one-minute turbulence from the 10-minute standard deviation, the
    # measured direction, and a row aligned with the record's prevailing direction.
    return WSISConfig(
        name="realistic",
        turbine=TurbineConfig(rated_power=2.5),
        farm=FarmConfig(n_turbines=6, spacing=5.0, orientation=PREVAILING_DIRECTION),
        wake=WakeConfig(overlap="area"),
        data=DataConfig(interpolation="mean_preserving", turbulence="ar1", direction="measured"),
    )


def _realistic_hifi() -> WSISConfig:
    # The realistic plant simulated by an established wake engine the controllers do not
    # model (issue 11): PyWake's Niayifar Gaussian deficit with Crespo-Hernandez added
    # turbulence, while MPC and the wake-aware upper level keep planning with Jensen.
    return dataclasses.replace(
        _realistic(),
        name="realistic-hifi",
        plant=PlantConfig(engine="pywake", deficit="niayifar", turbulence="crespo-hernandez"),
    )


PRESETS = {"seed": _seed, "realistic": _realistic, "realistic-hifi": _realistic_hifi}

#: The preset experiments use unless told otherwise: it describes a real plant.
DEFAULT_PRESET = "realistic"


def preset(name: str) -> WSISConfig:
    """A named preset: ``seed`` (the paper literally), ``realistic`` (rated power, turbulence)
    or ``realistic-hifi`` (``realistic`` with the plant on PyWake).

    :param name: preset name.
    :return: the validated config.
    """
    if name not in PRESETS:
        raise ConfigError(f"preset: must be one of {sorted(PRESETS)}, got {brief(name)}")
    return PRESETS[name]()


def load_config(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> WSISConfig:
    """Load a config from YAML (or a preset name), then apply dotted-key overrides.

    :param path: a YAML file, a preset name, or ``None`` for :data:`DEFAULT_PRESET`.
    :param overrides: dotted keys to values, applied last.
    :return: the validated config.
    """
    if path is None:
        config = preset(DEFAULT_PRESET)
    elif str(path) in PRESETS:
        config = preset(str(path))
    else:
        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"config file '{p}': not found (give a YAML file or one of {sorted(PRESETS)})")
        data = load_yaml_file(p) or {}
        if not isinstance(data, Mapping):
            raise ConfigError(
                f"config file '{p}': must hold a mapping of sections, got {type(data).__name__}"
            )
        data = dict(data)
        base = preset(data.pop("preset")) if isinstance(data.get("preset"), str) else None
        if "preset" in data:
            raise ConfigError(
                f"config key 'preset': must be one of {sorted(PRESETS)}, got {brief(data['preset'])}"
            )
        config = WSISConfig.from_dict(data, base=base or preset(DEFAULT_PRESET))
    if overrides:
        config = config.replace(**dict(overrides))
    return config


def dump_config(config: WSISConfig, path: str | Path | None = None) -> str:
    """Write the fully resolved config as YAML (turbine coordinates included).

    :param config: the config.
    :param path: where to write it atomically; ``None`` only returns the text.
    :return: the YAML text.
    """
    text = yaml.safe_dump(config.to_dict(resolved=True), sort_keys=False)
    if path is not None:
        atomic_write_text(Path(path), text)
    return text
