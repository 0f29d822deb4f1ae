"""``wsis reproduce``: run (or resume) every piece of the seed's section 4, then report."""

from __future__ import annotations

import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from sb3_wsis.common.versions import versions
from sb3_wsis.errors import UserError
from sb3_wsis.reproduce.executors import EXECUTORS, make_executor
from sb3_wsis.reproduce.jobs import Outcome, run_jobs, stored_outcomes
from sb3_wsis.reproduce.plan import build_jobs
from sb3_wsis.reproduce.report import write_report
from sb3_wsis.reproduce.settings import FULL, QUICK, Settings


def reproduce(
    out: Path,
    settings: Settings,
    workers: int | None = None,
    console: Console | None = None,
    argv: list[str] | None = None,
    report_only: bool = False,
    executor: str = "local",
    address: str | None = None,
) -> Path:
    """Run the reproduction's jobs (finished ones are kept), then write the report.

    :param out: the reproduction's folder; rerunning with the same folder resumes. On a
        cluster every worker must see it at the same path (a shared file system).
    :param settings: its size (:data:`QUICK`, :data:`FULL` or custom).
    :param workers: processes at a time (default: the machine's cores); with ``address``, the
        most pieces at a time (default: every worker of the cluster).
    :param console: where progress goes.
    :param argv: the command line to record.
    :param report_only: write the report from what the folder holds now, run nothing.
    :param executor: where the pieces run, one of
        :data:`~sb3_wsis.reproduce.executors.EXECUTORS` (``local``: this machine's processes).
    :param address: the Dask scheduler to join (``tcp://host:8786`` or a scheduler file);
        without it ``dask`` starts a local cluster of ``workers`` processes.
    :return: the path of ``report.md``.
    """
    console = console or Console()
    if workers is not None and workers < 1:
        raise UserError(f"--jobs: must be >= 1, got {workers}")
    if executor not in EXECUTORS:
        raise UserError(f"--executor: '{executor}' is not an executor; allowed: {', '.join(EXECUTORS)}")
    out = Path(out)
    jobs = build_jobs(settings)
    if report_only:
        out.mkdir(parents=True, exist_ok=True)
        outcomes = stored_outcomes(jobs, out)
        meta: dict[str, Any] = {
            "command": " ".join(argv or ["wsis", *sys.argv[1:]]),
            "wall": "n/a (report only)",
            "environment": environment(),
        }
        report = write_report(settings, outcomes, out, meta)
        done = sum(o.status == "cached" for o in outcomes.values())
        console.print(f"report: {report}  ({done} of {len(jobs)} pieces finished)")
        return report
    counts = {"done": 0, "cached": 0, "failed": 0, "skipped": 0}
    t0 = time.perf_counter()
    progress = Progress(
        TextColumn("[bold]reproduce[/] {task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
    )
    pool = make_executor(executor, address, workers)  # a wrong engine or address costs nothing
    if executor != "local":
        console.print(f"executor: {pool.describe()}")
    with pool, progress:
        out.mkdir(parents=True, exist_ok=True)
        task = progress.add_task("starting", total=len(jobs))

        def on_event(key: str, outcome: Outcome) -> None:
            counts[outcome.status] += 1
            if outcome.status == "failed":
                progress.console.print(
                    f"[red]failed[/] {key}: {outcome.error} (log: {out / key / 'log.txt'})"
                )
            elif outcome.status == "skipped":
                progress.console.print(f"[yellow]skipped[/] {key}: {outcome.error}")
            summary = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
            progress.update(task, advance=1, description=f"{key} ({summary})")
            if not progress.console.is_terminal:
                # A log file (nohup, CI) gets no live bar: one line per piece keeps it informative.
                elapsed = (time.perf_counter() - t0) / 60
                progress.console.print(
                    f"{sum(counts.values())}/{len(jobs)} {outcome.status} {key} ({elapsed:.1f} min)"
                )

        outcomes = run_jobs(jobs, out, on_event=on_event, executor=pool)
        where = pool.describe()
    wall = time.perf_counter() - t0
    meta = {
        "command": " ".join(argv if argv is not None else ["wsis", *sys.argv[1:]]),
        "wall": f"{wall / 60:.1f} min",
        "workers": workers if workers is not None else os.cpu_count(),
        "executor": where,
        "jobs": counts,
        "environment": environment(),
    }
    report = write_report(settings, outcomes, out, meta)
    console.print(
        f"report: {report}  ({counts['done']} run, {counts['cached']} cached, {counts['failed']} failed)"
    )
    if counts["failed"] or counts["skipped"]:
        console.print(
            "[red]some pieces failed[/]: their folders hold log.txt and error.json; rerun to retry them"
        )
    return report


def environment() -> dict[str, str]:
    """Machine and package versions for the report."""
    import platform

    packages = ("python", "sb3_wsis", "stable_baselines3", "torch", "gymnasium", "numpy", "scipy")
    machine = f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores"
    return {"machine": machine, **versions(packages)}


def settings_for(
    quick: bool,
    seeds: int | None,
    robustness_seeds: int | None = None,
    preset: str | None = None,
    parts: str | None = None,
) -> Settings:
    """The settings of ``--quick`` / full with optional ``--seeds``, ``--robustness-seeds``,
    ``--preset`` and ``--parts``."""
    settings = (QUICK if quick else FULL).with_seeds(seeds).with_robustness_seeds(robustness_seeds)
    settings = settings.with_preset(preset).with_parts(parts)
    if settings.preset != FULL.preset:
        settings = replace(settings, name=f"{settings.name}-{settings.preset}")
    return settings
