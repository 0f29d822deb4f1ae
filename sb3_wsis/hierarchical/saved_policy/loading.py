"""Loading a saved policy from any of its forms (:mod:`sb3_wsis.hierarchical.saved_policy`).

:func:`load` finds the policy a path names (:mod:`~sb3_wsis.hierarchical.saved_policy.location`),
reads its manifest and model files from the bundle, folder or SB3 zip, and loads each agent
(:mod:`~sb3_wsis.hierarchical.saved_policy.agent_loader`); :func:`load_policy` gives the result
as the evaluation runner's controllers.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

from sb3_wsis.controllers.base import Team
from sb3_wsis.errors import PolicyError
from sb3_wsis.hierarchical.normalization import find_vecnormalize, load_normalized
from sb3_wsis.hierarchical.saved_policy.agent_loader import infer_kind, load_agent
from sb3_wsis.hierarchical.saved_policy.loaded_policy import LoadedPolicy, check_compatible
from sb3_wsis.hierarchical.saved_policy.location import resolve_policy_path
from sb3_wsis.hierarchical.saved_policy.manifest import (
    EMBEDDED_MANIFEST,
    MANIFEST_NAME,
    member_name,
    read_manifest,
)
from sb3_wsis.system.config import WSISConfig


def _load_zip(path: Path, trust_pickle: bool) -> LoadedPolicy:
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise PolicyError(f"policy '{path}': not a readable .zip ({exc})") from None
    with archive:
        names = set(archive.namelist())
        try:
            if MANIFEST_NAME in names:
                manifest = read_manifest(archive.read(MANIFEST_NAME).decode(), path)
                agents = {}
                for role, entry in manifest["agents"].items():
                    member = member_name(entry, role, path)
                    if member not in names:
                        raise PolicyError(f"policy '{path}': the {role} model '{member}' is missing")
                    agents[role] = load_agent(entry, archive.read(member), path, trust_pickle)
                return LoadedPolicy(manifest["kind"], agents, manifest, path)
            if "data" in names and "policy.pth" in names:
                raw = path.read_bytes()
                if EMBEDDED_MANIFEST in names:
                    manifest = read_manifest(archive.read(EMBEDDED_MANIFEST).decode(), path)
                    role = next(iter(manifest["agents"]))
                    model = load_agent(manifest["agents"][role], raw, path, trust_pickle)
                    return LoadedPolicy(manifest["kind"], {role: model}, manifest, path)
                model = load_agent(None, raw, path, trust_pickle)
                kind, role = infer_kind(model, path)
                return LoadedPolicy(kind, {role: model}, None, path)
        except (zipfile.BadZipFile, KeyError, UnicodeDecodeError, OSError) as exc:
            raise PolicyError(f"policy '{path}': corrupt archive ({exc})") from None
    raise PolicyError(f"policy '{path}': neither an sb3_wsis policy bundle nor an SB3 model zip")


def _load_folder(path: Path, trust_pickle: bool) -> LoadedPolicy:
    try:
        text = (path / MANIFEST_NAME).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise PolicyError(f"policy '{path}': cannot read its manifest ({exc})") from None
    manifest = read_manifest(text, path)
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
        agents[role] = load_agent(entry, file.read_bytes(), path, trust_pickle)
    return LoadedPolicy(manifest["kind"], agents, manifest, path)


def _trusts_pickle(trust_pickle: bool, weights_only: bool | None) -> bool:
    """Whether to unpickle: ``trust_pickle``, or the former ``weights_only=False`` spelling of it."""
    if weights_only is None:
        return trust_pickle
    if weights_only and trust_pickle:
        raise PolicyError("give weights_only=True or trust_pickle=True, not both")
    # Before trust_pickle existed, an explicit weights_only=False asked for SB3's full loader.
    return trust_pickle or not weights_only


def load(path: str | Path, *, trust_pickle: bool = False, weights_only: bool | None = None) -> LoadedPolicy:
    """Load a policy (:mod:`sb3_wsis.hierarchical.saved_policy` says what ``path`` may be).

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


__all__ = ["load", "load_policy"]
