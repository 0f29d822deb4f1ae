"""A rich progress bar for training: steps, steps per second and the last evaluation."""

from __future__ import annotations

import time
from types import TracebackType

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


class TrainingProgress:
    """Progress of a training run (a no-op when disabled).

    :param total: the step budget.
    :param start: steps already done (a resumed run).
    :param description: label on the left.
    :param enabled: show it at all.
    :param refresh_seconds: minimum time between updates (keeps the bar off the hot loop).
    """

    def __init__(
        self,
        total: int,
        start: int = 0,
        description: str = "training",
        enabled: bool = True,
        refresh_seconds: float = 0.25,
    ) -> None:
        self.total = int(total)
        self.enabled = enabled
        self.refresh_seconds = refresh_seconds
        self._start_steps = int(start)
        self._steps = int(start)
        self._eval = "-"
        self._progress: Progress | None = None
        self._task: TaskID | None = None
        self._description = description
        self._t0 = time.perf_counter()
        self._last = 0.0

    def __enter__(self) -> TrainingProgress:
        self._t0 = time.perf_counter()
        if self.enabled:
            self._progress = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[rate]} steps/s"),
                TextColumn("eval {task.fields[eval]}"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
            )
            self._progress.start()
            self._task = self._progress.add_task(
                self._description, total=self.total, completed=self._steps, rate="-", eval=self._eval
            )
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.update(self._steps, force=True)
        if self._progress is not None:
            self._progress.stop()

    @property
    def rate(self) -> float:
        """Steps per second since the bar started."""
        elapsed = time.perf_counter() - self._t0
        return (self._steps - self._start_steps) / elapsed if elapsed > 0 else 0.0

    def update(self, steps: int, force: bool = False) -> None:
        """Set the step count (cheap: redraws at most every ``refresh_seconds``)."""
        self._steps = int(steps)
        if self._progress is None or self._task is None:
            return
        now = time.perf_counter()
        if not force and now - self._last < self.refresh_seconds:
            return
        self._last = now
        self._progress.update(self._task, completed=self._steps, rate=f"{self.rate:,.0f}", eval=self._eval)

    def set_eval(self, mean_reward: float) -> None:
        """Show the last evaluation's mean reward."""
        self._eval = f"{mean_reward:,.3f}"
        self.update(self._steps, force=True)
