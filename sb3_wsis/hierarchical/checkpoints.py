"""Checkpoints that a kill at any moment cannot corrupt.

A checkpoint is a folder ``checkpoints/step_<N>/`` (a policy folder: ``manifest.json`` plus one
SB3 zip per agent, optionally their replay buffers, and ``trainer.json`` with the loop's
counters and generator states). It is written into a hidden temporary folder, every file is
flushed to disk, the folder is renamed into place (atomic within one file system), and only then
does ``checkpoints/latest.json`` (itself written by write-then-rename) point to it. Whenever the
process dies, ``latest.json`` names a complete checkpoint: the new one or the previous one.
Leftover temporary folders are removed by the next :meth:`CheckpointStore.save`.

Replay buffers are pickles (SB3's format); :func:`check_replay_buffers` proves a checkpoint's
hold nothing but SB3 replay-buffer data before ``wsis train --resume`` lets SB3 load them.
"""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sb3_wsis.common.io import atomic_write_json, atomic_write_text
from sb3_wsis.errors import PolicyError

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


def read_trainer_state(checkpoint: Path) -> dict[str, Any]:
    """The loop state a checkpoint saved."""
    state: dict[str, Any] = json.loads((Path(checkpoint) / TRAINER_STATE).read_text())
    return state


#: The only globals a checkpoint's replay buffer may name: SB3's two buffer classes and what
#: their attributes are made of (NumPy arrays and generators, Gymnasium boxes, a torch device).
#: Anything else (``os.system``, ``builtins.eval``, a user's class) is refused unloaded.
REPLAY_BUFFER_GLOBALS = frozenset(
    {
        ("stable_baselines3.common.buffers", "ReplayBuffer"),
        ("stable_baselines3.common.buffers", "DictReplayBuffer"),
        ("gymnasium.spaces.box", "Box"),
        ("gymnasium.spaces.dict", "Dict"),
        ("collections", "OrderedDict"),
        ("torch", "device"),
        ("numpy", "dtype"),
        ("numpy", "ndarray"),
        # NumPy 2 pickles from numpy._core, NumPy 1 from numpy.core.
        *((f"numpy.{core}.numeric", "_frombuffer") for core in ("_core", "core")),
        *((f"numpy.{core}.multiarray", "_reconstruct") for core in ("_core", "core")),
        *((f"numpy.{core}.multiarray", "scalar") for core in ("_core", "core")),
        ("numpy.random._pickle", "__bit_generator_ctor"),
        ("numpy.random._pickle", "__generator_ctor"),
        ("numpy.random._pcg64", "PCG64"),
        ("numpy.random.bit_generator", "SeedSequence"),
        ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
    }
)


class _BufferUnpickler(pickle.Unpickler):
    """Unpickles only :data:`REPLAY_BUFFER_GLOBALS` (the "restricting globals" of the pickle docs)."""

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in REPLAY_BUFFER_GLOBALS:
            raise pickle.UnpicklingError(f"it names {module}.{name[:100]}, which is not replay-buffer data")
        return super().find_class(module, name)


def check_replay_buffer(path: Path) -> None:
    """Raise one :class:`~sb3_wsis.errors.PolicyError` unless ``path`` is an SB3 replay buffer.

    SB3's ``load_replay_buffer`` is ``pickle.load``: a crafted file runs any code it holds. This
    reads the file with an unpickler that can build only :data:`REPLAY_BUFFER_GLOBALS`, so
    nothing else is ever called, and checks that the object is exactly SB3's ``ReplayBuffer``
    or ``DictReplayBuffer``; SB3 may then load the same file.

    :param path: a ``*_replay_buffer.pkl``.
    """
    from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer

    try:
        with open(path, "rb") as fh:
            buffer = _BufferUnpickler(fh).load()
    except Exception as exc:  # a foreign or corrupt pickle fails in many ways
        raise PolicyError(
            f"replay buffer '{path}': refused, {str(exc)[:300]} (allowed: SB3's ReplayBuffer or "
            "DictReplayBuffer as a checkpoint saves it)"
        ) from None
    if type(buffer) not in (ReplayBuffer, DictReplayBuffer):
        raise PolicyError(
            f"replay buffer '{path}': holds a {type(buffer).__name__}, not SB3's ReplayBuffer or "
            "DictReplayBuffer"
        )


def check_replay_buffers(checkpoint: Path) -> None:
    """:func:`check_replay_buffer` on every ``*_replay_buffer.pkl`` of a checkpoint folder."""
    for path in sorted(Path(checkpoint).glob("*_replay_buffer.pkl")):
        check_replay_buffer(path)


def keep_monitor_rows(path: Path, steps: int) -> None:
    """Keep the rows of a monitor file (SB3's ``*.monitor.csv``) of the first ``steps`` steps.

    A resumed run continues from its checkpoint's step count; the episodes the killed session
    finished after that checkpoint are played again (differently), so their rows would be
    counted twice. Rows are kept while their lengths ``l`` add up to at most ``steps`` (an
    episode that ended exactly at the checkpoint is kept: its steps are in the checkpoint). The
    two header lines (SB3's JSON comment and the column names) stay; the file is rewritten
    atomically.

    :param path: the monitor file (nothing happens if it does not exist).
    :param steps: the checkpoint's step count (``lower_steps``).
    """
    path = Path(path)
    if not path.is_file():
        return
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    header = 2 if lines and lines[0].startswith("#") else 1
    columns = lines[header - 1].strip().split(",") if len(lines) >= header else []
    if "l" not in columns:
        return
    at = columns.index("l")
    kept, total = lines[:header], 0
    for line in lines[header:]:
        total += int(float(line.split(",")[at]))
        if total > steps:
            break
        kept.append(line)
    if len(kept) < len(lines):
        atomic_write_text(path, "".join(kept))
