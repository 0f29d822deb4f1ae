"""Evaluate a team on a set of days, compare it with baselines, and write a run folder.

A run folder holds everything needed to check the numbers without this package:

- ``records.csv``: the per-minute record of every day (a ``day`` column, then the ``info`` names
  of the environments, one column per turbine for ``alpha_<i>``, ``turbine_speed_<i>``,
  ``turbine_power_<i>`` and ``alpha_command_<i>``);
- ``metrics.json``: per day, the mean over days, and relative metrics against each baseline
  (per day, and the ratio of the means over days);
- ``config.yml``: the fully resolved config (turbine coordinates included);
- ``run.json``: what was run (controller, days, preset, versions, command line).

The folder is written as one unit (:func:`sb3_wsis.common.io.write_folder`): a killed run leaves
no folder that looks complete; ``run.json`` is the completion marker of a folder updated in place.
"""

from __future__ import annotations

import json
import platform
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_wsis.common.io import folder_error, write_folder, write_numbered_folder
from sb3_wsis.common.versions import versions
from sb3_wsis.controllers.base import Team
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.evaluation.metrics import mean_metrics, relative
from sb3_wsis.evaluation.runner import EpisodeResult, play_day
from sb3_wsis.system.config import WSISConfig, dump_config

TeamFactory = Callable[[], Team]


@dataclass
class Evaluation:
    """The results of one team on a set of days.

    :param name: the team's label.
    :param config: the config it was played with.
    :param results: day name to its :class:`EpisodeResult`, in play order.
    :param baselines: baseline name to its metrics per day, for the relative metrics.
    """

    name: str
    config: WSISConfig
    results: dict[str, EpisodeResult]
    baselines: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)

    @property
    def per_day(self) -> dict[str, dict[str, float]]:
        """Day name to metrics."""
        return {day: r.metrics for day, r in self.results.items()}

    @property
    def mean(self) -> dict[str, float]:
        """Mean of every metric over the days."""
        return mean_metrics(self.per_day)

    def relative_to(self, base: str) -> dict[str, dict[str, float]]:
        """Metrics over a baseline's: per day, and ``mean`` (the ratio of the means over days).

        The ratio of means stays defined when a baseline's metric is 0 on one day (VO on the
        low-wind day, say), where a mean of daily ratios would not.
        """
        base_days = self.baselines[base]
        out = {day: relative(m, base_days[day]) for day, m in self.per_day.items() if day in base_days}
        out["mean"] = relative(
            self.mean, mean_metrics({d: base_days[d] for d in self.per_day if d in base_days})
        )
        return out

    def to_json(self) -> dict[str, Any]:
        """The content of ``metrics.json``."""
        return {
            "controller": self.name,
            "preset": self.config.name,
            "days": self.per_day,
            "mean": self.mean,
            "relative": {base: self.relative_to(base) for base in self.baselines},
        }


def evaluate(
    config: WSISConfig,
    days: Sequence[WindDay],
    make_team: TeamFactory,
    name: str = "",
    on_day: Callable[[str], None] | None = None,
) -> Evaluation:
    """Play a fresh team on every day.

    :param config: the system config.
    :param days: the days (as the environments play them).
    :param make_team: builds the team; called once per day so no state leaks between days.
    :param name: the team's label (default the team's own).
    :param on_day: called with each day's name when it is done (progress reporting).
    """
    results: dict[str, EpisodeResult] = {}
    label = name
    for day in days:
        team = make_team()
        label = label or team.name
        results[day.name] = play_day(config, day, team)
        if on_day is not None:
            on_day(day.name)
    return Evaluation(name=label, config=config, results=results)


def records_table(results: Mapping[str, EpisodeResult]) -> pd.DataFrame:
    """All days' records in one table with a leading ``day`` column."""
    frames = []
    for day, r in results.items():
        frame = r.frame.copy()
        frame.insert(0, "day", day)
        frames.append(frame)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def run_info(
    evaluation: Evaluation, days: Iterable[str], argv: Sequence[str] | None = None
) -> dict[str, Any]:
    """The content of ``run.json``."""
    return {
        "controller": evaluation.name,
        "preset": evaluation.config.name,
        "days": list(days),
        "baselines": sorted(evaluation.baselines),
        "command": list(argv if argv is not None else sys.argv),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "versions": versions(("sb3_wsis", "python", "numpy", "scipy", "gymnasium")),
        "machine": f"{platform.system()} {platform.machine()}",
    }


#: The file written last: a run folder without it is incomplete.
RUN_MARKER = "run.json"


def _fill_run(evaluation: Evaluation, argv: Sequence[str] | None) -> Callable[[Path], None]:
    """What writes a run folder's files into the (temporary) folder it is given."""

    def fill(folder: Path) -> None:
        table = records_table(evaluation.results)
        table.to_csv(folder / "records.csv", index=False, float_format="%.10g")
        (folder / "metrics.json").write_text(json.dumps(evaluation.to_json(), indent=2) + "\n")
        (folder / "config.yml").write_text(dump_config(evaluation.config), encoding="utf-8")
        info = run_info(evaluation, evaluation.results, argv)
        (folder / RUN_MARKER).write_text(json.dumps(info, indent=2) + "\n")

    return fill


def write_run(
    out: Path, evaluation: Evaluation, argv: Sequence[str] | None = None, what: str = "run folder"
) -> Path:
    """Write the run folder as one unit (see the module docstring).

    :param out: the folder (created, or updated when it holds files).
    :param evaluation: the results.
    :param argv: the command line to record.
    :param what: how the user named the folder, for messages (``"--out"``).
    :return: ``out``.
    :raise UserError: the folder cannot be written (a file, under a file, read-only).
    """
    out = Path(out)
    try:
        return write_folder(out, _fill_run(evaluation, argv), RUN_MARKER)
    except OSError as exc:
        raise folder_error(out, what, exc) from None


def write_new_run(parent: Path, stem: str, evaluation: Evaluation, argv: Sequence[str] | None = None) -> Path:
    """Write a new run folder ``parent/<stem>_<N>`` as one unit; return it.

    :raise UserError: ``parent`` cannot be written.
    """
    try:
        return write_numbered_folder(Path(parent), stem, _fill_run(evaluation, argv))
    except OSError as exc:
        raise folder_error(Path(parent), "run folder", exc) from None


def read_metrics(path: Path) -> dict[str, Any]:
    """The ``metrics.json`` of a run folder."""
    metrics: dict[str, Any] = json.loads((Path(path) / "metrics.json").read_text())
    return metrics
