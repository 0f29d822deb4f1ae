"""Atomic writes: a reader sees the old file or folder or the new one, never half of one.

Temporaries are named ``.<name>.<random>.tmp`` next to their destination and locked
(``flock``) while they are written, so a later run can tell an abandoned one (its writer was
killed) from one being written, and removes only the former (:func:`remove_abandoned`).
Output folders are checked before any work starts (:func:`check_output_folder`): a folder that
is a file, lies under a file or cannot be written is one :class:`~sb3_wsis.errors.UserError`.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from sb3_wsis.errors import UserError

try:
    import fcntl

    _HAS_FLOCK = True
except ImportError:  # not POSIX: temporaries are never judged abandoned
    _HAS_FLOCK = False


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Write ``path`` through a temporary file in the same folder, then rename it into place.

    A kill at any moment leaves either the previous file or the complete new one, because a
    rename within one file system is atomic.

    :param path: destination.
    :param write: called with the temporary path; it must write the whole file there.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    tmp_path = Path(tmp)
    try:
        _lock(fd, blocking=True)  # held until the rename: the temporary is not abandoned
        # mkstemp makes the file private (0600); give it the mode a plain open() would.
        os.chmod(tmp_path, 0o666 & ~_umask())
        write(tmp_path)
        with open(tmp_path, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()
        os.close(fd)


def _lock(fd: int, blocking: bool) -> bool:
    """Take the exclusive ``flock`` of ``fd``; ``False`` if another process holds it."""
    if not _HAS_FLOCK:
        return not blocking
    try:
        fcntl.flock(fd, fcntl.LOCK_EX if blocking else fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


@contextlib.contextmanager
def held_lock(path: Path) -> Iterator[None]:
    """Hold the exclusive ``flock`` of the file ``path`` (created) while the block runs.

    A second holder, in this process or another, on this machine or (on NFS, where Linux
    maps ``flock`` to byte-range locks) another one, waits for the first. The kernel drops the
    lock of a killed process, so a lock is never left behind. Without ``fcntl`` (not POSIX) the
    block runs unlocked.

    :param path: the lock file; its content is never used.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        _lock(fd, blocking=True)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def remove_abandoned(folder: Path, folders_only: bool = False) -> None:
    """Remove the temporaries (``.*.tmp``) in ``folder`` whose writer is gone.

    A killed write leaves its temporary behind; one still locked is being written by a live
    process and stays.

    :param folder: where to look (not recursively).
    :param folders_only: only temporary folders (leave files to their own writers).
    """
    for stray in Path(folder).glob(".*.tmp"):
        if folders_only and not stray.is_dir():
            continue
        try:
            fd = os.open(stray, os.O_RDONLY)
        except OSError:
            continue
        try:
            if _lock(fd, blocking=False):
                if stray.is_dir():
                    shutil.rmtree(stray, ignore_errors=True)
                else:
                    stray.unlink(missing_ok=True)
        finally:
            os.close(fd)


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


def check_output_folder(path: Path, what: str) -> Path:
    """Raise one :class:`UserError` unless ``path`` can be (or is) a folder this process writes.

    Nothing is created: call it before the work, so a mistake costs nothing.

    :param path: the folder (it need not exist).
    :param what: how the user named it, e.g. ``"--out"``.
    :return: ``path``.
    """
    path = Path(path)
    existing = next((p for p in (path, *path.parents) if p.exists()), Path("."))
    if existing == path and not path.is_dir():
        raise UserError(f"{what} '{path}': is a file, not a folder; give a folder")
    if not existing.is_dir():
        raise UserError(f"{what} '{path}': lies under the file '{existing}'; give a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        where = "is" if existing == path else f"would be created in '{existing}', which is"
        raise UserError(f"{what} '{path}': {where} not writable; give a writable folder")
    return path


def folder_error(path: Path, what: str, exc: OSError) -> UserError:
    """One :class:`UserError` for an ``OSError`` met while writing the folder ``path``."""
    try:
        check_output_folder(path, what)
    except UserError as precise:
        return precise
    reason = "the file system is read-only" if exc.errno == errno.EROFS else (exc.strerror or str(exc))
    return UserError(f"{what} '{path}': cannot be written ({reason})")


@contextlib.contextmanager
def _temporary_folder(parent: Path, name: str) -> Iterator[Path]:
    """A locked, empty ``parent/.<name>.<random>.tmp``, removed unless renamed away."""
    parent.mkdir(parents=True, exist_ok=True)
    remove_abandoned(parent, folders_only=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.", suffix=".tmp", dir=parent))
    fd = os.open(tmp, os.O_RDONLY)
    try:
        _lock(fd, blocking=True)
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp's folder is private (0700)
        yield tmp
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
        os.close(fd)


def _sync_files(folder: Path) -> None:
    for item in folder.iterdir():
        if item.is_file():
            with open(item, "rb") as fh:
                os.fsync(fh.fileno())


def write_folder(out: Path, write: Callable[[Path], None], marker: str) -> Path:
    """Write the folder ``out`` as one unit: in a temporary folder, then renamed into place.

    A kill at any moment leaves no ``out`` (or the previous one) and an abandoned temporary that
    the next write next to it removes. A folder ``out`` that already holds files (a rerun, or
    files of the user's) is updated instead: its ``marker`` is removed first, every new file is
    renamed in, and ``marker`` comes last, so a folder without its marker is incomplete.

    :param out: the folder.
    :param write: fills the folder it is given with every file.
    :param marker: the file whose presence says the folder is complete (``write`` makes it).
    :return: ``out``.
    """
    out = Path(out)
    with _temporary_folder(out.parent, out.name) as tmp:
        write(tmp)
        _sync_files(tmp)
        try:
            os.rename(tmp, out)  # onto nothing or an empty folder: atomic
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST) or not out.is_dir():
                raise
            _update_in_place(out, tmp, marker)
    return out


def write_numbered_folder(parent: Path, stem: str, write: Callable[[Path], None]) -> Path:
    """Write a new ``parent/<stem>_<N>`` (see :func:`new_numbered_folder`) as one unit.

    The number is taken only when the folder is complete, and the complete folder replaces the
    empty one that reserves it in one rename.

    :return: the folder written.
    """
    parent = Path(parent)
    with _temporary_folder(parent, stem) as tmp:
        write(tmp)
        _sync_files(tmp)
        folder = new_numbered_folder(parent, stem)
        os.rename(tmp, folder)
    return folder


def _update_in_place(out: Path, tmp: Path, marker: str) -> None:
    remove_abandoned(out)
    (out / marker).unlink(missing_ok=True)  # incomplete from here until the marker is back
    for item in sorted(tmp.iterdir(), key=lambda p: p.name == marker):
        os.replace(item, out / item.name)
