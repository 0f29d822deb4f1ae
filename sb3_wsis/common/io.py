"""Atomic file writes: a reader sees the old file or the new one, never half of one."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Write ``path`` through a temporary file in the same folder, then rename it into place.

    A kill at any moment leaves either the previous file or the complete new one, because a
    rename within one file system is atomic.

    :param path: destination.
    :param write: called with the temporary path; it must write the whole file there.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        # mkstemp makes the file private (0600); give it the mode a plain open() would.
        os.chmod(tmp_path, 0o666 & ~_umask())
        write(tmp_path)
        with open(tmp_path, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: Path, text: str) -> None:
    """Atomically write a text file (UTF-8).

    :param path: destination.
    :param text: the whole content.
    """
    atomic_write(Path(path), lambda p: p.write_text(text, encoding="utf-8"))


def atomic_write_json(path: Path, data: Any) -> None:
    """Atomically write ``data`` as indented JSON.

    :param path: destination.
    :param data: JSON-serialisable data.
    """
    atomic_write_text(Path(path), json.dumps(data, indent=2, sort_keys=False) + "\n")


def new_numbered_folder(parent: Path, stem: str) -> Path:
    """Create ``parent/<stem>_<N>`` with the next free ``N`` from 1 (the rl-zoo convention).

    The ``mkdir`` is exclusive, so two processes started together never share a folder.

    :param parent: where the numbered folders live (created).
    :param stem: the name before ``_N``.
    :return: the new, empty folder.
    """
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    taken = [
        int(p.name.rsplit("_", 1)[1])
        for p in parent.glob(f"{stem}_*")
        if p.is_dir() and p.name.rsplit("_", 1)[1].isdigit()
    ]
    n = max(taken, default=0) + 1
    while True:
        folder = parent / f"{stem}_{n}"
        try:
            folder.mkdir()
            return folder
        except FileExistsError:
            n += 1
