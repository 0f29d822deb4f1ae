"""The versions of what produced a result (manifests, run folders, reports): one helper."""

from __future__ import annotations

import importlib
import platform
from collections.abc import Sequence
from pathlib import Path

#: The package's version, the one source of ``sb3_wsis.__version__`` and of its wheel's
#: (``pyproject.toml`` reads the same file).
VERSION_FILE = Path(__file__).resolve().parents[1] / "version.txt"


def package_version() -> str:
    """sb3_wsis's version, read from :data:`VERSION_FILE`.

    Read from the file, not from ``sb3_wsis.__version__``: that would import the top layer from
    the bottom one (a dynamic import, which tests/test_layers.py cannot see) and fails while the
    package's ``__init__``, which sets it from here, is still running; not from the installed
    metadata either, which an editable install freezes at install time.
    """
    return VERSION_FILE.read_text(encoding="utf-8").strip()


def versions(packages: Sequence[str]) -> dict[str, str]:
    """``{name: version}`` in the order given; ``python`` is the interpreter's, ``sb3_wsis`` ours.

    :param packages: import names (``stable_baselines3``, ``torch``, ...), ``python`` or ``sb3_wsis``.
    """
    out: dict[str, str] = {}
    for name in packages:
        if name == "python":
            out[name] = platform.python_version()
        elif name == "sb3_wsis":
            out[name] = package_version()
        else:
            out[name] = str(importlib.import_module(name).__version__)
    return out


__all__ = ["VERSION_FILE", "package_version", "versions"]
