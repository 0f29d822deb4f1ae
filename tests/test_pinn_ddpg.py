"""PINN-DDPG: the physics actor loss (Eqs. 35-40), its exact DDPG limit, and what it saves."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.logger import configure
from stable_baselines3.common.noise import NormalActionNoise

import sb3_wsis  # noqa: F401  (registers the ids)
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.policies import PINNDDPG, PhysicsSpec, power_smoothing_residual

SHORT = {"episode.minutes": 60}
SPEC = PhysicsSpec(p_w_index=4, p_g_prev_index=3, power_scale=15.0, p_low=-3.0, p_high=3.0, ramp_limit=3.0)


def lower_env() -> gym.Env:
    return gym.make("sb3_wsis/WSISLower-v0", config="realistic", config_overrides=SHORT)


def trained(cls: type, steps: int = 240, **kwargs: object) -> DDPG:
    model = cls(
        "MlpPolicy",
        lower_env(),
        learning_starts=60,
        batch_size=16,
        policy_kwargs={"net_arch": [16, 16]},
        action_noise=NormalActionNoise(np.zeros(1), np.full(1, 0.1)),
        seed=7,
        **kwargs,
    )
    return model.learn(steps)


def test_omega_f_zero_reproduces_stock_ddpg_exactly() -> None:
    stock = trained(DDPG)
    pinn = trained(PINNDDPG, omega_f=0.0)
    ours, theirs = pinn.policy.state_dict(), stock.policy.state_dict()
    assert list(ours) == list(theirs)
    for key in theirs:
        assert th.equal(ours[key], theirs[key]), key
    for opt in ("actor", "critic"):
        a = getattr(pinn, opt).optimizer.state_dict()["state"]
        b = getattr(stock, opt).optimizer.state_dict()["state"]
        assert all(th.equal(a[i]["exp_avg"], b[i]["exp_avg"]) for i in b)
    assert np.array_equal(pinn.replay_buffer.actions, stock.replay_buffer.actions)
    assert pinn._n_updates == stock._n_updates == 180


def test_physics_weight_changes_the_actor() -> None:
    stock = trained(DDPG)
    pinn = trained(PINNDDPG, omega_f=1.0)
    assert not th.equal(pinn.actor.mu[0].weight, stock.actor.mu[0].weight)
    # The critic of the first update saw the same batch, so it diverges only through the actor.
    assert pinn._n_updates == stock._n_updates


def test_residual_by_hand() -> None:
    obs = th.zeros(3, 6)
    obs[:, 4] = 10.0 / 15.0  # P_W = 10 MW
    obs[:, 3] = 8.0 / 15.0  # P_G(t-1) = 8 MW
    actions = th.tensor([[0.0], [2.0 / 3.0], [-1.0]])  # P_B = 0, 2, -3 MW
    residual = power_smoothing_residual(obs, actions, SPEC)
    # (P_W - P_B - P_G_prev) / (1 min * 3 MW/min)
    assert th.allclose(residual, th.tensor([2.0 / 3.0, 0.0, 5.0 / 3.0]), atol=1e-6)
    as_dict = power_smoothing_residual({"local": obs, "global": th.zeros(3, 2)}, actions, SPEC)
    assert th.equal(as_dict, residual)


def test_residual_is_the_plants_ramp_when_the_battery_is_free() -> None:
    # One source of physics: in torch the residual equals the plant's P_G(t) - P_G(t-1) over the
    # threshold, for requests the battery's safety projection leaves unchanged.
    env = WSISLowerEnv("realistic", days="validation", config_overrides=SHORT)
    spec = PhysicsSpec.from_mapping(env.physics_spec())
    obs, _ = env.reset(options={"day": 0})
    for a in (0.3, -0.4, 0.1, 0.0, -0.2):
        action = np.array([a], dtype=np.float32)
        residual = power_smoothing_residual(th.as_tensor(obs[None]), th.as_tensor(action[None]), spec)
        next_obs, _, _, _, record = env.step(action)
        assert record["P_B"] == pytest.approx(record["P_B_request"])
        ramp = (record["P_G"] - obs[3] * spec.power_scale) / spec.ramp_limit
        assert float(residual[0]) == pytest.approx(ramp, abs=1e-5)
        obs = next_obs


def test_physics_loss_alone_teaches_smoothing() -> None:
    model = PINNDDPG(
        "MlpPolicy",
        lower_env(),
        learning_starts=200,
        batch_size=64,
        omega_u=0.0,
        omega_f=1.0,
        actor_learning_rate=3e-3,
        policy_kwargs={"net_arch": [32, 32]},
        seed=1,
    ).learn(200)
    model.set_logger(configure(None, []))
    batch = model.replay_buffer.sample(256)
    before = model.physics_loss(batch.observations, model.actor(batch.observations)).item()
    model.train(gradient_steps=150, batch_size=64)
    after = model.physics_loss(batch.observations, model.actor(batch.observations)).item()
    assert after < 0.5 * before


def test_physics_loss_is_logged_beside_the_losses(tmp_path) -> None:
    model = PINNDDPG(
        "MlpPolicy",
        lower_env(),
        learning_starts=30,
        batch_size=16,
        omega_f=0.5,
        policy_kwargs={"net_arch": [8]},
        seed=0,
    )
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(120, log_interval=1)
    frame = pd.read_csv(tmp_path / "progress.csv")
    for column in ("train/actor_loss", "train/critic_loss", "train/physics_loss"):
        assert frame[column].notna().any(), column


def test_weights_and_learning_rates_live_in_the_saved_model(tmp_path) -> None:
    model = trained(PINNDDPG, omega_u=0.8, omega_f=0.5, learning_rate=1e-2, actor_learning_rate=1e-4)
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)
    assert model.critic.optimizer.param_groups[0]["lr"] == pytest.approx(1e-2)
    model.save(tmp_path / "model.zip")
    loaded = PINNDDPG.load(tmp_path / "model.zip", env=lower_env())
    assert (loaded.omega_u, loaded.omega_f, loaded.actor_learning_rate) == (0.8, 0.5, 1e-4)
    assert loaded.physics_spec == model.physics_spec
    obs = np.stack([loaded.observation_space.sample() for _ in range(8)])
    assert np.array_equal(loaded.predict(obs)[0], model.predict(obs)[0])
    loaded.learn(60, reset_num_timesteps=False)  # trains on after loading
    assert loaded.actor.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)


def test_bad_arguments() -> None:
    joint = gym.make("sb3_wsis/WSIS-v0", config="realistic", config_overrides=SHORT)
    with pytest.raises(ValueError, match="physics_spec"):
        PINNDDPG("MlpPolicy", joint, omega_f=1.0)
    with pytest.raises(ValueError, match=">= 0"):
        PINNDDPG("MlpPolicy", lower_env(), omega_f=-1.0)
    with pytest.raises(ValueError, match="unknown keys"):
        PhysicsSpec.from_mapping({**SPEC.to_dict(), "typo": 1})
