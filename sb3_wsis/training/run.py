"""``wsis train``: run an experiment config into an rl-zoo style run folder.

Layout of ``<log_folder>/<algo>/<EnvName>_<N>/`` (``EnvName`` is the environment id with
slashes as dashes, ``N`` the next free run number):

- ``<EnvName>.zip``: the final policy (the single-agent SB3 zip for ``ddpg``; the two-agent
  bundle ``upper.zip`` + ``lower.zip`` + ``manifest.json`` for ``ma_ddpg``/``pama_ddpg``);
- ``best_model.zip``: the best policy on the validation days; ``evaluations.npz``;
- ``0.monitor.csv``: one row per training episode (``r``, ``l``, ``t``; the bi-level runs add
  the upper agent's return ``r_upper`` and the day);
- ``checkpoints/step_<steps>/`` and ``checkpoints/latest.json`` (:mod:`sb3_wsis.hierarchical.checkpoints`);
- ``logs/<agent>/progress.csv`` (and TensorBoard events when ``tensorboard`` is installed),
  ``logs/<agent>_<k>/`` for the k-th resumed session;
- ``<EnvName>/config.yml`` (the hyperparameters as run), ``args.yml``, ``command.txt``, and
  ``wsis_config.yml`` (the resolved system config).

``--resume DIR`` (a run folder or one of its checkpoints) continues from the latest checkpoint
with the run's own saved config: the step count, the replay buffers (when checkpoints hold
them), the noise and generator states and the evaluation history continue; the interrupted
episode is not replayed (a new day starts).
"""

from __future__ import annotations

import shlex
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import yaml
from rich.console import Console
from stable_baselines3.common.callbacks import BaseCallback

from sb3_wsis.common.io import atomic_write_text, check_output_folder, folder_error, new_numbered_folder
from sb3_wsis.common.yaml_io import load_yaml_file
from sb3_wsis.errors import ConfigError, UserError
from sb3_wsis.hierarchical.checkpoints import TRAINER_STATE, CheckpointStore, check_replay_buffers
from sb3_wsis.hierarchical.signals import GracefulStop
from sb3_wsis.hierarchical.trainer import BilevelTrainer
from sb3_wsis.system.config import dump_config
from sb3_wsis.training.single import SingleAgentTrainer
from sb3_wsis.training.zoo import Experiment, load_experiment

_console = Console(stderr=True)


def new_run_dir(log_folder: Path, algo: str, env_name: str) -> Path:
    """Create ``<log_folder>/<algo>/<env_name>_<N>`` with the next free ``N`` (from 1).

    :raise UserError: ``log_folder`` is a file, lies under one, or cannot be written.
    """
    check_output_folder(Path(log_folder), "--log-folder")
    try:
        return new_numbered_folder(Path(log_folder) / algo, env_name)
    except OSError as exc:
        raise folder_error(Path(log_folder), "--log-folder", exc) from None


def command_line(args: dict[str, Any]) -> str:
    """The ``wsis train`` command that reproduces ``args``."""
    parts = ["wsis", "train"]
    if args.get("config"):
        parts += ["--config", str(args["config"])]
    if args.get("algo"):
        parts += ["--algo", str(args["algo"])]
    if args.get("n_timesteps") is not None:
        parts += ["-n", str(args["n_timesteps"])]
    parts += ["--seed", str(args["seed"])]
    for p in args.get("params") or []:
        parts += ["-params", p]
    parts += ["--log-folder", str(args["log_folder"])]
    if args.get("resume"):
        parts += ["--resume", str(args["resume"])]
    return " ".join(shlex.quote(p) for p in parts)


def _write_run_files(run: Path, exp: Experiment, args: dict[str, Any]) -> None:
    meta = run / exp.env_name
    meta.mkdir(parents=True, exist_ok=True)
    entry = dict(exp.entry)
    env_kwargs = dict(entry.get("env_kwargs") or {})
    if exp.run["config"] is not None:
        env_kwargs["config"] = exp.run["config"]  # absolute when it was a file
    entry["env_kwargs"] = env_kwargs
    atomic_write_text(meta / "config.yml", yaml.safe_dump({exp.env_id: entry}, sort_keys=False))
    atomic_write_text(meta / "args.yml", yaml.safe_dump(args, sort_keys=False))
    atomic_write_text(meta / "command.txt", command_line(args) + "\n")
    dump_config(exp.config, meta / "wsis_config.yml")


def _find_run(resume: Path) -> tuple[Path, Path]:
    """The run folder and the checkpoint to continue from."""
    resume = Path(resume)
    if (resume / TRAINER_STATE).is_file():
        return resume.parent.parent, resume
    latest = CheckpointStore(resume / "checkpoints").latest()
    if latest is None:
        raise UserError(f"--resume '{resume}': no checkpoint there (a run folder or a checkpoint folder)")
    return resume, latest


def _saved_experiment(run: Path) -> tuple[Experiment, dict[str, Any]]:
    metas = [p.parent for p in run.glob("*/config.yml")]
    if len(metas) != 1:
        raise UserError(
            f"--resume '{run}': expected one <Env>/config.yml in the run folder, found {len(metas)}"
        )
    meta = metas[0]
    saved = load_yaml_file(meta / "config.yml", "run file")
    args = load_yaml_file(meta / "args.yml", "run file")
    if not isinstance(saved, dict) or len(saved) != 1 or not isinstance(args, dict):
        raise UserError(
            f"--resume '{run}': its {meta.name}/config.yml or args.yml is not what wsis train wrote"
        )
    ((_, entry),) = saved.items()
    entry = dict(entry)
    env_kwargs = dict(entry.get("env_kwargs") or {})
    env_kwargs["config"] = str(meta / "wsis_config.yml")  # the exact plant of the run
    entry["env_kwargs"] = env_kwargs
    return load_experiment(None, args.get("algo"), (), entry=entry), args


def _build(
    exp: Experiment, run: Path, seed: int, resume_from: Path | None
) -> BilevelTrainer | SingleAgentTrainer:
    r = exp.run
    common = {
        "seed": seed,
        "run_dir": run,
        "eval_freq": r["eval_freq"],
        "eval_at_start": r.get("eval_at_start", False),
        "n_eval_episodes": r["n_eval_episodes"],
        "save_freq": r["save_freq"],
        "save_replay_buffer": r["save_replay_buffer"],
        "keep_checkpoints": r["keep_checkpoints"],
        "log_interval": r["log_interval"],
        "resume_from": resume_from,
        "algo": exp.algo,
    }
    if exp.kind == "joint":
        return SingleAgentTrainer(exp.config, exp.agents["joint"], **common)
    return BilevelTrainer(
        exp.config, exp.agents["upper"], exp.agents["lower"], centralised=r["centralised"], **common
    )


def train(
    config_path: str | Path | None = None,
    algo: str | None = None,
    n_timesteps: int | None = None,
    seed: int | None = None,
    params: Sequence[str] | None = None,
    log_folder: str | Path = "logs",
    resume: str | Path | None = None,
    progress: bool = True,
    make_callback: Callable[[BilevelTrainer | SingleAgentTrainer], BaseCallback] | None = None,
) -> Path:
    """Train an experiment config; write the rl-zoo run folder; return it.

    :param config_path: the experiment config (``zoo_configs/*.yml``); not needed with ``resume``.
    :param algo: ``ddpg``, ``ma_ddpg`` or ``pama_ddpg`` (default: the entry's ``algo``, else the
        file's name).
    :param n_timesteps: the budget (default: the config's ``n_timesteps``; with ``resume``, the
        run's). Bi-level algorithms count minutes (lower steps), ``ddpg`` its ``f``-minute steps.
    :param seed: the seed (default 0; with ``resume``, the run's).
    :param params: ``key:value`` hyperparameter overrides (rl-zoo's ``-params``).
    :param log_folder: the root of the run folders.
    :param resume: a run folder or checkpoint to continue (uses the run's saved config).
    :param progress: show the rich progress bar and a summary line.
    :param make_callback: called with the trainer once it is built; the SB3 callback it returns
        runs after every step, once the step's evaluation (if any) is in
        ``trainer.evaluator.history``, and stops the run by returning ``False`` from
        ``on_step()`` (``wsis tune`` reports the validation evaluations to Optuna this way).
    :return: the run folder.
    """
    if resume is not None:
        if params:
            raise ConfigError("--resume continues a run with its saved config: -params cannot change it")
        run, checkpoint = _find_run(Path(resume))
        check_output_folder(run, "--resume")  # it writes checkpoints and logs into the run
        # SB3 loads replay buffers with pickle.load: prove they are only buffer data first.
        check_replay_buffers(checkpoint)
        exp, args = _saved_experiment(run)
        total = int(n_timesteps if n_timesteps is not None else args["n_timesteps"])
        seed = int(args["seed"])
        meta = run / exp.env_name
        resume_args = {**args, "n_timesteps": total, "resume": str(resume)}
        history = (
            (meta / "command.txt").read_text(encoding="utf-8") if (meta / "command.txt").is_file() else ""
        )
        atomic_write_text(meta / "command.txt", history + command_line(resume_args) + "\n")
        if progress:
            _console.print(f"resuming {run} from {checkpoint.name}")
    else:
        exp = load_experiment(config_path, algo, list(params or ()))
        total_value = n_timesteps if n_timesteps is not None else exp.run["n_timesteps"]
        if total_value is None:
            raise ConfigError(f"n_timesteps: not in '{config_path}'; give -n STEPS")
        total = int(total_value)
        if total < 1:
            raise ConfigError(f"-n: must be >= 1, got {total}")
        seed = 0 if seed is None else int(seed)
        if seed < 0:
            raise ConfigError(f"--seed: must be a non-negative integer, got {seed}")
        run = new_run_dir(Path(log_folder), exp.algo, exp.env_name)
        args = {
            "config": str(config_path),
            "algo": exp.algo,
            "env": exp.env_id,
            "n_timesteps": total,
            "seed": seed,
            "params": list(params or ()),
            "log_folder": str(log_folder),
            "resume": None,
        }
        _write_run_files(run, exp, args)
        checkpoint = None
        if progress:
            _console.print(f"training {exp.algo} on {exp.env_id} ({exp.config.name} preset) into {run}")
    import torch as th

    threads = th.get_num_threads()
    if exp.run["torch_threads"] is not None:
        # Process-wide in torch: set for the run, restored after (docs/learning.md, "Training speed").
        th.set_num_threads(exp.run["torch_threads"])
    try:
        try:
            trainer = _build(exp, run, seed, checkpoint)
        except UserError:
            # A mistake found while building (a record's column, its days) leaves no new run
            # folder that looks like a run; a resumed run's folder is the user's and stays.
            if resume is None:
                shutil.rmtree(run, ignore_errors=True)
            raise
        callback = None if make_callback is None else make_callback(trainer)
        trainer.learn(total, progress_bar=progress, callback=callback)
        # A Ctrl-C or SIGTERM during the final save waits for it: the model file is then whole
        # (and the save is atomic anyway, so an abort could only leave the previous state).
        with GracefulStop() as stop:
            trainer.save(run / f"{exp.env_name}.zip")
        if stop.requested:
            trainer.interrupted = True
            _console.print(
                f"{stop.signal_name} during the final save: the save was finished first, "
                f"{run / (exp.env_name + '.zip')} is complete"
            )
    finally:
        th.set_num_threads(threads)
    if progress:
        best = trainer.evaluator.best_mean_reward
        stopped = " (stopped early: resume with --resume)" if trainer.interrupted else ""
        _console.print(f"saved {run / (exp.env_name + '.zip')}; best validation reward {best:.4g}{stopped}")
    return run
