"""One agent of a saved policy from its SB3 model file.

By default nothing is unpickled: :func:`policy_from_weights` rebuilds the agent's SB3 policy
from its manifest entry, whose class, activation and features extractor must be names in the
tables below (nothing else is built), and reads only the tensors of ``policy.pth``. With
``trust_pickle`` the whole model is loaded with SB3's loader, which unpickles (a crafted file
can run any code); a bare SB3 zip, which has no manifest, can only be read that way, and
:func:`infer_kind` then tells its level from its spaces.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.utils import ConstantSchedule
from stable_baselines3.td3.policies import TD3Policy

from sb3_wsis.common.activations import ACTIVATIONS
from sb3_wsis.errors import PolicyError
from sb3_wsis.hierarchical.saved_policy.manifest import space_from_dict
from sb3_wsis.policies.centralised import LOCAL_KEY, CentralisedCriticPolicy, KeysExtractor
from sb3_wsis.policies.pinn_ddpg import PINNDDPG
from sb3_wsis.system.spaces import JOINT_OBS, LOWER_OBS, UPPER_OBS

# What weights-only loading may build: names in the manifest map to these, nothing else.
_POLICY_CLASSES: dict[str, type[TD3Policy]] = {
    "TD3Policy": TD3Policy,
    "MlpPolicy": TD3Policy,
    "CentralisedCriticPolicy": CentralisedCriticPolicy,
}
_EXTRACTORS = {"FlattenExtractor": FlattenExtractor, "KeysExtractor": KeysExtractor}


def policy_from_weights(entry: Mapping[str, Any], raw: bytes, source: Path) -> TD3Policy:
    """Rebuild an agent's policy from its manifest entry and load its weights (no unpickling)."""
    desc = entry["policy"]
    cls = _POLICY_CLASSES.get(desc.get("class", ""))
    activation = ACTIVATIONS.get(desc.get("activation_fn", ""))
    extractor = _EXTRACTORS.get(desc.get("features_extractor_class", ""))
    if cls is None or activation is None or extractor is None:
        raise PolicyError(
            f"policy '{source}': weights-only loading supports policies {sorted(_POLICY_CLASSES)}, "
            f"activations {sorted(ACTIVATIONS)} and extractors {sorted(_EXTRACTORS)}; got {desc}"
        )
    kwargs: dict[str, Any] = {
        "net_arch": desc["net_arch"],
        "activation_fn": activation,
        "n_critics": int(desc["n_critics"]),
        "features_extractor_class": extractor,
        "features_extractor_kwargs": dict(desc.get("features_extractor_kwargs") or {}),
        "share_features_extractor": bool(desc.get("share_features_extractor", False)),
        "normalize_images": bool(desc.get("normalize_images", True)),
    }
    if cls is CentralisedCriticPolicy:
        kwargs.update(actor_keys=desc["actor_keys"], critic_keys=desc["critic_keys"])
    action_space = space_from_dict(entry["action_space"])
    if not isinstance(action_space, spaces.Box):
        raise PolicyError(f"policy '{source}': the {entry['level']} agent's action space must be a Box")
    policy = cls(space_from_dict(entry["observation_space"]), action_space, ConstantSchedule(0.0), **kwargs)
    _, params, _ = load_from_zip_file(io.BytesIO(raw), load_data=False, device="cpu")
    if "policy" not in params:
        raise PolicyError(f"policy '{source}': no policy.pth in the {entry['level']} model")
    # SB3 types the loaded parameters as tensors; each is a module's state dict.
    policy.load_state_dict(params["policy"])  # type: ignore[arg-type]
    policy.set_training_mode(False)
    return policy


def load_agent(entry: Mapping[str, Any] | None, raw: bytes, source: Path, trust_pickle: bool) -> Any:
    """An agent from its SB3 model zip: an SB3 policy from its weights, or, trusted, the model.

    :param entry: the agent's manifest entry (``None`` for a bare SB3 zip).
    :param raw: the model zip's bytes.
    :param source: the policy it belongs to, for the messages.
    :param trust_pickle: load the whole model with SB3's unpickling loader.
    :raise PolicyError: a bare zip without ``trust_pickle``, or a file that cannot be read.
    """
    try:
        if not trust_pickle:
            if entry is None:
                raise PolicyError(
                    f"policy '{source}': an SB3 zip without a manifest can only be loaded by "
                    "unpickling it, which runs any code the file holds; pass --trust-pickle "
                    "(trust_pickle=True in Python) if the file is trusted"
                )
            return policy_from_weights(entry, raw, source)
        return PINNDDPG.load(io.BytesIO(raw), device="cpu")
    except PolicyError:
        raise
    except Exception as exc:  # a corrupt or foreign zip fails in many ways inside SB3 and torch
        raise PolicyError(f"policy '{source}': cannot be read ({type(exc).__name__}: {exc})") from None


def infer_kind(model: Any, source: Path) -> tuple[str, str]:
    """Kind and role of a bare SB3 model zip, from its spaces."""
    obs = getattr(model, "observation_space", None)
    if isinstance(obs, spaces.Dict):
        obs = obs.spaces.get(LOCAL_KEY)
    n_obs = int(np.prod(obs.shape)) if obs is not None and obs.shape is not None else -1
    n_act = int(np.prod(model.action_space.shape))
    if n_obs == len(UPPER_OBS):
        return "bilevel", "upper"
    if n_obs == len(LOWER_OBS) and n_act == 1:
        return "bilevel", "lower"
    if n_obs == len(JOINT_OBS):
        return "joint", "joint"
    raise PolicyError(f"policy '{source}': observations of size {n_obs} fit no level of the WSIS")


__all__ = ["infer_kind", "load_agent", "policy_from_weights"]
