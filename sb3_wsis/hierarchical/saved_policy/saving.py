"""Writing a saved policy: a bundle (``.zip``), a folder, or, for a joint policy, an SB3 zip.

Every file goes through :mod:`sb3_wsis.common.io`'s atomic write, so a kill never leaves half
a policy: a bundle or SB3 zip appears whole or not at all, and a folder's manifest is written
last, so a folder with a manifest has all its models.
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from sb3_wsis.common.io import atomic_write
from sb3_wsis.hierarchical.saved_policy.manifest import EMBEDDED_MANIFEST, MANIFEST_NAME
from sb3_wsis.policies.pinn_ddpg import PINNDDPG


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
            atomic_write(path / name, _bytes_writer(members[name]))
    return path


def _bytes_writer(data: bytes) -> Callable[[Path], object]:
    """What :func:`~sb3_wsis.common.io.atomic_write` calls to write ``data``."""
    return lambda tmp: tmp.write_bytes(data)


__all__ = ["model_bytes", "save_policy"]
