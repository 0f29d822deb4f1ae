"""The ``wsis tune`` command (registered by :mod:`sb3_wsis.cli`): flags named as rl-zoo3's.

The machinery is :mod:`sb3_wsis.training.tuning` (imported when the command runs: Optuna is the
``tune`` extra); :func:`run_study` creates or joins the study, runs this command's trials in
this process (``--n-jobs 1``) or in ``--n-jobs`` worker processes, reports them
(:mod:`sb3_wsis.training.tuning_monitor`), writes ``best.yml`` and prints the best trials.
"""

from __future__ import annotations

import importlib.util
import multiprocessing
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console

from sb3_wsis.errors import UserError

if TYPE_CHECKING:
    from sb3_wsis.training.tuning import Plan, TuneSettings
    from sb3_wsis.training.tuning_trials import WorkerResult


@dataclass
class StudyOutcome:
    """What a command did.

    :param status: the exit status (0; 1 when trials kept failing).
    :param best_config: ``best.yml`` when a trial is complete.
    :param messages: the workers' closing messages.
    """

    status: int
    best_config: Path | None
    messages: list[str]


def _worker_process(plan: Plan, board: Any, slot: int, budget: Any, results: Any) -> None:
    """A worker process's body (module level: the spawn start method imports it)."""
    from sb3_wsis.training.tuning_trials import SlotBoard, TrialBudget, WorkerResult, run_worker

    try:
        result = run_worker(plan, SlotBoard(board), slot, TrialBudget(budget))
    except UserError as exc:
        result = WorkerResult(2, str(exc))
    results.put((result.status, result.message))


def _run_processes(plan: Plan, board: Any, budget: Any, context: Any) -> list[WorkerResult]:
    """Run ``--n-jobs`` worker processes and wait for them; a signal here is passed on to them."""
    from sb3_wsis.hierarchical.signals import GracefulStop
    from sb3_wsis.training.tuning_trials import WorkerResult

    results = context.SimpleQueue()
    procs = [
        context.Process(
            target=_worker_process, args=(plan, board, slot, budget, results), name=f"wsis-tune-{slot}"
        )
        for slot in range(plan.settings.n_jobs)
    ]
    for proc in procs:
        proc.start()
    passed_on = False
    with GracefulStop() as stop:
        while any(p.is_alive() for p in procs):
            if stop.requested and not passed_on:
                for proc in procs:
                    if proc.is_alive():
                        proc.terminate()  # SIGTERM: the worker stops its trial and queues it again
                passed_on = True
            for proc in procs:
                proc.join(timeout=0.2)
    out = []
    while not results.empty():
        out.append(WorkerResult(*results.get()))
    for proc in procs:
        if proc.exitcode not in (0, None) and len(out) < len(procs):
            out.append(WorkerResult(1, f"worker {proc.name} ended with status {proc.exitcode}"))
    return out


def run_study(settings: TuneSettings, console: Console) -> StudyOutcome:
    """Create or join the study, run this command's trials, report, write ``best.yml``.

    :param settings: the command's flags.
    :param console: where the progress and the lines go (stderr).
    """
    from sb3_wsis.training.tuning import open_storage, open_study, plan_study, quiet_optuna
    from sb3_wsis.training.tuning_monitor import StudyMonitor
    from sb3_wsis.training.tuning_trials import SlotBoard, TrialBudget, run_worker

    plan = plan_study(settings)
    plan.folder.mkdir(parents=True, exist_ok=True)
    with quiet_optuna():
        open_study(plan, open_storage(plan.storage), create=True)
    context = multiprocessing.get_context("spawn")
    if settings.n_jobs == 1:
        board: Any = [-1, 0]
        budget = TrialBudget.local(settings.n_trials)
    else:
        board = context.Array("q", [-1, 0] * settings.n_jobs, lock=False)
        budget = TrialBudget(context.Value("i", settings.n_trials))
    monitor = StudyMonitor(plan, SlotBoard(board), console, progress=settings.progress)
    console.print(
        f"tuning {plan.algo} ({len(plan.spec['space'])} keys) in study '{plan.study_name}' "
        f"({plan.storage.split(':', 1)[0]} storage), {settings.n_trials} trials of {plan.budget} steps "
        f"into {plan.folder}",
        highlight=False,
        markup=False,
    )
    with monitor:
        if settings.n_trials == 0:
            results = []
        elif settings.n_jobs == 1:
            results = [run_worker(plan, SlotBoard(board), 0, budget)]
        else:
            results = _run_processes(plan, board, budget.value, context)
    messages = list(dict.fromkeys(r.message for r in results if r.message))
    user = next((r for r in results if r.status == 2), None)
    if user is not None:
        raise UserError(user.message)
    status = 1 if any(r.status == 1 for r in results) else 0
    best = plan.best_config if plan.best_config.is_file() else None
    outcome = StudyOutcome(status, best, messages)
    _report(outcome, monitor.summary(), console)
    return outcome


def stdout_console() -> Console:
    """The console of the report: the terminal's width, or wide when piped (as ``wsis``'s own)."""
    if sys.stdout.isatty() or os.environ.get("COLUMNS"):
        return Console()
    return Console(width=1000)  # a log file gets whole values, not cells cut to 80 columns


def _report(outcome: StudyOutcome, table: Any, console: Console) -> None:
    stdout = stdout_console()
    # Paths and messages are text, not rich markup.
    for message in outcome.messages:
        console.print(message, highlight=False, soft_wrap=True, markup=False)
    stdout.print(table)  # its text is escaped
    if outcome.best_config is None:
        stdout.print("no trial is complete yet: no best config", highlight=False)
    else:
        path = outcome.best_config
        for line in (f"best config: {path}", f"train it:    wsis train --config {path}"):
            stdout.print(line, highlight=False, soft_wrap=True, markup=False)


def tune_command(
    ctx: typer.Context,
    config: Annotated[
        Path | None, typer.Option("--config", "-c", help="The zoo config to tune (zoo_configs/*.yml).")
    ] = None,
    algo: Annotated[
        str | None,
        typer.Option("--algo", help="ddpg, ma_ddpg, pama_ddpg or pama_ddpg_plus (default: from the config)."),
    ] = None,
    n_trials: Annotated[
        int, typer.Option("--n-trials", help="Trials this command runs (rerun it to run more).")
    ] = 20,
    max_total_trials: Annotated[
        int | None,
        typer.Option("--max-total-trials", help="Stop when the study has this many finished trials, in all."),
    ] = None,
    n_jobs: Annotated[int, typer.Option("--n-jobs", help="Worker processes on this machine.")] = 1,
    storage: Annotated[
        str | None,
        typer.Option(
            "--storage",
            help="Optuna storage URL: sqlite:///PATH.db or postgresql://USER:PASSWORD@HOST:PORT/DB "
            "(default: sqlite:///<log-folder>/study.db).",
        ),
    ] = None,
    study_name: Annotated[
        str | None, typer.Option("--study-name", help="The study (default: the config file's name).")
    ] = None,
    log_folder: Annotated[
        Path, typer.Option("--log-folder", "-f", help="Root of the studies' folders (<log-folder>/<study>/).")
    ] = Path("logs/tune"),
    sampler: Annotated[str, typer.Option("--sampler", help="tpe, random, qmc or gp.")] = "tpe",
    pruner: Annotated[str, typer.Option("--pruner", help="median, halving or none.")] = "median",
    n_startup_trials: Annotated[
        int,
        typer.Option(
            "--n-startup-trials", help="Random trials before TPE/GP, and before the median pruner prunes."
        ),
    ] = 5,
    n_evaluations: Annotated[
        int, typer.Option("--n-evaluations", help="Validation evaluations per trial (pruning points).")
    ] = 5,
    n_timesteps: Annotated[
        int | None, typer.Option("-n", "--n-timesteps", help="Each trial's budget (default: the config's).")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of every trial and of the sampler.")] = 0,
    params: Annotated[
        list[str] | None,
        typer.Option(
            "-params", "--hyperparams", help="Overrides of the base config, key:value ... (as wsis train's)."
        ),
    ] = None,
    heartbeat_interval: Annotated[
        int,
        typer.Option(
            "--heartbeat-interval",
            help="Seconds between a running trial's heartbeats; a trial silent for twice this is "
            "failed and queued again.",
        ),
    ] = 60,
    progress: Annotated[
        bool, typer.Option("--progress/--no-progress", "-P", help="Show the progress display.")
    ] = True,
) -> None:
    """Search the hyperparameters of a learned method with Optuna, scored on the validation days."""
    extra = list(ctx.args)
    bad = [a for a in extra if ":" not in a or a.startswith("-")]
    if bad:
        raise UserError(
            f"tune: unexpected arguments {bad} (overrides of the config are key:value after -params)"
        )
    if config is None:
        raise UserError("tune: give --config FILE (a zoo config, e.g. zoo_configs/pama_ddpg_quick.yml)")
    if importlib.util.find_spec("optuna") is None:
        raise UserError("wsis tune needs Optuna: pip install 'sb3-wsis[tune]'")
    from sb3_wsis.training.tuning import TuneSettings

    settings = TuneSettings(
        config=config,
        algo=algo,
        n_trials=n_trials,
        max_total_trials=max_total_trials,
        n_jobs=n_jobs,
        storage=storage,
        study_name=study_name,
        log_folder=log_folder,
        sampler=sampler,
        pruner=pruner,
        n_startup_trials=n_startup_trials,
        n_evaluations=n_evaluations,
        n_timesteps=n_timesteps,
        seed=seed,
        params=(*(params or []), *extra),
        heartbeat_interval=heartbeat_interval,
        progress=progress,
    )
    outcome = run_study(settings, Console(stderr=True))
    if outcome.status != 0:
        raise typer.Exit(outcome.status)


__all__ = ["StudyOutcome", "run_study", "tune_command"]
