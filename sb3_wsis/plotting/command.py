"""``wsis plot``: find what the given folders hold, draw it, save it.

A path can be a run folder, a file inside one (``records.csv``, ``metrics.json``,
``progress.csv``, ``evaluations.npz``), or a folder of such folders (searched down to
:data:`SEARCH_DEPTH` levels, e.g. ``logs/`` holding ``pama_1``, ``pama_2``...).

``kind="auto"`` draws everything the folders allow:

- evaluation runs with ``records.csv``: a day figure of every day of every run, and the wind
  profiles of the days (once: every run plays the same wind);
- two or more evaluation runs, or one whose ``metrics.json`` has ratios against the baseline:
  the relative bars;
- training logs: the learning curves, seeds grouped by folder name (``pama_1``, ``pama_2`` are
  two seeds of ``pama``, the rl-zoo naming).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

from sb3_wsis.plotting.common import PlotError, parse_formats, safe_name, save_figure
from sb3_wsis.plotting.day import day_frame, plot_day, plot_wind_profiles, record_days, window_bounds
from sb3_wsis.plotting.learning import DEFAULT_LEARNING_COLUMNS, plot_learning_curves
from sb3_wsis.plotting.loaders import (
    AGENT_FOLDERS,
    EVALUATIONS_FILE,
    METRICS_FILE,
    PROGRESS_FILE,
    RECORDS_FILE,
    EvaluationRun,
    TrainingLog,
    is_evaluation_folder,
    is_training_folder,
    load_evaluation_run,
    load_training_log,
    run_stem,
)
from sb3_wsis.plotting.relative import available_baselines, plot_relative_bars, relative_table

#: Figure kinds of :func:`plot_command`.
PLOT_KINDS = ("auto", "day", "wind", "relative", "learning")
#: How many folder levels below a given path are searched for runs.
SEARCH_DEPTH = 3
#: Files that stand for the folder they are in.
RUN_FILES = (RECORDS_FILE, METRICS_FILE, PROGRESS_FILE, EVALUATIONS_FILE)
#: Folder names that say nothing about the method: their parent names the seed group instead.
_GENERIC_NAMES = frozenset({"", "seed", "run", "logs", "log"})


def _search(folder: Path, depth: int, evals: list[Path], trains: list[Path]) -> None:
    """Collect run folders under ``folder`` (a run's own subfolders are not searched)."""
    found = False
    if is_evaluation_folder(folder):
        evals.append(folder)
        found = True
    if is_training_folder(folder):
        trains.append(folder)
        found = True
    if found or depth == 0:
        return
    for child in sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith(".")):
        if child.name not in AGENT_FOLDERS:
            _search(child, depth - 1, evals, trains)


def discover(paths: Sequence[str | Path]) -> tuple[list[Path], list[Path]]:
    """Evaluation run folders and training log folders at or under ``paths``, in order.

    :raises PlotError: on no path, a path that does not exist, or a file that is not one of
        :data:`RUN_FILES`.
    """
    if not paths:
        raise PlotError("no path given: pass evaluation run folders or training log folders")
    evals: list[Path] = []
    trains: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if not path.exists():
            raise PlotError(f"{path} does not exist; pass an evaluation run folder or a training log folder")
        if path.is_file():
            if path.name not in RUN_FILES:
                raise PlotError(f"{path} is not a folder nor one of {', '.join(RUN_FILES)}")
            path = path.parent
        _search(path, SEARCH_DEPTH, evals, trains)
    return list(dict.fromkeys(evals)), list(dict.fromkeys(trains))


def evaluation_labels(runs: Sequence[EvaluationRun]) -> list[str]:
    """A distinct label per run: its controller, disambiguated when two runs share one.

    Two runs of one controller (the seed's Fig. 6: the same method under model variants) are
    told apart by preset when their presets differ, else by folder name.
    """
    names = [r.controller for r in runs]
    labels = []
    for run, name in zip(runs, names, strict=True):
        twins = [r for r, n in zip(runs, names, strict=True) if n == name]
        if len(twins) == 1:
            labels.append(name)
        elif len({r.preset for r in twins}) == len(twins) and run.preset:
            labels.append(f"{name} ({run.preset})")
        else:
            labels.append(f"{name} ({run.folder.name})")
    if len(set(labels)) < len(labels):
        # Same controller, preset and folder name under different parents: use the whole path.
        labels = [f"{label} [{run.folder}]" for label, run in zip(labels, runs, strict=True)]
    return labels


def training_groups(folders: Sequence[Path]) -> dict[str, list[Path]]:
    """Seeds grouped into runs: ``name_<N>`` folders share the label ``name`` (rl-zoo naming).

    In the rl-zoo layout ``<algo>/<EnvName>_<N>/`` (recognised by its ``<EnvName>/`` metadata
    folder, as ``wsis train`` writes it) the label is the algorithm, the parent folder's name. A
    folder named only ``seed_<N>`` or ``run_<N>`` also takes its parent's name. The same label
    under different parents is qualified by the parent (``x/PPO``, ``y/PPO``).
    """

    def base(folder: Path) -> str:
        stem = run_stem(folder)
        if stem.lower() in _GENERIC_NAMES or (folder / stem).is_dir():
            return folder.parent.name
        return stem

    parents: dict[str, set[Path]] = {}
    for folder in folders:
        parents.setdefault(base(folder), set()).add(folder.parent)
    groups: dict[str, list[Path]] = {}
    for folder in folders:
        name = base(folder)
        label = f"{folder.parent.name}/{name}" if len(parents[name]) > 1 else name
        groups.setdefault(label, []).append(folder)
    return groups


class _Writer:
    """Saves figures into the output folder and remembers the paths."""

    def __init__(self, out: Path, formats: tuple[str, ...]) -> None:
        self.out = out
        self.formats = formats
        self.paths: list[Path] = []

    def __call__(self, fig: Figure, *name_parts: str) -> None:
        name = "_".join(safe_name(p) for p in name_parts)
        self.paths.extend(save_figure(fig, self.out / name, self.formats))


def _check_days(
    runs: Sequence[EvaluationRun], day: str | None, start: int | None, minutes: int | None
) -> None:
    """Raise on a day or window the records do not have, before any figure is drawn."""
    for run in runs:
        if run.has_records:
            for name in record_days(run.records) if day is None else [day]:
                window_bounds(day_frame(run.records, name), start, minutes)


def _day_figures(
    runs: Sequence[EvaluationRun],
    labels: Sequence[str],
    day: str | None,
    start: int | None,
    minutes: int | None,
    write: _Writer,
) -> None:
    with_records = [(r, lab) for r, lab in zip(runs, labels, strict=True) if r.has_records]
    if not with_records:
        raise PlotError(f"day plots need a {RECORDS_FILE}; none of the given run folders has one")
    for run, label in with_records:
        days = record_days(run.records) if day is None else [day]
        for name in days:
            frame = day_frame(run.records, name)  # raises, naming the days, if it is missing
            lo, hi = window_bounds(frame, start, minutes)
            fig = plot_day(
                run.records,
                name,
                start,
                minutes,
                ramp_limit=run.ramp_limit,
                soc_limits=run.soc_limits,
                controller=run.controller,
                preset=run.preset,
            )
            window = [] if start is None and minutes is None else [f"m{lo}-{hi}"]
            write(fig, "day", label, name, *window)


def _wind_figure(runs: Sequence[EvaluationRun], day: str | None, write: _Writer) -> None:
    with_records = [r for r in runs if r.has_records]
    if not with_records:
        raise PlotError(f"wind profiles need a {RECORDS_FILE}; none of the given run folders has one")
    # Every controller plays the same wind on a named day: the first run is enough.
    run = with_records[0]
    days = None if day is None else [day]
    write(plot_wind_profiles(run.records, days, preset=run.preset), "wind_profiles")


def _relative_figure(
    runs: Sequence[EvaluationRun],
    labels: Sequence[str],
    baseline: str,
    day: str | None,
    write: _Writer | None,
) -> None:
    """Draw and save the relative bars; with ``write=None`` only check that they can be drawn."""
    scored = {lab: r.metrics for r, lab in zip(runs, labels, strict=True) if r.metrics is not None}
    if not scored:
        raise PlotError(f"relative bars need a {METRICS_FILE}; none of the given run folders has one")
    if day is not None:
        known = list(dict.fromkeys(d for m in scored.values() for d in m["days"]))
        if day not in known:
            raise PlotError(f"day {day!r} is not in the runs' metrics; the days are {', '.join(known)}")
    days = None if day is None else [day]
    if write is None:
        relative_table(scored, baseline, days=days)  # raises on a missing baseline
        return
    write(plot_relative_bars(scored, baseline, days=days), "relative", baseline)


def _can_relate(runs: Sequence[EvaluationRun], baseline: str) -> bool:
    """Whether auto mode should draw relative bars (see the module docstring)."""
    scored = [r for r in runs if r.metrics is not None]
    if len(scored) >= 2:
        return True
    if len(scored) == 1:
        run = scored[0]
        # One run compared with itself would be a row of ones.
        return baseline != run.controller and baseline in ((run.metrics or {}).get("relative") or {})
    return False


def _learning_figure(folders: Sequence[Path], y: str | Sequence[str] | None, write: _Writer) -> None:
    runs: dict[str, list[TrainingLog]] = {
        label: [load_training_log(f) for f in group] for label, group in training_groups(folders).items()
    }
    if y is None:
        have = {c for group in runs.values() for log in group for a in log.agents for c in log.columns(a)}
        y = [c for c in DEFAULT_LEARNING_COLUMNS if c in have] or sorted(have)
        if not y:
            raise PlotError(f"the training logs {', '.join(map(str, folders))} hold no numeric column")
    write(plot_learning_curves(runs, y), "learning_curves")


def plot_command(
    paths: Sequence[str | Path],
    out: str | Path,
    kind: str = "auto",
    day: str | None = None,
    start: int | None = None,
    minutes: int | None = None,
    baseline: str = "mpc",
    formats: str | Sequence[str] = "png,pdf",
    y: str | Sequence[str] | None = None,
) -> list[Path]:
    """Draw the figures the folders allow and save them in ``out``.

    File names: ``day_<run>_<day>[_m<first>-<last>]``, ``wind_profiles``,
    ``relative_<baseline>``, ``learning_curves``, each with one suffix per format.

    :param paths: run folders, files in them, or folders of runs.
    :param out: the output folder (created).
    :param kind: ``auto``, ``day``, ``wind``, ``relative`` or ``learning`` (:data:`PLOT_KINDS`).
    :param day: only this day (day, wind and relative figures).
    :param start: first minute of the day figures' window.
    :param minutes: length of the day figures' window.
    :param baseline: the relative bars' baseline.
    :param formats: file formats, ``"png,pdf"`` or a sequence.
    :param y: learning-curve column(s) (default those of
        :data:`~sb3_wsis.plotting.learning.DEFAULT_LEARNING_COLUMNS` the logs have).
    :return: the written files.
    :raises PlotError: on a bad path, kind, format, day, window or baseline, or nothing to plot.
    """
    if kind not in PLOT_KINDS:
        raise PlotError(f"unknown plot kind {kind!r}; choose from {', '.join(PLOT_KINDS)}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise PlotError(f"the output {out} is a file; pass a folder (it is created if missing)")
    write = _Writer(out, parse_formats(formats))
    eval_folders, train_folders = discover(paths)
    if not eval_folders and not train_folders:
        raise PlotError(
            f"nothing to plot in {', '.join(map(str, paths))}: no {RECORDS_FILE} or {METRICS_FILE} "
            f"(evaluation runs) and no {PROGRESS_FILE} or {EVALUATIONS_FILE} (training logs)"
        )
    runs = [load_evaluation_run(f) for f in eval_folders]
    labels = evaluation_labels(runs)
    if kind in ("day", "wind", "relative") and not runs:
        raise PlotError(f"{kind} plots need evaluation run folders; the paths hold only training logs")
    if kind == "learning" and not train_folders:
        raise PlotError("learning curves need training log folders (progress.csv or evaluations.npz)")
    with_records = any(r.has_records for r in runs)
    draw_days = kind == "day" or (kind == "auto" and with_records)
    draw_wind = kind == "wind" or (kind == "auto" and with_records)
    draw_relative = kind == "relative" or (kind == "auto" and _can_relate(runs, baseline))
    # Check the cheap things first, so a mistake leaves no half-written set of figures behind.
    if draw_days:
        _check_days(runs, day, start, minutes)
    if draw_relative:
        _relative_figure(runs, labels, baseline, day, None)
    if draw_days:
        _day_figures(runs, labels, day, start, minutes, write)
    if draw_wind:
        _wind_figure(runs, day, write)
    if draw_relative:
        _relative_figure(runs, labels, baseline, day, write)
    if kind == "learning" or (kind == "auto" and train_folders):
        _learning_figure(train_folders, y, write)
    if not write.paths:
        # Only one run with a metrics.json and no ratio against the baseline gets here.
        known = available_baselines(
            {lab: r.metrics for r, lab in zip(runs, labels, strict=True) if r.metrics}
        )
        raise PlotError(
            f"nothing to plot in {', '.join(map(str, paths))}: no {RECORDS_FILE}, and relative bars need "
            f"a second run or ratios against {baseline!r}; pass --baseline with one of {', '.join(known)}"
        )
    return write.paths
