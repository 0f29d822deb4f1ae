"""Read the folders the figures are made from.

Two kinds of folder:

- an **evaluation run** (:func:`sb3_wsis.evaluation.evaluate.write_run`): ``records.csv``,
  ``metrics.json``, ``config.yml`` and ``run.json``; either of the first two is enough;
- a **training log** of Stable-Baselines3: ``progress.csv`` (SB3's CSV logger) and/or the
  rl-zoo ``evaluations.npz`` (``EvalCallback``), at the top of the folder or in one subfolder per
  agent (:data:`AGENT_FOLDERS`), directly or under ``logs/``. ``wsis train`` writes
  ``<run>/evaluations.npz`` and ``<run>/logs/<agent>/progress.csv`` (``upper`` and ``lower``
  for the bi-level methods, ``joint`` for DDPG), and ``logs/<agent>_<k>/`` for the k-th resumed
  session: the sessions of an agent are read as one log.

Every reading problem is a :class:`~sb3_wsis.plotting.common.PlotError` naming the file.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sb3_wsis.common.yaml_io import load_yaml_file
from sb3_wsis.errors import ConfigError
from sb3_wsis.plotting.common import PlotError

RECORDS_FILE = "records.csv"
METRICS_FILE = "metrics.json"
CONFIG_FILE = "config.yml"
RUN_FILE = "run.json"
PROGRESS_FILE = "progress.csv"
EVALUATIONS_FILE = "evaluations.npz"
#: Subfolders of a training log that hold one agent's log each.
AGENT_FOLDERS = ("lower", "upper", "joint")
#: The folder of a ``wsis train`` run that holds the agent folders.
LOGS_FOLDER = "logs"
#: Files naming the system config (its ``name`` is the preset), in the order they are tried;
#: ``{stem}`` is the run folder's name without its ``_<N>`` (the rl-zoo ``<EnvName>`` folder).
TRAINING_CONFIGS = ("wsis_config.yml", "{stem}/wsis_config.yml", CONFIG_FILE)
_AGENT_FOLDER = re.compile(r"^(?P<agent>[a-z]+)(?:_(?P<session>\d+))?$")
#: The x column of every learning curve: SB3 logs it with every dump.
TIMESTEPS = "time/total_timesteps"


def is_evaluation_folder(folder: Path) -> bool:
    """Whether ``folder`` holds an evaluation run's ``records.csv`` or ``metrics.json``."""
    return (folder / RECORDS_FILE).is_file() or (folder / METRICS_FILE).is_file()


def has_training_files(folder: Path) -> bool:
    """Whether ``folder`` itself holds ``progress.csv`` or ``evaluations.npz``."""
    return (folder / PROGRESS_FILE).is_file() or (folder / EVALUATIONS_FILE).is_file()


def agent_folders(folder: Path) -> dict[str, list[Path]]:
    """Each agent's log folders in session order: ``<agent>[_<k>]/``, also under ``logs/``."""
    found: dict[str, list[tuple[int, Path]]] = {}
    for base in (folder, folder / LOGS_FOLDER):
        if not base.is_dir():
            continue
        for child in base.iterdir():
            match = _AGENT_FOLDER.match(child.name)
            if match and match["agent"] in AGENT_FOLDERS and child.is_dir() and has_training_files(child):
                found.setdefault(match["agent"], []).append((int(match["session"] or 0), child))
    return {agent: [p for _, p in sorted(items)] for agent, items in found.items()}


def is_training_folder(folder: Path) -> bool:
    """Whether ``folder`` is a training log: log files at its top or in agent folders."""
    return has_training_files(folder) or bool(agent_folders(folder))


def run_stem(folder: Path) -> str:
    """A run folder's name without the rl-zoo run number (``pama_3`` -> ``pama``)."""
    return re.sub(r"_\d+$", "", folder.name)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PlotError(f"{path} is not a readable JSON file: {exc}") from None
    if not isinstance(data, dict):
        raise PlotError(f"{path} must hold a JSON object, found {type(data).__name__}")
    return data


def read_metrics(path: Path) -> dict[str, Any]:
    """A ``metrics.json``, checked to have a ``days`` mapping of day name to metrics.

    :param path: the file.
    :raises PlotError: if it cannot be read or lacks ``days``.
    """
    data = _read_json(Path(path))
    days = data.get("days")
    if not isinstance(days, dict) or not all(isinstance(m, dict) for m in days.values()):
        raise PlotError(f"{path} has no 'days' mapping of day name to metrics (is it a metrics.json?)")
    if not isinstance(data.get("relative", {}), dict):
        raise PlotError(f"{path}: 'relative' must map a baseline's name to its ratios")
    return data


def read_config(path: Path) -> dict[str, Any]:
    """A ``config.yml`` as a plain mapping (only the few keys figures need are read from it)."""
    try:
        data = load_yaml_file(path)
    except ConfigError as exc:
        raise PlotError(str(exc)) from None
    return data if isinstance(data, dict) else {}


def read_records(path: Path) -> pd.DataFrame:
    """A ``records.csv``, with ``day`` read as text (a day named ``2016-05-12`` stays a string).

    :param path: the file.
    :raises PlotError: if it cannot be read or lacks the ``day`` and ``minute`` columns.
    """
    path = Path(path)
    try:
        frame = pd.read_csv(path, dtype={"day": str})
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise PlotError(f"{path} is not a readable CSV file: {exc}") from None
    missing = [c for c in ("day", "minute") if c not in frame.columns]
    if missing:
        raise PlotError(f"{path} lacks the column(s) {', '.join(missing)} of a records.csv")
    return frame


@dataclass
class EvaluationRun:
    """An evaluation run folder; ``records.csv`` is read on first use (it is the large file).

    :param folder: the folder.
    :param metrics: its ``metrics.json``, if present.
    :param config: its ``config.yml``, if present.
    :param info: its ``run.json``, if present.
    """

    folder: Path
    metrics: dict[str, Any] | None = None
    config: dict[str, Any] | None = None
    info: dict[str, Any] | None = None
    _records: pd.DataFrame | None = field(default=None, repr=False)

    @property
    def controller(self) -> str:
        """The controller's name (``metrics.json``, then ``run.json``, then the folder name)."""
        for source in (self.metrics, self.info):
            if source and source.get("controller"):
                return str(source["controller"])
        return self.folder.name

    @property
    def preset(self) -> str | None:
        """The config preset's name, when recorded."""
        for source in (self.metrics, self.info, self.config):
            if source:
                value = source.get("preset", source.get("name") if source is self.config else None)
                if value:
                    return str(value)
        return None

    @property
    def has_records(self) -> bool:
        """Whether the folder holds ``records.csv``."""
        return self._records is not None or (self.folder / RECORDS_FILE).is_file()

    @property
    def records(self) -> pd.DataFrame:
        """The per-minute records of every day.

        :raises PlotError: if the folder has no ``records.csv``.
        """
        if self._records is None:
            path = self.folder / RECORDS_FILE
            if not path.is_file():
                raise PlotError(f"{self.folder} has no {RECORDS_FILE}: day and wind plots need one")
            self._records = read_records(path)
        return self._records

    def _config_value(self, section: str, key: str) -> float | None:
        value = (self.config or {}).get(section, {})
        value = value.get(key) if isinstance(value, dict) else None
        return float(value) if isinstance(value, int | float) else None

    @property
    def ramp_limit(self) -> float | None:
        """The fluctuation threshold ``P_FG,max`` (MW/min) from ``config.yml``, if known."""
        return self._config_value("grid", "ramp_limit")

    @property
    def soc_limits(self) -> tuple[float, float] | None:
        """The battery's energy window as state-of-charge fractions, from ``config.yml``."""
        capacity = self._config_value("battery", "capacity")
        e_min = self._config_value("battery", "e_min")
        e_max = self._config_value("battery", "e_max")
        if not capacity or e_min is None or e_max is None:
            return None
        return e_min / capacity, e_max / capacity


def load_evaluation_run(folder: str | Path) -> EvaluationRun:
    """Read an evaluation run folder (records are read lazily).

    :param folder: the run folder.
    :raises PlotError: if it is not a folder with ``records.csv`` or ``metrics.json``.
    """
    folder = Path(folder)
    if not folder.is_dir() or not is_evaluation_folder(folder):
        raise PlotError(f"{folder} is not an evaluation run folder (no {RECORDS_FILE} or {METRICS_FILE})")
    metrics = read_metrics(folder / METRICS_FILE) if (folder / METRICS_FILE).is_file() else None
    config = read_config(folder / CONFIG_FILE) if (folder / CONFIG_FILE).is_file() else None
    info = _read_json(folder / RUN_FILE) if (folder / RUN_FILE).is_file() else None
    return EvaluationRun(folder=folder, metrics=metrics, config=config, info=info)


def read_progress(path: Path) -> pd.DataFrame:
    """SB3's ``progress.csv`` with every column numeric (text cells become NaN).

    SB3 leaves a cell empty when a key was not logged in that dump (``eval/*`` rows between
    evaluations), so columns have gaps; :meth:`TrainingLog.series` drops them per column.
    A run killed while writing can leave a torn last line: such lines are skipped.
    """
    path = Path(path)
    try:
        frame = pd.read_csv(path, on_bad_lines="skip")
    except pd.errors.EmptyDataError:
        return pd.DataFrame()
    except (OSError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        raise PlotError(f"{path} is not a readable CSV file: {exc}") from None
    numeric: pd.DataFrame = frame.apply(pd.to_numeric, errors="coerce")  # typed: the stubs' is Any
    return numeric


def read_evaluations(path: Path) -> pd.DataFrame:
    """An rl-zoo ``evaluations.npz`` as a table in SB3's logger names.

    ``results`` (evaluations x episodes) becomes ``eval/mean_reward`` and ``eval/std_reward``,
    ``ep_lengths`` becomes ``eval/mean_ep_length``, ``timesteps`` becomes
    :data:`TIMESTEPS`, so both sources feed the same curves.
    """
    path = Path(path)
    try:
        # No pickles: an npz from elsewhere must not be able to run code.
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k], dtype=np.float64) for k in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise PlotError(f"{path} is not a readable evaluations.npz: {exc}") from None
    if "timesteps" not in arrays or "results" not in arrays:
        raise PlotError(f"{path} lacks the 'timesteps' and 'results' arrays of an evaluations.npz")
    steps = arrays["timesteps"].reshape(-1)
    if not len(steps):
        return pd.DataFrame(columns=[TIMESTEPS, "eval/mean_reward"], dtype=np.float64)
    if any(a.size % max(len(steps), 1) for a in arrays.values()):
        raise PlotError(f"{path}: every array must have one row per entry of 'timesteps'")
    results = arrays["results"].reshape(len(steps), -1)
    table = {
        TIMESTEPS: steps,
        "eval/mean_reward": results.mean(axis=1),
        "eval/std_reward": results.std(axis=1),
    }
    if "ep_lengths" in arrays:
        table["eval/mean_ep_length"] = arrays["ep_lengths"].reshape(len(steps), -1).mean(axis=1)
    for key, values in arrays.items():
        # The project's evaluator adds per-day FS, VO, total_profit...: their mean over days.
        if key not in ("timesteps", "results", "ep_lengths"):
            table[f"eval/{key}"] = values.reshape(len(steps), -1).mean(axis=1)
    return pd.DataFrame(table)


@dataclass
class TrainingLog:
    """The logs of one training run (one seed).

    :param folder: the run's folder.
    :param progress: agent name to its ``progress.csv`` table; ``""`` is the folder's top.
    :param evaluations: agent name to its ``evaluations.npz`` table.
    :param preset: the config preset's name, if the folder has a ``config.yml``.
    """

    folder: Path
    progress: dict[str, pd.DataFrame] = field(default_factory=dict)
    evaluations: dict[str, pd.DataFrame] = field(default_factory=dict)
    preset: str | None = None

    @property
    def agents(self) -> list[str]:
        """Agents with a log: ``""`` (the top) first, then :data:`AGENT_FOLDERS` order."""
        names = set(self.progress) | set(self.evaluations)
        order = ["", *AGENT_FOLDERS]
        return sorted(names, key=lambda a: (order.index(a) if a in order else len(order), a))

    def columns(self, agent: str = "") -> list[str]:
        """Columns with at least one number for ``agent`` (both sources, without the x column)."""
        out: dict[str, None] = {}
        for source in (self.progress, self.evaluations):
            table = source.get(agent)
            if table is not None:
                out.update(
                    dict.fromkeys(c for c in table.columns if c != TIMESTEPS and table[c].notna().any())
                )
        return list(out)

    def series(self, column: str, agent: str = "") -> tuple[np.ndarray, np.ndarray] | None:
        """``(timesteps, values)`` of a column, sorted by timestep, gaps dropped.

        ``progress.csv`` is preferred; ``evaluations.npz`` answers the ``eval/*`` columns a
        progress file lacks. A timestep logged twice keeps its last value.

        :return: ``None`` if this log has no value of ``column`` for ``agent``.
        """
        for source in (self.progress, self.evaluations):
            table = source.get(agent)
            if table is None or column not in table.columns or TIMESTEPS not in table.columns:
                continue
            pair = table[[TIMESTEPS, column]].dropna()
            if pair.empty:
                continue
            pair = pair.drop_duplicates(TIMESTEPS, keep="last").sort_values(TIMESTEPS)
            return pair[TIMESTEPS].to_numpy(np.float64), pair[column].to_numpy(np.float64)
        return None


def _training_preset(folder: Path) -> str | None:
    """The preset named by the run's system config, if one is found (see :data:`TRAINING_CONFIGS`)."""
    for pattern in TRAINING_CONFIGS:
        path = folder / pattern.format(stem=run_stem(folder))
        if not path.is_file():
            continue
        # Only a hint for the subtitle: an rl-zoo hyperparameter file (python tags, no name)
        # must not stop the curves from being drawn.
        try:
            name = read_config(path).get("name")
        except PlotError:
            continue
        if isinstance(name, str) and name:
            return name
    return None


def load_training_log(folder: str | Path) -> TrainingLog:
    """Read a training log folder: its top and each agent's folders (sessions concatenated).

    :param folder: the folder.
    :raises PlotError: if it holds no ``progress.csv`` or ``evaluations.npz``.
    """
    folder = Path(folder)
    if not folder.is_dir() or not is_training_folder(folder):
        raise PlotError(
            f"{folder} is not a training log folder (no {PROGRESS_FILE} or {EVALUATIONS_FILE} at its top "
            f"or in an agent folder {', '.join(a + '/' for a in AGENT_FOLDERS)}, nor under {LOGS_FOLDER}/)"
        )
    log = TrainingLog(folder=folder, preset=_training_preset(folder))
    sources = {"": [folder], **agent_folders(folder)}
    for agent, subs in sources.items():
        progress = [read_progress(sub / PROGRESS_FILE) for sub in subs if (sub / PROGRESS_FILE).is_file()]
        evaluations = [
            read_evaluations(sub / EVALUATIONS_FILE) for sub in subs if (sub / EVALUATIONS_FILE).is_file()
        ]
        # A resumed session continues the step count: its rows follow the previous session's.
        if progress:
            log.progress[agent] = pd.concat(progress, ignore_index=True)
        if evaluations:
            log.evaluations[agent] = pd.concat(evaluations, ignore_index=True)
    return log
