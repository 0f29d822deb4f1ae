"""The split of a record into test, validation and training days: :class:`DayCatalog`.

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

A user's record (``data.record``, :func:`catalog_of`) is split by the same rule; a user's CSV
named by ``--days`` is a catalog without a split (:func:`user_catalog`).
"""

from __future__ import annotations

import datetime as dt
import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd

from sb3_wsis.data.cleaning import CleanedRecord, clean_record
from sb3_wsis.data.record import MET_MAST_SOURCE, cached_cleaned_met_mast
from sb3_wsis.data.user_csv import load_user_csv
from sb3_wsis.errors import DataError

#: Test-day names and the percentile of the valid daily means each is nearest to.
TEST_PERCENTILES: Mapping[str, float] = MappingProxyType(
    {"low": 10.0, "moderate-1": 40.0, "moderate-2": 60.0, "high": 90.0}
)
#: Percentiles of the valid daily means the validation days are nearest to.
VALIDATION_PERCENTILES = (15.0, 30.0, 45.0, 55.0, 70.0, 85.0)


@dataclass(frozen=True)
class DayCatalog:
    """The test, validation and training days of a cleaned record.

    Build it with :meth:`from_record`; :func:`catalog` gives the shipped record's.

    :param record: the cleaned record the days come from (shared, read-only)
    :param test_days: the four test days by name, in the order ``low``, ``moderate-1``,
        ``moderate-2``, ``high``
    :param validation_days: the six validation days, in percentile order
    :param train_days: the training pool, in calendar order (some days may lack a valid direction)
    :param source: how the record is named in messages and :attr:`~sb3_wsis.data.wind_day.WindDay.source`
    """

    record: CleanedRecord = field(repr=False)
    test_days: Mapping[str, dt.date]
    validation_days: tuple[dt.date, ...]
    train_days: tuple[dt.date, ...]
    source: str = MET_MAST_SOURCE

    @classmethod
    def from_record(cls, record: CleanedRecord, *, source: str = MET_MAST_SOURCE) -> DayCatalog:
        """Split the valid days of ``record`` by the rule of :mod:`sb3_wsis.data.split`.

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


def catalog_for(settings: object | None) -> DayCatalog:
    """The catalog of a config section's wind record (its ``record`` and ``columns``, the
    environment config's ``data``; none: the shipped record's), :func:`catalog_of`."""
    return catalog_of(getattr(settings, "record", ""), getattr(settings, "columns", ""))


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
    "TEST_PERCENTILES",
    "VALIDATION_PERCENTILES",
    "DayCatalog",
    "catalog",
    "catalog_for",
    "catalog_of",
    "split_table",
    "user_catalog",
]
