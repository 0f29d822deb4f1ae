"""Users' CSV files: the accepted format and one clear message for every mistake."""

from __future__ import annotations

import gzip
import re

import numpy as np
import pandas as pd
import pytest

from sb3_wsis.data.cleaning import clean_record
from sb3_wsis.data.user_csv import load_user_csv
from sb3_wsis.errors import DataError, UserError

GOOD = """timestamp,speed,std,direction,price
2021-06-01 00:00,5.0,0.5,10,30
2021-06-01 00:10,6.0,0.6,20,31
2021-06-01 00:20,7.0,0.7,30,32
"""


def _write(tmp_path, text, name="wind.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _error(path) -> str:
    with pytest.raises(DataError) as caught:
        load_user_csv(path)
    assert isinstance(caught.value, UserError)
    message = str(caught.value)
    assert str(path) in message
    assert "Traceback" not in message
    return message


# --- the accepted format ------------------------------------------------------------------------


def test_good_file_has_the_raw_format(tmp_path):
    frame = load_user_csv(_write(tmp_path, GOOD))
    assert list(frame.columns) == ["speed", "speed_std", "direction", "price"]
    assert (frame.dtypes == np.float64).all()
    assert frame.index.name == "timestamp"
    assert list(frame.index) == list(pd.date_range("2021-06-01", periods=3, freq="10min"))
    np.testing.assert_array_equal(frame["speed"], [5.0, 6.0, 7.0])
    np.testing.assert_array_equal(frame["price"], [30.0, 31.0, 32.0])


def test_header_aliases_are_case_insensitive_and_optional_columns_become_nan(tmp_path):
    text = " DateTime , Wind_Speed ,SD,notes\n2021-06-01T00:00:00,5,0.2,a\n2021-06-01T00:05:00,,0.3,b\n"
    frame = load_user_csv(_write(tmp_path, text))
    assert list(frame.columns) == ["speed", "speed_std", "direction"]
    assert frame["speed"].iloc[0] == 5.0
    assert np.isnan(frame["speed"].iloc[1])  # an empty cell is a missing value
    assert np.isnan(frame["direction"]).all()
    for alias in ("time,ws,dir", "TIMESTAMP,SPEED,WIND_DIRECTION"):
        text = f"{alias}\n2021-06-01 00:00,5,90\n2021-06-01 01:00,NaN,180\n"
        frame = load_user_csv(_write(tmp_path, text))
        assert frame["direction"].tolist() == [90.0, 180.0]
        assert np.isnan(frame["speed"].iloc[1])


def test_gaps_offsets_and_gzip_are_accepted(tmp_path):
    text = "time,ws\n2021-06-01 00:00+02:00,5\n2021-06-01 00:30+02:00,6\n2021-06-01 00:45+02:00,7\n"
    frame = load_user_csv(_write(tmp_path, text))
    assert frame.index[0] == pd.Timestamp("2021-05-31 22:00")  # converted to UTC
    assert frame.index.tz is None
    path = tmp_path / "wind.csv.gz"
    path.write_bytes(gzip.compress(GOOD.encode()))
    assert load_user_csv(path)["speed"].tolist() == [5.0, 6.0, 7.0]


def test_a_loaded_file_is_cleaned_like_the_shipped_record(tmp_path):
    stamps = pd.date_range("2021-06-01 00:30", periods=2 * 144 - 3, freq="10min")
    speeds = 8 + np.sin(np.arange(stamps.size) / 10)
    rows = enumerate(zip(stamps, speeds, strict=True))
    lines = ["time,ws,dir"] + [f"{t},{s:.3f},{(i * 3) % 360}" for i, (t, s) in rows]
    # No standard-deviation column: the borrowed turbulence intensity is said, with its value.
    with pytest.warns(UserWarning, match=r"turbulence intensity 0\.133; add a speed_std column"):
        record = clean_record(load_user_csv(_write(tmp_path, "\n".join(lines) + "\n")))
    assert record.days["valid"].tolist() == [False, True]
    assert "no data 3" in record.days["reason"].iloc[0]


# --- one message per mistake --------------------------------------------------------------------


def test_missing_file(tmp_path):
    assert "no such file" in _error(tmp_path / "nope.csv")


def test_directory_instead_of_a_file(tmp_path):
    assert "is not a file" in _error(tmp_path)


def test_empty_file(tmp_path):
    assert "the file is empty" in _error(_write(tmp_path, ""))
    assert "the file is empty" in _error(_write(tmp_path, "\n , \n"))


def test_header_without_data(tmp_path):
    assert "has a header but no data rows" in _error(_write(tmp_path, "time,ws\n"))


def test_single_data_row(tmp_path):
    assert "at least 2 data rows" in _error(_write(tmp_path, "time,ws\n2021-06-01 00:00,5\n"))


def test_no_timestamp_column(tmp_path):
    message = _error(_write(tmp_path, "when,speed\n2021-06-01 00:00,5\n"))
    assert "row 1: no timestamp column" in message
    assert "timestamp, time, datetime" in message


def test_semicolon_file_gets_a_hint(tmp_path):
    message = _error(_write(tmp_path, "time;ws\n2021-06-01 00:00;5\n"))
    assert "does not seem to be comma-separated" in message


def test_no_speed_column(tmp_path):
    message = _error(_write(tmp_path, "time,velocity\n2021-06-01 00:00,5\n"))
    assert "row 1: no speed column" in message
    assert "speed, wind_speed, ws" in message
    assert "'velocity'" in message


def test_ambiguous_columns(tmp_path):
    message = _error(_write(tmp_path, "time,speed,ws\n2021-06-01 00:00,5,5\n"))
    assert "row 1: columns 'speed' and 'ws' both name the speed column" in message


def test_unparsable_timestamp(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace("2021-06-01 00:20", "01/06/2021 00:20")))
    assert "row 4, column 'timestamp': cannot read '01/06/2021 00:20' as a timestamp" in message
    assert "ISO 8601" in message


def test_empty_timestamp(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace("2021-06-01 00:10", "")))
    assert "row 3, column 'timestamp': cannot read an empty cell as a timestamp" in message


def test_non_numeric_speed(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace("6.0,0.6", "six,0.6")))
    assert "row 3, column 'speed': 'six' is not a number" in message
    assert "m/s" in message


def test_infinite_speed(tmp_path):
    assert "row 2, column 'speed': 'inf' is not a number" in _error(
        _write(tmp_path, GOOD.replace("5.0,", "inf,"))
    )


def test_non_numeric_direction_and_price(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace(",20,31", ",north,31")))
    assert "row 3, column 'direction': 'north' is not a number" in message
    message = _error(_write(tmp_path, GOOD.replace(",32\n", ",$32\n")))
    assert "row 4, column 'price': '$32' is not a number" in message


def test_duplicate_timestamp(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace("2021-06-01 00:20", "2021-06-01 00:10")))
    assert "row 4, column 'timestamp': 2021-06-01 00:10:00 repeats the timestamp of row 3" in message
    assert "increase strictly" in message


def test_decreasing_timestamp(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace("2021-06-01 00:20", "2021-06-01 00:05")))
    assert "row 4, column 'timestamp': 2021-06-01 00:05:00 is earlier than the timestamp of row 3" in message


def test_irregular_interval(tmp_path):
    text = "time,ws\n2021-06-01 00:00,5\n2021-06-01 00:10,5\n2021-06-01 00:20,5\n2021-06-01 00:25,5\n"
    message = _error(_write(tmp_path, text))
    assert "row 5, column 'time': 2021-06-01 00:25:00 is 5 minutes after row 4" in message
    assert "10-minute intervals" in message


def test_unsupported_interval(tmp_path):
    text = "time,ws\n2021-06-01 00:00,5\n2021-06-01 00:07,5\n2021-06-01 00:14,5\n"
    message = _error(_write(tmp_path, text))
    assert "row 3, column 'time': 2021-06-01 00:07:00 is 7 minutes after row 2" in message
    assert "one of 1, 2, 5, 10, 15, 30, 60 minutes" in message


def test_negative_speed(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace("7.0,0.7", "-7.0,0.7")))
    assert "row 4, column 'speed': -7.0 is out of range; the speed must be >= 0 m/s" in message


def test_negative_std(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace("5.0,0.5", "5.0,-0.5")))
    assert "row 2, column 'std': -0.5 is out of range" in message


def test_direction_outside_the_circle(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace(",20,31", ",361,31")))
    assert (
        "row 3, column 'direction': 361 is out of range; the direction must be in [0, 360] degrees" in message
    )


def test_negative_price(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace(",30\n", ",-30\n")))
    assert "row 2, column 'price': -30 is out of range; the price must be >= 0 $/MWh" in message


def test_row_numbers_count_blank_lines_like_a_spreadsheet(tmp_path):
    text = GOOD.replace("2021-06-01 00:10,6.0", "\n2021-06-01 00:10,oops")
    assert "row 4, column 'speed': 'oops'" in _error(_write(tmp_path, text))


def test_row_with_too_many_cells(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace(",31\n", ",31,extra\n")))
    assert "row 3: has 6 cells but the header has 5 columns" in message


def test_not_a_text_file(tmp_path):
    path = tmp_path / "wind.csv"
    path.write_bytes(b"\xff\xfe\x00\x81binary")
    assert "is not a UTF-8 text CSV file" in _error(path)


def test_first_row_must_be_the_header(tmp_path):
    assert "row 1 is empty" in _error(_write(tmp_path, "\n" + GOOD))


def test_messages_are_single_line(tmp_path):
    message = _error(_write(tmp_path, GOOD.replace("6.0,0.6", "six,0.6")))
    assert "\n" not in message
    assert re.search(r"row \d+, column '\w+'", message)


# -- other tools' records: brightwind 2.7.0's demo data (MIT, see sb3_wsis/data/LICENSE-brightwind.txt)
DATA = __import__("pathlib").Path(__file__).resolve().parent / "data"
LIDAR = DATA / "brightwind_floating_lidar.csv"  # Timestamp,Spd_40m,Dir_40m,Spd_50m,Dir_50m (10 min)
MERRA = DATA / "brightwind_merra2_hourly.csv"  # DateTime,WS50m_m/s,WD50m_deg,T2M_degC,PS_hPa (1 h)


def test_other_tools_header_names_are_recognised():
    from sb3_wsis.data.user_csv import recognise

    assert recognise(["DateTime", "WS50m_m/s", "WD50m_deg", "T2M_degC", "PS_hPa"]) == {
        "timestamp": [0],
        "speed": [1],
        "direction": [2],
    }
    logger = ["Timestamp", "Spd_80mN", "Spd_80mNStd", "Spd_80mNMax", "Dir_78mS", "Dir_78mSStd", "T2m"]
    assert recognise(logger) == {"timestamp": [0], "speed": [1], "speed_std": [2], "direction": [4]}
    assert recognise(["Date/Time", "Mean wind speed", "Wind direction"]) == {
        "timestamp": [0],
        "speed": [1],
        "direction": [2],
    }
    frame = load_user_csv(MERRA)
    assert (frame["speed"].iloc[0], frame["direction"].iloc[0]) == (13.40, 198.0)  # the file's first row
    assert frame["direction"].between(0, 360).all() and len(frame) == 960


def test_several_heights_need_a_column_map():
    with pytest.raises(
        DataError, match=r"'Spd_40m', 'Spd_50m' could each be the speed column.*speed=Spd_40m"
    ):
        load_user_csv(LIDAR)
    frame = load_user_csv(LIDAR, "speed=Spd_50m,direction=Dir_50m")
    raw = pd.read_csv(LIDAR)
    np.testing.assert_array_equal(frame["speed"].to_numpy(), raw["Spd_50m"].to_numpy())
    np.testing.assert_array_equal(frame["direction"].to_numpy(), raw["Dir_50m"].to_numpy())
    with pytest.raises(DataError, match="names 'Spd_60m' for the speed column, but the header has no such"):
        load_user_csv(LIDAR, "speed=Spd_60m")
    with pytest.raises(DataError, match="unknown column gust; allowed: timestamp, speed, speed_std"):
        load_user_csv(LIDAR, "gust=Spd_50m")
    with pytest.raises(DataError, match="'speed' is not column=header"):
        load_user_csv(LIDAR, "speed")


def test_an_hourly_reanalysis_plays_with_the_measured_direction():
    from sb3_wsis.envs.days import DaySource
    from sb3_wsis.system.config import load_config

    # Reanalysis rounds directions to whole degrees: two equal hours are not a stuck vane.
    cfg = load_config("realistic")
    assert cfg.data.direction == "measured"
    with pytest.warns(UserWarning, match="turbulence intensity 0.133"):
        days = DaySource(cfg, str(MERRA)).fixed_days()
    assert len(days) == 40 and all(np.isfinite(d.direction).all() for d in days)


def test_days_of_a_csv_and_the_config_key(capsys):
    from sb3_wsis.cli import main
    from sb3_wsis.data.days import resolve_days
    from sb3_wsis.system.config import load_config

    cfg = load_config("realistic", {"data.columns": "speed=Spd_50m,direction=Dir_50m"})
    (day,) = resolve_days(f"{LIDAR}:2012-10-25", cfg.data)
    assert day.name == "2012-10-25" and len(day.speed) == 1440
    with pytest.raises(DataError, match="2012-10-24"):
        resolve_days(f"{LIDAR}:2012-10-24", cfg.data)
    with pytest.raises(UserError, match=r"data\.columns: unknown column gust"):
        load_config("realistic", {"data.columns": "gust=Spd_50m"})
    assert main(["demo", "--days", f"{LIDAR}:2012-10-25"]) == 2  # the heights are ambiguous
    assert "choose one with data.columns" in capsys.readouterr().err
    # The command line says the same with --columns.
    assert (
        main(["demo", "--days", f"{LIDAR}:2012-10-25", "--columns", "speed=Spd_50m,direction=Dir_50m"]) == 0
    )
    assert "2012-10-25" in capsys.readouterr().out
    argv = ["eval", "--controller", "ramp-limiter", "--days", f"{LIDAR}:2012-10-25", "--baselines", "none"]
    assert main([*argv, "--columns", "speed=Spd_40m,direction=Dir_40m", "--format", "json"]) == 0
    assert main([*argv, "--columns", "gust=Spd_40m"]) == 2
    assert "data.columns: unknown column gust" in capsys.readouterr().err


def test_the_command_line_prints_a_warning_as_one_line(capsys, tmp_path):
    from sb3_wsis.cli import main

    out = tmp_path / "eval"
    argv = ["eval", "--controller", "no-battery", "--days", f"{MERRA}:2016-03-02", "--baselines", "none"]
    assert main([*argv, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: the wind record has no usable standard deviation" in " ".join(err.split())
    assert "np.where" not in err  # not the source line that warned


def test_a_users_record_is_split_and_trained_on_through_the_command_line(tmp_path, capsys):
    import json

    from sb3_wsis.cli import main
    from sb3_wsis.data.days import catalog_of
    from sb3_wsis.envs.days import DaySource
    from sb3_wsis.system.config import load_config

    cat = catalog_of(MERRA)
    assert len(cat.test_days) == 4 and len(cat.validation_days) == 6 and cat.train_days
    assert set(cat.train_days).isdisjoint({*cat.test_days.values(), *cat.validation_days})
    cfg = load_config("realistic", {"data.record": str(MERRA)})
    # The training pool draws fresh turbulence per episode, fixed days are the same every time.
    train = DaySource(cfg, "train")
    rng = np.random.default_rng(0)
    first, _ = train.draw(rng, {"start": 0})
    second, _ = train.draw(np.random.default_rng(1), {"start": 0})
    assert first.source.startswith("user CSV") and len(train) == len(cat.train_days_with_direction)
    assert not (first.name == second.name and np.array_equal(first.speed, second.speed))
    assert [d.name for d in DaySource(cfg, "test").fixed_days()] == [
        "low",
        "moderate-1",
        "moderate-2",
        "high",
    ]
    zoo = tmp_path / "pama_ddpg.yml"
    zoo.write_text(
        "default:\n  algo: pama_ddpg\n  policy: CentralisedCriticPolicy\n  n_timesteps: 120\n"
        "  learning_starts: 60\n  batch_size: 16\n  policy_kwargs: {net_arch: [16, 16]}\n"
        "  lower: {omega_f: 0.1}\n  eval_freq: 120\n  n_eval_episodes: 1\n"
        f"  env_kwargs: {{config_overrides: {{data.record: '{MERRA}', episode.minutes: 60}}}}\n"
    )
    logs = tmp_path / "logs"
    assert main(["train", "-c", str(zoo), "--log-folder", str(logs), "--no-progress"]) == 0
    (run,) = (logs / "pama_ddpg").iterdir()
    assert str(MERRA) in (run / "sb3_wsis-WSISLower-v0" / "wsis_config.yml").read_text()
    out = tmp_path / "eval"
    assert (
        main(["eval", "--policy", str(run), "--days", "test", "--baselines", "none", "--out", str(out)]) == 0
    )
    assert json.loads((out / "run.json").read_text())["days"] == list(cat.test_days)
    # A record too short to split is one message.
    short = tmp_path / "short.csv"
    short.write_text("\n".join(MERRA.read_text().splitlines()[: 24 * 5 + 1]) + "\n")
    config = tmp_path / "short.yml"
    config.write_text(f"preset: realistic\ndata: {{record: '{short}'}}\n")
    assert main(["demo", "--days", "test", "-c", str(config)]) == 2
    assert "has 5 valid days; splitting it needs at least 10" in " ".join(capsys.readouterr().err.split())


def test_wsis_train_takes_a_record_and_its_column_map_as_flags(tmp_path, capsys):
    from sb3_wsis.cli import main

    zoo = tmp_path / "pama_ddpg.yml"
    zoo.write_text(
        "default:\n  algo: pama_ddpg\n  policy: CentralisedCriticPolicy\n  n_timesteps: 60\n"
        "  learning_starts: 30\n  batch_size: 16\n  policy_kwargs: {net_arch: [16, 16]}\n"
        "  lower: {omega_f: 0.1}\n  env_kwargs: {config_overrides: {episode.minutes: 60}}\n"
    )
    logs = tmp_path / "logs"
    argv = ["train", "-c", str(zoo), "--log-folder", str(logs), "--no-progress", "--record", str(MERRA)]
    assert main([*argv, "--columns", "speed=WS50m_m/s,direction=WD50m_deg"]) == 0
    (run,) = (logs / "pama_ddpg").iterdir()
    saved = (run / "sb3_wsis-WSISLower-v0" / "wsis_config.yml").read_text()
    assert str(MERRA) in saved and "speed=WS50m_m/s,direction=WD50m_deg" in saved
    capsys.readouterr()
    # A header the file does not have is one message, before anything is trained.
    assert main([*argv, "--columns", "speed=Spd_50m"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and "Spd_50m" in err
    assert len(list((logs / "pama_ddpg").iterdir())) == 1
