"""The two agents as SB3 models driven by a hand-written loop.

An SB3 model needs an environment at construction for its spaces; the bi-level trainer drives
the plant itself, so each model gets a :class:`SpacesEnv` that only carries the spaces.
:class:`AgentSettings` is one agent's hyperparameters (what a zoo config gives); the loop uses
SB3's private pieces only through :mod:`sb3_wsis.hierarchical.manual`, which plays
``OffPolicyAlgorithm.learn``'s part (and is tested against it).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

from sb3_wsis.controllers.residual import ResidualSpec
from sb3_wsis.hierarchical.noise import Seed, make_noise
from sb3_wsis.hierarchical.shaping import SocShaping
from sb3_wsis.policies.pinn_ddpg import PINNDDPG


class SpacesEnv(gym.Env):
    """An environment that only declares spaces (for building models driven by hand).

    :param observation_space: the agent's observation space.
    :param action_space: the agent's action space.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(self, observation_space: gym.Space[Any], action_space: gym.Space[Any]) -> None:
        super().__init__()
        self.observation_space = observation_space
        self.action_space = action_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        raise RuntimeError(
            "this model is driven by the bi-level trainer (sb3_wsis.hierarchical.BilevelTrainer); "
            "it has no environment of its own to learn() on"
        )

    def step(self, action: Any) -> Any:
        raise RuntimeError("SpacesEnv only carries spaces")


#: Model arguments an agent's settings may carry (PINNDDPG's constructor arguments).
MODEL_KEYS = (
    "learning_rate",
    "actor_learning_rate",
    "buffer_size",
    "learning_starts",
    "batch_size",
    "tau",
    "gamma",
    "train_freq",
    "gradient_steps",
    "omega_u",
    "omega_f",
    "physics_loss",
    "policy_delay",
    "target_policy_noise",
    "target_noise_clip",
    "action_l2",
    "flush_denormals",
    "policy_kwargs",
    "device",
)


@dataclass(frozen=True)
class AgentSettings:
    """One agent's hyperparameters.

    :param policy: SB3 policy name or class (``MlpPolicy``, ``CentralisedCriticPolicy``).
    :param model_kwargs: arguments of :class:`~sb3_wsis.policies.PINNDDPG` (see :data:`MODEL_KEYS`).
    :param noise_type: exploration noise (``normal``, ``ornstein-uhlenbeck`` or ``None``).
    :param noise_std: its standard deviation in units of the [-1, 1] action.
    :param residual: its action as a correction of a base controller, and its extra
        observation features (:mod:`sb3_wsis.controllers.residual`; default: neither).
    :param soc_shaping: potential-based shaping of its reward (battery agent only,
        :mod:`sb3_wsis.hierarchical.shaping`; default: none).
    """

    policy: str | type = "MlpPolicy"
    model_kwargs: dict[str, Any] = field(default_factory=dict)
    noise_type: str | None = "normal"
    noise_std: float = 0.1
    residual: ResidualSpec = field(default_factory=ResidualSpec)
    soc_shaping: SocShaping = field(default_factory=SocShaping)

    def with_kwargs(self, **kwargs: Any) -> AgentSettings:
        """A copy with some model arguments replaced."""
        return replace(self, model_kwargs={**self.model_kwargs, **kwargs})


def build_agent(
    settings: AgentSettings,
    observation_space: gym.Space[Any],
    action_space: gym.spaces.Box,
    seed: int | None,
    noise_seed: Seed,
) -> PINNDDPG:
    """A :class:`PINNDDPG` model over :class:`SpacesEnv` (not learn()-able on its own).

    :param settings: the agent's hyperparameters.
    :param observation_space: its observation space.
    :param action_space: its action space.
    :param seed: the model's seed (SB3 seeds Python, NumPy, torch and the action space with it).
    :param noise_seed: seed of the exploration noise's own generator.
    """
    noise = make_noise(settings.noise_type, settings.noise_std, int(np.prod(action_space.shape)), noise_seed)
    model = PINNDDPG(
        settings.policy,
        SpacesEnv(observation_space, action_space),
        action_noise=noise,
        seed=seed,
        **settings.model_kwargs,
    )
    if settings.residual.zero_init:
        zero_last_layer(model)
    return model


def zero_last_layer(model: PINNDDPG) -> None:
    """Set the actor's (and its target's) output layer to zero: the actor then outputs 0 for
    every observation, and its first gradients still move that layer (they are its inputs
    times the critic's action gradient), so learning starts from the base controller.

    Draws no random numbers, so every generator stays where the network's construction left it.
    """
    for actor in (model.actor, model.actor_target):
        linear = [m for m in actor.mu if isinstance(m, th.nn.Linear)][-1]
        with th.no_grad():
            linear.weight.zero_()
            linear.bias.zero_()
