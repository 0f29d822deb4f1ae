"""Which days an environment plays.

A :class:`DaySource` is either the training pool (every episode draws a day and fresh
turbulence from the environment's generator: the same seed gives the same episodes) or a fixed
list of days (validation, test, named dates or a user's CSV), each synthesised once with a
turbulence seed derived from the config's ``data.seed`` and the date, so that every controller
sees the very same test day. Either way a day is a :class:`~sb3_wsis.data.wind_day.WindDay`, and an
episode on it is its :meth:`~sb3_wsis.data.wind_day.WindDay.window` from the start minute: the very
object the plant and the controllers read.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sb3_wsis.data.day_names import resolve_days
from sb3_wsis.data.day_synthesis import Synthesis
from sb3_wsis.data.split import catalog_for
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.errors import DataError
from sb3_wsis.system.config import WSISConfig


def apply_data_rules(day: WindDay, config: WSISConfig) -> WindDay:
    """The config's direction rule: the seed keeps the direction fixed along the row."""
    if config.data.direction == "fixed":
        return day.replace(direction=np.full(day.n_minutes, config.data.fixed_direction))
    return day


def to_series(day: WindDay, config: WSISConfig, start: int = 0, minutes: int | None = None) -> WindDay:
    """Deprecated: ``day.window(start, minutes or config.episode.minutes)``
    (:meth:`~sb3_wsis.data.wind_day.WindDay.window`), the episode the plant reads.

    :param day: the day (already under :func:`apply_data_rules`).
    :param config: the config (the episode's length).
    :param start: first minute of the episode.
    :param minutes: episode length (default the config's, capped by the day's end).
    """
    warnings.warn(
        "to_series(day, config, start) is deprecated: use day.window(start, config.episode.minutes)",
        DeprecationWarning,
        stacklevel=2,
    )
    return day.window(start, config.episode.minutes if minutes is None else minutes)


class DaySource:
    """The days of an environment.

    :param config: the system config (synthesis settings, episode length).
    :param days: ``train`` (the training pool, fresh turbulence per episode), ``validation``,
        ``test``, a comma-separated list of day names or ISO dates, a CSV path, or a sequence of
        :class:`WindDay`.
    """

    def __init__(self, config: WSISConfig, days: str | Sequence[WindDay] = "train") -> None:
        self.config = config
        # Names are case-blind everywhere else in the day language (resolve_days): "TRAIN" is
        # the pool too, not the pool's days replayed with one turbulence draw each.
        self.training = isinstance(days, str) and days.strip().lower() == "train"
        self._days: list[WindDay] = []
        if self.training:
            # Read (and for a user's CSV, split) once: every episode draws from it, synthesised
            # as resolve_days synthesises the fixed days (but with the environment's generator).
            cat = self._catalog = catalog_for(config.data)
            self._synthesis = Synthesis.from_settings(config.data)
            # With the measured direction, days of the failed vane cannot be played.
            measured = self._synthesis.require_direction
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
            day = apply_data_rules(self._synthesis.day(self._catalog, date, rng=rng), self.config)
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
