"""The hand-driven SB3 loop (sb3_wsis.hierarchical.manual) is OffPolicyAlgorithm.learn's."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import DDPG, TD3
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import NormalActionNoise

from sb3_wsis.hierarchical.manual import (
    UpdateGate,
    episode_count,
    finish_episode,
    finish_step,
    sample_action,
    start_session,
    store_transition,
)


def make(cls: type, seed: int, train_freq: int | tuple[int, str]) -> DDPG:
    env = gym.make("Pendulum-v1", max_episode_steps=50)
    noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))
    return cls(
        "MlpPolicy",
        env,
        learning_starts=60,
        batch_size=16,
        train_freq=train_freq,
        gradient_steps=-1 if isinstance(train_freq, tuple) else 1,
        policy_kwargs={"net_arch": [16, 16]},
        action_noise=noise,
        seed=seed,
    )


def weights(model: DDPG) -> list[np.ndarray]:
    return [v.detach().cpu().numpy().copy() for _, v in sorted(model.policy.state_dict().items())]


@pytest.mark.parametrize(("cls", "train_freq"), [(DDPG, 1), (TD3, 2), (DDPG, (1, "episode"))])
def test_driving_by_hand_is_learn(cls: type, train_freq: int | tuple[int, str]) -> None:
    steps, seed = 250, 3  # whole episodes: with episode-unit train_freq SB3 ends a rollout at an episode end
    threads = th.get_num_threads()
    th.set_num_threads(1)
    try:
        reference = make(cls, seed, train_freq)
        reference.learn(steps)
        model = make(cls, seed, train_freq)
        env = model.get_env().envs[0]  # type: ignore[union-attr]
        start_session(model, Logger(folder=None, output_formats=[]), steps)
        gate = UpdateGate(model)
        obs, _ = env.reset(seed=seed)
        episode_return, length = 0.0, 0
        for _ in range(steps):
            action, buffer_action = sample_action(model, obs)
            next_obs, reward, terminated, truncated, _ = env.step(action[0])
            model.num_timesteps += 1
            done = terminated or truncated
            store_transition(
                model, obs, next_obs, buffer_action, float(reward), done, truncated and not terminated
            )
            finish_step(model)
            episode_return += float(reward)
            length += 1
            if done:
                finish_episode(model, episode_return, length, 0.0)
                episode_return, length = 0.0, 0
                obs, _ = env.reset()
            else:
                obs = next_obs
            gate.step(episode_done=done)
    finally:
        th.set_num_threads(threads)
    assert episode_count(model) == episode_count(reference) == steps // 50
    for mine, theirs in zip(weights(model), weights(reference), strict=True):
        np.testing.assert_array_equal(mine, theirs)


def test_noise_sigma_reads_sb3_noise_and_refuses_others() -> None:
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise, VectorizedActionNoise

    from sb3_wsis.hierarchical.manual import noise_sigma

    normal = NormalActionNoise(np.zeros(2), np.array([0.1, 0.2]))
    assert noise_sigma(normal).tolist() == [0.1, 0.2]
    ou = OrnsteinUhlenbeckActionNoise(np.zeros(1), np.full(1, 0.3))
    assert noise_sigma(ou).tolist() == [0.3]
    with pytest.raises(TypeError, match="Ornstein-Uhlenbeck"):
        noise_sigma(VectorizedActionNoise(normal, 2))
