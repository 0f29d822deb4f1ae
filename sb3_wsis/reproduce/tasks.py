"""The job functions of a reproduction: each runs in its own process and folder.

Signature ``task(out_dir, **kwargs) -> dict`` (JSON), see :mod:`sb3_wsis.reproduce.jobs`.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sb3_wsis.controllers.registry import make_team
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.envs.days import DaySource
from sb3_wsis.evaluation.evaluate import evaluate, write_run
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.hierarchical.checkpoints import CheckpointStore, read_trainer_state
from sb3_wsis.hierarchical.saved_policy.loading import load_policy
from sb3_wsis.system.config import WSISConfig, load_config
from sb3_wsis.training.run import train


def test_config(preset: str, overrides: Mapping[str, Any] | None, minutes: int) -> WSISConfig:
    """The config a test plays: the preset, the experiment's overrides, whole test episodes."""
    return load_config(preset, {**dict(overrides or {}), "episode.minutes": minutes})


def _evaluate_and_write(
    out_dir: Path, name: str, cfg: WSISConfig, days: str, team_factory: Any
) -> dict[str, Any]:
    source = DaySource(cfg, days)
    ev = evaluate(cfg, [source.get(n) for n in source.names], team_factory, name=name)
    write_run(out_dir / "run", ev, argv=["wsis", "reproduce"])
    return {"run": "run", "days": ev.per_day, "mean": ev.mean}


def eval_baseline(
    out_dir: Path, name: str, preset: str, days: str, minutes: int, overrides: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Play a registry baseline on the test days and write its run folder."""
    cfg = test_config(preset, overrides, minutes)
    return _evaluate_and_write(out_dir, name, cfg, days, lambda: make_team(name, cfg))


def train_agent(
    out_dir: Path,
    algo: str,
    config_path: str,
    seed: int,
    minutes: int,
    f: int,
    params: Sequence[str] = (),
) -> dict[str, Any]:
    """Train one learned method with one seed into ``out_dir`` (the rl-zoo layout)."""
    steps = max(minutes // f if algo == "ddpg" else minutes, 1)  # ddpg counts f-minute decisions
    previous = sorted((out_dir / algo).glob("*_*")) if (out_dir / algo).is_dir() else []
    run = previous[-1] if previous else None
    latest = CheckpointStore(run / "checkpoints").latest() if run is not None else None
    stopped = latest is not None and bool(read_trainer_state(latest).get("interrupted"))
    if run is not None and not stopped and any(p.name != "best_model.zip" for p in run.glob("*.zip")):
        pass  # finished before the job could record it: keep it
    elif run is not None and latest is not None:
        run = train(resume=run, n_timesteps=steps, progress=False)  # a killed job goes on
    else:
        if run is not None:
            shutil.rmtree(run)  # died before its first checkpoint: start it again
        run = train(
            config_path=config_path,
            algo=algo,
            n_timesteps=steps,
            seed=seed,
            params=list(params),
            log_folder=out_dir,
            progress=False,
        )
    latest = CheckpointStore(run / "checkpoints").latest()
    if latest is not None and read_trainer_state(latest).get("interrupted"):
        # A SIGTERM (a pool shutting down, a scheduler's kill) stops a training cleanly with a
        # checkpoint; the job must not count as done, so the next run resumes it.
        raise RuntimeError(f"training stopped at {latest.name} before its budget; rerun to resume it")
    checkpoints = CheckpointStore(run / "checkpoints").all()
    return {
        "run": str(run.relative_to(out_dir)),
        "checkpoints": [str(p.relative_to(out_dir)) for p in checkpoints],
    }


def _trained(deps: Mapping[str, Any] | None) -> tuple[Path, dict[str, Any]]:
    """The folder and result of the single training a job depends on."""
    (trained,) = (deps or {}).values()
    return Path(trained["_dir"]), trained


def _best_policy(run: Path) -> Path:
    """The model kept by the validation evaluation (as rl-zoo's EvalCallback), else the final one."""
    best = run / "best_model.zip"
    return best if best.is_file() else run


def eval_policy(
    out_dir: Path,
    name: str,
    preset: str,
    days: str,
    minutes: int,
    overrides: Mapping[str, Any] | None = None,
    deps: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Play the trained policy of the single dependency on the test days."""
    folder, trained = _trained(deps)
    policy = _best_policy(folder / trained["run"])
    cfg = test_config(preset, overrides, minutes)
    # The reproduction's own training output: SB3's full loader, as when it was trained.
    team = load_policy(policy, config=cfg, trust_pickle=True)
    team.name = name
    result = _evaluate_and_write(out_dir, name, cfg, days, lambda: team)
    result["policy"] = str(policy)
    return result


def sequence_day(config: WSISConfig, speeds: Sequence[float]) -> Any:
    """The seed's fixed wind sequence as a day, blowing along the row (its fixed direction)."""
    n = len(speeds)
    return WindDay(
        name="seed-sequence",
        date=None,
        speed=np.asarray(speeds, dtype=np.float64),
        direction=np.full(n, config.farm.orientation),
        price=None,
        source=f"the seed's fixed sequence {list(speeds)} m/s (section 4.4)",
    )


def pinn_curve(
    out_dir: Path, preset: str, speeds: Sequence[float], deps: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Play every checkpoint of the dependency's run on the fixed sequence (Fig. 7's test).

    :return: per checkpoint: training step, reward (the objective, $), total profit ($), FS (MW).
    """
    folder, trained = _trained(deps)
    cfg = load_config(preset, {"episode.minutes": len(speeds)})
    day = sequence_day(cfg, speeds)
    points = []
    for path in trained["checkpoints"]:
        step = int(Path(path).name.split("_")[-1])
        m = play_day(cfg, day, load_policy(folder / path, config=cfg, trust_pickle=True)).metrics
        points.append({"step": step, "reward": m["objective"], "profit": m["total_profit"], "FS": m["FS"]})
    return {"points": points}
