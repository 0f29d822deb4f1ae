r"""The day-name language of ``--days`` and :func:`resolve_days`: which days a text names.

A specification, stripped of surrounding white space, is one of:

- **names**: a comma-separated list (white space around an item ignored, case-insensitive) of the
  set keywords ``test`` (the four test days, named ``low`` .. ``high``), ``validation`` and
  ``train``, the test-day names ``low``, ``moderate-1``, ``moderate-2``, ``high``, and dates
  ``YYYY-MM-DD`` of valid days of the record; the days come in the order named;
- **a CSV path**: every valid day of the file, each named by its date;
- **a CSV path with dates**: ``file.csv:YYYY-MM-DD,YYYY-MM-DD``, those days of the file only.

Which one is guessed from the text, by this rule (:func:`_looks_like_path`, in this order):

1. A text that is empty, or whose comma-separated items (stripped, lower-cased) are each a set
   keyword, a test-day name or of the form ``YYYY-MM-DD``, is names, even when a file of that
   name exists (``test``, ``low,2016-05-01``).
2. Any other text is a path when it contains ``/`` or ``\``, or ends (case-insensitive) with
   ``.csv``, ``.csv.gz`` or ``.txt``, or names an existing file (relative to the working
   directory).
3. Anything else is names, so an unknown name gets one message listing what is allowed.

Dates of a file: the text is split at its *last* colon; when the part after it is a
comma-separated list of ``YYYY-MM-DD`` items and the part before it is not empty and is a path
by the rule above, that part is the file and the items its days. Otherwise the whole text goes
through the rule, so a Windows drive letter stays in the path (``C:\data\wind.csv``).

The days are then synthesised to one-minute wind by
:class:`~sb3_wsis.data.day_synthesis.Synthesis`.
"""

from __future__ import annotations

import datetime as dt
import re
from pathlib import Path

from sb3_wsis.data.day_synthesis import Synthesis, SynthesisSettings
from sb3_wsis.data.split import TEST_PERCENTILES, DayCatalog, catalog_for, user_catalog
from sb3_wsis.data.synthesis import Method, Turbulence
from sb3_wsis.data.wind_day import WindDay, as_date
from sb3_wsis.errors import DataError

#: Keywords of :func:`resolve_days` for the three sets.
SET_NAMES = ("test", "validation", "train")

_ISO_DATE = re.compile(r"^\d{4}-\d{2}-\d{2}$")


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
    return path, [as_date(t) for t in tokens]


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
            day = as_date(key)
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


__all__ = ["SET_NAMES", "resolve_days"]
