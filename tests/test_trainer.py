"""The two-agent trainer: Algorithm 1's bookkeeping, evaluation, checkpoints, resume and kills."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import torch as th

from sb3_wsis.controllers.base import BaseController
from sb3_wsis.envs.base import resolve_config
from sb3_wsis.envs.days import DaySource
from sb3_wsis.envs.upper import WSISUpperEnv
from sb3_wsis.hierarchical import (
    AgentSettings,
    BilevelTrainer,
    BilevelTrainingEnv,
    CheckpointStore,
    UpperAgentHook,
    load,
)

REPO = Path(__file__).resolve().parents[1]
OVERRIDES = {"episode.minutes": 60, "reward.scale": 0.01}


def settings(learning_starts: int = 30, **extra: object) -> tuple[AgentSettings, AgentSettings]:
    kwargs = {
        "policy_kwargs": {"net_arch": [16, 16]},
        "batch_size": 16,
        "buffer_size": 2000,
        "learning_starts": learning_starts,
        "learning_rate": 1e-2,
        "actor_learning_rate": 1e-4,
        "tau": 1e-3,
        **extra,
    }
    # As the zoo configs do: the upper agent's warm-up and discount follow from the lower's.
    upper_kwargs = {k: v for k, v in kwargs.items() if k != "learning_starts"}
    upper = AgentSettings("CentralisedCriticPolicy", upper_kwargs, "normal", 0.1)
    lower = AgentSettings("CentralisedCriticPolicy", dict(kwargs, omega_f=0.1), "normal", 0.1)
    return upper, lower


def trainer(run_dir: Path | None = None, seed: int = 0, **kwargs: object) -> BilevelTrainer:
    upper, lower = settings()
    return BilevelTrainer(
        "realistic", upper, lower, config_overrides=OVERRIDES, seed=seed, run_dir=run_dir, **kwargs
    )


class Scripted(BaseController):
    """Plays a fixed sequence of actions."""

    def __init__(self, level: str, actions: np.ndarray) -> None:
        super().__init__()
        self.level = level  # type: ignore[misc]
        self.actions = list(actions)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.actions.pop(0)


def test_upper_reward_is_the_upper_environments() -> None:
    # One source of rewards: the trainer's per-decision sums over the plant's records equal
    # WSISUpperEnv's reward (Eqs. 26-27) for the same day and actions.
    cfg = resolve_config("realistic", {"episode.minutes": 30, "reward.scale": 0.01})
    day = DaySource(cfg, "validation").get(0)
    rng = np.random.default_rng(0)
    inductions = rng.uniform(-1, 1, size=(6, cfg.n_turbines)).astype(np.float32)
    battery = rng.uniform(-1, 1, size=(30, 1)).astype(np.float32)

    upper_env = WSISUpperEnv(cfg, days=[day], lower=Scripted("lower", battery))
    upper_env.reset(options={"day": 0})
    expected = [upper_env.step(a)[1] for a in inductions]

    sums: list[float] = []
    hook = Scripted("upper", inductions)
    decide = hook.act

    def on_decision(obs: np.ndarray) -> np.ndarray:
        sums.append(0.0)
        return decide(obs)

    env = BilevelTrainingEnv(
        cfg,
        upper=UpperAgentHook(on_decision),
        # The trainer's clock: each decision's minutes summed as the records arrive.
        on_record=lambda r: sums.__setitem__(-1, sums[-1] + env.upper_reward(r)),
        days=[day],
    )
    env.reset(options={"day": 0})
    for a in battery:
        env.step(a)
    assert np.allclose(sums, expected, rtol=1e-12, atol=1e-12)


def test_algorithm1_bookkeeping() -> None:
    tr = trainer().learn(120)
    lower, upper = tr.lower, tr.upper
    assert (lower.num_timesteps, upper.num_timesteps, tr.episodes) == (120, 24, 2)
    assert (lower.replay_buffer.pos, upper.replay_buffer.pos) == (120, 24)
    # Semi-Markov upper agent: f minutes per transition, discounted gamma ** f, same warm-up.
    assert upper.gamma == pytest.approx(0.99**5)
    assert upper.learning_starts == 6
    # Updates after each step past learning_starts (SB3's rule), each agent on its own clock.
    assert lower._n_updates == 120 - 30
    assert upper._n_updates == 24 - 6
    # A day ends by its time limit: stored as done and truncated, so the critics bootstrap.
    for buffer, ends in ((lower.replay_buffer, [59, 119]), (upper.replay_buffer, [11, 23])):
        n = buffer.pos
        assert np.flatnonzero(buffer.dones[:n, 0]).tolist() == ends
        assert np.array_equal(buffer.timeouts[:n, 0], buffer.dones[:n, 0])
    # The upper reward is the summed farm revenue: positive in these winds.
    assert (upper.replay_buffer.rewards[:24, 0] > 0).all()


def test_same_seed_same_models() -> None:
    a = trainer(seed=3).learn(90)
    b = trainer(seed=3).learn(90)
    c = trainer(seed=4).learn(90)
    for role in ("upper", "lower"):
        sa = getattr(a, role).policy.state_dict()
        sb = getattr(b, role).policy.state_dict()
        sc = getattr(c, role).policy.state_dict()
        assert all(th.equal(sa[k], sb[k]) for k in sa)
        assert not all(th.equal(sa[k], sc[k]) for k in sa)


def test_evaluation_on_validation_days_keeps_the_best(tmp_path: Path) -> None:
    tr = trainer(tmp_path, eval_freq=60).learn(120)
    evaluations = np.load(tmp_path / "evaluations.npz")
    assert evaluations["timesteps"].tolist() == [60, 120]
    assert evaluations["results"].shape == (2, 1)
    assert evaluations["ep_lengths"].tolist() == [[60], [60]]
    cfg = tr.config
    assert set(tr.evaluator.days) <= set(DaySource(cfg, "validation").names)
    assert not set(tr.evaluator.days) & set(DaySource(cfg, "test").names)
    best = load(tmp_path / "best_model.zip")
    best_step = int(evaluations["timesteps"][int(np.argmax(evaluations["results"].mean(axis=1)))])
    assert best.manifest["num_timesteps"] == best_step
    for role in ("lower", "upper"):
        assert (tmp_path / "logs" / role / "progress.csv").is_file()
    monitor = (tmp_path / "0.monitor.csv").read_text().splitlines()
    assert monitor[1] == "r,l,t,r_upper,day" and len(monitor) == 4


def test_resume_continues_steps_and_replay_buffers(tmp_path: Path) -> None:
    first = trainer(tmp_path, save_freq=60, save_replay_buffer=True).learn(90)
    latest = first.checkpoints.latest()
    assert latest is not None and latest.name == "step_90"
    state = json.loads((latest / "trainer.json").read_text())
    assert (state["lower_steps"], state["upper_steps"], state["episodes"]) == (90, 18, 1)

    resumed = trainer(tmp_path, save_freq=60, save_replay_buffer=True, resume_from=latest)
    for role in ("upper", "lower"):
        old, new = getattr(first, role), getattr(resumed, role)
        assert new.num_timesteps == old.num_timesteps
        assert new.replay_buffer.pos == old.replay_buffer.pos
        for key in ("local", "global"):
            assert np.array_equal(new.replay_buffer.observations[key], old.replay_buffer.observations[key])
        assert all(th.equal(v, new.policy.state_dict()[k]) for k, v in old.policy.state_dict().items())
        assert new.action_noise.rng.bit_generator.state == old.action_noise.rng.bit_generator.state
        assert new._n_updates == old._n_updates
    resumed.learn(150)
    assert (resumed.lower.num_timesteps, resumed.lower.replay_buffer.pos) == (150, 150)
    assert resumed.upper.replay_buffer.pos == 18 + 12  # the cut day was dropped, a new one played
    assert (tmp_path / "logs" / "lower_1" / "progress.csv").is_file()
    assert CheckpointStore(tmp_path / "checkpoints").latest().name == "step_150"


def test_a_failed_checkpoint_write_leaves_the_last_good_one(tmp_path: Path) -> None:
    tr = trainer(tmp_path, save_freq=60).learn(60)
    store = tr.checkpoints
    good = store.latest()

    def crash(folder: Path) -> None:
        tr.upper.save(folder / "upper.zip")
        raise OSError("disk full")

    tr.write_checkpoint = crash  # type: ignore[method-assign]
    with pytest.raises(OSError):
        tr.learn(120)
    assert store.latest() == good
    assert load(good).manifest["num_timesteps"] == 60


KILLED_SCRIPT = """
import sys, time
from pathlib import Path
sys.path.insert(0, {tests!r})
from test_trainer import trainer
tr = trainer(Path({run!r}), save_freq=60, save_replay_buffer=True).learn(60)

def slow(folder):
    tr.upper.save(folder / "upper.zip")
    (folder / "lower.zip").write_bytes(b"half a zip")
    print("WRITING", flush=True)
    time.sleep(120)

tr.write_checkpoint = slow
tr.learn(120)
"""


def test_a_kill_during_a_checkpoint_write_leaves_a_readable_checkpoint(tmp_path: Path) -> None:
    script = textwrap.dedent(KILLED_SCRIPT).format(tests=str(REPO / "tests"), run=str(tmp_path))
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 120
        line = ""
        while "WRITING" not in line and time.monotonic() < deadline:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            if not line and proc.poll() is not None:
                break
        assert "WRITING" in line, "the child never reached the checkpoint write"
        proc.kill()  # SIGKILL: no cleanup runs
    finally:
        proc.wait(timeout=30)
    store = CheckpointStore(tmp_path / "checkpoints")
    assert any((tmp_path / "checkpoints").glob(".tmp-*")), "the half-written checkpoint is left behind"
    latest = store.latest()
    assert latest is not None and latest.name == "step_60"
    assert load(latest).manifest["num_timesteps"] == 60
    resumed = trainer(tmp_path, resume_from=latest)
    assert (resumed.lower.num_timesteps, resumed.lower.replay_buffer.pos) == (60, 60)
    resumed.save_checkpoint()  # the next write cleans the leftovers
    assert not any((tmp_path / "checkpoints").glob(".tmp-*"))
