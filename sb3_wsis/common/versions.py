"""The versions of what produced a result (manifests, run folders, reports): one helper."""

from __future__ import annotations

import importlib
import platform
from collections.abc import Sequence


def versions(packages: Sequence[str]) -> dict[str, str]:
    """``{name: version}`` in the order given; ``python`` is the interpreter's, ``sb3_wsis`` ours.

    :param packages: import names (``stable_baselines3``, ``torch``, ...), ``python`` or ``sb3_wsis``.
    """
    out: dict[str, str] = {}
    for name in packages:
        if name == "python":
            out[name] = platform.python_version()
        else:
            out[name] = str(importlib.import_module(name).__version__)
    return out


__all__ = ["versions"]
