"""The manifest of a saved policy: what it records, built at saving and checked at loading.

A manifest is JSON (``manifest.json`` in a bundle or folder, ``wsis_manifest.json`` inside an
SB3 zip): the decision period ``f``, each agent's spaces, observation and action layouts and
network architecture, the system config the policy was trained on and the versions of what
produced it. Loading trusts nothing in it: :func:`read_manifest` checks its format, its agents
and their observation layouts against this version's, and :func:`member_name` that each model
file it names stays inside the policy.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_wsis.common.versions import versions as package_versions
from sb3_wsis.controllers.residual import ResidualSpec
from sb3_wsis.errors import ConfigError, PolicyError
from sb3_wsis.policies.pinn_ddpg import PINNDDPG
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.spaces import JOINT_OBS, LOWER_OBS, UPPER_OBS, ActionScaling

#: Name of the manifest in a bundle or a folder.
MANIFEST_NAME = "manifest.json"
#: Name of the manifest inside a single SB3 model zip.
EMBEDDED_MANIFEST = "wsis_manifest.json"
#: Identifier and version of the manifest format.
FORMAT = "sb3_wsis.policy"
FORMAT_VERSION = 1
#: Agents of each kind of policy.
ROLES = {"bilevel": ("upper", "lower"), "joint": ("joint",)}
#: The local observation layout each level was trained on, in this version.
CURRENT_LAYOUT = {"upper": list(UPPER_OBS), "lower": list(LOWER_OBS), "joint": list(JOINT_OBS)}


def versions() -> dict[str, str]:
    """Versions of what produced a policy."""
    return package_versions(("sb3_wsis", "stable_baselines3", "torch", "gymnasium", "numpy", "python"))


def space_to_dict(space: gym.Space[Any]) -> dict[str, Any]:
    """A Box or Dict-of-Box space as plain JSON."""
    if isinstance(space, spaces.Dict):
        return {"type": "Dict", "spaces": {k: space_to_dict(s) for k, s in space.spaces.items()}}
    if isinstance(space, spaces.Box):
        return {
            "type": "Box",
            "shape": list(space.shape),
            "low": space.low.reshape(-1).tolist(),
            "high": space.high.reshape(-1).tolist(),
            "dtype": str(space.dtype),
        }
    raise PolicyError(f"cannot describe space {space} in a manifest")


def space_from_dict(data: Mapping[str, Any]) -> gym.Space[Any]:
    """Inverse of :func:`space_to_dict`."""
    if data.get("type") == "Dict":
        return spaces.Dict({k: space_from_dict(v) for k, v in data["spaces"].items()})
    if data.get("type") == "Box":
        shape = tuple(int(s) for s in data["shape"])
        low = np.asarray(data["low"], dtype=np.float32).reshape(shape)
        high = np.asarray(data["high"], dtype=np.float32).reshape(shape)
        return spaces.Box(low, high, dtype=np.dtype(data.get("dtype", "float32")))
    raise PolicyError(f"unknown space description {dict(data)!r}")


def policy_description(model: PINNDDPG) -> dict[str, Any]:
    """The network architecture of a model's policy, as names and numbers only."""
    params = model.policy._get_constructor_parameters()
    extractor = params["features_extractor_class"]
    out: dict[str, Any] = {
        "class": type(model.policy).__name__,
        "net_arch": params["net_arch"],
        "activation_fn": params["activation_fn"].__name__,
        "n_critics": params["n_critics"],
        "features_extractor_class": extractor.__name__,
        "features_extractor_kwargs": dict(params["features_extractor_kwargs"] or {}),
        "share_features_extractor": params["share_features_extractor"],
        "normalize_images": params["normalize_images"],
    }
    for key in ("actor_keys", "critic_keys"):
        if key in params:
            out[key] = list(params[key])
    return out


def agent_entry(
    model: PINNDDPG,
    level: str,
    layout: Mapping[str, Any],
    action_names: list[str],
    action_low: list[float],
    action_high: list[float],
    file: str | None,
    residual: ResidualSpec | None = None,
) -> dict[str, Any]:
    """The manifest's description of one agent.

    :param model: the agent.
    :param level: ``upper``, ``lower`` or ``joint``.
    :param layout: its observation layout (``local``/``global`` column names).
    :param action_names: names of its action's components.
    :param action_low: physical value of each component at action -1.
    :param action_high: physical value of each component at action +1.
    :param file: its model file inside the bundle or folder (``None``: the zip itself).
    :param residual: how its action is composed with a base controller (recorded only when
        active, so the seed's manifests are unchanged).
    """
    extra = {"residual": residual.to_dict()} if residual is not None and residual.active else {}
    return {
        "level": level,
        "file": file,
        "algorithm": type(model).__name__,
        "policy": policy_description(model),
        "observation_space": space_to_dict(model.observation_space),
        "action_space": space_to_dict(model.action_space),
        "observation": dict(layout),
        "action": {"names": action_names, "physical_low": action_low, "physical_high": action_high},
        "num_timesteps": int(model.num_timesteps),
        "gamma": float(model.gamma),
        "omega_u": float(model.omega_u),
        "omega_f": float(model.omega_f),
        **extra,
    }


def build_manifest(
    kind: str, algo: str, config: WSISConfig, agents: Mapping[str, Mapping[str, Any]], **extra: Any
) -> dict[str, Any]:
    """A policy's manifest.

    :param kind: ``bilevel`` or ``joint``.
    :param algo: the algorithm's name (``ddpg``, ``ma_ddpg``, ``pama_ddpg``).
    :param config: the system config the policy was trained on.
    :param agents: :func:`agent_entry` per role.
    :param extra: more JSON facts (e.g. ``num_timesteps``).
    """
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "algo": algo,
        "f": config.episode.f,
        "agents": {k: dict(v) for k, v in agents.items()},
        "config": config.to_dict(resolved=True),
        "versions": versions(),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        **extra,
    }


def joint_action_layout(config: WSISConfig) -> tuple[list[str], list[float], list[float]]:
    """Action names and physical ranges of the joint agent: ``[alpha_0..alpha_n-1, P_B]``."""
    s = ActionScaling.from_config(config)
    n = config.n_turbines
    return (
        [f"alpha_{i}" for i in range(n)] + ["P_B"],
        [s.a_low] * n + [s.p_low],
        [s.a_high] * n + [s.p_high],
    )


def _check_agents(manifest: Mapping[str, Any], source: Path) -> None:
    """Raise :class:`PolicyError` unless ``agents`` maps the kind's roles to mappings."""
    kind = manifest.get("kind")
    agents = manifest.get("agents")
    roles = ROLES.get(kind) if isinstance(kind, str) else None
    if roles is None:
        raise PolicyError(f"policy '{source}': manifest of unknown kind {kind!r} (allowed: {sorted(ROLES)})")
    if not isinstance(agents, dict):
        raise PolicyError(
            f"policy '{source}': the manifest's 'agents' must map {list(roles)} to their entries, "
            f"got a {type(agents).__name__}"
        )
    if set(agents) != set(roles):
        raise PolicyError(f"policy '{source}': manifest of kind {kind!r} with agents {list(agents)}")
    for role, entry in agents.items():
        if not isinstance(entry, dict) or not isinstance(entry.get("observation", {}), dict):
            raise PolicyError(
                f"policy '{source}': the manifest's {role} agent must be a mapping with an "
                "'observation' mapping"
            )


def member_name(entry: Mapping[str, Any], role: str, source: Path) -> str:
    """The model file an agent's manifest entry names, refused unless it stays inside the policy.

    A manifest is data from the file's author: a ``file`` such as ``../elsewhere/upper.zip`` or
    an absolute path would make loading read (and, trusted, unpickle) a file outside the
    bundle or folder the user chose.

    :raise PolicyError: not a plain relative path (no ``..``, ``.``, empty part, ``\\`` or drive).
    """
    file = entry.get("file")
    if not _is_plain_relative(file):
        raise PolicyError(
            f"policy '{source}': the {role} model file {str(file)[:200]!r} is not a plain relative "
            "path inside the policy (allowed: names such as 'upper.zip', no '..', no absolute path)"
        )
    return str(file)


def _is_plain_relative(file: object) -> bool:
    if not isinstance(file, str) or "\\" in file or ":" in file:
        return False
    return all(part not in ("", ".", "..") for part in file.split("/"))


def read_manifest(text: str, source: Path) -> dict[str, Any]:
    """The manifest in ``text``, checked before anything it names is read.

    :param text: the manifest's JSON.
    :param source: the policy it belongs to, for the messages.
    :raise PolicyError: not JSON, not an sb3_wsis manifest, a newer format, agents that do not
        fit its kind, or an agent trained on observations this version does not give.
    """
    try:
        manifest = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PolicyError(f"policy '{source}': its manifest is not valid JSON ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise PolicyError(f"policy '{source}': not an sb3_wsis policy manifest")
    version = manifest.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise PolicyError(
            f"policy '{source}': manifest format version {version!r} is newer than this sb3_wsis "
            f"reads ({FORMAT_VERSION}); upgrade sb3_wsis"
        )
    _check_agents(manifest, source)
    for role, entry in manifest["agents"].items():
        local = entry.get("observation", {}).get("local")
        spec = residual_spec_of(entry, role, source)
        expected = [*CURRENT_LAYOUT[entry.get("level", role)], *spec.feature_names()]
        if local != expected:
            raise PolicyError(
                f"policy '{source}': its {role} agent was trained on observations {local}, this "
                f"version of sb3_wsis gives {expected}"
            )
    return manifest


def residual_spec_of(entry: Mapping[str, Any], role: str, source: Path) -> ResidualSpec:
    """The residual composition an agent was trained with (none for the seed's agents)."""
    try:
        return ResidualSpec.from_mapping(entry.get("residual"), role, f"{role}.residual")
    except ConfigError as exc:
        raise PolicyError(f"policy '{source}': its manifest's {exc}") from None


__all__ = [
    "CURRENT_LAYOUT",
    "EMBEDDED_MANIFEST",
    "FORMAT",
    "FORMAT_VERSION",
    "MANIFEST_NAME",
    "ROLES",
    "agent_entry",
    "build_manifest",
    "joint_action_layout",
    "member_name",
    "policy_description",
    "read_manifest",
    "residual_spec_of",
    "space_from_dict",
    "space_to_dict",
    "versions",
]
