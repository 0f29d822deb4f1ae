"""rl-zoo3 as a client: train, enjoy and optimise pama_ddpg with rl-zoo3's own scripts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sb3_wsis.cli import main

rl_zoo3 = pytest.importorskip("rl_zoo3")

REPO = Path(__file__).resolve().parents[1]
QUICK = REPO / "zoo_configs" / "pama_ddpg_quick.yml"
COMMON = ["--algo", "pama_ddpg", "--env", "sb3_wsis/WSISLower-v0", "--gym-packages", "sb3_wsis"]


def zoo(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sb3_wsis.rl_zoo", *args],
        check=False,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_importing_the_package_registers_with_rl_zoo3() -> None:
    import sb3_wsis.rl_zoo
    from sb3_wsis.training import PAMADDPG

    sb3_wsis.rl_zoo.register()
    assert rl_zoo3.ALGOS["pama_ddpg"] is PAMADDPG
    assert {"pinn_ddpg", "ma_ddpg", "pama_ddpg_plus"} <= set(rl_zoo3.ALGOS)
    # Every bi-level zoo config is what rl-zoo3's -conf hands its algorithm's class.
    import yaml

    for path in sorted((REPO / "zoo_configs").glob("*_quick.yml")):
        entry = yaml.safe_load(path.read_text())["default"]
        if entry["algo"] == "ddpg":
            continue  # stock DDPG: our run keys are not its arguments (docs/learning.md)
        hyperparams = {k: v for k, v in entry.items() if k not in ("n_timesteps", "env_kwargs")}
        model = rl_zoo3.ALGOS[entry["algo"]](
            hyperparams.pop("policy"), "sb3_wsis/WSISLower-v0", **hyperparams
        )
        assert model.algo == entry["algo"]
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_SAMPLER

    assert "pama_ddpg" in HYPERPARAMS_SAMPLER


def test_rl_zoo3_trains_pama_ddpg_and_wsis_eval_plays_it(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    done = zoo(
        "train", *COMMON, "-conf", str(QUICK), "-n", "240", "-f", str(logs),
        "--eval-freq", "120", "--eval-episodes", "1", "--seed", "0",
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    (run,) = (logs / "pama_ddpg").iterdir()
    assert (run / "sb3_wsis-WSISLower-v0.zip").is_file() and (run / "best_model.zip").is_file()
    assert np.load(run / "evaluations.npz")["timesteps"].tolist() == [120, 240]
    out = tmp_path / "eval"
    argv = ["eval", "--policy", str(run), "--days", "low", "--baselines", "none", "--out", str(out)]
    assert main(argv) == 0
    assert json.loads((out / "run.json").read_text())["controller"].startswith("pama_ddpg")
    # rl-zoo3's enjoy plays the same run folder.
    shown = zoo("enjoy", *COMMON, "-f", str(logs), "--no-render", "-n", "150", cwd=tmp_path)
    assert shown.returncode == 0, shown.stderr[-2000:]
    assert "Episode Length 120" in shown.stdout


def test_rl_zoo3_reads_the_single_agent_zoo_config_as_pinn_ddpg(tmp_path: Path) -> None:
    """`--algo pinn_ddpg -conf zoo_configs/ddpg_quick.yml`: the project's own entry (its `algo`,
    run keys, string activation and separate actor learning rate) builds the model `wsis train`
    builds, and a bi-level entry is refused by name."""
    from sb3_wsis.policies import PINNDDPG

    logs = tmp_path / "logs"
    single = ["--algo", "pinn_ddpg", "--env", "sb3_wsis/WSIS-v0", "--gym-packages", "sb3_wsis"]
    conf = REPO / "zoo_configs" / "ddpg_quick.yml"
    done = zoo("train", *single, "-conf", str(conf), "-n", "60", "-f", str(logs), "--seed", "0", cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    (run,) = (logs / "pinn_ddpg").iterdir()
    model = PINNDDPG.load(run / "sb3_wsis-WSIS-v0.zip")
    assert model.num_timesteps == 60 and model.batch_size == 32
    assert model.actor_learning_rate == pytest.approx(1e-4) and model.learning_rate == pytest.approx(0.01)
    assert type(model.actor.mu[1]).__name__ == "ReLU"
    refused = zoo("train", *single, "-conf", str(QUICK), "-n", "60", "-f", str(logs), cwd=tmp_path)
    assert refused.returncode != 0 and "algo: pinn_ddpg takes the project's single-agent" in refused.stderr


def test_rl_zoo3_optimises_pama_ddpg_into_a_study(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    done = zoo(
        "train", *COMMON, "-conf", str(QUICK), "-n", "120", "-f", str(tmp_path / "opt"),
        "--optimize", "--n-trials", "2", "--n-jobs", "1", "--sampler", "random", "--pruner", "none",
        "--n-evaluations", "1", "--eval-episodes", "1", "--storage", storage, "--study-name", "pama",
        "--seed", "0",
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    import optuna

    study = optuna.load_study(study_name="pama", storage=storage)
    assert len([t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]) == 2


def test_the_launcher_says_how_to_use_it(capsys: pytest.CaptureFixture[str]) -> None:
    import sb3_wsis.rl_zoo

    assert sb3_wsis.rl_zoo.main(["fly"]) == 2
    assert "usage: python -m sb3_wsis.rl_zoo {train,enjoy}" in capsys.readouterr().err


def test_wsis_eval_applies_a_runs_vecnormalize(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import gymnasium as gym
    from stable_baselines3 import TD3
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sb3_wsis.hierarchical.normalization import NormalizedPredictor
    from sb3_wsis.hierarchical.saved_policy.loading import load

    conf = tmp_path / "td3.yml"
    conf.write_text(
        "sb3_wsis/WSISLower-v0:\n"
        "  n_timesteps: 150\n  policy: MlpPolicy\n  normalize: true\n  learning_starts: 50\n"
        "  policy_kwargs: 'dict(net_arch=[16, 16])'\n"
        "  env_kwargs: {config_overrides: {episode.minutes: 60}}\n"
    )
    logs = tmp_path / "logs"
    done = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "td3", "--env", "sb3_wsis/WSISLower-v0",
         "--gym-packages", "sb3_wsis", "-conf", str(conf), "-f", str(logs), "--eval-freq", "-1"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    (run,) = (logs / "td3").iterdir()
    stats = run / "sb3_wsis-WSISLower-v0" / "vecnormalize.pkl"
    assert stats.is_file()
    policy = load(run, trust_pickle=True)
    agent = policy.agents["lower"]
    assert isinstance(agent, NormalizedPredictor) and policy.normalization == stats
    # The same actions as the model behind SB3's own VecNormalize.
    model = TD3.load(run / "sb3_wsis-WSISLower-v0.zip")
    venv = VecNormalize.load(str(stats), DummyVecEnv([lambda: gym.make("sb3_wsis/WSISLower-v0")]))
    obs = np.random.default_rng(0).uniform(-1, 1, (20, 6)).astype(np.float32)
    want, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    got, _ = agent.predict(obs, deterministic=True)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    raw, _ = model.predict(obs, deterministic=True)
    assert not np.allclose(raw, want)  # normalisation matters for this model
    argv = ["eval", "--policy", str(run), "--trust-pickle", "--days", "low", "--baselines", "none"]
    assert main([*argv, "--out", str(tmp_path / "eval")]) == 0
    assert f"observations normalised with {stats}" in " ".join(capsys.readouterr().out.split())
