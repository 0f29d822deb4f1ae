"""The saved policy a path names: the path itself, or the model a ``wsis train`` run folder holds.

A run folder holds its final model (``<env id>.zip``), the best validation model
(``best_model.zip``) and checkpoints (``checkpoints/step_<n>/``); the final one is preferred,
then the best, then the latest checkpoint (:class:`~sb3_wsis.hierarchical.checkpoints.CheckpointStore`).
"""

from __future__ import annotations

from pathlib import Path

from sb3_wsis.errors import PolicyError
from sb3_wsis.hierarchical.checkpoints import CheckpointStore
from sb3_wsis.hierarchical.saved_policy.manifest import MANIFEST_NAME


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


__all__ = ["resolve_policy_path"]
