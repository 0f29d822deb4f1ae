"""The Gymnasium views over the plant: checkers, the info contract, seeding and timing."""

from __future__ import annotations

import typing

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_wsis  # noqa: F401  (registers the ids)
from sb3_wsis.envs import WSISJointEnv, WSISLowerEnv, WSISUpperEnv
from sb3_wsis.errors import ActionError, UserError
from sb3_wsis.system import RECORD_KEYS, MinuteRecord
from sb3_wsis.system.config import preset
from sb3_wsis.system.spaces import ActionScaling

ENV_IDS = ["sb3_wsis/WSIS-v0", "sb3_wsis/WSISLower-v0", "sb3_wsis/WSISUpper-v0"]
SHORT = {"episode.minutes": 60}


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("name", ["seed", "realistic"])
def test_checkers_pass(env_id: str, name: str) -> None:
    env = gym.make(env_id, config=name, config_overrides=SHORT)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_registered_ids_train_on_the_reward_settings_that_learn(env_id: str) -> None:
    from sb3_wsis.registration import LEARNING_DEFAULTS
    from sb3_wsis.system.config import load_config

    defaults = LEARNING_DEFAULTS[env_id]
    made = gym.make(env_id).unwrapped.config
    assert made == load_config("realistic", defaults)
    assert made.reward.scale == 0.01
    # The user's own keys win; a config object is taken as it is; the classes keep the presets.
    assert gym.make(env_id, config="seed", config_overrides={"reward.scale": 1.0}).unwrapped.config == (
        load_config("seed", {**defaults, "reward.scale": 1.0})
    )
    plain = load_config("realistic")
    assert plain.reward.scale == 1.0  # the preset itself is unchanged ...
    assert gym.make(env_id, config=plain).unwrapped.config == plain  # ... and a config object is kept


@pytest.mark.parametrize("cls", [WSISLowerEnv, WSISUpperEnv, WSISJointEnv])
def test_info_contract_and_episode_length(cls: type) -> None:
    env = cls("realistic", days="test", config_overrides=SHORT)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert info["day"] == "low"
    steps = 0
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.isfinite(reward)
        assert env.observation_space.contains(obs)
        assert set(RECORD_KEYS) <= set(info)
        assert info["alpha"].shape == (env.n_turbines,)
        done = terminated or truncated
        steps += 1
    expected = 60 if cls is WSISLowerEnv else 60 // env.f
    assert steps == expected
    assert truncated and not terminated


def test_every_record_is_a_minute_record() -> None:
    """The plant's record has MinuteRecord's keys, in its order, each holding its declared kind."""
    hints = typing.get_type_hints(MinuteRecord)
    assert tuple(hints) == RECORD_KEYS
    env = WSISLowerEnv("realistic", days="test", config_overrides={"episode.minutes": 5})
    env.reset(seed=0)
    for _ in range(5):
        info = env.step(env.action_space.sample())[4]
        assert tuple(info) == RECORD_KEYS
        for key, value in info.items():
            if hints[key] is int:
                assert isinstance(value, int) and not isinstance(value, bool), key
            elif hints[key] is float:
                assert isinstance(value, float), key
            else:  # NDArray[np.float64], one value per turbine
                assert isinstance(value, np.ndarray) and value.dtype == np.float64, key
                assert value.shape == (env.n_turbines,), key


def test_same_seed_same_training_episode() -> None:
    def rollout(seed: int) -> list[float]:
        env = WSISLowerEnv("realistic", days="train", config_overrides=SHORT)
        env.reset(seed=seed)
        env.action_space.seed(seed)
        return [env.step(env.action_space.sample())[1] for _ in range(30)]

    assert rollout(3) == rollout(3)
    assert rollout(3) != rollout(4)


def test_lower_env_record_is_consistent_physics() -> None:
    env = WSISLowerEnv("seed", days="test", config_overrides=SHORT)
    env.reset(seed=0)
    cfg = env.config
    prev = env.plant.p_grid_prev
    for k in range(60):
        _, reward, _, _, rec = env.step(np.array([np.sin(k)], dtype=np.float32))
        assert rec["P_G"] == rec["P_W"] - rec["P_B"]
        assert rec["P_FG"] == pytest.approx(abs(rec["P_G"] - prev))
        assert rec["P_W"] == pytest.approx(float(np.sum(rec["turbine_power"])))
        assert cfg.battery.e_min <= rec["E_B"] <= cfg.battery.e_max
        assert rec["C_deg"] >= 0 and rec["P_VG"] >= 0 and rec["G_L"] >= 0
        expected = (
            rec["revenue"] - rec["C_deg"] - cfg.reward.beta1 * rec["P_VG"] - cfg.reward.beta2 * rec["G_L"]
        )
        assert reward == pytest.approx(expected)
        prev = rec["P_G"]


def test_greedy_upper_by_default_and_kappa_penalty() -> None:
    env = WSISUpperEnv("seed", days="test", config_overrides=SHORT)
    env.reset(seed=0)
    # Action -1 asks for a = -m/2 < 0: clipped to 0 and charged kappa * distance.
    _, reward, _, _, info = env.step(-np.ones(env.n_turbines, dtype=np.float32))
    m = env.config.episode.induction_margin
    np.testing.assert_allclose(info["alpha_command"], 0.0)
    assert info["records"][0]["G_U"] == pytest.approx(env.n_turbines * m / 2)
    assert reward == pytest.approx(-env.config.reward.kappa * env.n_turbines * m / 2)  # no power at a = 0

    lower = WSISLowerEnv("seed", days="test", config_overrides=SHORT)
    lower.reset(seed=0)
    _, _, _, _, rec = lower.step(np.zeros(1, dtype=np.float32))
    np.testing.assert_allclose(rec["alpha_command"], 1 / 3)


def test_upper_decides_every_f_minutes_in_lower_env() -> None:
    from sb3_wsis.controllers.base import BaseController

    class Counting(BaseController):
        level = "upper"

        def __init__(self) -> None:
            super().__init__()
            self.calls = 0

        def act(self, obs):  # type: ignore[no-untyped-def]
            self.calls += 1
            return np.zeros(6, dtype=np.float32)

    upper = Counting()
    env = WSISLowerEnv("seed", days="test", upper=upper, config_overrides=SHORT)
    env.reset(seed=0)
    for _ in range(60):
        env.step(np.zeros(1, dtype=np.float32))
    assert upper.calls == 60 // 5


def test_action_scaling_round_trip() -> None:
    s = ActionScaling.from_config(preset("seed"))
    for p in (-3.0, -1.0, 0.0, 2.5, 3.0):
        assert s.battery_power(s.battery_action(p)) == pytest.approx(p)
    a = np.array([0.0, 0.1, 1 / 3, 0.5])
    np.testing.assert_allclose(s.inductions(s.induction_action(a)), a, atol=1e-6)


def test_grid_power_before_minute_zero_follows_the_first_decision() -> None:
    from sb3_wsis.controllers.wake_steering import WakeSteeringUpper

    env = WSISLowerEnv("seed", days="test", upper=WakeSteeringUpper(), config_overrides=SHORT)
    env.reset(seed=0)
    idle = np.array([env.scaling.battery_action(0.0)], dtype=np.float32)
    _, _, _, _, rec = env.step(idle)
    # Steady operation before the episode at the inductions of the first decision: no jump.
    assert rec["P_FG"] == 0.0
    assert not np.allclose(rec["alpha_command"], 1 / 3)


def test_battery_revenue_drops_only_the_farm_revenue() -> None:
    grid = WSISLowerEnv("seed", days="test", config_overrides=SHORT)
    battery = WSISLowerEnv("seed", days="test", config_overrides={**SHORT, "reward.lower_revenue": "battery"})
    grid.reset(seed=0)
    battery.reset(seed=0)
    for k in range(30):
        action = np.array([np.cos(k)], dtype=np.float32)
        _, r_grid, _, _, rec = grid.step(action)
        _, r_bat, _, _, _ = battery.step(action)
        assert r_grid - r_bat == pytest.approx(rec["price"] * rec["P_W"] / 60.0)
        assert r_bat == pytest.approx(
            -rec["price"] * rec["P_B"] / 60.0 - rec["C_deg"] - 5.0 * rec["P_VG"] - 10.0 * rec["G_L"]
        )


def test_wake_advection_delay_reaches_downstream_later() -> None:
    from sb3_wsis.data.days import WindDay
    from sb3_wsis.system.plant import Plant

    cfg = preset("seed").replace(**{"wake.advection_delay": True, "episode.minutes": 10})
    # 500 m at 4.17 m/s is two minutes (x / U = 120 s): turbine 1 sees a change at turbine 0
    # two minutes after it, turbine 2 (1000 m) four minutes after it.
    n = 10
    series = WindDay("steady", None, np.full(n, 500 / 120), np.full(n, 270.0), np.full(n, 300.0), "test")
    plant = Plant(cfg)
    plant.reset(series)  # greedy 1/3 everywhere, steady
    speeds = [plant.step(0.0)["turbine_speed"].copy()]
    plant.command_inductions([0.0] + [1 / 3] * 5)  # turbine 0 stops taking energy at minute 1
    for _ in range(6):
        speeds.append(plant.step(0.0)["turbine_speed"].copy())
    s = np.array(speeds)
    steady = s[0]
    np.testing.assert_allclose(s[1:3, 1], steady[1])  # minutes 1-2: the old wake still arrives
    assert s[3, 1] > steady[1] + 0.1  # minute 3: turbine 1 is unwaked by turbine 0
    np.testing.assert_allclose(s[3, 2], steady[2], atol=1e-12)  # turbine 2 waits for 4 minutes
    assert s[5, 2] > steady[2]

    no_delay = Plant(preset("seed").replace(**{"episode.minutes": 10}))
    no_delay.reset(series)
    no_delay.step(0.0)
    no_delay.command_inductions([0.0] + [1 / 3] * 5)
    assert no_delay.step(0.0)["turbine_speed"][1] > steady[1] + 0.1  # at once without the delay


def test_idle_is_idle_with_asymmetric_limits() -> None:
    s = ActionScaling.from_config(preset("seed").replace(**{"battery.p_discharge_max": 0.7}))
    idle = np.float32(s.battery_action(0.0))
    assert s.battery_power(idle) == 0.0
    assert s.battery_power(1.0) == 3.0 and s.battery_power(-1.0) == -0.7


def test_joint_env_first_observation_holds_the_grid_power_it_shows() -> None:
    env = WSISJointEnv("seed", days="test", config_overrides=SHORT)
    obs, _ = env.reset(seed=0)
    shown = float(obs[3]) * env.scales.power
    action = np.zeros(env.n_turbines + 1, dtype=np.float32)
    action[-1] = env.scaling.battery_action(0.0)
    _, _, _, _, info = env.step(action)
    first = info["records"][0]
    assert first["P_FG"] == pytest.approx(abs(first["P_G"] - shown), abs=1e-5)


def plant_state(env: WSISLowerEnv | WSISUpperEnv | WSISJointEnv) -> tuple[object, ...]:
    plant = env.plant
    return (plant.t, plant.energy, plant.p_grid_prev, plant.alpha_command.tolist(), plant._pending_gu)


@pytest.mark.parametrize("cls", [WSISLowerEnv, WSISUpperEnv, WSISJointEnv])
def test_malformed_or_non_finite_actions_are_refused_and_change_nothing(cls: type) -> None:
    env = cls("realistic", days="test", config_overrides=SHORT)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    size = env.action_space.shape[0]
    before = plant_state(env)
    good = np.zeros(size, dtype=np.float32)
    bad: list[object] = [None, np.zeros(size + 1), np.zeros(size - 1), np.zeros((size, 2)), "high"]
    for i in range(size):
        for value in (np.nan, np.inf, -np.inf):
            action = good.copy()
            action[i] = value
            bad.append(action)
    for action in bad:
        with pytest.raises(ActionError) as refused:
            env.step(action)
        message = str(refused.value)
        assert message.startswith(f"{cls.__name__} action: ") and "\n" not in message
        assert f"shape ({size},)" in message or "finite" in message
        assert plant_state(env) == before
    with pytest.raises(ValueError, match=rf"expected {size} finite number\(s\), shape \({size},\), got None"):
        env.step(None)
    _, reward, *_ = env.step(good)
    assert np.isfinite(reward) and env.plant.t > before[0]


def test_the_plant_refuses_non_finite_inductions_and_battery_requests() -> None:
    env = WSISLowerEnv("realistic", days="test", config_overrides=SHORT)
    env.reset(seed=0)
    plant = env.plant
    held = plant.alpha_command.copy()
    for alpha in ([np.nan] * plant.n, [0.3] * (plant.n - 1) + [np.inf], [0.3] * (plant.n + 1), None):
        with pytest.raises(ActionError, match="inductions: "):
            plant.command_inductions(alpha)
        assert np.array_equal(plant.alpha_command, held)
    for request in (np.nan, np.inf, None, "x"):
        with pytest.raises(ActionError, match="battery power request must be"):
            plant.step(request)  # type: ignore[arg-type]
        assert plant.t == 0
    # An upper controller that answers NaN inside the lower environment is refused the same way.
    env.upper.act = lambda obs: np.full(plant.n, np.nan, dtype=np.float32)  # type: ignore[method-assign]
    with pytest.raises(ActionError, match="finite"):
        env.reset(seed=0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_draws_a_frame_on_every_environment(env_id: str) -> None:
    env = gym.make(env_id, config_overrides=SHORT, days="test", render_mode="rgb_array")
    env.reset(seed=0, options={"day": "moderate-2", "start": 600})
    for _ in range(3):
        env.step(env.action_space.sample())
    frame = env.render()
    assert frame is not None and frame.shape == (300, 720, 3) and frame.dtype == np.uint8
    assert frame.std() > 10
    plain = gym.make(env_id, config_overrides=SHORT, days="test")
    plain.reset(seed=0)
    assert plain.unwrapped.render() is None
    with pytest.raises(UserError, match="render_mode: one of"):
        type(plain.unwrapped)(render_mode="video")


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({}, 233.0),  # the Jensen plant's wake table has 1-degree bins
        ({"wake.direction_resolution": 0.1}, 233.4),
        ({"plant.engine": "pywake"}, 233.4),  # PyWake takes any direction
    ],
)
def test_records_name_the_direction_the_wakes_were_evaluated_at(
    overrides: dict[str, object], expected: float
) -> None:
    fixed = {"data.direction": "fixed", "data.fixed_direction": 233.4, "episode.minutes": 5}
    env = WSISLowerEnv("realistic", days="test", config_overrides={**fixed, **overrides})
    env.reset(seed=0)
    info = env.step(env.action_space.sample())[4]
    assert info["wind_direction"] == 233.4
    assert info["wake_direction"] == pytest.approx(expected, abs=1e-9)
