"""The PettingZoo view of the bi-level problem: the API test, the same plant, the farm's timing."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test

from sb3_wsis.controllers.base import GreedyUpper
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.envs.parallel import BATTERY, FARM, parallel_env
from sb3_wsis.errors import ActionError
from sb3_wsis.system.spaces import ActionScaling

SHORT = {"episode.minutes": 60}
#: An hour of the most turbulent test day, with the wind above cut-in.
WINDY = {"day": "moderate-2", "start": 600}


def test_the_pettingzoo_parallel_api_test_passes() -> None:
    from sb3_wsis.envs import parallel_env as by_convention  # PettingZoo's naming

    env = by_convention(days="test", config_overrides=SHORT)
    assert env.observation_space("farm") is env.observation_space("farm")
    parallel_api_test(env, num_cycles=200)


def test_with_greedy_inductions_it_is_the_battery_environment() -> None:
    env = parallel_env(days="test", config_overrides=SHORT)
    lower = WSISLowerEnv(env.config, days="test", upper=GreedyUpper())
    obs, _ = env.reset(seed=5, options=WINDY)
    lower_obs, _ = lower.reset(seed=5, options=WINDY)
    greedy = ActionScaling.from_config(env.config).induction_action(np.full(env.config.n_turbines, 1 / 3))
    rng = np.random.default_rng(0)
    energy = 0.0
    while env.agents:
        np.testing.assert_array_equal(obs[BATTERY], lower_obs)
        battery = rng.uniform(-1, 1, 1).astype(np.float32)
        obs, rewards, _, truncations, infos = env.step({FARM: greedy, BATTERY: battery})
        lower_obs, reward, _, truncated, record = lower.step(battery)
        assert rewards[BATTERY] == reward and truncations[BATTERY] == truncated
        np.testing.assert_array_equal(infos[BATTERY]["P_W"], record["P_W"])
        energy += record["P_W"]
    assert energy > 60  # MW-minutes: the wind blew
    assert env.config.reward.scale == 0.01  # the registered ids' settings that learn


def test_the_farm_commits_each_block_one_minute_ahead_and_earns_eq_26() -> None:
    env = parallel_env(days="test", config_overrides=SHORT)
    f, n, scale = env.config.episode.f, env.config.n_turbines, env.config.reward.scale
    _, infos = env.reset(seed=0, options=WINDY)
    commanded, earned = [], 0.0
    for t in range(3 * f):
        acts = infos[FARM]["acts"]
        assert acts == ((t + 1) % f == 0)
        farm = np.full(n, -0.5 + 0.1 * t, dtype=np.float32)  # a different command every minute
        _, rewards, _, _, infos = env.step({FARM: farm, BATTERY: np.zeros(1, np.float32)})
        commanded.append(infos[BATTERY]["alpha_command"].copy())
        record = infos[BATTERY]
        want = scale * (record["price"] * record["P_W"] / 60 - env.config.reward.kappa * record["G_U"])
        assert rewards[FARM] == pytest.approx(want, rel=1e-12)
        earned += rewards[FARM]
    assert earned > 0
    # Blocks start at minutes f, 2f, ...: each holds the command given in the minute before.
    for k in (1, 2):
        block = commanded[k * f : (k + 1) * f]
        assert all(np.array_equal(block[0], c) for c in block)
        assert not np.array_equal(commanded[k * f - 1], block[0])


def test_bad_actions_are_one_message_and_change_nothing() -> None:
    env = parallel_env(days="test", config_overrides=SHORT)
    env.reset(seed=0)
    n = env.config.n_turbines
    with pytest.raises(ActionError, match="battery acts every minute"):
        env.step({FARM: np.zeros(n)})
    for _ in range(env.config.episode.f - 1):
        env.step({BATTERY: np.zeros(1)})  # the farm's action is not needed yet
    t = env._env.plant.t
    with pytest.raises(ActionError, match="give its inductions"):
        env.step({BATTERY: np.zeros(1)})
    with pytest.raises(ActionError, match=f"{n} finite numbers"):
        env.step({FARM: np.full(n, np.nan), BATTERY: np.zeros(1)})
    with pytest.raises(ActionError, match=f"{n} finite numbers"):
        env.step({FARM: np.zeros(n + 1), BATTERY: np.zeros(1)})
    assert env._env.plant.t == t


def test_render_draws_the_minute() -> None:
    env = parallel_env(days="test", config_overrides=SHORT, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(10):
        env.step({a: env.action_space(a).sample() for a in env.agents})
    frame = env.render()
    assert frame is not None and frame.shape == (300, 720, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # drawn, not blank
    assert parallel_env(days="test", config_overrides=SHORT).render() is None
    with pytest.raises(ValueError, match="render_mode"):
        parallel_env(render_mode="human")


def test_the_parameter_sharing_example_trains() -> None:
    pytest.importorskip("supersuit")
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "pettingzoo_parameter_sharing.py"
    spec = importlib.util.spec_from_file_location("example", path)
    assert spec is not None and spec.loader is not None
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    model = example.train(steps=256, seed=0, minutes=60)
    assert model.num_timesteps >= 256
    first = example.train(steps=256, seed=1, minutes=60)
    again = example.train(steps=256, seed=1, minutes=60)
    import torch as th

    for a, b in zip(first.policy.parameters(), again.policy.parameters(), strict=True):
        assert th.equal(a, b)  # same seed, same result
