"""Cleaning of a raw wind record: the rules, and which days survive them.

:func:`clean_record` takes a raw frame (the shipped met-mast record from
:func:`sb3_wsis.data.record.load_met_mast` or a user's file from
:func:`sb3_wsis.data.user_csv.load_user_csv`), puts it on a regular grid, rejects implausible
values, repairs what can be repaired and says, day by day, what could not. The rules, in the order
they run (the counts are those of the shipped record, ``docs/data.md`` gives the commands):

1. **Grid.** The frame is reindexed to a full regular grid from the first calendar day's first
   slot to the last day's last slot; slots without a row are missing (3,011 of 98,640 slots,
   mostly the 2016-05-11 .. 2016-05-31 logger gap and the partial first and last days).
2. **Range.** NaN, negative or absurd values are missing: speed outside [0, 50] m/s, standard
   deviation outside [0, 10] m/s, direction outside [0, 360] degrees (none on the shipped record).
   A backup speed that is not in (0, 50] m/s is unusable: the backup anemometer reads exactly 0
   when it has failed (11,583 records, from 2017-09-04 on).
3. **Stuck sensors.** A value repeated identically for at least one hour (6 records at 10 minutes,
   60 at 1 minute, never fewer than 2) is a frozen sensor or logger, except a calm: the primary
   speed may sit at its calm offset (0.215 m/s on the shipped record, a cup that does not turn)
   for hours in still air. So a
   primary run is rejected only when its value exceeds :data:`CALM_SPEED` (0 records: all 28
   runs of the shipped record, 246 records, are at the calm offset with a zero standard
   deviation). A stuck backup is unusable whatever its value (81 records besides its failure:
   6 icing runs at its own offset, 0.094 m/s).
4. **Stalled primary.** A primary reading at calm level (at most :data:`CALM_SPEED`) with a zero
   standard deviation (the cup did not turn during the period) while the usable backup reads more
   than :data:`CALM_SPEED` is a stalled cup, not a calm: it is rejected (33 records). The
   threshold comes from the record: while the primary is just above its offset
   (0.215 .. 0.6 m/s), the backup reads up to 0.84 m/s more (99th percentile), the normal
   disagreement of two cups near their starting threshold; beyond 1 m/s it is a stall. Calm
   readings below the threshold are kept: below the 3 m/s cut-in they give no power either way.
5. **Repair from the backup.** A missing or rejected primary speed is replaced by the usable
   backup times the median primary/backup ratio measured on the frame itself over records where
   both read at least 3 m/s (1.0076 on the shipped record, 72,479 pairs; 5-95 % range of the ratio
   0.986 .. 1.024); 33 records.
6. **Short gaps.** Remaining runs of missing speeds of at most ``max_gap_records`` records that have
   a usable neighbour on both sides are interpolated linearly in time; longer runs stay missing and
   invalidate their days.
7. **Standard deviation.** A missing standard deviation (also that of every rejected or repaired
   speed) is the day's median turbulence intensity (std / speed over the day's records above
   :data:`CALM_SPEED`) times the speed; a day without such records uses the frame's median, a frame
   without any standard deviation :data:`DEFAULT_TURBULENCE_INTENSITY`.
8. **Direction.** A vane that reads the identical direction for at least one hour (and at least
   :data:`STUCK_MIN_RECORDS` records, so that an hourly record's repeated whole degrees are not
   a failure; the same rule holds for stuck cups) while the median
   speed over that hour exceeds :data:`CALM_SPEED` is stuck (the vane does not move in a calm, so
   calm runs are kept): 15,043 records, nearly all the vane failure from 2017-08-11 02:10 to the
   end of the record. Missing directions are filled by circular interpolation (unwrapped, the
   short way round) for runs of at most ``max_gap_records``; longer gaps stay NaN.
9. **Price** (users' files only): short gaps interpolated linearly like speeds, longer gaps
   invalidate the day.

A day is **valid** (it can be played) when every one of its slots has a speed (and a price when the
frame has prices) after repair and at most ``max_repaired_share`` of its speeds (10 % by default:
14 of 144 ten-minute records) were repaired. Its direction is judged separately
(``direction_valid``: every slot has a direction after repair), because the seed, and the default
configuration, keep the direction fixed: excluding the 105 otherwise complete days of the vane
failure would throw away a sixth of the record for a quantity that is not used. Consumers that use
the measured direction must ask for ``direction_valid`` days (see
:attr:`sb3_wsis.data.split.DayCatalog.train_days_with_direction`). Every excluded day stays in
:attr:`CleanedRecord.days` with the reason; nothing is dropped silently.
"""

from __future__ import annotations

import datetime as dt
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pandas as pd

from sb3_wsis.data.synthesis import wrap_degrees
from sb3_wsis.errors import DataError

#: Sampling intervals a record may have, minutes.
ALLOWED_INTERVALS_MINUTES = (1, 2, 5, 10, 15, 30, 60)
#: Largest plausible mean speed, m/s.
MAX_SPEED = 50.0
#: Largest plausible standard deviation of the speed within a period, m/s.
MAX_SPEED_STD = 10.0
#: Speeds at or below this are calms, where two cups legitimately disagree, m/s.
CALM_SPEED = 1.0
#: A value repeated identically for this long is a stuck sensor, minutes.
STUCK_MINUTES = 60
#: ... and for at least this many records: a coarse record repeats a value by chance (hourly
#: reanalysis gives whole degrees, so two equal hours are common), ten-minute data is unchanged.
STUCK_MIN_RECORDS = 6
#: The primary/backup ratio is measured where both read at least this, m/s (above cut-in).
RATIO_MIN_SPEED = 3.0
#: Fewest primary/backup pairs needed to trust the measured ratio.
RATIO_MIN_PAIRS = 144
#: Median turbulence intensity (std / speed, speeds above :data:`CALM_SPEED`) of the shipped record,
#: used for frames that have no standard deviation at all, dimensionless.
DEFAULT_TURBULENCE_INTENSITY = 0.133
#: Default largest share of a day's speeds that may be repaired.
MAX_REPAIRED_SHARE = 0.10

MINUTES_PER_DAY = 1440

# Causes of an unusable speed, in the order they are reported.
_CAUSES = ("no data", "NaN or out of range", "stuck", "stalled")


@dataclass(frozen=True)
class CleanedRecord:
    """A record on a regular grid after cleaning, and the verdict on each calendar day.

    Treat the frames as read-only: :func:`sb3_wsis.data.record.load_cleaned_met_mast` hands out
    copies, but a :class:`~sb3_wsis.data.split.DayCatalog` shares the instance it was built from.

    :param frame: one row per grid slot (index ``timestamp``, the period start), columns ``speed``
        (m/s), ``speed_std`` (m/s), ``direction`` (degrees in [0, 360)), ``repaired`` (bool, the
        speed was repaired) and ``price`` ($/MWh) when the input had one. Slots of invalid days may
        hold NaN.
    :param days: one row per calendar day (index ``date``, :class:`datetime.date`), columns
        ``n_records`` (slots with a usable speed after repair), ``n_repaired`` (of which repaired),
        ``valid`` (bool), ``reason`` (why the day is excluded, ``''`` when valid), ``mean_speed``
        (mean of the usable speeds, m/s), ``direction_valid`` (bool, every slot has a direction)
        and ``direction_reason`` (``''`` when the direction is valid).
    :param interval_minutes: grid spacing, minutes
    :param backup_ratio: median primary/backup speed ratio used for repairs, ``None`` when the
        frame has no usable backup
    :param rule_counts: number of grid slots each rule touched
    :param max_gap_records: longest interpolated gap, records
    :param max_repaired_share: largest repaired share of a valid day, in [0, 1]
    """

    frame: pd.DataFrame
    days: pd.DataFrame
    interval_minutes: int
    backup_ratio: float | None
    rule_counts: Mapping[str, int]
    max_gap_records: int
    max_repaired_share: float

    @property
    def records_per_day(self) -> int:
        """Grid slots per calendar day."""
        return MINUTES_PER_DAY // self.interval_minutes

    @property
    def valid_dates(self) -> list[dt.date]:
        """The valid days, in calendar order."""
        return list(self.days.index[self.days["valid"].to_numpy()])

    @property
    def direction_dates(self) -> list[dt.date]:
        """The valid days whose direction is valid too, in calendar order."""
        both = self.days["valid"].to_numpy() & self.days["direction_valid"].to_numpy()
        return list(self.days.index[both])

    @property
    def first_date(self) -> dt.date:
        """First calendar day of the record."""
        first: dt.date = self.days.index[0]
        return first

    @property
    def last_date(self) -> dt.date:
        """Last calendar day of the record."""
        last: dt.date = self.days.index[-1]
        return last

    def require_valid(self, date: dt.date, *, source: str = "the record", direction: bool = False) -> None:
        """Raise unless ``date`` is a valid day of the record.

        :param date: calendar day
        :param source: how to name the record in the message
        :param direction: require a valid direction as well
        :raises DataError: the day is outside the record or was excluded by the cleaning
        """
        if date not in self.days.index:
            raise DataError(
                f"day {date.isoformat()} is not in {source}, which covers "
                f"{self.first_date.isoformat()} to {self.last_date.isoformat()}"
            )
        row = self.days.loc[date]
        if not row["valid"]:
            raise DataError(
                f"day {date.isoformat()} of {source} was excluded by the cleaning: {row['reason']}"
            )
        if direction and not row["direction_valid"]:
            raise DataError(
                f"day {date.isoformat()} of {source} has no usable direction ({row['direction_reason']}); "
                f"choose another day or keep the direction fixed"
            )

    def day_frame(self, date: dt.date, *, source: str = "the record") -> pd.DataFrame:
        """The cleaned slots of one valid day.

        :param date: calendar day
        :param source: how to name the record in an error message
        :return: ``records_per_day`` rows of :attr:`frame`
        :raises DataError: the day is outside the record or was excluded
        """
        self.require_valid(date, source=source)
        start = pd.Timestamp(date) + self._grid_offset()
        return self.frame.loc[start : start + pd.Timedelta(days=1) - pd.Timedelta(minutes=1)]

    def _grid_offset(self) -> pd.Timedelta:
        first: pd.Timestamp = self.frame.index[0]
        return first - first.normalize()


def infer_interval_minutes(index: pd.DatetimeIndex, *, source: str = "the record") -> int:
    """The regular spacing of a sorted, duplicate-free index, which may have gaps.

    :param index: timestamps (period starts)
    :param source: how to name the data in an error message
    :return: the spacing, one of :data:`ALLOWED_INTERVALS_MINUTES`, minutes
    :raises DataError: fewer than two timestamps, or an unsupported or irregular spacing
    """
    allowed = ", ".join(str(m) for m in ALLOWED_INTERVALS_MINUTES)
    if len(index) < 2:
        raise DataError(f"{source} needs at least two timestamps to show its interval ({allowed} minutes)")
    steps = np.diff(index.asi8) * _ns_per_unit(index)
    median = int(np.quantile(steps, 0.5, method="lower"))  # an observed spacing, also for 2 steps
    minute = 60 * 10**9
    if median % minute or median // minute not in ALLOWED_INTERVALS_MINUTES:
        raise DataError(
            f"{source} has a median spacing of {median / minute:g} minutes; "
            f"the interval must be one of {allowed} minutes"
        )
    off_grid = np.flatnonzero(steps % median != 0)
    if off_grid.size:
        at = index[off_grid[0] + 1]
        raise DataError(
            f"{source} is irregular: {at} is not on its {median // minute}-minute grid "
            f"(gaps are allowed, but every timestamp must be a whole number of intervals "
            f"after the previous one)"
        )
    median //= minute
    return int(median)


def _ns_per_unit(index: pd.DatetimeIndex) -> int:
    # pandas 3 may store datetimes in s, ms, us or ns; asi8 counts in that unit.
    return int(pd.Timedelta(1, unit=index.unit).value)


def _run_lengths(values: np.ndarray) -> np.ndarray:
    """Length of the run of identical consecutive finite values each element belongs to.

    :param values: 1-D array; NaN never joins a run
    :return: integer array of the same shape (NaN elements get 1)
    """
    if values.size == 0:
        return np.zeros(0, dtype=int)
    same = (values[1:] == values[:-1]) & np.isfinite(values[1:])
    run_id = np.concatenate(([0], np.cumsum(~same)))
    return np.bincount(run_id)[run_id]


def _true_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts and lengths of the runs of ``True`` in a boolean array."""
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    edges = np.diff(padded)
    starts = np.flatnonzero(edges == 1)
    return starts, np.flatnonzero(edges == -1) - starts


def _short_interior_gaps(missing: np.ndarray, max_gap: int) -> np.ndarray:
    """Mask of missing elements in runs of at most ``max_gap`` with a known value on both sides."""
    fill = np.zeros_like(missing)
    starts, lengths = _true_runs(missing)
    ok = (lengths <= max_gap) & (starts > 0) & (starts + lengths < missing.size)
    for start, length in zip(starts[ok], lengths[ok], strict=True):
        fill[start : start + length] = True
    return fill


def _interpolate(values: np.ndarray, fill: np.ndarray) -> np.ndarray:
    """Linear interpolation in time (equally spaced slots) of the elements selected by ``fill``."""
    out = values.copy()
    known = np.flatnonzero(np.isfinite(values))
    targets = np.flatnonzero(fill)
    if targets.size and known.size:
        out[targets] = np.interp(targets, known, values[known])
    return out


def circular_interpolate(directions: np.ndarray, fill: np.ndarray) -> np.ndarray:
    """Fill selected directions by interpolating the unwrapped neighbours, the short way round.

    :param directions: directions, NaN where unknown, degrees
    :param fill: mask of the elements to fill (each must have known neighbours on both sides)
    :return: a copy with the selected elements filled, everything in [0, 360) degrees
    """
    out = wrap_degrees(directions)
    known = np.flatnonzero(np.isfinite(directions))
    targets = np.flatnonzero(fill)
    if targets.size and known.size:
        unwrapped = np.unwrap(directions[known], period=360.0)
        out[targets] = wrap_degrees(np.interp(targets, known, unwrapped))
    return out


def _full_grid(index: pd.DatetimeIndex, interval: int) -> pd.DatetimeIndex:
    """Every slot of every calendar day touched by ``index``, keeping its phase within the interval."""
    step = pd.Timedelta(minutes=interval)
    first, last = index[0], index[-1]
    phase = (first - first.normalize()) % step
    start = first.normalize() + phase
    end = last.normalize() + pd.Timedelta(days=1) - step + phase
    return pd.date_range(start, end, freq=step, name="timestamp", unit=index.unit)


def _column(frame: pd.DataFrame, name: str) -> np.ndarray:
    if name not in frame:
        return np.full(len(frame), np.nan)
    return pd.to_numeric(frame[name], errors="coerce").to_numpy(dtype=float, na_value=np.nan)


def _validate_frame(frame: pd.DataFrame) -> pd.DatetimeIndex:
    if not isinstance(frame.index, pd.DatetimeIndex):
        raise DataError("a wind record needs a DatetimeIndex of period starts (the timestamp column)")
    if "speed" not in frame:
        raise DataError(f"a wind record needs a 'speed' column; it has {list(frame.columns)}")
    index = frame.index
    if index.tz is not None:
        index = index.tz_convert("UTC").tz_localize(None)
    if index.hasnans:
        raise DataError("a wind record's timestamps must not be missing (NaT)")
    if not index.is_monotonic_increasing or index.has_duplicates:
        raise DataError("a wind record's timestamps must be strictly increasing (sorted, no duplicates)")
    return index


def clean_record(
    frame: pd.DataFrame,
    *,
    max_gap_records: int = 3,
    max_repaired_share: float = MAX_REPAIRED_SHARE,
) -> CleanedRecord:
    """Put a raw wind record on a regular grid, reject implausible values, repair what can be repaired.

    The rules are listed, with what they touch on the shipped record, in the docstring of
    :mod:`sb3_wsis.data.cleaning` and in ``docs/data.md``.

    :param frame: raw record: a sorted :class:`pandas.DatetimeIndex` of period starts on a regular
        grid (gaps allowed) with a ``speed`` column (m/s) and optionally ``speed_std`` (m/s),
        ``speed_backup`` (a redundant anemometer, m/s), ``direction`` (degrees) and ``price`` ($/MWh)
    :param max_gap_records: longest run of missing values that is interpolated, records
    :param max_repaired_share: largest share of a valid day's speeds that may be repaired, in [0, 1]
    :return: the cleaned grid and the verdict on every calendar day
    :raises DataError: the frame has no timestamps, no speed column or an irregular grid
    """
    if max_gap_records < 0:
        raise DataError(f"max_gap_records must be >= 0, got {max_gap_records}")
    if not 0.0 <= max_repaired_share <= 1.0:
        raise DataError(f"max_repaired_share must be in [0, 1], got {max_repaired_share}")
    index = _validate_frame(frame)
    interval = infer_interval_minutes(index)
    grid = _full_grid(index, interval)
    raw = frame.set_axis(index).reindex(grid)
    absent = ~grid.isin(index)
    stuck_records = max(STUCK_MINUTES // interval, STUCK_MIN_RECORDS)
    counts: dict[str, int] = {"grid slots": len(grid), "slots without a row": int(absent.sum())}

    speed = _column(raw, "speed")
    std = _column(raw, "speed_std")
    backup = _column(raw, "speed_backup")
    direction = _column(raw, "direction")
    has_backup = "speed_backup" in frame and bool(np.isfinite(backup).any())
    has_price = "price" in frame

    cause = np.full(len(grid), "", dtype=object)
    cause[absent] = "no data"

    # Rule 2: ranges. Comparisons with NaN are False, so NaN lands in the "bad" masks below.
    bad_speed = ~((speed >= 0.0) & (speed <= MAX_SPEED)) & ~absent
    cause[bad_speed] = "NaN or out of range"
    counts["speed out of range"] = int(bad_speed.sum())
    bad_std = ~((std >= 0.0) & (std <= MAX_SPEED_STD)) & np.isfinite(std)
    counts["std out of range"] = int(bad_std.sum())
    bad_direction = ~((direction >= 0.0) & (direction <= 360.0)) & np.isfinite(direction)
    counts["direction out of range"] = int(bad_direction.sum())
    speed = np.where(bad_speed, np.nan, speed)
    std = np.where(bad_std, np.nan, std)
    direction = np.where(bad_direction, np.nan, direction)

    backup_ok = (backup > 0.0) & (backup <= MAX_SPEED)
    counts["backup unusable (zero, NaN or out of range)"] = (
        int((~backup_ok & ~absent).sum()) if has_backup else 0
    )
    backup_stuck = backup_ok & (_run_lengths(np.where(backup_ok, backup, np.nan)) >= stuck_records)
    counts["backup stuck"] = int(backup_stuck.sum())
    backup_ok &= ~backup_stuck

    # Rule 3: a primary frozen above calm level.
    runs = _run_lengths(speed)
    stuck = (runs >= stuck_records) & (speed > CALM_SPEED)
    cause[stuck] = "stuck"
    counts["primary stuck"] = int(stuck.sum())

    # Rule 4: a cup that did not turn while the backup saw wind.
    not_turning = (std == 0.0) | (runs >= stuck_records)
    stalled = (speed <= CALM_SPEED) & not_turning & backup_ok & (backup > CALM_SPEED)
    cause[stalled] = "stalled"
    counts["primary stalled"] = int(stalled.sum())

    rejected = stuck | stalled
    speed = np.where(rejected, np.nan, speed)
    std = np.where(rejected, np.nan, std)

    # Rule 5: repair from the backup, scaled by the ratio measured on this frame.
    ratio = _backup_ratio(speed, backup, backup_ok)
    missing = np.isnan(speed)
    from_backup = missing & backup_ok if ratio is not None else np.zeros_like(missing)
    speed = np.where(from_backup, backup * (ratio or 1.0), speed)
    counts["speed from backup"] = int(from_backup.sum())

    # Rule 6: short gaps.
    gap_fill = _short_interior_gaps(np.isnan(speed), max_gap_records)
    speed = _interpolate(speed, gap_fill)
    counts["speed interpolated"] = int(gap_fill.sum())
    repaired = from_backup | gap_fill
    speed_missing = np.isnan(speed)
    counts["speed unrepaired"] = int(speed_missing.sum())

    day_code = _day_codes(grid)
    # Rule 7: standard deviation from the day's turbulence intensity.
    std_missing = np.isnan(std) & ~speed_missing
    std = np.where(std_missing, _day_turbulence_intensity(std, speed, day_code) * speed, std)
    counts["std from turbulence intensity"] = int(std_missing.sum())

    # Rule 8: direction.
    direction, direction_missing = _clean_direction(direction, speed, stuck_records, max_gap_records, counts)

    columns: dict[str, np.ndarray] = {
        "speed": speed,
        "speed_std": std,
        "direction": direction,
        "repaired": repaired,
    }
    price_missing = np.zeros(len(grid), dtype=bool)
    if has_price:
        price = _column(raw, "price")
        price_fill = _short_interior_gaps(np.isnan(price), max_gap_records)
        columns["price"] = _interpolate(price, price_fill)
        price_missing = np.isnan(columns["price"])
        counts["price interpolated"] = int(price_fill.sum())
        counts["price unrepaired"] = int(price_missing.sum())

    cleaned = pd.DataFrame(columns, index=grid)
    cause[~speed_missing] = ""
    days = _judge_days(
        grid,
        day_code,
        speed=speed,
        repaired=repaired,
        cause=cause,
        absent=absent,
        direction_missing=direction_missing,
        price_missing=price_missing,
        records_per_day=MINUTES_PER_DAY // interval,
        max_gap_records=max_gap_records,
        max_repaired_share=max_repaired_share,
    )
    counts["valid days"] = int(days["valid"].sum())
    counts["invalid days"] = int((~days["valid"]).sum())
    counts["valid days without a valid direction"] = int((days["valid"] & ~days["direction_valid"]).sum())
    return CleanedRecord(
        frame=cleaned,
        days=days,
        interval_minutes=interval,
        backup_ratio=ratio,
        rule_counts=MappingProxyType(counts),
        max_gap_records=max_gap_records,
        max_repaired_share=max_repaired_share,
    )


def _backup_ratio(speed: np.ndarray, backup: np.ndarray, backup_ok: np.ndarray) -> float | None:
    """Median primary/backup ratio where both are trustworthy and above cut-in, ``None`` if too few."""
    pairs = backup_ok & (speed >= RATIO_MIN_SPEED) & (backup >= RATIO_MIN_SPEED)
    if pairs.sum() < RATIO_MIN_PAIRS:
        return None
    return float(np.median(speed[pairs] / backup[pairs]))


def _day_codes(grid: pd.DatetimeIndex) -> np.ndarray:
    """0-based calendar-day number of every slot."""
    days = grid.normalize()
    return ((days - days[0]) // pd.Timedelta(days=1)).to_numpy(dtype=np.int64)


def _day_turbulence_intensity(std: np.ndarray, speed: np.ndarray, day_code: np.ndarray) -> np.ndarray:
    """Per slot, the median std/speed of its day (above calm), else of the frame, else the default."""
    usable = np.isfinite(std) & (speed > CALM_SPEED)
    intensity = pd.Series(np.where(usable, std / np.where(usable, speed, 1.0), np.nan))
    if not usable.any() and std.size:
        # Silently borrowing another site's turbulence would give wrong one-minute ramps.
        warnings.warn(
            "the wind record has no usable standard deviation of the speed: every slot gets the "
            f"shipped record's median turbulence intensity {DEFAULT_TURBULENCE_INTENSITY:g}; add a "
            "speed_std column (std, speed_std or sd) for the site's own, or set "
            "data.turbulence: none for no one-minute turbulence",
            UserWarning,
            stacklevel=2,
        )
    frame_median = float(intensity.median()) if usable.any() else DEFAULT_TURBULENCE_INTENSITY
    per_day = intensity.groupby(day_code).median().to_numpy()
    per_slot = per_day[day_code]
    return np.where(np.isnan(per_slot), frame_median, per_slot)


def _clean_direction(
    direction: np.ndarray,
    speed: np.ndarray,
    stuck_records: int,
    max_gap_records: int,
    counts: dict[str, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Reject a vane stuck while the wind blows, fill short gaps circularly.

    :return: the directions in [0, 360) degrees (NaN where unrepaired) and the mask of unrepaired slots
    """
    runs = _run_lengths(direction)
    in_run = runs >= stuck_records
    stuck = np.zeros_like(in_run)
    if in_run.any():
        same = (direction[1:] != direction[:-1]) | ~np.isfinite(direction[1:])
        run_id = np.concatenate(([0], np.cumsum(same)))
        median_speed = pd.Series(speed).groupby(run_id).transform("median").to_numpy()
        stuck = in_run & (median_speed > CALM_SPEED)
    counts["direction stuck"] = int(stuck.sum())
    direction = np.where(stuck, np.nan, direction)
    fill = _short_interior_gaps(np.isnan(direction), max_gap_records)
    counts["direction interpolated"] = int(fill.sum())
    direction = circular_interpolate(direction, fill)
    missing = np.isnan(direction)
    counts["direction unrepaired"] = int(missing.sum())
    return direction, missing


def _judge_days(
    grid: pd.DatetimeIndex,
    day_code: np.ndarray,
    *,
    speed: np.ndarray,
    repaired: np.ndarray,
    cause: np.ndarray,
    absent: np.ndarray,
    direction_missing: np.ndarray,
    price_missing: np.ndarray,
    records_per_day: int,
    max_gap_records: int,
    max_repaired_share: float,
) -> pd.DataFrame:
    """The per-day table of :class:`CleanedRecord`."""
    n_days = int(day_code[-1]) + 1

    def per_day(weights: np.ndarray) -> np.ndarray:
        return np.bincount(day_code, weights=weights, minlength=n_days)

    usable = np.isfinite(speed)
    n_records = per_day(usable).astype(int)
    n_repaired = per_day(repaired & usable).astype(int)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_speed = per_day(np.where(usable, speed, 0.0)) / n_records
    n_absent = per_day(absent).astype(int)
    n_direction = per_day(direction_missing).astype(int)
    # Slots without a row are reported as missing speeds already.
    n_price = per_day(price_missing & ~absent).astype(int)
    by_cause = {c: per_day(cause == c).astype(int) for c in _CAUSES}
    limit = int(np.floor(max_repaired_share * records_per_day + 1e-9))
    reasons, direction_reasons = [], []
    for day in range(n_days):
        problems = []
        if n_absent[day] == records_per_day:
            problems.append("no data on this day")
        elif n_records[day] < records_per_day:
            detail = ", ".join(f"{c} {by_cause[c][day]}" for c in _CAUSES if by_cause[c][day])
            problems.append(
                f"speed unusable in {records_per_day - n_records[day]} of {records_per_day} records "
                f"({detail}), not repairable from the backup nor by interpolating a gap of at most "
                f"{max_gap_records} records"
            )
        if n_repaired[day] > limit:
            problems.append(
                f"{n_repaired[day]} of {records_per_day} speeds repaired, more than "
                f"{max_repaired_share:.0%} ({limit})"
            )
        if n_price[day]:
            problems.append(f"price missing in {n_price[day]} of the records that have a row")
        reasons.append("; ".join(problems))
        if n_absent[day] == records_per_day:
            direction_reasons.append("no data on this day")
        elif n_direction[day] == records_per_day:
            direction_reasons.append("no direction in any record")
        elif n_direction[day]:
            direction_reasons.append(
                f"direction unusable in {n_direction[day]} of {records_per_day} records "
                f"(vane stuck, no data or a gap longer than {max_gap_records} records)"
            )
        else:
            direction_reasons.append("")
    start = grid[0].normalize()
    dates = pd.Index([d.date() for d in pd.date_range(start, periods=n_days, freq="D")], name="date")
    return pd.DataFrame(
        {
            "n_records": n_records,
            "n_repaired": n_repaired,
            "valid": np.array([r == "" for r in reasons]),
            "reason": reasons,
            "mean_speed": mean_speed,
            "direction_valid": np.array([r == "" for r in direction_reasons]),
            "direction_reason": direction_reasons,
        },
        index=dates,
    )
