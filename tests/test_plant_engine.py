"""The plant's engine (``plant.engine``): config, PyWake against itself and against our Jensen.

The config tests run everywhere; the engine tests need the ``hifi`` extra (py_wake 2.6.20).

- The plant on PyWake equals a direct PyWake call on the same inputs to 1e-9 relative: the
  plant adds only its block memo and the unit change W -> MW.
- PyWake's top-hat NOJ (``plant.deficit: jensen``) agrees with our Jensen plant to 1e-9 m/s
  and 1e-9 relative in power at wake-table bin centres; measured here, the largest
  differences are about 1e-14 m/s (float rounding of the two lens-area formulas and of the
  order of the sums), far below the tolerance, which leaves room for other BLAS/NumPy builds.
  Off the bin centres they differ by design: our Jensen bins the direction to
  ``wake.direction_resolution``, PyWake does not.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sb3_wsis.data.days import WindDay
from sb3_wsis.errors import ConfigError, DataError
from sb3_wsis.physics.farm import Farm
from sb3_wsis.system import engines
from sb3_wsis.system.config import PlantConfig, WSISConfig, dump_config, load_config, preset
from sb3_wsis.system.plant import Plant, build_farm, planning_farm, turbine_model

HAVE_PYWAKE = engines.pywake_available()
needs_pywake = pytest.mark.skipif(not HAVE_PYWAKE, reason="needs the hifi extra (py_wake)")
ENGINE_SETTINGS = settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


# -- config ------------------------------------------------------------------------------------
def test_presets_choose_the_engine() -> None:
    assert preset("seed").plant.engine == "jensen"
    assert preset("realistic").plant.engine == "jensen"
    hifi = preset("realistic-hifi")
    assert hifi.plant == PlantConfig(engine="pywake", deficit="niayifar", turbulence="crespo-hernandez")
    # Everything but the plant's engine is the realistic preset.
    assert dataclasses.replace(hifi, name="realistic", plant=PlantConfig()) == preset("realistic")


@pytest.mark.parametrize("name", ["seed", "realistic", "realistic-hifi"])
def test_preset_round_trip(name: str, tmp_path: Path) -> None:
    c = preset(name)
    path = tmp_path / "c.yml"
    dump_config(c, path)
    back = load_config(path)
    assert back.plant == c.plant and back.name == c.name
    # The dump resolves the row into coordinates; the farm is the same.
    assert back.farm.coordinates(100.0) == c.farm.coordinates(100.0)
    assert dataclasses.replace(back, farm=c.farm) == c
    assert load_config(name) == c


def test_a_config_without_a_plant_section_is_jensen() -> None:
    # Configs written before the section existed (run folders, saved policies) load unchanged.
    data = preset("realistic").to_dict()
    del data["plant"]
    assert WSISConfig.from_dict(data).plant.engine == "jensen"


@pytest.mark.parametrize(
    ("overrides", "fragment"),
    [
        ({"plant.engine": "floris"}, "config key 'plant.engine': must be one of 'jensen', 'pywake'"),
        (
            {"plant.deficit": "gauss"},
            "config key 'plant.deficit': must be one of 'niayifar', 'bastankhah', 'turbopark', 'jensen'",
        ),
        ({"plant.turbulence": "quarton"}, "'plant.turbulence': must be one of 'crespo-hernandez', 'none'"),
        (
            {"plant.ambient_ti": 0.0},
            "config key 'plant.ambient_ti': must be in (0, 0.5] or 'record', got 0.0",
        ),
        (
            {"plant.ambient_ti": "high"},
            "config key 'plant.ambient_ti': must be a number or one of 'record', got 'high'",
        ),
        ({"plant.engne": "pywake"}, "config key 'plant.engne': unknown key (did you mean 'engine'?)"),
        (
            {"plant.engine": "pywake", "wake.advection_delay": True},
            "config key 'wake.advection_delay': must be false with plant.engine 'pywake'",
        ),
        ({"plant.engine": "pywake", "turbine.yaw": 10.0}, "config key 'turbine.yaw': must be 0 with"),
    ],
)
def test_bad_engine_settings_give_one_message(overrides: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as err:
        preset("realistic").replace(**overrides)
    message = str(err.value)
    assert fragment in message
    assert "\n" not in message


def test_missing_pywake_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "py_wake", None)  # import py_wake now fails
    monkeypatch.setattr(engines, "_PYWAKE_FARMS", {})
    with pytest.raises(ConfigError, match=r"'plant.engine': 'pywake' needs PyWake.*hifi"):
        Plant(preset("realistic-hifi"))
    # The Jensen plant and every controller's planning model never need it.
    assert isinstance(build_farm(preset("realistic")), Farm)
    assert isinstance(planning_farm(preset("realistic-hifi")), Farm)


# -- PyWake against a direct call ----------------------------------------------------------------
def layout_config(
    x: np.ndarray, y: np.ndarray, **plant: object
) -> WSISConfig:  # the realistic turbines on any layout
    return preset("realistic").replace(
        **{"farm.x": list(map(float, x)), "farm.y": list(map(float, y))},
        **{f"plant.{k}": v for k, v in plant.items()},
    )


@st.composite
def farms(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float]:
    """Staggered columns roughly along an integer wind direction, so most turbines are waked."""
    n = draw(st.integers(2, 7))
    direction = float(draw(st.integers(0, 359)))
    spacing = draw(st.floats(300.0, 700.0))
    lateral = draw(st.floats(0.0, 250.0))
    jitter = np.array(draw(st.lists(st.floats(-50.0, 50.0), min_size=2 * n, max_size=2 * n)))
    theta = np.radians(direction)
    down = np.array([-np.sin(theta), -np.cos(theta)])
    cross = np.array([down[1], -down[0]])
    along = np.arange(n) * spacing + jitter[:n]
    side = (np.arange(n) % 2) * lateral + jitter[n:]
    pts = along[:, None] * down + side[:, None] * cross
    return np.round(pts[:, 0], 6), np.round(pts[:, 1], 6), direction


def play_plant(config: WSISConfig, series: WindDay, alphas: np.ndarray, hold: int) -> dict[str, np.ndarray]:
    """P_W and per-turbine speeds and powers, with ``alphas[k]`` held from minute ``k * hold``."""
    plant = Plant(config)
    plant.reset(series)
    out: dict[str, list] = {"P_W": [], "turbine_speed": [], "turbine_power": [], "alpha": []}
    for t in range(len(series)):
        if t % hold == 0:
            plant.command_inductions(alphas[t // hold])
        record = plant.step(0.0)
        for key, values in out.items():
            values.append(record[key])
    return {key: np.asarray(values) for key, values in out.items()}


def direct_pywake(
    config: WSISConfig,
    speed: np.ndarray,
    direction: np.ndarray,
    alpha: np.ndarray,
    ti: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Effective speeds and powers (MW), shape (T, n), from PyWake called here, independently.

    ``ti``: the ambient turbulence intensity of each minute (default the config's number).
    """
    from py_wake.deficit_models.gaussian import NiayifarGaussianDeficit
    from py_wake.deficit_models.utils import ct2a_mom1d
    from py_wake.rotor_avg_models import GaussianOverlapAvgModel
    from py_wake.site import UniformSite
    from py_wake.superposition_models import SqrMaxSum, SquaredSum
    from py_wake.turbulence_models import CrespoHernandez
    from py_wake.wind_farm_models import PropagateDownwind
    from py_wake.wind_turbines import WindTurbine
    from py_wake.wind_turbines.power_ct_functions import PowerCtFunction

    from sb3_wsis.physics.turbine import disk_power, effective_induction

    model = turbine_model(config)

    def f(ws, induction, run_only):  # type: ignore[no-untyped-def]
        a = effective_induction(ws, induction, model)
        return disk_power(ws, a, model) * 1e6 if run_only == 0 else 4 * a * (1 - a)

    curve = PowerCtFunction(
        input_keys=["ws", "induction"], power_ct_func=f, power_unit="w", additional_models=[]
    )
    wt = WindTurbine(name="disk", diameter=config.turbine.diameter, hub_height=80.0, powerCtFunction=curve)
    site_ti = config.plant.ambient_ti if ti is None else None  # a TI per call replaces the site's
    if ti is None:
        ti = np.full(speed.size, config.plant.ambient_ti)
    wfm = PropagateDownwind(
        UniformSite(ti=site_ti),
        wt,
        NiayifarGaussianDeficit(ct2a=ct2a_mom1d, rotorAvgModel=GaussianOverlapAvgModel()),
        SquaredSum(),
        turbulenceModel=CrespoHernandez(ct2a=ct2a_mom1d, addedTurbulenceSuperpositionModel=SqrMaxSum()),
    )
    xs, ys = config.farm.coordinates(config.turbine.diameter)
    ws_eff, _, power, *_ = wfm(
        np.array(xs),
        np.array(ys),
        ws=speed,
        wd=direction,
        time=True,
        induction=alpha.T,
        TI=np.asarray(ti, dtype=float)[None, :],
        return_simulationResult=False,
    )
    return ws_eff[:, :, 0].T, power[:, :, 0].T / 1e6


@needs_pywake
@ENGINE_SETTINGS
@given(
    farm=farms(),
    data=st.data(),
)
def test_pywake_plant_equals_a_direct_pywake_call(farm: tuple, data: st.DataObject) -> None:
    x, y, direction = farm
    n, minutes, hold = len(x), 20, 5
    speed = np.array(data.draw(st.lists(st.floats(2.0, 26.0), min_size=minutes, max_size=minutes)))
    # Directions wander around the row's (off the wake-table bins: PyWake takes any direction).
    wander = np.array(data.draw(st.lists(st.floats(-15.0, 15.0), min_size=minutes, max_size=minutes)))
    directions = (direction + wander) % 360.0
    raw = data.draw(st.lists(st.floats(0.0, 0.5), min_size=n * minutes // hold, max_size=n * minutes // hold))
    alphas = np.array(raw).reshape(minutes // hold, n)
    config = layout_config(x, y, engine="pywake")
    series = WindDay("random", None, speed, directions, np.full(minutes, 300.0), "test")
    got = play_plant(config, series, alphas, hold)
    per_minute = np.repeat(alphas, hold, axis=0)
    ws, power = direct_pywake(config, speed, directions, per_minute)
    np.testing.assert_allclose(got["turbine_speed"], ws, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got["turbine_power"], power, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got["P_W"], power.sum(axis=1), rtol=1e-9, atol=1e-12)


@needs_pywake
def test_memo_reuses_blocks_without_changing_them() -> None:
    config = preset("realistic-hifi").replace(**{"plant.ambient_ti": 0.0837})  # a farm of its own
    rng = np.random.default_rng(3)
    speed, direction = rng.uniform(4, 20, 300), rng.uniform(195, 215, 300)
    series = WindDay("random", None, speed, direction, np.full(300, 300.0), "test")
    alphas = np.array([[0.33] * 6, [0.2] * 6, [0.33] * 6, [0.25] * 6])[rng.integers(0, 4, 60)]
    first = play_plant(config, series, alphas, 5)
    memo = build_farm(config).memo  # type: ignore[attr-defined]
    misses = memo.misses
    again = play_plant(config, series, alphas, 5)
    assert memo.misses == misses and memo.hits > 0  # the replay computed nothing
    for key in first:
        np.testing.assert_array_equal(first[key], again[key])
    _, power = direct_pywake(config, series.speed, series.direction, np.repeat(alphas, 5, axis=0))
    np.testing.assert_allclose(first["turbine_power"], power, rtol=1e-9, atol=1e-12)


# -- the farm's direct path and the memo's spans --------------------------------------------------
@needs_pywake
@pytest.mark.parametrize("deficit", ["niayifar", "bastankhah", "turbopark", "jensen"])
@pytest.mark.parametrize(
    ("turbulence", "combination", "overlap"),
    [
        ("crespo-hernandez", "rss", "area"),
        ("none", "linear", "hub"),
        ("crespo-hernandez", "max", "hub"),
    ],
)
def test_the_shortcuts_are_pywakes_own_code(
    deficit: str, turbulence: str, combination: str, overlap: str
) -> None:
    config = preset("realistic-hifi").replace(
        **{"plant.deficit": deficit, "plant.turbulence": turbulence, "wake.combination": combination},
        **{"wake.overlap": overlap},
    )
    farm = build_farm(config)
    assert farm.direct  # type: ignore[attr-defined]  # the pinned release
    rng = np.random.default_rng(7)
    minutes = 40
    speed = rng.uniform(2.0, 27.0, minutes)  # cut-in, region 3 and cut-out
    direction = rng.uniform(0.0, 360.0, minutes)
    alpha = rng.uniform(0.0, 0.5, (farm.n, minutes))
    ti = rng.uniform(0.02, 0.5, minutes)
    got = farm.run(speed, direction, alpha, ti)  # type: ignore[attr-defined]
    farm.direct = False  # type: ignore[attr-defined]  # PyWake's own code throughout
    try:
        want = farm.run(speed, direction, alpha, ti)  # type: ignore[attr-defined]
    finally:
        farm.direct = True  # type: ignore[attr-defined]
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a, b)  # the same operations on the same numbers
    assert np.ptp(got[0][1:]) > 0  # the layout is waked: the comparison reads the wakes


@needs_pywake
def test_the_lean_interpolator_is_pywakes_to_the_last_bit() -> None:
    from py_wake.rotor_avg_models import GaussianOverlapAvgModel

    from sb3_wsis.physics.engines.pywake import RegularBilinear

    grid = GaussianOverlapAvgModel().overlap_interpolator  # PyWake's table of the overlap
    assert RegularBilinear.applies(grid)
    rng = np.random.default_rng(2)
    # Inside the table, beyond both ends of both axes (clipped) and on its nodes.
    points = np.vstack(
        [
            np.c_[rng.uniform(-2.0, 23.0, 5000), rng.uniform(-2.0, 12.0, 5000)],
            np.c_[np.round(rng.uniform(0, 20, 200), 2), np.round(rng.uniform(0, 10, 200), 2)],
            [[0.0, 0.0], [20.0, 10.0], [20.0, 0.0], [0.0, 10.0]],
        ]
    )
    np.testing.assert_array_equal(RegularBilinear(grid)(points), grid(points))


@needs_pywake
def test_another_pywake_release_takes_the_public_call(monkeypatch: pytest.MonkeyPatch) -> None:
    import py_wake

    from sb3_wsis.physics.engines.pywake import PyWakeFarm

    config = preset("realistic-hifi")
    xs, ys = config.farm.coordinates(config.turbine.diameter)
    pinned = PyWakeFarm(xs, ys, turbine_model(config))
    monkeypatch.setattr(py_wake, "__version__", "2.7.0")
    other = PyWakeFarm(xs, ys, turbine_model(config))
    assert pinned.direct and not other.direct
    speed, alpha = np.array([6.0, 9.0, 12.0]), np.full(6, 0.3)
    np.testing.assert_allclose(
        other.evaluate(speed, 205.0, alpha).power, pinned.evaluate(speed, 205.0, alpha).power, rtol=1e-12
    )


@needs_pywake
def test_new_inductions_get_f_plus_one_minutes_and_held_ones_the_lookahead() -> None:
    config = preset("realistic-hifi").replace(**{"plant.ambient_ti": 0.0931})  # a farm of its own
    farm = build_farm(config)
    memo = farm.memo  # type: ignore[attr-defined]
    rng = np.random.default_rng(5)
    minutes = 600
    series = WindDay(
        "random",
        None,
        rng.uniform(4, 20, minutes),
        rng.uniform(195, 215, minutes),
        np.full(minutes, 300.0),
        "test",
    )
    # New inductions at every decision for 100 minutes, then held for the rest of the day.
    alphas = np.vstack([rng.uniform(0.1, 0.33, (20, 6)), np.full((100, 6), 0.3)])
    plant = Plant(config)
    plant.reset(series)
    lengths = []
    for t in range(minutes):
        if t % 5 == 0:
            plant.command_inductions(alphas[t // 5])
        plant.step(0.0)
        if plant._block_start == t:  # a block began at this minute
            lengths.append(len(plant._block_pw))
    # f + 1 minutes for each new vector (the next decision's minute too), then the lookahead.
    assert lengths == [6] * 21 + [240, 240, 14]  # 100 + 6 + 240 + 240 + 14 = 600 minutes
    # The bi-level trainer reads P_W at the held inductions on a decision's minute before it
    # commands new ones: that minute is in the first block, so each new vector is one call.
    memo.clear()
    plant.reset(series)
    misses = memo.misses
    for t in range(100):
        if t % 5 == 0:
            plant.farm_power()
            plant.command_inductions(alphas[t // 5])
        plant.step(0.0)
    assert memo.misses - misses == 1 + 20  # the greedy start, then one per decision
    # The blocks are the same numbers as those of the fixed lookahead.
    memo.clear()
    adaptive = play_plant(config, series, alphas, 5)
    memo.clear()
    memo.adaptive = False
    try:
        fixed = play_plant(config, series, alphas, 5)
    finally:
        memo.adaptive = True
    for key in adaptive:
        np.testing.assert_allclose(adaptive[key], fixed[key], rtol=1e-12, atol=1e-12)


# -- the record's turbulence intensity -----------------------------------------------------------
@needs_pywake
def test_record_ti_plant_equals_a_direct_pywake_call_with_each_minutes_ti() -> None:
    from sb3_wsis.envs.days import DaySource
    from sb3_wsis.system.engines import RECORD_TI_RANGE

    config = preset("realistic-hifi").replace(**{"plant.ambient_ti": "record", "episode.minutes": 300})
    day = DaySource(config, "test").get("low")  # the calm day: TI 0.06 to 0.21 in these minutes
    series = day.window(360, config.episode.minutes)
    assert series.turbulence_intensity is not None
    lo, hi = RECORD_TI_RANGE
    ti = np.clip(series.turbulence_intensity, lo, hi)
    assert np.ptp(ti) > 0.05  # the intensity moves over the episode
    rng = np.random.default_rng(11)
    alphas = rng.uniform(0.0, 0.5, (len(series) // 5, 6))
    alphas[10:30] = alphas[10]  # held for 100 minutes: the memo's long blocks carry the TI too
    got = play_plant(config, series, alphas, 5)
    per_minute = np.repeat(alphas, 5, axis=0)
    ws, power = direct_pywake(config, series.speed, series.direction, per_minute, ti)
    np.testing.assert_allclose(got["turbine_speed"], ws, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got["turbine_power"], power, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got["P_W"], power.sum(axis=1), rtol=1e-9, atol=1e-12)
    # ... and not the farm at the preset's constant 0.1.
    _, constant = direct_pywake(preset("realistic-hifi"), series.speed, series.direction, per_minute)
    assert np.abs(constant.sum(axis=1) - got["P_W"]).max() > 1e-3
    # Beyond the range (a user's record: cups at rest, a calm of mean 0) the plant clips.
    raw = np.concatenate([[0.0, 0.01, np.inf, 0.9], rng.uniform(0.0, 0.7, 16)])
    wild = WindDay("wild", None, np.linspace(5, 14, 20), np.full(20, 205.0), np.full(20, 300.0), "test", raw)
    got = play_plant(config, wild, alphas[:4], 5)
    _, power = direct_pywake(config, wild.speed, wild.direction, per_minute[:20], np.clip(raw, lo, hi))
    np.testing.assert_allclose(got["P_W"], power.sum(axis=1), rtol=1e-9, atol=1e-12)


def test_the_days_ti_is_each_record_periods_std_over_its_mean_speed() -> None:
    from sb3_wsis.data.days import catalog
    from sb3_wsis.envs.days import DaySource
    from sb3_wsis.system.engines import plant_turbulence_intensity

    config = preset("realistic-hifi").replace(**{"plant.ambient_ti": "record"})
    day = DaySource(config, "test").get("moderate-1")
    rows = catalog().record.day_frame(day.date)
    expected = np.repeat(rows["speed_std"].to_numpy() / rows["speed"].to_numpy(), 10)
    assert day.turbulence_intensity is not None
    np.testing.assert_array_equal(day.turbulence_intensity, expected)
    series = day.window(100, 50)
    np.testing.assert_array_equal(series.turbulence_intensity, expected[100:150])
    assert plant_turbulence_intensity([0.0, 0.1, 0.7, np.inf]).tolist() == [0.02, 0.1, 0.5, 0.5]


def test_record_ti_needs_a_day_of_a_record() -> None:
    series = WindDay("seed-sequence", None, np.full(10, 8.0), np.full(10, 205.0), np.full(10, 300.0), "test")
    jensen = preset("realistic").replace(**{"plant.ambient_ti": "record"})
    Plant(jensen).reset(series)  # the Jensen plant reads no turbulence
    if not HAVE_PYWAKE:
        return
    plant = Plant(preset("realistic-hifi").replace(**{"plant.ambient_ti": "record"}))
    with pytest.raises(DataError) as refused:
        plant.reset(series)
    message = str(refused.value)
    assert "\n" not in message
    assert message.startswith("config key 'plant.ambient_ti': 'record' takes each minute's turbulence")
    assert "series 'seed-sequence' has none" in message and "set plant.ambient_ti to a number" in message


@needs_pywake
def test_the_plant_optimal_upper_level_needs_one_ti() -> None:
    from sb3_wsis.controllers.wake_steering import optimal_inductions

    config = preset("realistic-hifi").replace(**{"plant.ambient_ti": "record"})
    with pytest.raises(ConfigError, match=r"'plant.ambient_ti': the wake-aware upper level on the plant"):
        optimal_inductions(config, 205.0, model="plant")
    optimal_inductions(config, 205.0)  # the Jensen-planned one needs none


# -- PyWake's NOJ against our Jensen -------------------------------------------------------------
@needs_pywake
@ENGINE_SETTINGS
@given(
    farm=farms(),
    combination=st.sampled_from(["rss", "linear", "max"]),
    overlap=st.sampled_from(["hub", "area"]),
    data=st.data(),
)
def test_pywake_jensen_agrees_with_our_jensen(
    farm: tuple, combination: str, overlap: str, data: st.DataObject
) -> None:
    x, y, direction = farm
    n, minutes = len(x), 10
    speed = np.array(data.draw(st.lists(st.floats(2.0, 26.0), min_size=minutes, max_size=minutes)))
    alphas = np.array(data.draw(st.lists(st.floats(0.0, 0.5), min_size=2 * n, max_size=2 * n))).reshape(2, n)
    wake = {"wake.combination": combination, "wake.overlap": overlap}
    ours = layout_config(x, y).replace(**wake)
    theirs = layout_config(x, y, engine="pywake", deficit="jensen").replace(**wake)
    # Bin centres: our Jensen rounds directions to whole degrees, PyWake does not.
    series = WindDay("random", None, speed, np.full(minutes, direction), np.full(minutes, 300.0), "test")
    a = play_plant(ours, series, alphas, 5)
    b = play_plant(theirs, series, alphas, 5)
    # Two codes' own formulas for the same top-hat wake and overlap: they agree to the last
    # digits except on a partial overlap at a rotor's edge, where 1.4e-8 m/s was once seen.
    np.testing.assert_allclose(b["turbine_speed"], a["turbine_speed"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(b["alpha"], a["alpha"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(b["P_W"], a["P_W"], rtol=1e-8, atol=1e-7)


# -- a whole day -------------------------------------------------------------------------------
@needs_pywake
def test_a_test_day_on_the_pywake_plant() -> None:
    from sb3_wsis.controllers.forecast import make_forecast
    from sb3_wsis.controllers.registry import make_team
    from sb3_wsis.controllers.wake_steering import uncapped_farm
    from sb3_wsis.envs.days import DaySource
    from sb3_wsis.evaluation.runner import play_day

    hifi, jensen = preset("realistic-hifi"), preset("realistic")
    day = DaySource(hifi, "test").get("moderate-1")  # wind along the row for part of the day
    result = play_day(hifi, day, make_team("ramp-limiter", hifi))
    frame = result.frame
    assert len(frame) == 1440
    assert all(np.isfinite(v) for v in result.metrics.values())
    # The records are the engine's farm at the commanded inductions.
    series = day.window(0, hifi.episode.minutes)
    cmd = frame[[f"alpha_command_{i}" for i in range(6)]].to_numpy()
    expected = build_farm(hifi).evaluate(series.speed, series.direction, cmd).total
    np.testing.assert_allclose(frame["P_W"], expected, rtol=1e-9)
    # ... which is not the Jensen model the controllers plan with.
    ours = play_day(jensen, day, make_team("ramp-limiter", jensen)).frame["P_W"].to_numpy()
    assert np.abs(ours - frame["P_W"].to_numpy()).max() > 0.1
    # Controllers that plan keep Jensen; only the perfect forecast replays the plant.
    assert isinstance(uncapped_farm(hifi), Farm)
    from sb3_wsis.controllers.base import EpisodeContext, GreedyUpper

    context = EpisodeContext(config=hifi, series=series)
    for kind in ("persistence", "mean-reverting", "noisy", "perfect"):
        forecast = make_forecast(kind)  # type: ignore[arg-type]
        forecast.reset(context, GreedyUpper())
        assert isinstance(forecast.farm, Farm)
    perfect = make_forecast("perfect")
    perfect.reset(context, GreedyUpper())
    plan = perfect.plan  # type: ignore[attr-defined]
    exact = build_farm(hifi).evaluate(series.speed, series.direction, plan.commands).total
    np.testing.assert_allclose(plan.p_wind, exact, rtol=1e-9)


@needs_pywake
@pytest.mark.parametrize("deficit", ["niayifar", "bastankhah", "turbopark", "jensen"])
@pytest.mark.parametrize("turbulence", ["crespo-hernandez", "none"])
def test_every_engine_setting_builds_and_runs(deficit: str, turbulence: str) -> None:
    config = preset("realistic-hifi").replace(**{"plant.deficit": deficit, "plant.turbulence": turbulence})
    # a = 1/2 is Ct = 1, where a Gaussian's initial width diverges: PyWake clips Ct (ctlim).
    state = build_farm(config).evaluate(np.array([0.0, 5.0, 9.0, 14.0, 30.0]), 205.0, np.full(6, 0.5))
    assert np.isfinite(state.power).all() and np.isfinite(state.speed).all()
    assert (state.speed[1:4, 1:] < state.speed[1:4, :1]).all()  # the row is waked
    assert (state.power[[0, 4]] == 0).all()  # parked below cut-in and above cut-out


@needs_pywake
def test_out_of_range_inductions_are_clamped_to_the_disk() -> None:
    # A finite-difference step below a = 0 used to trip PyWake's squared-sum assertion.
    farm = build_farm(preset("realistic-hifi"))
    alpha = np.array([[-1e-6, 0.2, 0.5 + 1e-6, 0.3, 0.0, 0.5]])
    clamped = np.clip(alpha, 0.0, 0.5)
    got = farm.evaluate(np.array([8.0]), 205.0, alpha)
    want = farm.evaluate(np.array([8.0]), 205.0, clamped)
    np.testing.assert_array_equal(got.power, want.power)


@needs_pywake
def test_the_plant_optimal_static_inductions_beat_the_planned_ones_on_the_plant() -> None:
    from sb3_wsis.controllers.wake_steering import optimal_inductions

    along_row = 205.0
    jensen = preset("realistic")
    # On a Jensen plant the plant is the planning model: both optimisations agree exactly.
    np.testing.assert_array_equal(
        optimal_inductions(jensen, along_row, model="plant"), optimal_inductions(jensen, along_row)
    )
    hifi = preset("realistic-hifi")
    planned = optimal_inductions(hifi, along_row)
    plant = optimal_inductions(hifi, along_row, model="plant")
    np.testing.assert_array_equal(planned, optimal_inductions(jensen, along_row))
    uncapped = build_farm(hifi.replace(**{"turbine.rated_power": None}))
    greedy = np.full(hifi.n_turbines, uncapped.turbine.greedy_induction)
    power = uncapped.evaluate(np.full(3, 8.0), along_row, np.vstack([greedy, planned, plant])).total
    assert power[2] >= power[0] - 1e-9 and power[2] > power[1]
