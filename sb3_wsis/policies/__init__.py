"""Stable-Baselines3 pieces of PAMA-DDPG: the physics-informed DDPG and the centralised critic.

- :class:`PINNDDPG`: DDPG whose actor loss adds the power-smoothing residual (Eqs. 35-40), with
  an optional separate actor learning rate (the seed's Table 1);
- :class:`CentralisedCriticPolicy`: actor on the agent's ``local`` observation, critic on all
  keys (MA-DDPG's centralised training, decentralised execution, section 3.3), available to
  YAML configs as ``policy: CentralisedCriticPolicy``;
- :class:`KeysExtractor`: the features extractor that concatenates chosen Dict keys.
"""

from sb3_wsis.policies.centralised import GLOBAL_KEY, LOCAL_KEY, CentralisedCriticPolicy, KeysExtractor
from sb3_wsis.policies.pinn_ddpg import PINNDDPG, PhysicsSpec, power_smoothing_residual

__all__ = [
    "GLOBAL_KEY",
    "LOCAL_KEY",
    "PINNDDPG",
    "CentralisedCriticPolicy",
    "KeysExtractor",
    "PhysicsSpec",
    "power_smoothing_residual",
]
