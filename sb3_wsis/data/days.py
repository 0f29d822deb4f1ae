"""Named wind days, kept as one import for users and tests: the names now live by job.

``from sb3_wsis.data.days import ...`` keeps working; the package's own modules import from the
new homes:

- :mod:`sb3_wsis.data.wind_day`: :class:`WindDay`, the one day type from the record to the plant;
- :mod:`sb3_wsis.data.split`: :class:`DayCatalog` and the split of a record into test,
  validation and training days (:data:`TEST_PERCENTILES`, :data:`VALIDATION_PERCENTILES`,
  :func:`catalog`, :func:`catalog_of`, :func:`catalog_for`, :func:`user_catalog`,
  :func:`split_table`);
- :mod:`sb3_wsis.data.day_synthesis`: one day of a record as one-minute wind and the seed of its
  turbulence (:func:`build_day`, :class:`Synthesis`, :class:`SynthesisSettings`,
  :func:`day_seed`); the minute-level arithmetic is :mod:`sb3_wsis.data.synthesis`'s;
- :mod:`sb3_wsis.data.day_names`: the day-name language of ``--days`` (:func:`resolve_days`,
  :data:`SET_NAMES`), whose docstring gives the rule by which a text is taken for a CSV path.
"""

from __future__ import annotations

from sb3_wsis.data.day_names import SET_NAMES, resolve_days
from sb3_wsis.data.day_synthesis import Synthesis, SynthesisSettings, build_day, day_seed
from sb3_wsis.data.split import (
    TEST_PERCENTILES,
    VALIDATION_PERCENTILES,
    DayCatalog,
    catalog,
    catalog_for,
    catalog_of,
    split_table,
    user_catalog,
)
from sb3_wsis.data.wind_day import WindDay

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
