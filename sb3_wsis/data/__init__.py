"""Real wind data: the shipped met-mast record, its cleaning, users' CSV files, minute synthesis, days.

- :func:`load_met_mast`: the raw 10-minute record (brightwind 2.7.0 demo data, MIT, see
  ``PROVENANCE.md``); :func:`load_cleaned_met_mast`: the same after :func:`clean_record`.
- :func:`load_user_csv`: a user's record in the same raw format.
- :func:`to_minutes`: 10-minute (block) statistics to one-minute wind.
- :class:`WindDay` (``wind_day.py``): one-minute wind of a day, the one day type from the record
  to the plant (:class:`CleanedRecord` is the whole cleaned record, at its own interval, that the
  days are cut from).
- :class:`DayCatalog`, :func:`catalog` (``split.py``): the test, validation and training days.
- :func:`build_day`, :class:`Synthesis`, :func:`day_seed` (``day_synthesis.py``): one day of the
  record as one-minute wind, its turbulence seeded by the date.
- :func:`resolve_days` (``day_names.py``): the days a ``--days`` text names.
- ``days.py``: all of the four above under one name, for users and tests.

``docs/data.md`` documents the rules and the numbers they give on the shipped record.
"""

from __future__ import annotations

from sb3_wsis.data.cleaning import CleanedRecord, clean_record
from sb3_wsis.data.day_names import resolve_days
from sb3_wsis.data.day_synthesis import Synthesis, build_day, day_seed
from sb3_wsis.data.record import load_cleaned_met_mast, load_met_mast
from sb3_wsis.data.split import DayCatalog, catalog, split_table, user_catalog
from sb3_wsis.data.synthesis import to_minutes
from sb3_wsis.data.user_csv import load_user_csv
from sb3_wsis.data.wind_day import WindDay

__all__ = [
    "CleanedRecord",
    "DayCatalog",
    "Synthesis",
    "WindDay",
    "build_day",
    "catalog",
    "clean_record",
    "day_seed",
    "load_cleaned_met_mast",
    "load_met_mast",
    "load_user_csv",
    "resolve_days",
    "split_table",
    "to_minutes",
    "user_catalog",
]
