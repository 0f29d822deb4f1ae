"""PAMADDPG and MADDPG as SB3 algorithms: callbacks, save/load, predict, and the same training."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import (
    CheckpointCallback,
    EvalCallback,
    StopTrainingOnNoModelImprovement,
)
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_wsis.cli import main
from sb3_wsis.errors import ConfigError, PolicyError
from sb3_wsis.hierarchical import BilevelTrainer
from sb3_wsis.training import MADDPG, PAMADDPG, load_experiment

#: A small, fast experiment: two-hour days, small networks.
SMALL = {
    "learning_starts": 40,
    "batch_size": 16,
    "policy_kwargs": {"net_arch": [32, 32], "activation_fn": th.nn.ReLU},
    "env_kwargs": {
        "config_overrides": {"episode.minutes": 120, "reward.scale": 0.01, "reward.lower_revenue": "battery"}
    },
}


def digest(model) -> str:
    h = hashlib.sha256()
    for _, value in sorted(model.policy.state_dict().items()):
        h.update(value.detach().cpu().numpy().tobytes())
    return h.hexdigest()


def test_learn_trains_exactly_as_the_trainer_does() -> None:
    model = PAMADDPG("CentralisedCriticPolicy", "sb3_wsis/WSISLower-v0", seed=4, **SMALL)
    model.learn(300)
    entry = {"algo": "pama_ddpg", "policy": "CentralisedCriticPolicy", **SMALL, "lower": {"omega_f": 0.1}}
    entry["policy_kwargs"] = {"net_arch": [32, 32], "activation_fn": "ReLU"}
    exp = load_experiment(None, "pama_ddpg", (), entry=entry)
    trainer = BilevelTrainer(exp.config, exp.agents["upper"], exp.agents["lower"], seed=4)
    trainer.learn(300)
    assert model.num_timesteps == 300
    assert digest(model.lower) == digest(trainer.lower)
    assert digest(model.upper) == digest(trainer.upper)
    # A second learn() continues the clocks.
    model.learn(60)
    assert model.num_timesteps == 360


def test_sb3_callbacks_evaluate_checkpoint_and_stop(tmp_path: Path) -> None:
    model = MADDPG("CentralisedCriticPolicy", seed=0, **SMALL)
    stop = StopTrainingOnNoModelImprovement(max_no_improvement_evals=1, min_evals=1)
    evaluation = EvalCallback(
        model.make_env("validation"),
        eval_freq=60,
        n_eval_episodes=1,
        best_model_save_path=str(tmp_path),
        log_path=str(tmp_path),
        callback_after_eval=stop,
    )
    checkpoints = CheckpointCallback(save_freq=100, save_path=str(tmp_path), name_prefix="ma")
    model.learn(2000, callback=[evaluation, checkpoints])
    assert model.num_timesteps < 2000  # stopped by the no-improvement rule
    assert model.num_timesteps % 60 == 0
    results = np.load(tmp_path / "evaluations.npz")
    assert results["timesteps"].tolist() == list(range(60, model.num_timesteps + 1, 60))
    assert (tmp_path / "best_model.zip").is_file() and (tmp_path / "ma_100_steps.zip").is_file()
    # A function callback returning False stops at once.
    calls = []
    model.learn(500, callback=lambda _locals, _globals: calls.append(1) is not None)
    assert len(calls) == 1


def test_save_load_predict_and_wsis_eval(tmp_path: Path) -> None:
    model = PAMADDPG("CentralisedCriticPolicy", seed=1, **SMALL)
    model.learn(200)
    path = model.save(tmp_path / "pama")
    assert path == tmp_path / "pama.zip"
    loaded = PAMADDPG.load(path)
    env = model.make_env("validation")
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        a, _ = model.predict(obs, deterministic=True)
        b, _ = loaded.predict(obs, deterministic=True)
        np.testing.assert_array_equal(a, b)
        obs, *_ = env.step(a)
    mean, _ = evaluate_policy(loaded, loaded.make_env("validation"), n_eval_episodes=1)
    assert np.isfinite(mean)
    params = model.get_parameters()
    assert {"upper.policy", "lower.policy", "lower.actor.optimizer"} <= set(params)
    loaded.set_parameters(params)
    assert digest(loaded.lower) == digest(model.lower)
    # The bundle is wsis train's: wsis eval plays it.
    out = tmp_path / "eval"
    argv = ["eval", "--policy", str(path), "--days", "low", "--baselines", "none", "--out", str(out)]
    assert main(argv) == 0
    assert json.loads((out / "run.json").read_text())["controller"].startswith("pama_ddpg")
    # Loaded models train on.
    loaded.learn(60)
    assert loaded.num_timesteps == 260


def test_mistakes_are_one_clear_message(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="ma_ddpg has no physics term"):
        MADDPG("CentralisedCriticPolicy", lower={"omega_f": 0.1})
    with pytest.raises(ConfigError, match="unknown"):
        PAMADDPG("CentralisedCriticPolicy", learning_rat=0.1)
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("sb3_wsis/WSISLower-v0")]))
    with pytest.raises(ValueError, match="normalize: false"):
        PAMADDPG("CentralisedCriticPolicy", venv)
    with pytest.raises(ValueError, match="sb3_wsis environment"):
        PAMADDPG("CentralisedCriticPolicy", gym.make("Pendulum-v1"))
    ma = MADDPG("CentralisedCriticPolicy", **SMALL)
    path = ma.save(tmp_path / "ma.zip")
    with pytest.raises(PolicyError, match="not pama_ddpg"):
        PAMADDPG.load(path)
    with pytest.raises(ValueError, match="not the one the agents train on"):
        ma.set_env(gym.make("sb3_wsis/WSISLower-v0", config="seed"))
