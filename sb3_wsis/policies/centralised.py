"""Centralised critic, decentralised actor (MA-DDPG, seed section 3.3).

Each agent's observation is a :class:`gymnasium.spaces.Dict` with a ``local`` key (what the agent
sees when it acts) and a ``global`` key (what only training may use: the other agent's
observation and action). :class:`CentralisedCriticPolicy` builds the actor on the ``local`` keys
and the critic on all keys, so the actor runs on its own observation at execution
(decentralised execution) while the critic is trained on the joint information (centralised
training), as in Eqs. (30)-(32).

The critic sees the other agent's action as it was *stored in the observation* by the trainer
(:mod:`sb3_wsis.hierarchical.observations`), also in the target of Eq. (31): this is the
"stored action" variant of MADDPG, not the variant that re-evaluates the other agent's target
policy on the next observation (that one needs index-aligned sampling across both replay
buffers, which the two agents' different clocks, one minute and ``f`` minutes, rule out).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.td3.policies import Actor, TD3Policy
from torch import nn

#: Key of the agent's own observation in a centralised Dict observation.
LOCAL_KEY = "local"
#: Key of the information only the critic sees.
GLOBAL_KEY = "global"


class KeysExtractor(BaseFeaturesExtractor):
    """Flatten and concatenate chosen keys of a Dict observation, in the given order.

    :param observation_space: a Dict of Box spaces.
    :param keys: the keys to read (default: all keys of the space, in its order).
    """

    def __init__(self, observation_space: spaces.Dict, keys: Sequence[str] | None = None) -> None:
        if not isinstance(observation_space, spaces.Dict):
            raise TypeError(f"KeysExtractor needs a Dict observation space, got {observation_space}")
        chosen = list(observation_space.spaces) if keys is None else list(keys)
        missing = [k for k in chosen if k not in observation_space.spaces]
        if missing or not chosen:
            raise ValueError(
                f"KeysExtractor: keys {chosen} must be a non-empty subset of {list(observation_space.spaces)}"
            )
        dim = sum(get_flattened_obs_dim(observation_space.spaces[k]) for k in chosen)
        super().__init__(observation_space, features_dim=dim)
        self.keys = chosen
        self.flatten = nn.Flatten()

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        return th.cat([self.flatten(observations[k]) for k in self.keys], dim=1)


class CentralisedCriticPolicy(TD3Policy):
    """TD3/DDPG policy whose actor reads ``actor_keys`` and whose critic reads ``critic_keys``.

    Same arguments as :class:`~stable_baselines3.td3.policies.TD3Policy`, plus:

    :param actor_keys: keys of the Dict observation the actor (and its target) sees;
        default ``("local",)``.
    :param critic_keys: keys the critic (and its target) sees; default all keys.
    """

    # Narrower than TD3Policy's: a Dict observation (checked below), of which the actor and the
    # critic each read their own keys.
    observation_space: spaces.Dict
    features_extractor_class: type[KeysExtractor]

    def __init__(
        self,
        observation_space: spaces.Dict,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[KeysExtractor] = KeysExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        share_features_extractor: bool = False,
        actor_keys: Sequence[str] = (LOCAL_KEY,),
        critic_keys: Sequence[str] | None = None,
    ) -> None:
        if not isinstance(observation_space, spaces.Dict):
            raise ValueError(
                "CentralisedCriticPolicy needs a Dict observation space with 'local' and 'global' keys "
                f"(see sb3_wsis.hierarchical.observations), got {observation_space}"
            )
        if share_features_extractor:
            raise ValueError(
                "CentralisedCriticPolicy: actor and critic read different keys, so they cannot share"
            )
        if features_extractor_kwargs and "keys" in features_extractor_kwargs:
            raise ValueError(
                "CentralisedCriticPolicy: give actor_keys/critic_keys, not features_extractor_kwargs.keys"
            )
        # Set before TD3Policy.__init__, which builds the networks through make_actor/make_critic.
        self.actor_keys = list(actor_keys)
        self.critic_keys = list(observation_space.spaces) if critic_keys is None else list(critic_keys)
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=net_arch,
            activation_fn=activation_fn,
            features_extractor_class=features_extractor_class,
            features_extractor_kwargs=features_extractor_kwargs,
            normalize_images=normalize_images,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            n_critics=n_critics,
            share_features_extractor=False,
        )

    def set_training_mode(self, mode: bool) -> None:
        """Put the actor and the critic in training (or evaluation) mode, as
        ``TD3Policy.set_training_mode`` does (the target networks stay in evaluation mode).

        SB3 switches twice a step (``predict`` to act, ``train`` to learn), and ``Module.train``
        walks the tree recursively through generators each time; a flat list of the modules,
        made once, does the same for a fraction of the cost.
        """
        modules: list[nn.Module] | None = self.__dict__.get("_mode_modules")
        if modules is None:
            # Kept out of nn.Module's registries: the list is a view, not a submodule.
            modules = self.__dict__["_mode_modules"] = [*self.actor.modules(), *self.critic.modules()]
        for module in modules:
            module.training = mode
        self.training = mode

    def _keys_extractor(self, keys: list[str]) -> BaseFeaturesExtractor:
        return self.features_extractor_class(
            self.observation_space, keys=keys, **self.features_extractor_kwargs
        )

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> Actor:
        if features_extractor is None:
            features_extractor = self._keys_extractor(self.actor_keys)
        return super().make_actor(features_extractor)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        if features_extractor is None:
            features_extractor = self._keys_extractor(self.critic_keys)
        return super().make_critic(features_extractor)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(actor_keys=self.actor_keys, critic_keys=self.critic_keys)
        return data
