"""The day-name language's rule for telling a CSV path from day names (``data/day_names.py``),
case by case as its docstring and ``docs/data.md`` state it, and the ``data/days.py`` facade."""

from __future__ import annotations

import datetime as dt
import re

import pytest

from sb3_wsis.data import day_names, day_synthesis, days, split, wind_day
from sb3_wsis.data.day_names import resolve_days
from sb3_wsis.errors import DataError

TEST_NAMES = ["low", "moderate-1", "moderate-2", "high"]


def _write_days(path, n_days: int) -> None:
    """``n_days`` complete 10-minute days from 2021-06-01."""
    lines = ["timestamp,speed,std,direction"]
    for i in range(n_days * 144):
        stamp = (dt.datetime(2021, 6, 1) + dt.timedelta(minutes=10 * i)).isoformat(sep=" ")
        lines.append(f"{stamp},{6 + (i % 7) * 0.5:.1f},0.5,{(10 * i) % 360}")
    path.write_text("\n".join(lines) + "\n")


def test_names_win_over_files_of_the_same_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("test", "low"):
        _write_days(tmp_path / name, 1)
    assert [d.name for d in resolve_days("test")] == TEST_NAMES
    assert [d.name for d in resolve_days("low, 2016-05-01")] == ["low", "2016-05-01"]
    # Such a file is reached through a slash.
    assert [d.name for d in resolve_days("./test")] == ["2021-06-01"]


def test_an_existing_file_is_a_path_without_a_slash_or_an_extension(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _write_days(tmp_path / "mysite", 2)
    days_of_file = resolve_days("mysite")
    assert [d.name for d in days_of_file] == ["2021-06-01", "2021-06-02"]
    assert "user CSV mysite" in days_of_file[0].source
    assert [d.name for d in resolve_days("mysite:2021-06-02")] == ["2021-06-02"]


@pytest.mark.parametrize(
    "spec", ["nosuch.csv", "NOSUCH.CSV.GZ", "notes.txt", "data/nosuch", "data\\nosuch", "low,data/x"]
)
def test_a_slash_or_an_extension_makes_a_path(tmp_path, monkeypatch, spec):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(DataError, match=re.escape(f"{spec}: no such file")):
        resolve_days(spec)


def test_other_text_is_names_and_gets_the_allowed_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(DataError, match="unknown day 'nosuch'; allowed: test, validation, train"):
        resolve_days("nosuch")


def test_the_last_colon_starts_the_dates_only_before_dates(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # Not dates after the colon: the whole text is the path, drive letter included.
    with pytest.raises(DataError, match=re.escape("C:\\data\\wind.csv: no such file")):
        resolve_days("C:\\data\\wind.csv")
    # Dates after the last colon: the file is what comes before it.
    with pytest.raises(DataError, match=re.escape("C:\\data\\wind.csv: no such file")):
        resolve_days("C:\\data\\wind.csv:2021-06-01")


def test_the_facade_gives_the_very_objects_of_the_new_homes():
    homes = (wind_day, split, day_synthesis, day_names)
    for name in days.__all__:
        (home,) = [m for m in homes if name in m.__all__]
        assert getattr(days, name) is getattr(home, name), name
    assert sorted(days.__all__) == sorted(n for m in homes for n in m.__all__ if n != "as_date")


def test_the_training_pool_is_named_in_any_case() -> None:
    from sb3_wsis.envs.days import DaySource
    from sb3_wsis.system.config import preset

    config = preset("realistic")
    for spec in ("train", "TRAIN", " Train "):
        assert DaySource(config, spec).training, spec
    assert not DaySource(config, "test").training
