"""The two-agent trainer (the seed's Algorithm 1) and the saved two-agent policy.

- :class:`BilevelTrainer`: PAMA-DDPG / MA-DDPG training of the upper (farm) and lower (battery)
  agents on one environment, with evaluation on validation days, atomic checkpoints, resume and
  a progress bar;
- :class:`BilevelLayout`: the centralised Dict observations of both agents;
- :func:`load`, :func:`load_policy`, :func:`save_policy`: saved policies (bundle, folder or SB3
  zip with a manifest) behind the controller interface.
"""

from sb3_wsis.hierarchical.agents import AgentSettings, SpacesEnv, build_agent
from sb3_wsis.hierarchical.checkpoints import CheckpointStore
from sb3_wsis.hierarchical.evaluation import ValidationEvaluator
from sb3_wsis.hierarchical.manual import UpdateGate
from sb3_wsis.hierarchical.noise import GaussianNoise, OrnsteinUhlenbeckNoise, make_noise
from sb3_wsis.hierarchical.observations import AgentLayout, BilevelLayout
from sb3_wsis.hierarchical.saved_policy.loaded_policy import LoadedPolicy, check_compatible
from sb3_wsis.hierarchical.saved_policy.loading import load, load_policy
from sb3_wsis.hierarchical.saved_policy.saving import save_policy
from sb3_wsis.hierarchical.trainer import (
    BilevelTrainer,
    BilevelTrainingEnv,
    UpperAgentHook,
)

__all__ = [
    "AgentLayout",
    "AgentSettings",
    "BilevelLayout",
    "BilevelTrainer",
    "BilevelTrainingEnv",
    "CheckpointStore",
    "GaussianNoise",
    "LoadedPolicy",
    "OrnsteinUhlenbeckNoise",
    "SpacesEnv",
    "UpdateGate",
    "UpperAgentHook",
    "ValidationEvaluator",
    "build_agent",
    "check_compatible",
    "load",
    "load_policy",
    "make_noise",
    "save_policy",
]
