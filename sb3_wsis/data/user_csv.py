"""Reading a user's own wind record from a CSV file.

The file is a comma-separated table with a header row. Recognised columns (header names are
matched case-insensitively, surrounding spaces ignored; other columns are ignored):

========================================  =========================================  =========
column                                    header names                               required
========================================  =========================================  =========
timestamp, start of each period           ``timestamp``, ``time``, ``datetime``      yes
mean wind speed, m/s                      ``speed``, ``wind_speed``, ``ws``          yes
standard deviation of the speed, m/s      ``std``, ``speed_std``, ``sd``             no
mean wind direction, degrees in [0, 360]  ``direction``, ``wind_direction``, ``dir``  no
electricity price, $/MWh, >= 0            ``price``                                  no
========================================  =========================================  =========

Other tools name their columns by quantity, height and boom (brightwind's and data loggers'
``Spd_80mN``, ``Dir_78mS``, ``Spd_80mNStd``; WindPRO/WAsP exports' ``Mean wind speed``,
``Wind direction``); :func:`recognise` maps a header to these columns by those patterns when no
exact name is there, and refuses when several columns could be one quantity (several heights),
naming them. ``columns`` (config key ``data.columns``, ``speed=Spd_50m,direction=Dir_50m``) says
which header is which, whatever the names.

Timestamps are ISO 8601 (``2016-01-09 15:30``, ``2016-01-09T15:30:00``); ones with a UTC offset
are converted to UTC. They must increase strictly with a regular interval of 1, 2, 5, 10, 15, 30
or 60 minutes (inferred from the median spacing); gaps of whole intervals are allowed and left to
the cleaning. An empty cell (or ``nan``, ``na``, ``n/a``) is a missing value, also left to the
cleaning. Anything else that is wrong raises :class:`~sb3_wsis.errors.DataError` with one message
naming the file, the row as a spreadsheet numbers it (the header is row 1) and the column.
"""

from __future__ import annotations

import csv
import gzip
import io
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from sb3_wsis.common.csv_columns import HEADER_NAMES, parse_columns
from sb3_wsis.data.cleaning import ALLOWED_INTERVALS_MINUTES
from sb3_wsis.errors import DataError

#: Patterns of other tools' header names per column (lower case, full match): a quantity, then
#: optionally a height (``80m``, ``_80``) and a boom or sensor tag (``N``, ``S``, ``A``); the
#: standard deviation adds ``std``/``sd``/``stdev``.
_QUANTITY = {
    "timestamp": r"(date[ _/]?time|time[ _]?stamp|date)",
    "speed": r"(spd|ws|wspd|mean[ _]wind[ _]speed|wind[ _]speed|windspeed|speed)",
    "direction": r"(dir|wd|wdir|wind[ _]direction|winddirection|direction)",
}
_SUFFIX = r"([ _]?\d+(\.\d+)?[ _]?m?)?([ _]?[a-z]{1,3}\d?)??([ _]?(m/s|ms|deg|degrees|°))?"
_STD = r"[ _]?(std|sd|stdev|std[ _]?dev)"
#: A statistic of a quantity rather than its mean (a standard deviation, a minimum, a maximum).
_STATISTIC = re.compile(r".*[a-z0-9 _](std|sd|stdev|std[ _]?dev|min|max)")
_PATTERNS = {
    "timestamp": re.compile(_QUANTITY["timestamp"]),
    "speed": re.compile(_QUANTITY["speed"] + _SUFFIX),
    "speed_std": re.compile(_QUANTITY["speed"] + _SUFFIX + _STD),
    "direction": re.compile(_QUANTITY["direction"] + _SUFFIX),
}
#: Cell contents read as a missing value (lower case, after stripping spaces).
MISSING_TOKENS = frozenset({"", "nan", "na", "n/a"})

_UNITS = {"speed": "m/s", "speed_std": "m/s", "direction": "degrees", "price": "$/MWh"}
_TIMESTAMP_EXAMPLE = "ISO 8601, e.g. 2016-01-09 15:30 or 2016-01-09T15:30:00"


def _read_text(path: Path) -> str:
    if not path.exists():
        raise DataError(f"{path}: no such file")
    if not path.is_file():
        raise DataError(f"{path}: is not a file")
    try:
        raw = path.read_bytes()
        if path.suffix == ".gz":
            raw = gzip.decompress(raw)
        return raw.decode("utf-8-sig")
    except (OSError, EOFError) as error:
        raise DataError(f"{path}: cannot be read ({error})") from None
    except UnicodeDecodeError:
        raise DataError(f"{path}: is not a UTF-8 text CSV file") from None


def recognise(header: list[str]) -> dict[str, list[int]]:
    """Positions of the columns other tools' names suggest for each quantity (see the module
    docstring), for the quantities without an exact name."""
    names = [h.strip().lower() for h in header]
    out: dict[str, list[int]] = {}
    for canonical, pattern in _PATTERNS.items():
        hits = [i for i, n in enumerate(names) if pattern.fullmatch(n)]
        if canonical != "speed_std":
            # A standard deviation (or a min/max) column is not the quantity itself.
            hits = [i for i in hits if not _STATISTIC.fullmatch(names[i])]
        if hits:
            out[canonical] = hits
    return out


def _map_header(path: Path, header: list[str], columns: Mapping[str, str] | None = None) -> dict[str, int]:
    """Canonical column -> position in the row, checking required and ambiguous columns.

    ``columns`` names headers explicitly; otherwise the accepted names, then the recognised
    patterns of other tools (:func:`recognise`), each refusing ambiguity.
    """
    names = [h.strip().lower() for h in header]
    found: dict[str, int] = {}
    for canonical, given in (columns or {}).items():
        matches = [i for i, n in enumerate(names) if n == given.strip().lower()]
        if not matches:
            raise DataError(
                f"{path}: row 1: data.columns names '{given}' for the {canonical} column, but the header "
                f"has no such column; it has {[h.strip() for h in header]}"
            )
        found[canonical] = matches[0]
    for canonical, accepted in HEADER_NAMES.items():
        if canonical in found:
            continue
        positions = [i for i, n in enumerate(names) if n in accepted]
        if len(positions) > 1:
            both = " and ".join(f"'{header[i].strip()}'" for i in positions)
            raise DataError(f"{path}: row 1: columns {both} both name the {canonical} column; keep one")
        if positions:
            found[canonical] = positions[0]
    taken = set(found.values())
    for canonical, positions in recognise(header).items():
        free = [i for i in positions if i not in taken]
        if canonical in found or not free:
            continue
        if len(free) > 1:
            listed = ", ".join(f"'{header[i].strip()}'" for i in free)
            example = f"{canonical}={header[free[0]].strip()}"
            raise DataError(
                f"{path}: row 1: columns {listed} could each be the {canonical} column (several "
                f"heights or sensors); choose one with data.columns, e.g. {example}"
            )
        found[canonical] = free[0]
        taken.add(free[0])
    for required in ("timestamp", "speed"):
        if required not in found:
            hint = ""
            if len(header) == 1 and any(sep in header[0] for sep in ";\t"):
                hint = " (the file does not seem to be comma-separated)"
            raise DataError(
                f"{path}: row 1: no {required} column{hint}; the header must name one of "
                f"{', '.join(HEADER_NAMES[required])} (case-insensitive), found {header}; "
                f"or say which column it is with data.columns, e.g. {required}=<header>"
            )
    return found


def _timestamps(path: Path, cells: list[str], rows: np.ndarray, column: str) -> pd.DatetimeIndex:
    parsed = pd.to_datetime(pd.Series(cells, dtype=object), format="ISO8601", errors="coerce", utc=True)
    bad = np.flatnonzero(parsed.isna().to_numpy())
    if bad.size:
        i = bad[0]
        shown = f"'{cells[i]}'" if cells[i].strip() else "an empty cell"
        raise DataError(
            f"{path}: row {rows[i]}, column '{column}': cannot read {shown} as a timestamp "
            f"({_TIMESTAMP_EXAMPLE})"
        )
    return pd.DatetimeIndex(parsed).tz_localize(None)


def _check_order_and_interval(path: Path, index: pd.DatetimeIndex, rows: np.ndarray, column: str) -> None:
    allowed = ", ".join(str(m) for m in ALLOWED_INTERVALS_MINUTES)
    if len(index) < 2:
        raise DataError(f"{path}: needs at least 2 data rows to show its interval ({allowed} minutes)")
    steps = np.diff(index.asi8) * int(pd.Timedelta(1, unit=index.unit).value)
    back = np.flatnonzero(steps <= 0)
    if back.size:
        i = back[0] + 1
        what = "repeats" if steps[back[0]] == 0 else "is earlier than"
        raise DataError(
            f"{path}: row {rows[i]}, column '{column}': {index[i]} {what} the timestamp of "
            f"row {rows[i - 1]}; timestamps must increase strictly"
        )
    minute = 60 * 10**9
    median = int(np.quantile(steps, 0.5, method="lower"))  # an observed spacing, also for 2 steps
    if median % minute or median // minute not in ALLOWED_INTERVALS_MINUTES:
        i = int(np.flatnonzero(steps == median)[0]) + 1
        raise DataError(
            f"{path}: row {rows[i]}, column '{column}': {index[i]} is {median / minute:g} minutes after "
            f"row {rows[i - 1]}, the file's median spacing; the interval must be one of {allowed} minutes"
        )
    off = np.flatnonzero(steps % median)
    if off.size:
        i = off[0] + 1
        raise DataError(
            f"{path}: row {rows[i]}, column '{column}': {index[i]} is {steps[off[0]] / minute:g} "
            f"minutes after row {rows[i - 1]}, not a whole number of the file's "
            f"{median // minute}-minute intervals (gaps are allowed, the interval must be regular)"
        )


def _numbers(path: Path, cells: list[str], rows: np.ndarray, canonical: str, column: str) -> np.ndarray:
    stripped = pd.Series(cells, dtype=object).str.strip()
    missing = stripped.str.lower().isin(MISSING_TOKENS).to_numpy()
    values = pd.to_numeric(stripped.where(~missing), errors="coerce").to_numpy(dtype=float, na_value=np.nan)
    bad = np.flatnonzero(~missing & ~np.isfinite(values))
    if bad.size:
        i = bad[0]
        raise DataError(
            f"{path}: row {rows[i]}, column '{column}': '{cells[i]}' is not a number; "
            f"the {canonical} must be a finite number in {_UNITS[canonical]} "
            f"(or an empty cell for a missing value)"
        )
    limits = {
        "speed": (0.0, np.inf, ">= 0"),
        "speed_std": (0.0, np.inf, ">= 0"),
        "direction": (0.0, 360.0, "in [0, 360]"),
        "price": (0.0, np.inf, ">= 0"),
    }
    low, high, text = limits[canonical]
    outside = np.flatnonzero((values < low) | (values > high))
    if outside.size:
        i = outside[0]
        raise DataError(
            f"{path}: row {rows[i]}, column '{column}': {cells[i].strip()} is out of range; "
            f"the {canonical} must be {text} {_UNITS[canonical]}"
        )
    return values


def load_user_csv(path: str | Path, columns: str | Mapping[str, str] | None = None) -> pd.DataFrame:
    """Read a user's wind record (see :mod:`sb3_wsis.data.user_csv` for the format).

    :param path: the CSV file (``.csv`` or gzip-compressed ``.csv.gz``)
    :param columns: which header is which column (:func:`parse_columns`), for other names
    :return: a raw frame like :func:`sb3_wsis.data.record.load_met_mast`'s: index ``timestamp``
        (period starts), float columns ``speed`` (m/s), ``speed_std`` (m/s, NaN when absent),
        ``direction`` (degrees, NaN when absent) and ``price`` ($/MWh) when the file has one;
        ``attrs['source']`` is the path. Feed it to :func:`~sb3_wsis.data.cleaning.clean_record`.
    :raises DataError: the file is missing, empty or malformed (one message naming row and column)
    """
    path = Path(path)
    text = _read_text(path)
    try:
        records = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as error:
        raise DataError(f"{path}: is not a valid CSV file ({error})") from None
    # A spreadsheet counts every record, blank ones included: row = position + 1.
    numbered = [(n, r) for n, r in enumerate(records, start=1) if any(c.strip() for c in r)]
    if not numbered:
        raise DataError(f"{path}: the file is empty; it needs a header row and data rows")
    header_row, header = numbered[0]
    if header_row != 1:
        raise DataError(f"{path}: row 1 is empty; the first row must be the header")
    positions = _map_header(path, header, parse_columns(columns))
    data = numbered[1:]
    if not data:
        raise DataError(f"{path}: has a header but no data rows")
    width = len(header)
    for n, record in data:
        if len(record) > width and any(c.strip() for c in record[width:]):
            raise DataError(f"{path}: row {n}: has {len(record)} cells but the header has {width} columns")
    rows = np.array([n for n, _ in data])

    def cells(canonical: str) -> list[str]:
        i = positions[canonical]
        return [r[i] if i < len(r) else "" for _, r in data]

    def name(canonical: str) -> str:
        return header[positions[canonical]].strip()

    index = _timestamps(path, cells("timestamp"), rows, name("timestamp"))
    _check_order_and_interval(path, index, rows, name("timestamp"))
    frame = pd.DataFrame(index=pd.DatetimeIndex(index, name="timestamp"))
    for canonical in ("speed", "speed_std", "direction", "price"):
        if canonical in positions:
            frame[canonical] = _numbers(path, cells(canonical), rows, canonical, name(canonical))
        elif canonical != "price":
            frame[canonical] = np.nan
    frame.attrs["source"] = str(path)
    return frame
