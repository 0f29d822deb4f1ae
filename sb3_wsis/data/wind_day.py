"""The one day type from the record to the plant: :class:`WindDay`, a day (or any stretch) of
one-minute wind, and :func:`as_date`, how a day's date is read.

:func:`~sb3_wsis.data.day_synthesis.build_day` makes a day from a record,
:func:`~sb3_wsis.data.day_names.resolve_days` the days a specification names; the environments,
the plant and the controllers read it (``docs/data.md``, "Days for the environments").
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.errors import DataError


@dataclass(frozen=True, eq=False)
class WindDay:
    """One day (or any stretch) of one-minute wind: the one type from the record to the plant.

    :func:`~sb3_wsis.data.day_synthesis.build_day` and :func:`~sb3_wsis.data.day_names.resolve_days`
    make it from a record, an environment plays it
    (:class:`~sb3_wsis.envs.days.DaySource`), an episode is a :meth:`window` of it, and the
    plant and the controllers read that window (:class:`~sb3_wsis.system.plant.Plant`,
    :class:`~sb3_wsis.controllers.base.EpisodeContext`). The arrays are stored as read-only
    float64 copies.

    :param name: how the day is called (``low``, ``2016-05-01``, ...)
    :param date: calendar day, ``None`` for a synthetic sequence
    :param speed: one-minute mean speed at hub height, m/s
    :param direction: one-minute mean direction, degrees in [0, 360) (NaN throughout when the
        source has no direction)
    :param price: electricity price of each minute, $/MWh, from a user's CSV; ``None`` when the
        source has none (the config's constant price applies: :meth:`prices`)
    :param source: where the wind comes from and how it was synthesised
    :param turbulence_intensity: the record's turbulence intensity of each minute: the speed
        standard deviation over the mean speed of the record period holding the minute
        (``inf`` for a period of mean speed 0), ``None`` for a day not from a record; what the
        PyWake plant reads with ``plant.ambient_ti: record``
    """

    name: str
    date: dt.date | None
    speed: NDArray[np.float64]
    direction: NDArray[np.float64]
    price: NDArray[np.float64] | None
    source: str
    turbulence_intensity: np.ndarray | None = None

    def __post_init__(self) -> None:
        arrays = {"speed": self.speed, "direction": self.direction}
        if self.price is not None:
            arrays["price"] = self.price
        if self.turbulence_intensity is not None:
            arrays["turbulence_intensity"] = self.turbulence_intensity
        for key, value in arrays.items():
            array = np.array(value, dtype=float)
            if array.ndim != 1 or array.size != np.size(self.speed):
                raise DataError(f"day '{self.name}': {key} must be 1-D with one value per minute")
            array.flags.writeable = False
            object.__setattr__(self, key, array)

    @property
    def n_minutes(self) -> int:
        """Number of minutes in the day."""
        return int(self.speed.size)

    def __len__(self) -> int:
        return self.n_minutes

    def prices(self, default: float) -> NDArray[np.float64]:
        """The price of every minute ($/MWh): the day's own, else ``default`` throughout.

        :param default: the constant price of a day without one (the config's ``grid.price``)
        """
        return self.price if self.price is not None else np.full(self.n_minutes, float(default))

    def window(self, start: int = 0, minutes: int | None = None) -> WindDay:
        """The minutes ``start .. start + minutes - 1`` of the day (an episode), cut at its end.

        The window keeps the day's name, date and source; the whole day is the day itself.

        :param start: first minute
        :param minutes: length (default: to the day's end)
        :raises DataError: no minute is left after ``start``
        """
        stop = self.n_minutes if minutes is None else min(start + minutes, self.n_minutes)
        if stop <= start:
            raise DataError(f"day '{self.name}': no minutes left after start minute {start}")
        if start == 0 and stop == self.n_minutes:
            return self
        ti = self.turbulence_intensity
        return self.replace(
            speed=self.speed[start:stop],
            direction=self.direction[start:stop],
            price=None if self.price is None else self.price[start:stop],
            turbulence_intensity=None if ti is None else ti[start:stop],
        )

    def replace(self, **changes: Any) -> WindDay:
        """A :class:`WindDay` with some fields changed (:func:`dataclasses.replace`, always of
        this class: a subclass's own constructor may take other arguments)."""
        values = {f.name: getattr(self, f.name) for f in fields(WindDay)}
        return WindDay(**{**values, **changes})


def as_date(value: dt.date | str) -> dt.date:
    """The calendar day of a date, a datetime or ``YYYY-MM-DD`` text.

    :raises DataError: text that is not an ISO date
    """
    if isinstance(value, dt.datetime):
        return value.date()
    if isinstance(value, dt.date):
        return value
    try:
        return dt.date.fromisoformat(str(value))
    except ValueError:
        raise DataError(f"day '{value}' is not a calendar date; write it as YYYY-MM-DD") from None


__all__ = ["WindDay", "as_date"]
