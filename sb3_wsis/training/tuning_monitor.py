"""What ``wsis tune`` shows while it runs: the study as its storage holds it.

:class:`StudyMonitor` reads the study from the storage every ``interval`` seconds, in a thread of
the command's process, so it sees every trial of the study, those of the other machines too:

- one line per trial that finishes (complete with its score, pruned at which evaluation, failed
  with why);
- a rich progress display: this command's trials, the study's counts and best score, and a bar
  of steps for each trial a local worker trains (the workers write their step counts on a
  shared :class:`~sb3_wsis.training.tuning_trials.SlotBoard`);
- ``best.yml`` rewritten (atomically) whenever the best trial changes, so a stopped command
  leaves the best config found so far.
"""

from __future__ import annotations

import threading
from collections import Counter
from types import TracebackType

import optuna
from optuna.study import Study
from optuna.trial import FrozenTrial, TrialState
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn, TimeElapsedColumn
from rich.table import Table

from sb3_wsis.training.tuning import MAX_RETRY, Plan, open_storage, quiet_optuna
from sb3_wsis.training.tuning_trials import SlotBoard, write_best_config

#: States of a trial that will not change any more.
FINISHED = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL)


def _value(value: float | None) -> str:
    return "-" if value is None else f"{value:,.2f} $"


def describe(trial: FrozenTrial) -> str:
    """One line on a finished trial."""
    where = trial.user_attrs.get("host", "?")
    base = ", the base config's values" if trial.user_attrs.get("base") else ""
    if trial.state == TrialState.COMPLETE:
        return f"trial {trial.number} complete: {_value(trial.value)} ({where}{base})"
    if trial.state == TrialState.PRUNED:
        steps = sorted(trial.intermediate_values)
        last = trial.intermediate_values[steps[-1]] if steps else None
        at = f"at evaluation {steps[-1]}" if steps else "before its first evaluation"
        return f"trial {trial.number} pruned {at}: {_value(last)} ({where})"
    if trial.user_attrs.get("surplus"):
        return f"trial {trial.number} not run: the study already had its trials"
    error = trial.user_attrs.get("error")
    if error is None:
        retried = len(trial.system_attrs.get("retry_history", []))
        again = "queued again" if retried < MAX_RETRY else f"not queued again (retried {retried} times)"
        error = f"stopped (a signal or a lost process); {again}"
    return f"trial {trial.number} failed: {error} ({where})"


class StudyMonitor:
    """Polls a study and reports it (module docstring).

    :param plan: the study's plan.
    :param board: the local workers' board.
    :param console: where lines and the display go (stderr).
    :param progress: show the rich display (lines are printed either way).
    :param interval: seconds between reads of the storage.
    """

    def __init__(
        self, plan: Plan, board: SlotBoard, console: Console, progress: bool = True, interval: float = 1.0
    ) -> None:
        self.plan = plan
        self.board = board
        self.console = console
        self.interval = interval
        with quiet_optuna():
            self.study: Study = optuna.load_study(
                study_name=plan.study_name, storage=open_storage(plan.storage)
            )
        self._known: dict[int, TrialState] = {}
        self._best: int | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._progress: Progress | None = None
        self._main: TaskID | None = None
        self._slots: dict[int, tuple[int, TaskID]] = {}
        if progress:
            self._progress = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[info]}"),
                TimeElapsedColumn(),
                console=console,
            )
        self._first_poll()

    # -- reading the study -----------------------------------------------------------------------
    def _first_poll(self) -> None:
        trials = self.study.get_trials(deepcopy=False)
        for t in trials:
            self._known[t.number] = t.state
        counts = Counter(t.state for t in trials)
        if trials:
            self.console.print(
                f"study '{self.plan.study_name}': {counts[TrialState.COMPLETE]} complete, "
                f"{counts[TrialState.PRUNED]} pruned, {counts[TrialState.FAIL]} failed trials so far",
                highlight=False,
                markup=False,
            )
        self._write_best()

    def _write_best(self) -> None:
        best = write_best_config(self.plan, self.study)
        if best is not None and best.number != self._best:
            self._best = best.number

    def poll(self) -> None:
        """Read the study once: announce finished trials, update the display and ``best.yml``."""
        trials = self.study.get_trials(deepcopy=False)
        changed = False
        for t in trials:
            if t.state in FINISHED and self._known.get(t.number) != t.state:
                self._say(describe(t))
                changed = True
            self._known[t.number] = t.state
        if changed:
            self._write_best()
        if self._progress is not None:
            self._draw(trials)

    def _say(self, line: str) -> None:
        self.console.print(escape(line), highlight=False, soft_wrap=True)

    def _draw(self, trials: list[FrozenTrial]) -> None:
        assert self._progress is not None and self._main is not None
        counts = Counter(t.state for t in trials)
        mine = sum(
            1 for t in trials if t.state in FINISHED and t.user_attrs.get("command") == self.plan.command_id
        )
        best = (
            f"best {_value(self._best_value(trials))} (trial {self._best})" if self._best is not None else ""
        )
        info = (
            f"study: {counts[TrialState.COMPLETE]} complete, {counts[TrialState.PRUNED]} pruned, "
            f"{counts[TrialState.FAIL]} failed, {counts[TrialState.RUNNING]} running; {best}"
        )
        self._progress.update(self._main, completed=mine, info=escape(info))
        for slot in range(self.board.slots):
            number, steps = self.board.get(slot)
            current = self._slots.get(slot)
            if current is not None and current[0] != number:
                self._progress.remove_task(current[1])
                del self._slots[slot]
                current = None
            if number >= 0:
                if current is None:
                    task = self._progress.add_task(f"trial {number}", total=self.plan.budget, info="steps")
                    self._slots[slot] = (number, task)
                    current = self._slots[slot]
                self._progress.update(current[1], completed=steps)

    def _best_value(self, trials: list[FrozenTrial]) -> float | None:
        return next((t.value for t in trials if t.number == self._best), None)

    # -- the thread ------------------------------------------------------------------------------
    def _loop(self) -> None:
        while not self._stop.wait(self.interval):
            self.poll()

    def __enter__(self) -> StudyMonitor:
        if self._progress is not None:
            self._progress.start()
            self._main = self._progress.add_task(
                escape(f"study {self.plan.study_name}"), total=self.plan.settings.n_trials, info=""
            )
        self._thread = threading.Thread(target=self._loop, name="wsis-tune-monitor", daemon=True)
        self._thread.start()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.poll()
        if self._progress is not None:
            self._progress.stop()

    # -- the end ---------------------------------------------------------------------------------
    def summary(self, top: int = 5) -> Table | str:
        """The study's best trials and their values, as a table (a line when none is complete)."""
        trials = self.study.get_trials(deepcopy=False)
        counts = Counter(t.state for t in trials)
        complete = sorted((t for t in trials if t.state == TrialState.COMPLETE), key=_best_first)
        title = (
            f"study '{self.plan.study_name}': {counts[TrialState.COMPLETE]} complete, "
            f"{counts[TrialState.PRUNED]} pruned, {counts[TrialState.FAIL]} failed trials"
        )
        if not complete:
            return escape(title)
        table = Table(
            title=escape(
                f"{title}; validation score ($ per validation day) at beta1 = {self.plan.weights[0]:g}, "
                f"beta2 = {self.plan.weights[1]:g}"
            )
        )
        table.add_column("trial")
        best = complete[:top]
        for t in best:
            table.add_column(str(t.number), justify="right")
        table.add_row("score", *(f"{t.value:,.2f}" for t in best))
        for key in best[0].params if best else []:
            table.add_row(escape(key), *(escape(_short(t.params.get(key))) for t in best))
        return table


def _best_first(trial: FrozenTrial) -> tuple[float, int]:
    """Sort key of complete trials: the highest value first, then the lowest number."""
    assert trial.value is not None  # a complete trial of a one-objective study has its value
    return -float(trial.value), trial.number


def _short(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


__all__ = ["FINISHED", "StudyMonitor", "describe"]
