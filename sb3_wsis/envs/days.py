"""Which days an environment plays, and how a day becomes an episode's one-minute series.

A :class:`DaySource` is either the training pool (every episode draws a day and fresh
turbulence from the environment's generator: the same seed gives the same episodes) or a fixed
list of days (validation, test, named dates or a user's CSV), each synthesised once with a
turbulence seed derived from the config's ``data.seed`` and the date, so that every controller
sees the very same test day.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from sb3_wsis.data.days import WindDay, build_day, catalog_of, resolve_days
from sb3_wsis.errors import DataError
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.plant import WindSeries


def apply_data_rules(day: WindDay, config: WSISConfig) -> WindDay:
    """The config's direction rule: the seed keeps the direction fixed along the row."""
    if config.data.direction == "fixed":
        return replace(day, direction=np.full(day.n_minutes, config.data.fixed_direction))
    return day


def to_series(day: WindDay, config: WSISConfig, start: int = 0, minutes: int | None = None) -> WindSeries:
    """The one-minute inputs of an episode on ``day`` from minute ``start``.

    :param day: the day (already under :func:`apply_data_rules`).
    :param config: the config (price when the day has none).
    :param start: first minute of the episode.
    :param minutes: episode length (default the config's, capped by the day's end).
    """
    n = config.episode.minutes if minutes is None else minutes
    stop = min(start + n, day.n_minutes)
    if stop <= start:
        raise DataError(f"day '{day.name}': no minutes left after start minute {start}")
    price = day.price if day.price is not None else np.full(day.n_minutes, config.grid.price)
    ti = day.turbulence_intensity
    return WindSeries(
        speed=np.asarray(day.speed[start:stop], dtype=np.float64),
        direction=np.asarray(day.direction[start:stop], dtype=np.float64),
        price=np.asarray(price[start:stop], dtype=np.float64),
        name=day.name,
        turbulence_intensity=None if ti is None else np.asarray(ti[start:stop], dtype=np.float64),
    )


class DaySource:
    """The days of an environment.

    :param config: the system config (synthesis settings, episode length).
    :param days: ``train`` (the training pool, fresh turbulence per episode), ``validation``,
        ``test``, a comma-separated list of day names or ISO dates, a CSV path, or a sequence of
        :class:`WindDay`.
    """

    def __init__(self, config: WSISConfig, days: str | Sequence[WindDay] = "train") -> None:
        self.config = config
        self.training = isinstance(days, str) and days == "train"
        self._days: list[WindDay] = []
        if self.training:
            # Read (and for a user's CSV, split) once: every episode draws from it.
            cat = self._catalog = catalog_of(config.data.record, config.data.columns)
            # With the measured direction, days of the failed vane cannot be played.
            measured = config.data.direction == "measured"
            self._pool = list(cat.train_days_with_direction if measured else cat.train_days)
            if not self._pool:
                raise DataError("the training pool is empty")
        elif isinstance(days, str):
            self._days = [apply_data_rules(d, config) for d in resolve_days(days, config.data)]
        else:
            self._days = [apply_data_rules(d, config) for d in days]
            if not self._days:
                raise DataError("no days given")
        self._cursor = 0

    @property
    def names(self) -> list[str]:
        """Names of the fixed days (empty for the training pool)."""
        return [d.name for d in self._days]

    def fixed_days(self) -> list[WindDay]:
        """The fixed days, for evaluation.

        :raises DataError: for the training pool, which is drawn from, never played in full.
        """
        if self.training:
            raise DataError(
                f"days 'train': the training pool ({len(self._pool)} days) is for training; evaluate on "
                "test, validation, day names, ISO dates or a CSV"
            )
        return list(self._days)

    def __len__(self) -> int:
        return len(self._pool) if self.training else len(self._days)

    def draw(self, rng: np.random.Generator, options: Mapping[str, Any] | None = None) -> tuple[WindDay, int]:
        """The day and start minute of the next episode.

        ``options`` may hold ``day`` (a name or an index into the fixed days) and ``start``.

        :param rng: the environment's generator (training draws day, start and turbulence).
        :param options: the options of ``reset``.
        """
        options = dict(options or {})
        minutes = self.config.episode.minutes
        if self.training:
            date = self._pool[int(rng.integers(len(self._pool)))]
            data = self.config.data
            day = build_day(
                self._catalog,
                date,
                method=data.interpolation,
                turbulence=data.turbulence,
                rng=rng,
                rho=data.rho,
                sigma_ratio=data.sigma_ratio,
                require_direction=data.direction == "measured",
            )
            day = apply_data_rules(day, self.config)
        else:
            day = self._pick(options.get("day"))
        start = options.get("start")
        if start is None:
            latest = max(day.n_minutes - minutes, 0)
            start = int(rng.integers(latest + 1)) if self.training and self.config.episode.random_start else 0
        if not (isinstance(start, int | np.integer) and 0 <= start < day.n_minutes):
            raise DataError(
                f"reset option 'start': must be a minute in [0, {day.n_minutes - 1}], got {start!r}"
            )
        return day, int(start)

    def get(self, key: str | int) -> WindDay:
        """A fixed day by name or index."""
        if self.training:
            raise DataError("the training pool has no fixed days; pick 'validation', 'test' or names")
        return self._pick(key)

    def _pick(self, key: Any) -> WindDay:
        if key is None:
            day = self._days[self._cursor % len(self._days)]
            self._cursor += 1
            return day
        if isinstance(key, int | np.integer):
            if not 0 <= key < len(self._days):
                raise DataError(f"reset option 'day': index must be in [0, {len(self._days) - 1}], got {key}")
            return self._days[int(key)]
        for day in self._days:
            if day.name == key:
                return day
        raise DataError(f"reset option 'day': unknown day {key!r}; this environment plays {self.names}")


__all__ = ["DaySource", "apply_data_rules", "to_series"]
