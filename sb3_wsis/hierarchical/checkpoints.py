"""Checkpoints that a kill at any moment cannot corrupt.

A checkpoint is a folder ``checkpoints/step_<N>/`` (a policy folder: ``manifest.json`` plus one
SB3 zip per agent, optionally their replay buffers, and ``trainer.json`` with the loop's
counters and generator states). It is written into a hidden temporary folder, every file is
flushed to disk, the folder is renamed into place (atomic within one file system), and only then
does ``checkpoints/latest.json`` (itself written by write-then-rename) point to it. Whenever the
process dies, ``latest.json`` names a complete checkpoint: the new one or the previous one.
Leftover temporary folders are removed by the next :meth:`CheckpointStore.save`.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path

from sb3_wsis.common.io import atomic_write_json

#: File a checkpoint writes last; its presence marks a checkpoint as complete.
TRAINER_STATE = "trainer.json"
_POINTER = "latest.json"
_PREFIX = "step_"


def _fsync_tree(folder: Path) -> None:
    for path in folder.rglob("*"):
        if path.is_file():
            with open(path, "rb") as fh:
                os.fsync(fh.fileno())
    with contextlib.suppress(OSError):  # directories cannot be opened for fsync on every OS
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


class CheckpointStore:
    """The checkpoints of one run.

    :param folder: where the checkpoints live (``<run>/checkpoints``).
    :param keep: how many checkpoints to keep (the oldest are deleted); ``None`` keeps all.
    """

    def __init__(self, folder: str | Path, keep: int | None = None) -> None:
        self.folder = Path(folder)
        if keep is not None and keep < 1:
            raise ValueError(f"keep: must be >= 1 or None, got {keep}")
        self.keep = keep

    def path(self, step: int) -> Path:
        """Folder of the checkpoint at ``step`` lower steps."""
        return self.folder / f"{_PREFIX}{step}"

    def save(self, step: int, write: Callable[[Path], None]) -> Path:
        """Write the checkpoint of ``step`` (a no-op if the latest one is of that step).

        :param step: the training step it captures (names the folder).
        :param write: writes the checkpoint's files into the folder it is given; it must write
            :data:`TRAINER_STATE` last.
        :return: the checkpoint's folder.
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        for stale in self.folder.glob(".tmp-*"):
            shutil.rmtree(stale, ignore_errors=True)
        final = self.path(step)
        latest = self.latest()
        if latest == final:
            return final
        tmp = self.folder / f".tmp-{_PREFIX}{step}-{os.getpid()}"
        tmp.mkdir()
        write(tmp)
        if not (tmp / TRAINER_STATE).is_file():
            raise RuntimeError(f"a checkpoint must write {TRAINER_STATE}")
        _fsync_tree(tmp)
        if final.exists():
            # Left by a run that died between the rename and the pointer update: never the latest.
            shutil.rmtree(final)
        os.replace(tmp, final)
        atomic_write_json(self.folder / _POINTER, {"step": step, "path": final.name})
        self._prune(final)
        return final

    def latest(self) -> Path | None:
        """The latest complete checkpoint, or ``None``."""
        try:
            pointer = json.loads((self.folder / _POINTER).read_text())
            path = self.folder / str(pointer["path"])
            if (path / TRAINER_STATE).is_file():
                return path
        except (OSError, ValueError, KeyError, TypeError):
            pass
        # No (readable) pointer: the newest complete folder.
        done = [p for p in self.all() if (p / TRAINER_STATE).is_file()]
        return done[-1] if done else None

    def all(self) -> list[Path]:
        """Checkpoint folders, oldest first."""
        if not self.folder.is_dir():
            return []
        found = [
            p for p in self.folder.glob(f"{_PREFIX}*") if p.is_dir() and p.name[len(_PREFIX) :].isdigit()
        ]
        return sorted(found, key=lambda p: int(p.name[len(_PREFIX) :]))

    def _prune(self, latest: Path) -> None:
        if self.keep is None:
            return
        old = [p for p in self.all() if p != latest]
        for path in old[: max(len(old) - (self.keep - 1), 0)]:
            shutil.rmtree(path, ignore_errors=True)


def read_trainer_state(checkpoint: Path) -> dict:
    """The loop state a checkpoint saved."""
    return json.loads((Path(checkpoint) / TRAINER_STATE).read_text())
