"""The ``wsis`` command-line tool.

Every user mistake (a config key, a CSV row, an argument, a corrupt policy file) is a
:class:`~sb3_wsis.errors.UserError`: :func:`main` prints its one-line message and exits with
status 2, never a traceback.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from sb3_wsis.common.io import check_output_folder
from sb3_wsis.common.yaml_io import load_yaml_text
from sb3_wsis.errors import ConfigError, UserError
from sb3_wsis.system.config import load_config

# The commands import their implementations when they run, so that starting `wsis` does not
# load what only another command needs (matplotlib for `plot`, the reproduction's machinery).

app = typer.Typer(
    name="wsis",
    help="Coordinated power smoothing control of wind storage integrated systems (PAMA-DDPG).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
#: Width of the output when it goes to a file or a pipe: no terminal to fit, so no cut values.
PIPED_WIDTH = 1000


def stdout_console() -> Console:
    """The console of ``wsis``'s reports: the terminal's width, or :data:`PIPED_WIDTH` when piped.

    Rich falls back to 80 columns when stdout is not a terminal, and cuts table cells to fit
    (a profit becomes ``4,1…`` in a log file); ``COLUMNS`` still wins when set.
    """
    if sys.stdout.isatty() or os.environ.get("COLUMNS"):
        return Console()
    return Console(width=PIPED_WIDTH)


console = stdout_console()
err_console = Console(stderr=True)


@app.callback()
def _root() -> None:
    """Coordinated power smoothing control of wind storage integrated systems (PAMA-DDPG)."""


ConfigOption = Annotated[
    str | None,
    typer.Option("--config", "-c", help="YAML config file or preset name (seed, realistic)."),
]
ColumnsOption = Annotated[
    str | None,
    typer.Option(
        "--columns",
        help="Which header of a wind CSV is which column, e.g. speed=Spd_50m,direction=Dir_50m "
        "(the config key data.columns).",
    ),
]


def _columns(columns: str | None) -> dict[str, str]:
    """``--columns`` as a config override (checked where the config is built)."""
    return {} if columns is None else {"data.columns": columns}


@app.command()
def demo(
    config: ConfigOption = None,
    days: Annotated[
        str, typer.Option(help="Days: test, validation, names, ISO dates or a CSV path.")
    ] = "test",
    columns: ColumnsOption = None,
) -> None:
    """Run the plant on the four test days with no battery and print energy, profit, FS and VO."""
    from sb3_wsis.controllers.base import Team
    from sb3_wsis.envs.days import DaySource
    from sb3_wsis.evaluation.runner import play_day

    cfg = load_config(config, _columns(columns))
    source = DaySource(cfg, days)
    table = Table(title=f"No battery, greedy inductions ({cfg.name} preset)")
    for col in ("day", "energy (MWh)", "profit ($)", "FS (MW)", "VO", "max ramp (MW/min)", "10-min viol."):
        table.add_column(col, justify="right")
    for day in source.fixed_days():
        m = play_day(cfg, day, Team(name="no battery")).metrics
        table.add_row(
            day.name,
            f"{m['energy_mwh']:.1f}",
            f"{m['total_profit']:,.0f}",
            f"{m['FS']:.1f}",
            str(m["VO"]),
            f"{m['max_ramp']:.2f}",
            str(m["window_violations"]),
        )
    console.print(table)


def _register_train() -> None:
    from sb3_wsis.training.cli import train_command

    # rl-zoo's space-separated `-params a:1 b:2`: the values after the first arrive as extra args.
    app.command("train", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})(
        train_command
    )


_register_train()


def _register_tune() -> None:
    from sb3_wsis.training.tune_cli import tune_command

    # -params a:1 b:2 as for train.
    app.command("tune", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})(
        tune_command
    )


_register_tune()


def _parse_options(pairs: list[str], what: str) -> dict[str, object]:
    """``key=value`` pairs to a mapping; values are read as YAML scalars (numbers, booleans)."""
    out: dict[str, object] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise UserError(f"{what} {pair!r}: write it as key=value")
        try:
            out[key.strip()] = load_yaml_text(value, what)
        except ConfigError:  # not YAML: the text itself
            out[key.strip()] = value
    return out


@app.command("eval")
def eval_command(
    controller: Annotated[
        str | None, typer.Option("--controller", help="A baseline's name (see --list).")
    ] = None,
    policy: Annotated[
        Path | None,
        typer.Option("--policy", help="A saved policy: bundle, folder, SB3 .zip or wsis train run."),
    ] = None,
    days: Annotated[
        str, typer.Option(help="test, validation, day names, ISO dates (comma-separated) or a CSV.")
    ] = "test",
    config: ConfigOption = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Run folder (default runs/eval/<name>_<N>).")
    ] = None,
    fmt: Annotated[str, typer.Option("--format", help="table or json.")] = "table",
    baselines: Annotated[
        str, typer.Option(help="Comma-separated baselines for relative metrics, or 'none'.")
    ] = "no-battery,mpc,oracle",
    option: Annotated[
        list[str] | None, typer.Option("--option", "-o", help="Controller option key=value (repeatable).")
    ] = None,
    trust_pickle: Annotated[
        bool,
        typer.Option(
            "--trust-pickle",
            help="Load the policy with SB3's loader, which UNPICKLES it: a crafted file runs any code "
            "it holds. Only for files you trust; needed only for a bare SB3 zip without a manifest "
            "(by default only tensors are read, never unpickled).",
        ),
    ] = False,
    weights_only: Annotated[
        bool,
        typer.Option(
            "--weights-only",
            help="Accepted for compatibility and does nothing: loading is weights-only by default.",
        ),
    ] = False,
    list_controllers: Annotated[bool, typer.Option("--list", help="List the baselines and exit.")] = False,
    columns: ColumnsOption = None,
) -> None:
    """Play a controller (a baseline or a saved policy) on days and report metrics."""
    from sb3_wsis.commands.eval import run_eval
    from sb3_wsis.controllers.registry import describe_controllers

    if list_controllers:
        table = Table(title="Controllers (wsis eval --controller NAME)")
        table.add_column("name")
        table.add_column("what it does")
        for name, text in describe_controllers():
            table.add_row(name, text)
        console.print(table)
        return
    if fmt not in ("table", "json"):
        raise UserError(f"--format: must be 'table' or 'json', got {fmt!r}")
    if (controller is None) == (policy is None):
        raise UserError("give exactly one of --controller NAME or --policy PATH (see wsis eval --list)")
    if weights_only and trust_pickle:
        raise UserError("--weights-only and --trust-pickle contradict each other: give one")
    run_eval(
        controller=controller,
        policy=policy,
        days=days,
        config=config,
        out=out,
        fmt=fmt,
        baselines=baselines,
        options=_parse_options(option or [], "--option"),
        trust_pickle=trust_pickle,
        console=console,
        overrides=_columns(columns),
    )


@app.command("plot")
def plot(
    paths: Annotated[list[Path], typer.Argument(help="Run folders, files in them, or folders of runs.")],
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("plots"),
    kind: Annotated[str, typer.Option("--kind", help="auto, day, wind, relative or learning.")] = "auto",
    day: Annotated[str | None, typer.Option("--day", help="The day of a day figure.")] = None,
    start: Annotated[int | None, typer.Option("--start", help="First minute of a day figure.")] = None,
    minutes: Annotated[
        int | None, typer.Option("--minutes", help="Length of a day figure (minutes).")
    ] = None,
    baseline: Annotated[str, typer.Option("--baseline", help="Baseline of relative bars.")] = "mpc",
    fmt: Annotated[str, typer.Option("--format", help="png, pdf, svg, comma-separated.")] = "png,pdf",
    y: Annotated[list[str] | None, typer.Option("--y", help="Learning-curve column (repeatable).")] = None,
) -> None:
    """Draw the seed's figures from evaluation runs and training logs."""
    from sb3_wsis.plotting import plot_command

    for path in plot_command(paths, out, kind, day, start, minutes, baseline, fmt, y=y or None):
        typer.echo(str(path))


@app.command("reproduce")
def reproduce_command(
    quick: Annotated[
        bool, typer.Option("--quick", help="Small budgets and seeds: minutes, not hours.")
    ] = False,
    out: Annotated[Path | None, typer.Option("--out", help="Output folder (rerun it to resume).")] = None,
    seeds: Annotated[int | None, typer.Option("--seeds", help="Seeds per learned method.")] = None,
    robustness_seeds: Annotated[
        int | None,
        typer.Option("--robustness-seeds", help="Seeds per robustness variant (default: as --seeds)."),
    ] = None,
    jobs: Annotated[
        int | None,
        typer.Option(
            "--jobs",
            "-j",
            help="Runs in parallel (default: cores; with --address: every worker of the cluster).",
        ),
    ] = None,
    report_only: Annotated[
        bool, typer.Option("--report-only", help="Report what the folder holds now; run nothing.")
    ] = False,
    preset: Annotated[
        str | None,
        typer.Option(
            "--preset", help="System preset trained and tested on (default realistic; e.g. realistic-hifi)."
        ),
    ] = None,
    parts: Annotated[
        str | None,
        typer.Option(
            "--parts",
            help="Comma-separated pieces to run: comparison, completeness, robustness (default all).",
        ),
    ] = None,
    executor: Annotated[
        str,
        typer.Option(
            "--executor",
            # Help is rich markup, which would take "[cluster]" for a style tag.
            help="Where the pieces run: local (this machine's processes) or dask (a Dask cluster; "
            + escape("pip install 'sb3_wsis[cluster]'; docs/scaling.md)."),
        ),
    ] = "local",
    address: Annotated[
        str | None,
        typer.Option(
            "--address",
            help="The Dask scheduler to join (tcp://host:8786 or a scheduler file); without it "
            "--executor dask starts a local cluster of --jobs processes.",
        ),
    ] = None,
) -> None:
    """Reproduce the seed's section 4: comparison, completeness, PINN curves, robustness, figures."""
    from sb3_wsis.reproduce.command import reproduce, settings_for

    settings = settings_for(quick, seeds, robustness_seeds, preset, parts)
    folder = out or Path("runs") / f"reproduce-{settings.name}"
    check_output_folder(folder, "--out" if out else "the default output folder (give --out)")
    reproduce(
        folder,
        settings,
        workers=jobs,
        console=console,
        report_only=report_only,
        executor=executor,
        address=address,
    )


#: Most characters of an error message printed: a message that echoes a huge value stays readable.
MAX_MESSAGE = 2000


def _bounded(message: str) -> str:
    """``message`` on one line, its middle cut when it is longer than :data:`MAX_MESSAGE`.

    The end is kept: it usually says what is allowed.
    """
    message = " ".join(message.splitlines())
    if len(message) <= MAX_MESSAGE:
        return message
    head, tail = MAX_MESSAGE * 3 // 4, MAX_MESSAGE // 4
    return f"{message[:head]} ... ({len(message) - head - tail} characters cut) ... {message[-tail:]}"


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``wsis``: run the app, turn user errors into one message and status 2.

    :param argv: arguments (default ``sys.argv[1:]``).
    :return: the exit status.
    """
    with warnings.catch_warnings():
        # A warning for a user is one line naming what and how to change it, not a source line.
        warnings.showwarning = _one_line_warning
        return _run(argv)


def _one_line_warning(message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
    err_console.print(f"[yellow]warning:[/] {escape(str(message))}", highlight=False, soft_wrap=True)


def _run(argv: list[str] | None) -> int:
    try:
        app(args=argv, prog_name="wsis")
    except UserError as exc:
        message = escape(_bounded(str(exc)))  # the message is text, not rich markup
        err_console.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
        return 2
    except SystemExit as exc:  # typer/click end every run, usage errors included, this way
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

__all__ = ["app", "main"]
