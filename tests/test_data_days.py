"""Test, validation and training days; one-minute days; day specifications."""

from __future__ import annotations

import datetime as dt
from types import SimpleNamespace

import numpy as np
import pytest

from sb3_wsis.data.days import (
    DayCatalog,
    Synthesis,
    WindDay,
    build_day,
    catalog,
    day_seed,
    resolve_days,
    split_table,
)
from sb3_wsis.data.synthesis import block_means
from sb3_wsis.errors import ConfigError, DataError

D = dt.date


@pytest.fixture(scope="module")
def cat() -> DayCatalog:
    return catalog()


def _valid_means(cat: DayCatalog):
    days = cat.record.days
    return days.loc[days["valid"], "mean_speed"]


# --- the split ----------------------------------------------------------------------------------


def test_test_days_are_the_reference_dates(cat):
    assert dict(cat.test_days) == {
        "low": D(2016, 3, 18),
        "moderate-1": D(2016, 4, 28),
        "moderate-2": D(2016, 11, 30),
        "high": D(2017, 2, 26),
    }
    assert list(cat.test_days) == ["low", "moderate-1", "moderate-2", "high"]


def test_test_days_are_nearest_their_percentiles(cat):
    means = _valid_means(cat)
    eligible = means[[d in set(cat.record.direction_dates) for d in means.index]]
    for (name, date), p in zip(cat.test_days.items(), (10, 40, 60, 90), strict=True):
        target = np.percentile(means, p)
        assert abs(means[date] - target) == pytest.approx(np.abs(eligible - target).min()), name
        assert abs(means[date] - target) < 0.01


def test_validation_days_avoid_test_days_and_their_neighbours(cat):
    assert len(cat.validation_days) == len(set(cat.validation_days)) == 6
    means = _valid_means(cat)
    for date, p in zip(cat.validation_days, (15, 30, 45, 55, 70, 85), strict=True):
        assert abs(means[date] - np.percentile(means, p)) < 0.05
        assert all(abs((date - t).days) > 1 for t in cat.test_days.values())
        assert cat.record.days.loc[date, "direction_valid"]


def test_training_pool_is_every_other_valid_day(cat):
    valid = set(cat.valid_dates)
    train = set(cat.train_days)
    near_test = {t + dt.timedelta(days=o) for t in cat.test_days.values() for o in (-1, 0, 1)}
    assert train.isdisjoint(near_test)
    assert train.isdisjoint(cat.validation_days)
    assert train | (near_test & valid) | set(cat.validation_days) == valid
    assert len(cat.train_days) == 644
    assert list(cat.train_days) == sorted(cat.train_days)
    with_direction = cat.train_days_with_direction
    assert len(with_direction) == 539
    assert set(with_direction) <= train
    assert cat.record.days.loc[list(with_direction), "direction_valid"].all()


def test_split_table_lists_the_evaluation_days(cat):
    table = split_table(cat)
    assert list(table["set"]) == ["test"] * 4 + ["validation"] * 6
    assert table["mean_speed"].iloc[0] == pytest.approx(3.64, abs=0.01)
    assert table["mean_speed"].iloc[3] == pytest.approx(11.82, abs=0.01)


def test_a_record_with_too_few_valid_days_cannot_be_split(cat):
    record = cat.record
    few = type(record)(**{**record.__dict__, "days": record.days.iloc[:5]})
    with pytest.raises(DataError, match="needs at least 10"):
        DayCatalog.from_record(few)


# --- building one day ---------------------------------------------------------------------------


def test_build_day_gives_1440_minutes_that_keep_the_records_means(cat):
    date = cat.test_days["high"]
    rows = cat.record.day_frame(date)
    day = build_day(cat, date, method="mean_preserving", name="high")
    assert isinstance(day, WindDay)
    assert (day.name, day.date, day.n_minutes, day.price) == ("high", date, 1440, None)
    assert day.speed.min() > 0
    np.testing.assert_allclose(block_means(day.speed, 10), rows["speed"].to_numpy(), atol=1e-9)
    assert ((day.direction >= 0) & (day.direction < 360)).all()
    assert "mean_preserving" in day.source
    with pytest.raises(ValueError, match="read-only"):
        day.speed[0] = 1.0


def test_build_day_accepts_the_record_and_an_iso_string(cat):
    by_record = build_day(cat.record, "2016-03-18")
    by_catalog = build_day(cat, D(2016, 3, 18))
    np.testing.assert_array_equal(by_record.speed, by_catalog.speed)
    assert by_record.name == "2016-03-18"


def test_build_day_with_turbulence_needs_a_generator(cat):
    with pytest.raises(ConfigError, match="Generator"):
        build_day(cat, D(2016, 3, 18), turbulence="ar1")


def test_build_day_names_its_signature_when_called_wrongly():
    with pytest.raises(TypeError, match="must be a DayCatalog"):
        build_day(D(2016, 3, 18), None)


@pytest.mark.parametrize(
    ("date", "message"),
    [
        (D(2015, 6, 1), "is not in the met-mast record .* covers 2016-01-09 to 2017-11-23"),
        (D(2016, 5, 20), "2016-05-20 .* was excluded by the cleaning: no data on this day"),
        (D(2016, 1, 9), "2016-01-09 .* excluded .* speed unusable in 100 of 144 records"),
        ("2016-02-30", "'2016-02-30' is not a calendar date"),
    ],
)
def test_build_day_refuses_unavailable_days(cat, date, message):
    with pytest.raises(DataError, match=message):
        build_day(cat, date)


def test_a_day_without_valid_direction_has_no_direction_at_all(cat):
    day = build_day(cat, D(2017, 9, 1))
    assert np.isnan(day.direction).all()
    assert np.isfinite(day.speed).all()
    assert "direction unknown" in day.source
    with pytest.raises(DataError, match=r"no usable direction .* keep the direction fixed"):
        build_day(cat, D(2017, 9, 1), require_direction=True)


def test_wind_day_checks_its_arrays():
    with pytest.raises(DataError, match="one value per minute"):
        WindDay("x", None, np.ones(5), np.ones(4), None, "test")


def test_a_window_is_the_same_day_cut_and_prices_fill_in_the_constant():
    speed, direction, price = np.arange(10.0), np.full(10, 270.0), np.arange(10.0) + 100
    day = WindDay("d", D(2016, 3, 18), speed, direction, None, "test")
    part = day.window(7, 5)  # cut at the day's end
    assert (part.name, part.date, part.source, len(part)) == ("d", D(2016, 3, 18), "test", 3)
    np.testing.assert_array_equal(part.speed, speed[7:])
    assert part.price is None and not part.speed.flags.writeable
    np.testing.assert_array_equal(part.prices(300.0), [300.0] * 3)
    assert day.window() is day and day.window(0, 10) is day
    priced = day.replace(price=price)
    np.testing.assert_array_equal(priced.window(2, 3).prices(300.0), price[2:5])
    with pytest.raises(DataError, match="day 'd': no minutes left after start minute 10"):
        day.window(10)


def test_the_deprecated_series_and_to_series_build_wind_days():
    from sb3_wsis.envs.days import to_series
    from sb3_wsis.system import WindSeries, preset

    with pytest.deprecated_call():
        series = WindSeries(np.ones(9), np.full(9, 270.0), np.full(9, 50.0), name="s")
    assert isinstance(series, WindDay) and (series.name, len(series)) == ("s", 9)
    np.testing.assert_array_equal(series.window(6).prices(300.0), [50.0] * 3)
    config = preset("seed").replace(**{"episode.minutes": 5})
    with pytest.deprecated_call():
        episode = to_series(series, config, start=1)
    assert type(episode) is WindDay and len(episode) == 5


# --- per-day seeds ------------------------------------------------------------------------------


def test_day_seed_depends_on_base_seed_and_date_only():
    a = day_seed(7, D(2016, 3, 18)).standard_normal(5)
    np.testing.assert_array_equal(a, day_seed(7, D(2016, 3, 18)).standard_normal(5))
    assert not np.array_equal(a, day_seed(7, D(2016, 3, 19)).standard_normal(5))
    assert not np.array_equal(a, day_seed(8, D(2016, 3, 18)).standard_normal(5))
    with pytest.raises(ConfigError, match="non-negative integer"):
        day_seed(-1, D(2016, 3, 18))


# --- resolving specifications -------------------------------------------------------------------


def test_resolve_test_gives_the_four_named_days_in_order():
    days = resolve_days("test")
    assert [d.name for d in days] == ["low", "moderate-1", "moderate-2", "high"]
    assert [d.date for d in days] == [D(2016, 3, 18), D(2016, 4, 28), D(2016, 11, 30), D(2017, 2, 26)]


def test_resolve_lists_of_names_and_dates():
    days = resolve_days(" low , 2016-05-01,high")
    assert [d.name for d in days] == ["low", "2016-05-01", "high"]
    assert [d.n_minutes for d in days] == [1440] * 3
    assert len(resolve_days("validation")) == 6


def test_resolved_turbulent_days_are_identical_for_every_caller():
    first = resolve_days("low,high", turbulence="ar1", method="mean_preserving", base_seed=3)
    again = resolve_days("high,low", turbulence="ar1", method="mean_preserving", base_seed=3)
    np.testing.assert_array_equal(first[0].speed, again[1].speed)
    np.testing.assert_array_equal(first[1].speed, again[0].speed)
    other = resolve_days("low", turbulence="ar1", method="mean_preserving", base_seed=4)
    assert not np.array_equal(first[0].speed, other[0].speed)
    smooth = resolve_days("low", method="mean_preserving")[0]
    assert np.std(first[0].speed - smooth.speed) > 0.1


def test_resolve_reads_a_config_section():
    section = SimpleNamespace(
        interpolation="mean_preserving",
        turbulence="ar1",
        rho=0.43,
        sigma_ratio=0.65,
        seed=3,
        direction="fixed",
    )
    from_section = resolve_days("low", section)[0]
    explicit = resolve_days("low", method="mean_preserving", turbulence="ar1", base_seed=3)[0]
    np.testing.assert_array_equal(from_section.speed, explicit.speed)
    measured = SimpleNamespace(**{**section.__dict__, "direction": "measured"})
    with pytest.raises(DataError, match=r"2017-09-01 .* no usable direction"):
        resolve_days("2017-09-01", measured)
    assert np.isnan(resolve_days("2017-09-01", section)[0].direction).all()


def test_fixed_and_training_days_are_one_synthesis_of_the_config(cat):
    from sb3_wsis.envs.days import DaySource
    from sb3_wsis.system import preset

    config = preset("realistic")
    synthesis = Synthesis.from_settings(config.data)
    assert synthesis == Synthesis("mean_preserving", "ar1", 0.43, 0.65, 0, require_direction=True)
    assert Synthesis.from_settings(config.data, turbulence="none", base_seed=2).seed == 2
    # A fixed day: the day's own generator, whoever asks.
    low = resolve_days("low", config.data)[0]
    np.testing.assert_array_equal(synthesis.day(cat, cat.test_days["low"]).speed, low.speed)
    # A training day: the same settings, the environment's generator.
    day, _ = DaySource(config, "train").draw(np.random.default_rng(7))
    rng = np.random.default_rng(7)
    date = cat.train_days_with_direction[int(rng.integers(len(cat.train_days_with_direction)))]
    expected = build_day(
        cat, date, method="mean_preserving", turbulence="ar1", rng=rng, require_direction=True
    )
    assert day.name == date.isoformat()
    np.testing.assert_array_equal(day.speed, expected.speed)
    np.testing.assert_array_equal(day.direction, expected.direction)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("lowish", "unknown day 'lowish'; allowed: test, validation, train, the test days low, moderate-1"),
        ("low,windy", "unknown day 'windy' in 'low,windy'"),
        ("2015-06-01", "not in the met-mast record"),
        ("2016-05-20", "excluded by the cleaning: no data on this day"),
        ("", "no days given"),
    ],
)
def test_resolve_refuses_unknown_or_unavailable_days(spec, message):
    with pytest.raises(DataError, match=message):
        resolve_days(spec)


def _write_csv(path, interval, days, price=True):
    n = days * 1440 // interval
    minutes = np.arange(n) * interval
    lines = ["timestamp,speed,std,direction" + (",price" if price else "")]
    for i, m in enumerate(minutes):
        stamp = (dt.datetime(2021, 6, 1) + dt.timedelta(minutes=int(m))).isoformat(sep=" ")
        row = f"{stamp},{7 + 2 * np.sin(i / 20):.3f},0.5,{(350 + i) % 360}"
        lines.append(row + (f",{40 + i % 7}" if price else ""))
    path.write_text("\n".join(lines) + "\n")


def test_resolve_a_ten_minute_csv_gives_each_valid_day_with_its_price(tmp_path):
    path = tmp_path / "wind.csv"
    _write_csv(path, 10, 2)
    days = resolve_days(str(path))
    assert [d.name for d in days] == ["2021-06-01", "2021-06-02"]
    assert all(d.n_minutes == 1440 for d in days)
    np.testing.assert_array_equal(days[0].price[:20], [40.0] * 10 + [41.0] * 10)
    assert "user CSV wind.csv" in days[0].source


def test_resolve_a_one_minute_csv_uses_it_as_is(tmp_path):
    path = tmp_path / "minutes.csv"
    _write_csv(path, 1, 1, price=False)
    (day,) = resolve_days(str(path), turbulence="ar1", method="mean_preserving")
    expected = np.round(7 + 2 * np.sin(np.arange(1440) / 20), 3)
    np.testing.assert_array_equal(day.speed, expected)
    assert day.price is None
    assert "as recorded" in day.source


@pytest.mark.filterwarnings("ignore:the wind record has no usable standard deviation")
def test_resolve_a_csv_without_a_complete_day_says_why(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text("time,ws\n2021-06-01 00:00,5\n2021-06-01 00:10,6\n")
    with pytest.raises(DataError, match=r"no day is complete .* speed unusable in 142 of 144"):
        resolve_days(str(path))
