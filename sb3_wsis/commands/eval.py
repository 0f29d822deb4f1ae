"""``wsis eval``: a baseline or a saved policy on days, with baselines, a run folder and a report."""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from sb3_wsis.common.io import check_output_folder
from sb3_wsis.controllers.registry import get_spec, make_team
from sb3_wsis.envs.days import DaySource
from sb3_wsis.errors import UserError
from sb3_wsis.evaluation.evaluate import Evaluation, TeamFactory, evaluate, write_new_run, write_run
from sb3_wsis.hierarchical.saved_policy.loading import load_policy
from sb3_wsis.system.config import WSISConfig, load_config

#: Where ``wsis eval`` writes its run folders unless given ``--out``.
DEFAULT_PARENT = Path("runs/eval")

#: Columns of the report: metric, header, format.
COLUMNS = (
    ("total_profit", "profit $", "{:,.0f}"),
    ("objective", "objective $", "{:,.0f}"),
    ("FS", "FS MW", "{:.1f}"),
    ("VO", "VO", "{:.0f}"),
    ("max_ramp", "ramp MW", "{:.2f}"),
    ("discharge_mwh", "dis. MWh", "{:.2f}"),
)
#: Relative columns: baseline, metric, header.
RELATIVE = (
    ("mpc", "total_profit", "profit /mpc"),
    ("mpc", "FS", "FS /mpc"),
    ("mpc", "VO", "VO /mpc"),
    ("oracle", "objective", "obj. /oracle"),
)


def resolve_team(
    controller: str | None,
    policy: Path | None,
    config: str | None,
    options: dict[str, Any],
    trust_pickle: bool = False,
    overrides: Mapping[str, Any] | None = None,
) -> tuple[str, WSISConfig, TeamFactory]:
    """The team's name, the config it plays and a factory of fresh teams.

    A policy plays on the config it was trained with (with whole-day episodes) unless ``config``
    is given. It is read without unpickling unless ``trust_pickle``. ``overrides`` (dotted keys,
    e.g. ``data.columns`` from ``--columns``) apply to either.
    """
    overrides = dict(overrides or {})
    if controller is not None:
        cfg = load_config(config, overrides)
        make_team(controller, cfg, **options)  # fail now, not after the first day
        return controller, cfg, lambda: make_team(controller, cfg, **options)
    assert policy is not None
    if options:
        raise UserError("--option applies to baselines (--controller), not to --policy")
    team = load_policy(policy, trust_pickle=trust_pickle)
    trained = team.extra.get("config")
    if config is not None:
        cfg = load_config(config, overrides)
    elif trained is not None:
        # Its training config, but whole days: training episodes may be shorter (quick configs).
        cfg = trained.replace(**{"episode.minutes": 1440, **overrides})
    else:
        cfg = load_config(None, overrides)
    team = load_policy(policy, config=cfg, trust_pickle=trust_pickle)
    name = team.name or Path(policy).stem
    return name, cfg, lambda: team


def folder_name(name: str) -> str:
    """A team's name as a folder name (letters, digits, ``-``, ``_`` and ``.``)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-") or "run"


def baseline_names(spec: str, exclude: str) -> list[str]:
    """The baselines of ``--baselines`` (validated), without the evaluated controller itself."""
    if spec.strip().lower() in ("", "none"):
        return []
    names = [n.strip() for n in spec.split(",") if n.strip()]
    for n in names:
        get_spec(n)
    return [n for n in names if n != exclude]


def run_eval(
    controller: str | None,
    policy: Path | None,
    days: str,
    config: str | None,
    out: Path | None,
    fmt: str,
    baselines: str,
    options: dict[str, Any],
    console: Console,
    trust_pickle: bool = False,
    overrides: Mapping[str, Any] | None = None,
) -> Path:
    """Everything ``wsis eval`` does; returns the run folder."""
    # Before any work: a folder that cannot be written should cost nothing.
    if out is not None:
        check_output_folder(out, "--out")
    else:
        check_output_folder(DEFAULT_PARENT, "the default run folder (give --out)")
    name, cfg, factory = resolve_team(controller, policy, config, options, trust_pickle, overrides)
    normalization = factory().extra.get("normalization") if policy is not None else None
    if normalization is not None and fmt != "json":
        console.print(f"observations normalised with {normalization} (the run's VecNormalize statistics)")
    day_list = DaySource(cfg, days).fixed_days()
    bases = baseline_names(baselines, exclude=name)
    progress = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=fmt == "json",
    )
    with progress:
        task = progress.add_task(f"{name}", total=len(day_list) * (1 + len(bases)))

        def tick(day: str) -> None:
            progress.advance(task)

        result = evaluate(cfg, day_list, factory, name=name, on_day=tick)
        for base in bases:
            progress.update(task, description=f"baseline {base}")
            made = evaluate(cfg, day_list, functools.partial(make_team, base, cfg), name=base, on_day=tick)
            result.baselines[base] = made.per_day
    if name in {n.strip() for n in baselines.split(",")}:
        result.baselines[name] = result.per_day  # asked to compare with itself: ratios of 1
    if out is not None:
        folder = write_run(out, result, what="--out")
    else:
        folder = write_new_run(DEFAULT_PARENT, folder_name(name), result)
    if fmt == "json":
        console.print_json(json.dumps(result.to_json()))
    else:
        console.print(report_table(result, folder))
    return folder


def report_table(result: Evaluation, folder: Path) -> Table:
    """The rich table of ``wsis eval``: metrics per day and their mean, and relative columns."""
    relative = [(b, m, h) for b, m, h in RELATIVE if b in result.baselines]
    rel = {b: result.relative_to(b) for b in {b for b, _, _ in relative}}
    table = Table(title=f"{result.name} ({result.config.name} preset)", caption=f"run folder: {folder}")
    table.add_column("day", no_wrap=True, min_width=10)
    for _, header, _ in COLUMNS:
        table.add_column(header, justify="right")
    for _, _, header in relative:
        table.add_column(header, justify="right")
    rows = [*result.per_day.items(), ("mean", result.mean)]
    for day, metrics in rows:
        cells = [fmt.format(metrics[key]) for key, _, fmt in COLUMNS]
        for base, key, _ in relative:
            ratio = rel[base].get(day, {}).get(key)
            cells.append("-" if ratio is None else f"{ratio:.3f}")
        table.add_row(day, *cells, end_section=day == rows[-2][0])
    return table
