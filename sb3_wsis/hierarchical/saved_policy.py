"""Saved policies: the two-agent policy (``upper.zip`` + ``lower.zip`` + a manifest) and the joint one.

On disk a policy is one of:

- a *bundle*: one ``.zip`` holding ``manifest.json`` and one SB3 model zip per agent
  (``upper.zip`` and ``lower.zip``; ``joint.zip`` for the single-agent baseline);
- a *folder* with the same files (checkpoints are such folders);
- an SB3 model ``.zip`` as ``model.save`` writes it, for the single-agent DDPG; training adds
  the manifest inside it as ``wsis_manifest.json``, which SB3 ignores, so ``DDPG.load`` still
  reads it;
- a run folder written by ``wsis train``: its final model, else its best model, else its latest
  checkpoint.

The manifest records the decision period ``f``, each agent's observation layout (``local`` and
``global`` columns) and action layout (names and physical ranges), its network architecture,
the system config the policy was trained on, and the versions of sb3_wsis, SB3, torch, Gymnasium,
NumPy and Python.

Loading a policy gives a :class:`LoadedPolicy`: it implements the controller interface
(:meth:`LoadedPolicy.team` for the evaluation runner) and SB3's
``predict(obs, state, episode_start, deterministic)`` for ``evaluate_policy`` on
:meth:`LoadedPolicy.make_env`.

Security: an SB3 ``.zip`` stores some attributes with cloudpickle, and ``PINNDDPG.load`` (any
``BaseAlgorithm.load``) unpickles them: loading an untrusted file runs arbitrary code
(SB3 issue 1831). By default loading never unpickles: it rebuilds the actor from the manifest
(JSON) and loads the network weights with ``torch.load(weights_only=True)``; that is enough to
evaluate, not to resume training. ``trust_pickle=True`` loads the whole model with SB3's loader;
a bare SB3 zip (no manifest) can only be read that way. A manifest names its model files; each
must be a plain relative path inside the bundle or folder.
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.utils import ConstantSchedule
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

from sb3_wsis.common.io import atomic_write
from sb3_wsis.common.versions import versions as package_versions
from sb3_wsis.controllers.base import BaseController, Team
from sb3_wsis.controllers.learned import PolicyController, expected_shapes
from sb3_wsis.controllers.residual import ResidualController, ResidualSpec
from sb3_wsis.envs.joint import WSISJointEnv
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.errors import ConfigError, PolicyError
from sb3_wsis.hierarchical.checkpoints import CheckpointStore
from sb3_wsis.hierarchical.normalization import find_vecnormalize, load_normalized
from sb3_wsis.policies.centralised import LOCAL_KEY, CentralisedCriticPolicy, KeysExtractor
from sb3_wsis.policies.pinn_ddpg import PINNDDPG
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.spaces import JOINT_OBS, LOWER_OBS, UPPER_OBS, ActionScaling, ObservationScales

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

# What weights-only loading may build: names in the manifest map to these, nothing else.
_POLICY_CLASSES: dict[str, type[TD3Policy]] = {
    "TD3Policy": TD3Policy,
    "MlpPolicy": TD3Policy,
    "CentralisedCriticPolicy": CentralisedCriticPolicy,
}
_EXTRACTORS = {"FlattenExtractor": FlattenExtractor, "KeysExtractor": KeysExtractor}
ACTIVATIONS: dict[str, type[nn.Module]] = {
    "ReLU": nn.ReLU,
    "Tanh": nn.Tanh,
    "ELU": nn.ELU,
    "LeakyReLU": nn.LeakyReLU,
    "GELU": nn.GELU,
    "SiLU": nn.SiLU,
    "Sigmoid": nn.Sigmoid,
}


# -- manifest ----------------------------------------------------------------------------------
def versions() -> dict[str, str]:
    """Versions of what produced a policy."""
    return package_versions(("sb3_wsis", "stable_baselines3", "torch", "gymnasium", "numpy", "python"))


def space_to_dict(space: gym.Space) -> dict[str, Any]:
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


def space_from_dict(data: Mapping[str, Any]) -> gym.Space:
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


# -- saving -----------------------------------------------------------------------------------
def model_bytes(model: PINNDDPG) -> bytes:
    """The model's SB3 zip, in memory."""
    buffer = io.BytesIO()
    model.save(buffer)
    return buffer.getvalue()


def _write_zip(path: Path, members: Mapping[str, bytes]) -> None:
    # Deflated although the members are zips: stored, an inner zip's end-of-archive record would
    # sit in the bundle in clear, and a truncated bundle would read as that inner zip.
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as archive:
        for name, data in members.items():
            archive.writestr(name, data)


def save_policy(path: str | Path, models: Mapping[str, PINNDDPG], manifest: Mapping[str, Any]) -> Path:
    """Write a policy atomically: a bundle if ``path`` ends in ``.zip``, else a folder.

    A joint policy saved to a ``.zip`` is the SB3 model zip itself, with the manifest inside.

    :param path: destination.
    :param models: model per role (``upper``/``lower`` or ``joint``).
    :param manifest: :func:`build_manifest`'s output; each agent's ``file`` is filled in here.
    :return: the path written.
    """
    path = Path(path)
    manifest = json.loads(json.dumps(manifest))
    if path.suffix == ".zip" and manifest["kind"] == "joint":
        manifest["agents"]["joint"]["file"] = None
        raw = model_bytes(models["joint"])

        def write(tmp: Path) -> None:
            tmp.write_bytes(raw)
            with zipfile.ZipFile(tmp, "a") as archive:
                archive.writestr(EMBEDDED_MANIFEST, json.dumps(manifest, indent=2))

        atomic_write(path, write)
        return path
    members: dict[str, bytes] = {}
    for role, model in models.items():
        manifest["agents"][role]["file"] = f"{role}.zip"
        members[f"{role}.zip"] = model_bytes(model)
    members[MANIFEST_NAME] = (json.dumps(manifest, indent=2) + "\n").encode()
    if path.suffix == ".zip":
        atomic_write(path, lambda tmp: _write_zip(tmp, members))
    else:
        path.mkdir(parents=True, exist_ok=True)
        # The manifest goes last: a folder with a manifest has all its models.
        for name in sorted(members, key=lambda n: n == MANIFEST_NAME):
            data = members[name]
            atomic_write(path / name, lambda tmp, data=data: tmp.write_bytes(data))
    return path


# -- loading ----------------------------------------------------------------------------------
@dataclass
class LoadedPolicy:
    """A loaded policy: its agents, manifest and the config it was trained on.

    :param kind: ``bilevel`` or ``joint``.
    :param agents: predictor per role (an SB3 model, or an SB3 policy when loaded from weights).
    :param manifest: the manifest (``None`` for a bare SB3 zip).
    :param source: the file or folder it came from.
    :param normalization: the ``vecnormalize.pkl`` its agent's observations go through
        (:mod:`sb3_wsis.hierarchical.normalization`), if any.
    """

    kind: str
    agents: dict[str, Any]
    manifest: dict[str, Any] | None
    source: Path
    config: WSISConfig | None = field(default=None)
    normalization: Path | None = field(default=None)

    def __post_init__(self) -> None:
        if self.config is None and self.manifest is not None:
            try:
                self.config = WSISConfig.from_dict(self.manifest["config"])
            except (ConfigError, KeyError, TypeError) as exc:
                raise PolicyError(
                    f"policy '{self.source}': its manifest's config is invalid ({exc})"
                ) from None

    @property
    def name(self) -> str:
        """Label of the policy in reports."""
        algo = (self.manifest or {}).get("algo", self.kind)
        return f"{algo} ({self.source.name})"

    def controller(self, role: str) -> BaseController:
        """The agent of ``role`` as a controller (a residual one if it was trained as one)."""
        if role not in self.agents:
            raise PolicyError(f"policy '{self.source}' has no {role} agent (it has {sorted(self.agents)})")
        level = "joint" if role == "joint" else role
        name = f"{self.name} {role}"
        spec = self.residual_spec(role)
        if spec.active:
            return ResidualController(self.agents[role], level, spec, name=name)  # type: ignore[arg-type]
        return PolicyController(self.agents[role], level, name=name)  # type: ignore[arg-type]

    def residual_spec(self, role: str) -> ResidualSpec:
        """The residual composition of ``role``'s agent (inactive without a manifest)."""
        entry = (self.manifest or {}).get("agents", {}).get(role, {})
        return residual_spec_of(entry, role, self.source)

    def team(self, name: str | None = None) -> Team:
        """Controllers for the evaluation runner."""
        extra = {
            "policy": str(self.source),
            "config": self.config,
            "manifest": self.manifest,
            "normalization": self.normalization,
        }
        label = name or self.name
        if self.kind == "joint":
            return Team(joint=self.controller("joint"), name=label, extra=extra)
        upper = self.controller("upper") if "upper" in self.agents else None
        lower = self.controller("lower") if "lower" in self.agents else None
        return Team(upper=upper, lower=lower, name=label, extra=extra)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict`` for ``evaluate_policy`` on :meth:`make_env`.

        A bi-level policy answers for the battery agent on the lower environment's observation;
        its upper agent sits inside that environment as the upper controller (exactly as in the
        runner). The actors are deterministic, so ``state`` passes through unchanged.
        """
        role = "joint" if self.kind == "joint" else "lower"
        if self.residual_spec(role).active:
            raise PolicyError(
                f"policy '{self.source}': its {role} agent is a residual policy with memory "
                "(sb3_wsis.controllers.residual); play it with wsis eval or LoadedPolicy.team()"
            )
        model = self.agents[role]
        obs: Any = observation
        if isinstance(getattr(model, "observation_space", None), spaces.Dict):
            obs = {LOCAL_KEY: observation}
        action, _ = model.predict(obs, deterministic=deterministic)
        return action, state

    def make_env(self, days: str = "validation", config: WSISConfig | None = None) -> gym.Env:
        """An environment that :meth:`predict` plays with SB3's ``evaluate_policy``.

        :param days: the days to play (see :class:`~sb3_wsis.envs.days.DaySource`).
        :param config: the plant (default: the one the policy was trained on).
        """
        from stable_baselines3.common.monitor import Monitor

        cfg = config or self.config
        if cfg is None:
            raise PolicyError(f"policy '{self.source}' has no manifest: give the config to play it on")
        check_compatible(self, cfg)
        if self.kind == "joint":
            return Monitor(WSISJointEnv(cfg, days=days))
        upper = self.controller("upper") if "upper" in self.agents else None
        return Monitor(WSISLowerEnv(cfg, days=days, upper=upper))


def check_compatible(policy: LoadedPolicy, config: WSISConfig) -> None:
    """Raise :class:`PolicyError` unless ``config``'s plant speaks the policy's language.

    The turbine count, the observation scales, the action scalings and ``f`` must match the
    training config (the physics and economics may differ: that is a robustness study).
    """
    trained = policy.config
    if trained is None:
        for role, model in policy.agents.items():
            space = getattr(model, "action_space", None)
            if space is not None and role in ("upper", "joint"):
                want = expected_shapes(role, config.n_turbines)[1]  # type: ignore[arg-type]
                if int(np.prod(space.shape)) != want:
                    raise PolicyError(
                        f"policy '{policy.source}': its {role} agent has {int(np.prod(space.shape))} "
                        f"actions, this plant needs {want} ({config.n_turbines} turbines)"
                    )
        return
    checks = {
        "number of turbines": (trained.n_turbines, config.n_turbines),
        "observation scales": (ObservationScales.from_config(trained), ObservationScales.from_config(config)),
        "action scaling": (ActionScaling.from_config(trained), ActionScaling.from_config(config)),
        "upper decision period f": (trained.episode.f, config.episode.f),
    }
    for what, (was, now) in checks.items():
        if was != now:
            raise PolicyError(
                f"policy '{policy.source}' does not fit this config: {what} was {was} in training, "
                f"is {now} now"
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


def _read_manifest_text(text: str, source: Path) -> dict[str, Any]:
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


def _policy_from_weights(entry: Mapping[str, Any], raw: bytes, source: Path) -> TD3Policy:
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
    policy = cls(
        space_from_dict(entry["observation_space"]),
        space_from_dict(entry["action_space"]),  # type: ignore[arg-type]
        ConstantSchedule(0.0),
        **kwargs,
    )
    _, params, _ = load_from_zip_file(io.BytesIO(raw), load_data=False, device="cpu")
    if "policy" not in params:
        raise PolicyError(f"policy '{source}': no policy.pth in the {entry['level']} model")
    policy.load_state_dict(params["policy"])
    policy.set_training_mode(False)
    return policy


def _load_agent(entry: Mapping[str, Any] | None, raw: bytes, source: Path, trust_pickle: bool) -> Any:
    try:
        if not trust_pickle:
            if entry is None:
                raise PolicyError(
                    f"policy '{source}': an SB3 zip without a manifest can only be loaded by "
                    "unpickling it, which runs any code the file holds; pass --trust-pickle "
                    "(trust_pickle=True in Python) if the file is trusted"
                )
            return _policy_from_weights(entry, raw, source)
        return PINNDDPG.load(io.BytesIO(raw), device="cpu")
    except PolicyError:
        raise
    except Exception as exc:  # a corrupt or foreign zip fails in many ways inside SB3 and torch
        raise PolicyError(f"policy '{source}': cannot be read ({type(exc).__name__}: {exc})") from None


def _infer_kind(model: Any, source: Path) -> tuple[str, str]:
    """Kind and role of a bare SB3 model zip, from its spaces."""
    obs = getattr(model, "observation_space", None)
    if isinstance(obs, spaces.Dict):
        obs = obs.spaces.get(LOCAL_KEY)
    n_obs = int(np.prod(obs.shape)) if obs is not None else -1
    n_act = int(np.prod(model.action_space.shape))
    if n_obs == len(UPPER_OBS):
        return "bilevel", "upper"
    if n_obs == len(LOWER_OBS) and n_act == 1:
        return "bilevel", "lower"
    if n_obs == len(JOINT_OBS):
        return "joint", "joint"
    raise PolicyError(f"policy '{source}': observations of size {n_obs} fit no level of the WSIS")


def _load_zip(path: Path, trust_pickle: bool) -> LoadedPolicy:
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise PolicyError(f"policy '{path}': not a readable .zip ({exc})") from None
    with archive:
        names = set(archive.namelist())
        try:
            if MANIFEST_NAME in names:
                manifest = _read_manifest_text(archive.read(MANIFEST_NAME).decode(), path)
                agents = {}
                for role, entry in manifest["agents"].items():
                    member = member_name(entry, role, path)
                    if member not in names:
                        raise PolicyError(f"policy '{path}': the {role} model '{member}' is missing")
                    agents[role] = _load_agent(entry, archive.read(member), path, trust_pickle)
                return LoadedPolicy(manifest["kind"], agents, manifest, path)
            if "data" in names and "policy.pth" in names:
                raw = path.read_bytes()
                if EMBEDDED_MANIFEST in names:
                    manifest = _read_manifest_text(archive.read(EMBEDDED_MANIFEST).decode(), path)
                    role = next(iter(manifest["agents"]))
                    model = _load_agent(manifest["agents"][role], raw, path, trust_pickle)
                    return LoadedPolicy(manifest["kind"], {role: model}, manifest, path)
                model = _load_agent(None, raw, path, trust_pickle)
                kind, role = _infer_kind(model, path)
                return LoadedPolicy(kind, {role: model}, None, path)
        except (zipfile.BadZipFile, KeyError, UnicodeDecodeError, OSError) as exc:
            raise PolicyError(f"policy '{path}': corrupt archive ({exc})") from None
    raise PolicyError(f"policy '{path}': neither an sb3_wsis policy bundle nor an SB3 model zip")


def _load_folder(path: Path, trust_pickle: bool) -> LoadedPolicy:
    try:
        text = (path / MANIFEST_NAME).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise PolicyError(f"policy '{path}': cannot read its manifest ({exc})") from None
    manifest = _read_manifest_text(text, path)
    agents = {}
    root = path.resolve()
    for role, entry in manifest["agents"].items():
        member = member_name(entry, role, path)
        file = path / member
        # A plain name may still be a symbolic link that leads out of the folder.
        if not file.resolve().is_relative_to(root):
            raise PolicyError(f"policy '{path}': the {role} model '{member}' links outside the policy folder")
        if not file.is_file():
            raise PolicyError(f"policy '{path}': the {role} model '{member}' is missing")
        agents[role] = _load_agent(entry, file.read_bytes(), path, trust_pickle)
    return LoadedPolicy(manifest["kind"], agents, manifest, path)


def resolve_policy_path(path: Path) -> Path:
    """The policy a path names: itself, or a run folder's final / best / latest checkpoint."""
    if not path.exists():
        raise PolicyError(f"policy '{path}': not found")
    if path.is_file() or (path / MANIFEST_NAME).is_file():
        return path
    finals = sorted(p for p in path.glob("*.zip") if p.name != "best_model.zip")
    if finals:
        return finals[0]
    if (path / "best_model.zip").is_file():
        return path / "best_model.zip"

    latest = CheckpointStore(path / "checkpoints").latest()
    if latest is not None:
        return latest
    raise PolicyError(
        f"policy '{path}': a folder without a manifest, a final model, best_model.zip or a checkpoint"
    )


def _trusts_pickle(trust_pickle: bool, weights_only: bool | None) -> bool:
    """Whether to unpickle: ``trust_pickle``, or the former ``weights_only=False`` spelling of it."""
    if weights_only is None:
        return trust_pickle
    if weights_only and trust_pickle:
        raise PolicyError("give weights_only=True or trust_pickle=True, not both")
    # Before trust_pickle existed, an explicit weights_only=False asked for SB3's full loader.
    return trust_pickle or not weights_only


def load(path: str | Path, *, trust_pickle: bool = False, weights_only: bool | None = None) -> LoadedPolicy:
    """Load a policy (see the module docstring for what ``path`` may be).

    By default nothing is unpickled: the actors are rebuilt from the manifest and only tensors
    are read, so a crafted file cannot run code.

    :param path: bundle, folder, SB3 zip or run folder.
    :param trust_pickle: load whole models with SB3's loader, which unpickles (a crafted file
        can run any code): only for files you trust, and needed only for a bare SB3 zip
        without a manifest.
    :param weights_only: the former switch, kept for compatibility: ``True`` is the default,
        ``False`` means ``trust_pickle=True``.
    :raise PolicyError: missing, corrupt or incompatible file.
    """
    trusted = _trusts_pickle(trust_pickle, weights_only)
    resolved = resolve_policy_path(Path(path))
    if resolved.is_dir():
        return _load_folder(resolved, trusted)
    policy = _load_zip(resolved, trusted)
    if policy.manifest is None:
        # A bare SB3 zip (loaded with the pickle loader): rl-zoo3 keeps its observation
        # normalisation beside it, and without it the model reads the wrong inputs.
        stats = find_vecnormalize(resolved)
        if stats is not None:
            (role,) = policy.agents
            policy.agents[role] = load_normalized(policy.agents[role], stats, resolved)
            policy.normalization = stats
    return policy


def load_policy(
    path: str | Path,
    *,
    config: WSISConfig | None = None,
    trust_pickle: bool = False,
    weights_only: bool | None = None,
) -> Team:
    """Load a saved policy as the controllers of the evaluation runner.

    ``team.extra`` holds ``config`` (the config it was trained on, ``None`` for a bare SB3 zip),
    ``manifest`` and ``policy`` (the path).

    :param path: a bundle, a folder, an SB3 zip or a run folder written by ``wsis train``.
    :param config: the config it will play on; checked for compatibility when given.
    :param trust_pickle: unpickle with SB3's loader (see :func:`load`).
    :param weights_only: the former switch (see :func:`load`).
    :raise PolicyError: missing, corrupt or incompatible file.
    """
    policy = load(path, trust_pickle=trust_pickle, weights_only=weights_only)
    if config is not None:
        check_compatible(policy, config)
    return policy.team()
