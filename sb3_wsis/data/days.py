"""Named wind days: the test, validation and training days of a record, and one-minute days.

The split of the shipped record (:func:`catalog`) follows one rule, applied to the valid days of a
:class:`~sb3_wsis.data.cleaning.CleanedRecord` and their daily mean speeds:

- **test days**, the seed's four scenarios: the days whose daily means are nearest the 10th,
  40th, 60th and 90th percentiles of the valid days' daily means, named ``low``, ``moderate-1``,
  ``moderate-2`` and ``high``;
- **validation days**: the six days nearest the 15th, 30th, 45th, 55th, 70th and 85th
  percentiles that are neither test days nor the calendar day before or after one;
- **training days**: every other valid day except the test and validation days and the days
  adjacent (plus or minus one day) to a test day, whose weather is correlated with it.

Percentiles are taken over all valid days; test and validation days are picked among the valid
days whose direction is valid too, so that they serve with the measured direction as well as with
a fixed one. Ties go to the earlier date, and a day is never picked twice. ``docs/data.md`` lists
the dates.

Evaluation days must be the same for every controller, turbulence included: :func:`day_seed`
derives each day's generator from a base seed and the date alone (``numpy.random.SeedSequence``),
so the test day ``low`` gets the same one-minute wind whichever controller, process or order asks.
"""

from __future__ import annotations

import datetime as dt
import functools
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, Protocol, TypeVar

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from sb3_wsis.data.cleaning import CleanedRecord, clean_record
from sb3_wsis.data.record import MET_MAST_SOURCE, cached_cleaned_met_mast
from sb3_wsis.data.synthesis import DEFAULT_RHO, DEFAULT_SIGMA_RATIO, Method, Turbulence, to_minutes
from sb3_wsis.data.user_csv import load_user_csv
from sb3_wsis.errors import ConfigError, DataError

#: Test-day names and the percentile of the valid daily means each is nearest to.
TEST_PERCENTILES: Mapping[str, float] = MappingProxyType(
    {"low": 10.0, "moderate-1": 40.0, "moderate-2": 60.0, "high": 90.0}
)
#: Percentiles of the valid daily means the validation days are nearest to.
VALIDATION_PERCENTILES = (15.0, 30.0, 45.0, 55.0, 70.0, 85.0)
#: Keywords of :func:`resolve_days` for the three sets.
SET_NAMES = ("test", "validation", "train")

_ISO_DATE = re.compile(r"^\d{4}-\d{2}-\d{2}$")


@dataclass(frozen=True, eq=False)
class WindDay:
    """One day (or any stretch) of one-minute wind: the one type from the record to the plant.

    :func:`build_day` and :func:`resolve_days` make it from a record, an environment plays it
    (:class:`~sb3_wsis.envs.days.DaySource`), an episode is a :meth:`window` of it, and the
    plant and the controllers read that window (:class:`~sb3_wsis.system.plant.Plant`,
    :class:`~sb3_wsis.controllers.base.EpisodeContext`). The arrays are stored as read-only
    float64 copies.

    :param name: how the day is called (``low``, ``2016-05-01``, ...)
    :param date: calendar day, ``None`` for a synthetic sequence
    :param speed: one-minute mean speed at hub height, m/s
    :param direction: one-minute mean direction, degrees in [0, 360) (NaN throughout when the
        source has no direction)
    :param price: electricity price of each minute, $/MWh, from a user's CSV; ``None`` when the
        source has none (the config's constant price applies: :meth:`prices`)
    :param source: where the wind comes from and how it was synthesised
    :param turbulence_intensity: the record's turbulence intensity of each minute: the speed
        standard deviation over the mean speed of the record period holding the minute
        (``inf`` for a period of mean speed 0), ``None`` for a day not from a record; what the
        PyWake plant reads with ``plant.ambient_ti: record``
    """

    name: str
    date: dt.date | None
    speed: NDArray[np.float64]
    direction: NDArray[np.float64]
    price: NDArray[np.float64] | None
    source: str
    turbulence_intensity: np.ndarray | None = None

    def __post_init__(self) -> None:
        arrays = {"speed": self.speed, "direction": self.direction}
        if self.price is not None:
            arrays["price"] = self.price
        if self.turbulence_intensity is not None:
            arrays["turbulence_intensity"] = self.turbulence_intensity
        for key, value in arrays.items():
            array = np.array(value, dtype=float)
            if array.ndim != 1 or array.size != np.size(self.speed):
                raise DataError(f"day '{self.name}': {key} must be 1-D with one value per minute")
            array.flags.writeable = False
            object.__setattr__(self, key, array)

    @property
    def n_minutes(self) -> int:
        """Number of minutes in the day."""
        return int(self.speed.size)

    def __len__(self) -> int:
        return self.n_minutes

    def prices(self, default: float) -> NDArray[np.float64]:
        """The price of every minute ($/MWh): the day's own, else ``default`` throughout.

        :param default: the constant price of a day without one (the config's ``grid.price``)
        """
        return self.price if self.price is not None else np.full(self.n_minutes, float(default))

    def window(self, start: int = 0, minutes: int | None = None) -> WindDay:
        """The minutes ``start .. start + minutes - 1`` of the day (an episode), cut at its end.

        The window keeps the day's name, date and source; the whole day is the day itself.

        :param start: first minute
        :param minutes: length (default: to the day's end)
        :raises DataError: no minute is left after ``start``
        """
        stop = self.n_minutes if minutes is None else min(start + minutes, self.n_minutes)
        if stop <= start:
            raise DataError(f"day '{self.name}': no minutes left after start minute {start}")
        if start == 0 and stop == self.n_minutes:
            return self
        ti = self.turbulence_intensity
        return self.replace(
            speed=self.speed[start:stop],
            direction=self.direction[start:stop],
            price=None if self.price is None else self.price[start:stop],
            turbulence_intensity=None if ti is None else ti[start:stop],
        )

    def replace(self, **changes: Any) -> WindDay:
        """A :class:`WindDay` with some fields changed (:func:`dataclasses.replace`, always of
        this class: a subclass's own constructor may take other arguments)."""
        values = {f.name: getattr(self, f.name) for f in fields(WindDay)}
        return WindDay(**{**values, **changes})


@dataclass(frozen=True)
class DayCatalog:
    """The test, validation and training days of a cleaned record.

    Build it with :meth:`from_record`; :func:`catalog` gives the shipped record's.

    :param record: the cleaned record the days come from (shared, read-only)
    :param test_days: the four test days by name, in the order ``low``, ``moderate-1``,
        ``moderate-2``, ``high``
    :param validation_days: the six validation days, in percentile order
    :param train_days: the training pool, in calendar order (some days may lack a valid direction)
    :param source: how the record is named in messages and :attr:`WindDay.source`
    """

    record: CleanedRecord = field(repr=False)
    test_days: Mapping[str, dt.date]
    validation_days: tuple[dt.date, ...]
    train_days: tuple[dt.date, ...]
    source: str = MET_MAST_SOURCE

    @classmethod
    def from_record(cls, record: CleanedRecord, *, source: str = MET_MAST_SOURCE) -> DayCatalog:
        """Split the valid days of ``record`` by the rule of :mod:`sb3_wsis.data.days`.

        :param record: a cleaned record with at least ten valid days
        :param source: how to name the record
        :return: the catalog
        :raises DataError: fewer than ten valid days
        """
        valid = record.days.loc[record.days["valid"], "mean_speed"]
        needed = len(TEST_PERCENTILES) + len(VALIDATION_PERCENTILES)
        if len(valid) < needed:
            raise DataError(f"{source} has {len(valid)} valid days; splitting it needs at least {needed}")
        dates = list(valid.index)
        means = valid.to_numpy(dtype=float)
        # Days without a valid direction cannot be evaluation days: they start out as taken.
        taken = set(dates) - set(record.direction_dates)
        test = {
            name: _nearest(dates, means, float(np.percentile(means, p)), taken)
            for name, p in TEST_PERCENTILES.items()
        }
        near_test = {d + dt.timedelta(days=offset) for d in test.values() for offset in (-1, 0, 1)}
        taken |= near_test
        validation = tuple(
            _nearest(dates, means, float(np.percentile(means, p)), taken) for p in VALIDATION_PERCENTILES
        )
        excluded = near_test | set(validation)
        train = tuple(d for d in dates if d not in excluded)
        return cls(
            record=record,
            test_days=MappingProxyType(test),
            validation_days=validation,
            train_days=train,
            source=source,
        )

    @property
    def valid_dates(self) -> list[dt.date]:
        """Every valid day of the record, in calendar order."""
        return self.record.valid_dates

    @property
    def train_days_with_direction(self) -> tuple[dt.date, ...]:
        """The training days whose direction is valid: the pool when the measured direction is used."""
        with_direction = set(self.record.direction_dates)
        return tuple(d for d in self.train_days if d in with_direction)

    def mean_speed(self, date: dt.date) -> float:
        """Daily mean speed of a day of the record, m/s.

        :param date: calendar day
        :return: mean of the cleaned 10-minute speeds of the day, m/s
        """
        return float(self.record.days["mean_speed"].loc[date])


def _nearest(dates: list[dt.date], means: np.ndarray, target: float, taken: set[dt.date]) -> dt.date:
    """The earliest untaken day whose mean is nearest ``target``; marks it taken."""
    distance = np.abs(means - target)
    distance[[d in taken for d in dates]] = np.inf
    chosen = dates[int(np.argmin(distance))]  # argmin returns the first, i.e. earliest, minimum
    taken.add(chosen)
    return chosen


@functools.lru_cache(maxsize=1)
def catalog() -> DayCatalog:
    """The day catalog of the shipped met-mast record (built once per process).

    :return: the shared, read-only :class:`DayCatalog`
    """
    return DayCatalog.from_record(cached_cleaned_met_mast())


def catalog_of(record: str | Path = "", columns: str = "") -> DayCatalog:
    """The day catalog of the config's wind record (``data.record``): the shipped one, or a
    user's CSV split into test, validation and training days by the same rule.

    :param record: the CSV path (empty: the shipped record)
    :param columns: which header is which column (``data.columns``)
    :raises DataError: a malformed CSV, or fewer valid days than the split needs
    """
    if not str(record):
        return catalog()
    path = Path(record).resolve()
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        raise DataError(f"data.record: {record}: no such file") from None
    return _user_split(str(path), stamp, columns)


@functools.lru_cache(maxsize=4)
def _user_split(path: str, stamp: int, columns: str) -> DayCatalog:
    # Keyed by the file's modification time too: an edited file is read again.
    record = clean_record(load_user_csv(path, columns or None))
    return DayCatalog.from_record(record, source=f"user CSV {Path(path).name}")


def day_seed(base_seed: int, date: dt.date | str) -> np.random.Generator:
    """The turbulence generator of one evaluation day.

    ``numpy.random.default_rng(SeedSequence([base_seed, date.toordinal()]))``: it depends on the base
    seed and the date only, so every controller, process and evaluation order sees the same day.

    :param base_seed: non-negative integer (the config's ``data.seed``)
    :param date: calendar day (a :class:`datetime.date` or ``YYYY-MM-DD``)
    :return: a fresh generator
    :raises ConfigError: a negative or non-integer seed
    """
    if isinstance(base_seed, bool) or not isinstance(base_seed, int | np.integer) or base_seed < 0:
        raise ConfigError(f"seed: must be a non-negative integer, got {base_seed!r}")
    return np.random.default_rng(np.random.SeedSequence([int(base_seed), _as_date(date).toordinal()]))


def _as_date(value: dt.date | str) -> dt.date:
    if isinstance(value, dt.datetime):
        return value.date()
    if isinstance(value, dt.date):
        return value
    try:
        return dt.date.fromisoformat(str(value))
    except ValueError:
        raise DataError(f"day '{value}' is not a calendar date; write it as YYYY-MM-DD") from None


def build_day(
    catalog_or_record: DayCatalog | CleanedRecord,
    date: dt.date | str,
    *,
    method: Method = "linear",
    turbulence: Turbulence = "none",
    rng: np.random.Generator | None = None,
    rho: float = DEFAULT_RHO,
    sigma_ratio: float = DEFAULT_SIGMA_RATIO,
    name: str | None = None,
    source: str | None = None,
    require_direction: bool = False,
) -> WindDay:
    """Synthesise one valid day of a cleaned record to one-minute wind (1440 minutes).

    A one-minute record is used as is. A price column is held constant over each record's minutes.
    A day without a valid direction (``direction_valid`` false in the record's ``days``) gets NaN
    directions throughout, never a partial series, unless ``require_direction`` makes it an error.

    :param catalog_or_record: a :class:`DayCatalog` or a cleaned record
    :param date: the calendar day (a :class:`datetime.date` or ``YYYY-MM-DD``)
    :param method: baseline, see :func:`~sb3_wsis.data.synthesis.to_minutes`
    :param turbulence: ``none`` or ``ar1``
    :param rng: generator of the turbulence (required for ``ar1``; see :func:`day_seed`)
    :param rho: lag-one-minute autocorrelation of the turbulence
    :param sigma_ratio: standard deviation of the minutes within a block over the block's measured one
    :param name: name of the day (default: the ISO date)
    :param source: how to name the record (default: the catalog's, or ``the record``)
    :param require_direction: raise for a day without a valid direction (when the measured
        direction is used)
    :return: the day
    :raises DataError: the date is not in the record or was excluded by the cleaning
    :raises TypeError: the first argument is not a catalog or a cleaned record
    """
    if isinstance(catalog_or_record, DayCatalog):
        record, label = catalog_or_record.record, catalog_or_record.source
    elif isinstance(catalog_or_record, CleanedRecord):
        record, label = catalog_or_record, "the record"
    else:
        raise TypeError(
            "build_day(catalog_or_record, date, *, method=..., turbulence=..., rng=...): the first "
            f"argument must be a DayCatalog (e.g. catalog()) or a CleanedRecord, "
            f"got {type(catalog_or_record).__name__}"
        )
    label = source or label
    day = _as_date(date)
    rows = record.day_frame(day, source=label)
    record.require_valid(day, source=label, direction=require_direction)
    k = record.interval_minutes
    direction_ok = bool(record.days["direction_valid"].loc[day])
    blocks_direction = rows["direction"].to_numpy(dtype=float) if direction_ok else np.full(len(rows), np.nan)
    block_speed = rows["speed"].to_numpy(dtype=float)
    block_std = rows["speed_std"].to_numpy(dtype=float)
    # The period's own statistics, not the synthesised minutes' speeds: the turbulence the
    # period measured (the synthesis draws the minutes' turbulence from the same std).
    block_ti = np.divide(block_std, block_speed, out=np.full(len(rows), np.inf), where=block_speed > 0)
    speed, direction = to_minutes(
        block_speed,
        block_std,
        blocks_direction,
        block_minutes=k,
        method=method,
        turbulence=turbulence,
        rho=rho,
        sigma_ratio=sigma_ratio,
        rng=rng,
    )
    price = np.repeat(rows["price"].to_numpy(dtype=float), k) if "price" in rows else None
    how = "as recorded" if k == 1 else f"{method} from {k}-minute means, turbulence {turbulence}"
    if not direction_ok:
        how += ", direction unknown"
    return WindDay(
        name=name or day.isoformat(),
        date=day,
        speed=speed,
        direction=direction,
        price=price,
        source=f"{label}, {how}",
        turbulence_intensity=np.repeat(block_ti, k),
    )


class SynthesisSettings(Protocol):
    """What :func:`resolve_days` reads from a config section (e.g. the environment's ``data``)."""

    @property
    def interpolation(self) -> Method: ...

    @property
    def turbulence(self) -> Turbulence: ...

    @property
    def rho(self) -> float: ...

    @property
    def sigma_ratio(self) -> float: ...

    @property
    def seed(self) -> int: ...


@dataclass(frozen=True)
class Synthesis:
    """How the valid days of a record become one-minute wind: the one path of every day an
    environment plays, fixed (:func:`resolve_days`) or drawn for training
    (:class:`~sb3_wsis.envs.days.DaySource`).

    Build it from a config section with :meth:`from_settings`.

    :param method: baseline, see :func:`~sb3_wsis.data.synthesis.to_minutes`
    :param turbulence: ``none`` or ``ar1``
    :param rho: lag-one-minute autocorrelation of the turbulence
    :param sigma_ratio: one-minute over block standard deviation
    :param seed: base of the per-day turbulence seeds (:func:`day_seed`), non-negative
    :param require_direction: every day must have a valid direction (the measured direction is
        used)
    """

    method: Method = "linear"
    turbulence: Turbulence = "none"
    rho: float = DEFAULT_RHO
    sigma_ratio: float = DEFAULT_SIGMA_RATIO
    seed: int = 0
    require_direction: bool = False

    @classmethod
    def from_settings(
        cls,
        settings: SynthesisSettings | None = None,
        *,
        method: Method | None = None,
        turbulence: Turbulence | None = None,
        rho: float | None = None,
        sigma_ratio: float | None = None,
        base_seed: int | None = None,
        require_direction: bool | None = None,
    ) -> Synthesis:
        """The synthesis a config section asks for (``interpolation``, ``turbulence``, ``rho``,
        ``sigma_ratio``, ``seed``, ``direction``: the environment config's ``data``); keywords
        override it, and what neither gives is the default.

        :param settings: the section, or ``None``
        :return: the synthesis
        """
        # getattr(None, name, default) is the default, so settings=None needs no special case.
        if require_direction is None:
            require_direction = getattr(settings, "direction", "fixed") == "measured"
        return cls(
            method=_setting(method, settings, "interpolation", "linear"),
            turbulence=_setting(turbulence, settings, "turbulence", "none"),
            rho=_setting(rho, settings, "rho", DEFAULT_RHO),
            sigma_ratio=_setting(sigma_ratio, settings, "sigma_ratio", DEFAULT_SIGMA_RATIO),
            seed=_setting(base_seed, settings, "seed", 0),
            require_direction=require_direction,
        )

    def day(
        self,
        cat: DayCatalog,
        date: dt.date,
        *,
        name: str | None = None,
        rng: np.random.Generator | None = None,
    ) -> WindDay:
        """One valid day of the catalog as one-minute wind (:func:`build_day`).

        :param cat: the catalog the day belongs to
        :param date: the calendar day
        :param name: name of the day (default: the ISO date)
        :param rng: generator of the turbulence; default :func:`day_seed` of :attr:`seed` and the
            date with ``ar1`` (the same day whoever asks), none without turbulence. Training
            passes the environment's own generator: fresh turbulence every episode.
        :return: the day
        :raises DataError: the date is not a valid day of the catalog's record
        """
        if rng is None and self.turbulence == "ar1":
            rng = day_seed(self.seed, date)
        return build_day(
            cat,
            date,
            name=name,
            rng=rng,
            require_direction=self.require_direction,
            method=self.method,
            turbulence=self.turbulence,
            rho=self.rho,
            sigma_ratio=self.sigma_ratio,
        )


def catalog_for(settings: object | None) -> DayCatalog:
    """The catalog of a config section's wind record (its ``record`` and ``columns``, the
    environment config's ``data``; none: the shipped record's), :func:`catalog_of`."""
    return catalog_of(getattr(settings, "record", ""), getattr(settings, "columns", ""))


def _looks_like_path(spec: str, names: set[str]) -> bool:
    """A CSV path rather than names: path-like text, or an existing file that is not a day name."""
    if not spec or all(t.strip().lower() in names or _ISO_DATE.match(t.strip()) for t in spec.split(",")):
        return False
    return (
        "/" in spec
        or "\\" in spec
        or spec.lower().endswith((".csv", ".csv.gz", ".txt"))
        or Path(spec).is_file()
    )


def _csv_and_dates(spec: str) -> tuple[str, list[dt.date] | None]:
    """``file.csv:2016-03-01,2016-03-02`` as the file and its days (``None``: no days given)."""
    path, sep, tail = spec.rpartition(":")
    tokens = [t.strip() for t in tail.split(",")]
    if not sep or not path or not all(_ISO_DATE.match(t) for t in tokens):
        return spec, None
    return path, [_as_date(t) for t in tokens]


def _allowed(cat: DayCatalog) -> str:
    return (
        f"allowed: {', '.join(SET_NAMES)}, the test days {', '.join(cat.test_days)}, dates YYYY-MM-DD of "
        f"valid days between {cat.record.first_date.isoformat()} and {cat.record.last_date.isoformat()} "
        f"(comma-separated), or the path of a CSV file (all its valid days, or some: file.csv:YYYY-MM-DD,...)"
    )


def _named_dates(spec: str, cat: DayCatalog) -> list[tuple[str, dt.date]]:
    """Turn a day specification into (name, date) pairs of the catalog."""
    chosen: list[tuple[str, dt.date]] = []
    tokens = [t.strip() for t in spec.split(",")]
    for token in tokens:
        key = token.lower()
        if key == "test":
            chosen.extend(cat.test_days.items())
        elif key == "validation":
            chosen.extend((d.isoformat(), d) for d in cat.validation_days)
        elif key == "train":
            chosen.extend((d.isoformat(), d) for d in cat.train_days)
        elif key in cat.test_days:
            chosen.append((key, cat.test_days[key]))
        elif _ISO_DATE.match(key):
            day = _as_date(key)
            cat.record.require_valid(day, source=cat.source)
            chosen.append((key, day))
        else:
            shown = f"'{token}'" + (f" in '{spec}'" if len(tokens) > 1 else "")
            raise DataError(f"unknown day {shown}; {_allowed(cat)}")
    return chosen


def resolve_days(
    spec: str,
    settings: SynthesisSettings | None = None,
    *,
    day_catalog: DayCatalog | None = None,
    method: Method | None = None,
    turbulence: Turbulence | None = None,
    rho: float | None = None,
    sigma_ratio: float | None = None,
    base_seed: int | None = None,
    require_direction: bool | None = None,
) -> list[WindDay]:
    """The days a specification names, synthesised to one-minute wind.

    ``spec`` is ``test`` (the four test days, named ``low`` .. ``high``), ``validation``, ``train``,
    a comma-separated list of test-day names and ISO dates (``low,2016-05-01``), or the path of a
    user's CSV (:func:`~sb3_wsis.data.user_csv.load_user_csv`): every valid day of the file becomes
    a day named by its date (``file.csv:2016-03-01,2016-03-02``: those days only); a one-minute
    file is used as is. The settings' ``columns`` (``data.columns``) say which header is which.
    With ``ar1`` turbulence each day's generator is :func:`day_seed` of the base seed and its date.

    :param spec: the specification
    :param settings: an object with ``interpolation``, ``turbulence``, ``rho``, ``sigma_ratio`` and
        ``seed`` attributes (the environment config's ``data`` section); keywords override it
    :param day_catalog: the catalog of named days (default: the shipped record's, :func:`catalog`)
    :param method: baseline (default ``linear``)
    :param turbulence: ``none`` (default) or ``ar1``
    :param rho: lag-one-minute autocorrelation of the turbulence (default 0.43)
    :param sigma_ratio: one-minute over block standard deviation (default 0.65)
    :param base_seed: base of the per-day turbulence seeds (default 0), non-negative
    :param require_direction: every day must have a valid direction (default: when ``settings``
        has ``direction == 'measured'``)
    :return: the days, in the order the specification names them
    :raises DataError: an unknown name, a date outside the record or excluded by the cleaning, a
        malformed CSV or one without a valid day
    """
    synthesis = Synthesis.from_settings(
        settings,
        method=method,
        turbulence=turbulence,
        rho=rho,
        sigma_ratio=sigma_ratio,
        base_seed=base_seed,
        require_direction=require_direction,
    )
    text = str(spec).strip()
    names = {*SET_NAMES, *TEST_PERCENTILES}
    columns = getattr(settings, "columns", "") or None
    path, dates = _csv_and_dates(text)
    if dates is not None and _looks_like_path(path, names):
        cat = user_catalog(path, columns)
        pairs = []
        for day in dates:
            cat.record.require_valid(day, source=cat.source)
            pairs.append((day.isoformat(), day))
    elif _looks_like_path(text, names):
        cat = user_catalog(text, columns)
        pairs = [(d.isoformat(), d) for d in cat.valid_dates]
    else:
        cat = day_catalog if day_catalog is not None else catalog_for(settings)
        if not text:
            raise DataError(f"no days given; {_allowed(cat)}")
        pairs = _named_dates(text, cat)
    return [synthesis.day(cat, day, name=name) for name, day in pairs]


_T = TypeVar("_T")


def _setting(explicit: _T | None, settings: object, attribute: str, default: _T) -> _T:
    value: _T = explicit if explicit is not None else getattr(settings, attribute, default)
    return value


def user_catalog(path: str | Path, columns: str | None = None) -> DayCatalog:
    """A user's CSV loaded and cleaned, as a catalog without test/validation/train split.

    :param path: the CSV file
    :param columns: which header is which column (``data.columns``,
        :func:`~sb3_wsis.data.user_csv.parse_columns`)
    :return: a catalog whose ``valid_dates`` are the file's usable days (its sets are empty)
    :raises DataError: a malformed file, or a file without a single valid day
    """
    frame = load_user_csv(path, columns)
    record = clean_record(frame)
    label = f"user CSV {Path(path).name}"
    if not record.valid_dates:
        first = record.days["reason"].head(3)
        reasons = "; ".join(f"{d.isoformat()}: {r}" for d, r in zip(first.index, first, strict=True))
        raise DataError(f"{path}: no day is complete after cleaning ({len(record.days)} days; {reasons})")
    return DayCatalog(
        record=record, test_days=MappingProxyType({}), validation_days=(), train_days=(), source=label
    )


def split_table(cat: DayCatalog | None = None) -> pd.DataFrame:
    """The test and validation days with their daily mean speeds (the table of ``docs/data.md``).

    :param cat: the catalog (default: the shipped record's)
    :return: one row per day: ``set``, ``name``, ``date``, ``mean_speed`` (m/s)
    """
    cat = cat or catalog()
    rows = [("test", n, d, cat.mean_speed(d)) for n, d in cat.test_days.items()]
    rows += [("validation", d.isoformat(), d, cat.mean_speed(d)) for d in cat.validation_days]
    return pd.DataFrame(rows, columns=["set", "name", "date", "mean_speed"])


__all__ = [
    "SET_NAMES",
    "TEST_PERCENTILES",
    "VALIDATION_PERCENTILES",
    "DayCatalog",
    "Synthesis",
    "SynthesisSettings",
    "WindDay",
    "build_day",
    "catalog",
    "catalog_for",
    "catalog_of",
    "day_seed",
    "resolve_days",
    "split_table",
    "user_catalog",
]
