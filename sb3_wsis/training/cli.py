"""The ``wsis train`` command's typer signature (registered by :mod:`sb3_wsis.cli`).

Register it with extra arguments allowed, so that rl-zoo's space-separated ``-params a:1 b:2``
works (click options take one value; the rest arrive as extra arguments)::

    app.command("train", context_settings={"allow_extra_args": True})(train_command)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from sb3_wsis.errors import UserError
from sb3_wsis.training.run import train


def train_command(
    ctx: typer.Context,
    config: Annotated[
        Path | None, typer.Option("--config", "-c", help="Experiment config (zoo_configs/*.yml).")
    ] = None,
    algo: Annotated[
        str | None, typer.Option("--algo", help="ddpg, ma_ddpg or pama_ddpg (default: from the config).")
    ] = None,
    n_timesteps: Annotated[
        int | None, typer.Option("-n", "--n-timesteps", help="Training budget (default: the config's).")
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Seed (default 0).")] = None,
    params: Annotated[
        list[str] | None,
        typer.Option("-params", "--hyperparams", help="Overrides key:value ... (e.g. learning_rate:0.001)."),
    ] = None,
    log_folder: Annotated[Path, typer.Option("--log-folder", "-f", help="Root of the run folders.")] = Path(
        "logs"
    ),
    resume: Annotated[
        Path | None,
        typer.Option(
            "--resume",
            help="Continue a run folder (or checkpoint) from its last checkpoint. This UNPICKLES the "
            "checkpoint's SB3 model zips and replay buffers (a crafted file runs any code it holds): "
            "resume only runs you trust. Replay buffers are first checked to hold only SB3 "
            "ReplayBuffer data.",
        ),
    ] = None,
    progress: Annotated[
        bool, typer.Option("--progress/--no-progress", "-P", help="Show the progress bar.")
    ] = True,
    record: Annotated[
        Path | None,
        typer.Option(
            "--record",
            help="Train on your own wind CSV: its days are split into training pool, validation and "
            "test days by the shipped record's rules (-params env_kwargs.config_overrides.data.record).",
        ),
    ] = None,
    columns: Annotated[
        str | None,
        typer.Option(
            "--columns",
            help="Which header of the wind CSV is which column, e.g. speed=Spd_50m,direction=Dir_50m "
            "(-params env_kwargs.config_overrides.data.columns).",
        ),
    ] = None,
) -> None:
    """Train ddpg, ma_ddpg or pama_ddpg from an rl-zoo style config into logs/<algo>/<Env>_<N>/."""
    extra = list(ctx.args)
    bad = [a for a in extra if ":" not in a or a.startswith("-")]
    if bad:
        raise UserError(f"train: unexpected arguments {bad} (hyperparameters are key:value after -params)")
    # The flags are spelled-out -params, given last so that they win over the config's keys; the
    # value is a quoted YAML string, so that a path is never read as a number or a mapping.
    data = {"record": record, "columns": columns}
    flags = [
        f"env_kwargs.config_overrides.data.{key}:{json.dumps(str(value))}"
        for key, value in data.items()
        if value is not None
    ]
    path = train(
        config_path=config,
        algo=algo,
        n_timesteps=n_timesteps,
        seed=seed,
        params=[*(params or []), *extra, *flags],
        log_folder=log_folder,
        resume=resume,
        progress=progress,
    )
    typer.echo(str(path))
