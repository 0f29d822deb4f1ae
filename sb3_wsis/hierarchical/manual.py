"""SB3 off-policy models driven by hand: the one module that touches SB3's private API.

The bi-level trainer steps two models on one plant with two clocks, which
``OffPolicyAlgorithm.learn`` cannot do: it owns the environment loop. So the trainer plays
``learn``'s part itself, and everything of ``learn`` that SB3 keeps private is done here and
nowhere else (the package pins ``stable-baselines3>=2.9.2,<2.10``):

=============================  ====================================================================
here                           what it does in SB3's ``learn``
=============================  ====================================================================
:func:`start_session`          ``_setup_learn``: logger, start time, step budget, info buffers
:func:`sample_action`          ``collect_rollouts``: ``_last_obs`` then ``_sample_action`` (random
                               before ``learning_starts``, else the actor plus exploration noise)
:func:`store_transition`       ``_store_transition``: one transition, ``TimeLimit.truncated`` kept
:func:`finish_step`            ``_update_current_progress_remaining`` and ``_on_step`` per step
:func:`finish_episode`         ``_episode_num``, the episode-info buffer, the noise's reset
:class:`UpdateGate`            ``learning_starts`` / ``train_freq`` / ``gradient_steps`` gating
:func:`noise_sigma`            an action noise's standard deviation (SB3 keeps it in ``_sigma``)
=============================  ====================================================================

``tests/test_manual.py`` drives a stock SB3 ``DDPG`` through these functions and checks that its
weights equal those of ``DDPG.learn`` after the same steps, so an SB3 release that changes any of
them fails there, by name.
"""

from __future__ import annotations

import time
from collections import deque
from typing import Any

import numpy as np
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit

from sb3_wsis.hierarchical.observations import add_batch_axis


def start_session(model: OffPolicyAlgorithm, logger: Logger, total_timesteps: int) -> None:
    """What ``_setup_learn`` would do for a model driven by hand.

    :param model: the model.
    :param logger: its logger (SB3's ``train()`` records into it).
    :param total_timesteps: the model's own step budget (its learning-rate schedule runs on it).
    """
    model.set_logger(logger)
    model.start_time = time.time_ns()
    model._num_timesteps_at_start = model.num_timesteps
    model._total_timesteps = max(int(total_timesteps), 1)
    if model.ep_info_buffer is None:
        model.ep_info_buffer = deque(maxlen=model._stats_window_size)
        model.ep_success_buffer = deque(maxlen=model._stats_window_size)
    if model.action_noise is not None:
        model.action_noise.reset()


def sample_action(model: OffPolicyAlgorithm, obs: Any) -> tuple[np.ndarray, np.ndarray]:
    """The action to play and the one to store for observation ``obs``, as ``collect_rollouts``
    picks them (both with a batch axis of one)."""
    model._last_obs = add_batch_axis(obs)
    return model._sample_action(model.learning_starts, model.action_noise, 1)


def store_transition(
    model: OffPolicyAlgorithm,
    obs: Any,
    next_obs: Any,
    action: Any,
    reward: float,
    done: bool,
    truncated: bool,
) -> None:
    """One transition into ``model``'s replay buffer, in the batch-of-one layout SB3 stores.

    ``truncated`` goes in as ``TimeLimit.truncated`` so that SB3 bootstraps through a time limit.
    """
    assert model.replay_buffer is not None
    # The base buffer's type names the array form; a DictReplayBuffer (the centralised critic's)
    # overrides add with the dict form, under SB3's own ignore of that override.
    model.replay_buffer.add(
        add_batch_axis(obs),  # type: ignore[arg-type]
        add_batch_axis(next_obs),  # type: ignore[arg-type]
        action,
        np.array([reward], dtype=np.float32),
        np.array([done]),
        [{"TimeLimit.truncated": truncated}],
    )


def finish_step(model: OffPolicyAlgorithm, on_step: bool = True) -> None:
    """After a stored step: the learning-rate progress and (``on_step``) the model's ``_on_step``."""
    model._update_current_progress_remaining(model.num_timesteps, model._total_timesteps)
    if on_step:
        model._on_step()


def finish_episode(model: OffPolicyAlgorithm, episode_return: float, length: int, seconds: float) -> None:
    """An episode's end: its count, its entry in the info buffer (``rollout/ep_rew_mean``) and a
    reset of the exploration noise."""
    model._episode_num += 1
    assert model.ep_info_buffer is not None
    model.ep_info_buffer.append({"r": episode_return, "l": length, "t": seconds})
    if model.action_noise is not None:
        model.action_noise.reset()


def noise_sigma(noise: ActionNoise) -> np.ndarray:
    """The standard deviation of SB3's normal or Ornstein-Uhlenbeck action noise, flat, in
    float64 (rl-zoo3 builds such an object from a config's ``noise_type``/``noise_std``).

    :raise TypeError: another kind of noise.
    """
    if not isinstance(noise, NormalActionNoise | OrnsteinUhlenbeckActionNoise):
        raise TypeError(f"not a normal or Ornstein-Uhlenbeck action noise: {noise!r}")
    return np.asarray(noise._sigma, dtype=np.float64).ravel()


def episode_count(model: OffPolicyAlgorithm) -> int:
    """Episodes the model has finished."""
    return int(model._episode_num)


class UpdateGate:
    """``OffPolicyAlgorithm.learn``'s update rule for a model stepped by hand.

    A "rollout" is ``train_freq`` steps (or episodes); after each one, if the model has more than
    ``learning_starts`` steps, it does ``gradient_steps`` updates (``-1``: one per step of the
    rollout).

    :param model: the model (its ``train_freq`` converted to :class:`TrainFreq`).
    """

    def __init__(self, model: OffPolicyAlgorithm) -> None:
        self.model = model
        # SB3 types train_freq as the constructor's argument, an int or a pair.
        freq: object = model.train_freq
        assert isinstance(freq, TrainFreq), "the model's train_freq is converted in _setup_model"
        self.freq = freq
        self.steps = 0
        self.episodes = 0

    def step(self, episode_done: bool) -> int:
        """Count one step (and the episode's end); update when a rollout completes.

        :param episode_done: whether this step ended an episode.
        :return: the number of gradient steps done.
        """
        self.steps += 1
        self.episodes += int(episode_done)
        if self.freq.unit == TrainFrequencyUnit.STEP:
            complete = self.steps >= self.freq.frequency
        else:
            complete = self.episodes >= self.freq.frequency
        if not complete:
            return 0
        steps, self.steps, self.episodes = self.steps, 0, 0
        model = self.model
        if model.num_timesteps > 0 and model.num_timesteps > model.learning_starts:
            gradient_steps = model.gradient_steps if model.gradient_steps >= 0 else steps
            if gradient_steps > 0:
                model.train(gradient_steps=gradient_steps, batch_size=model.batch_size)
                return gradient_steps
        return 0


__all__ = [
    "UpdateGate",
    "episode_count",
    "finish_episode",
    "finish_step",
    "noise_sigma",
    "sample_action",
    "start_session",
    "store_transition",
]
