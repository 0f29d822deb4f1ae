"""The real 10-minute met-mast record shipped with the package.

``met_mast.csv.gz`` holds the hub-height columns of brightwind 2.7.0's MIT-licensed demo record
(2016-01-09 15:30 to 2017-11-23 10:50, 95,629 ten-minute records), raw, as derived by
``scripts/build_met_mast.py``; see ``PROVENANCE.md`` next to it. It is read through
:mod:`importlib.resources`, so it works from an installed wheel and offline.
"""

from __future__ import annotations

import dataclasses
import functools
from importlib import resources

import pandas as pd

from sb3_wsis.data.cleaning import CleanedRecord, clean_record

#: File name of the shipped record inside the ``sb3_wsis.data`` package.
MET_MAST_FILE = "met_mast.csv.gz"
#: How the shipped record is named in messages and in :attr:`WindDay.source`.
MET_MAST_SOURCE = "the met-mast record (brightwind 2.7.0 demo data, 80 m)"
#: Columns of the raw frame, in order: mean speed (m/s), its standard deviation within the
#: 10 minutes (m/s), the redundant anemometer's mean speed (m/s), direction (degrees).
RAW_COLUMNS = ("speed", "speed_std", "speed_backup", "direction")


@functools.lru_cache(maxsize=1)
def _parsed() -> pd.DataFrame:
    with resources.files("sb3_wsis.data").joinpath(MET_MAST_FILE).open("rb") as stream:
        frame = pd.read_csv(stream, compression="gzip", dtype=dict.fromkeys(RAW_COLUMNS, "float64"))
    index = pd.DatetimeIndex(
        pd.to_datetime(frame.pop("timestamp"), format="%Y-%m-%dT%H:%M"), name="timestamp"
    )
    return frame.set_axis(index)[list(RAW_COLUMNS)]


@functools.lru_cache(maxsize=1)
def _cleaned() -> CleanedRecord:
    return clean_record(_parsed())


def load_met_mast() -> pd.DataFrame:
    """The raw shipped record, uncleaned.

    :return: a copy (free to modify) indexed by ``timestamp`` (period start, 10-minute spacing with
        gaps), float columns ``speed`` (m/s, 80 m north boom), ``speed_std`` (m/s),
        ``speed_backup`` (m/s, 80 m south boom, reads 0 when failed) and ``direction`` (degrees,
        78 m vane)
    """
    return _parsed().copy()


def load_cleaned_met_mast() -> CleanedRecord:
    """The shipped record cleaned by :func:`~sb3_wsis.data.cleaning.clean_record` with its defaults.

    Parsed and cleaned once per process (a few tenths of a second), then served from a cache.

    :return: a :class:`~sb3_wsis.data.cleaning.CleanedRecord` whose frames are copies of the cached ones
    """
    cached = _cleaned()
    return dataclasses.replace(cached, frame=cached.frame.copy(), days=cached.days.copy())


def cached_cleaned_met_mast() -> CleanedRecord:
    """The cached cleaned record itself, without copying; read-only by contract.

    :return: the shared :class:`~sb3_wsis.data.cleaning.CleanedRecord`
    """
    return _cleaned()
