"""One valid day of a record as one-minute wind, and the seed of its turbulence.

:func:`build_day` cuts a day from a cleaned record (or a :class:`~sb3_wsis.data.split.DayCatalog`)
and synthesises its minutes with :func:`~sb3_wsis.data.synthesis.to_minutes`; :class:`Synthesis`
holds how (baseline, turbulence, seed), read from a config section, and is the one path of every
day an environment plays. The minute-level arithmetic stays in :mod:`sb3_wsis.data.synthesis`,
which the cleaning imports too and so cannot import the catalog this module needs.

Evaluation days must be the same for every controller, turbulence included: :func:`day_seed`
derives each day's generator from a base seed and the date alone (``numpy.random.SeedSequence``),
so the test day ``low`` gets the same one-minute wind whichever controller, process or order asks.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np

from sb3_wsis.data.cleaning import CleanedRecord
from sb3_wsis.data.split import DayCatalog
from sb3_wsis.data.synthesis import DEFAULT_RHO, DEFAULT_SIGMA_RATIO, Method, Turbulence, to_minutes
from sb3_wsis.data.wind_day import WindDay, as_date
from sb3_wsis.errors import ConfigError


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
    return np.random.default_rng(np.random.SeedSequence([int(base_seed), as_date(date).toordinal()]))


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
    day = as_date(date)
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
    """What :func:`~sb3_wsis.data.day_names.resolve_days` reads from a config section (e.g. the
    environment's ``data``)."""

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
    environment plays, fixed (:func:`~sb3_wsis.data.day_names.resolve_days`) or drawn for training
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


_T = TypeVar("_T")


def _setting(explicit: _T | None, settings: object, attribute: str, default: _T) -> _T:
    value: _T = explicit if explicit is not None else getattr(settings, attribute, default)
    return value


__all__ = ["Synthesis", "SynthesisSettings", "build_day", "day_seed"]
