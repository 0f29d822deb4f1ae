"""Gymnasium environments over the plant simulator (:mod:`sb3_wsis.system`).

Registered when :mod:`sb3_wsis` is imported:

- ``sb3_wsis/WSIS-v0``: joint single-agent environment (:class:`WSISJointEnv`);
- ``sb3_wsis/WSISLower-v0``: battery agent (:class:`WSISLowerEnv`);
- ``sb3_wsis/WSISUpper-v0``: farm agent (:class:`WSISUpperEnv`).

Names are resolved lazily (PEP 562) so that importing a submodule such as
:mod:`sb3_wsis.envs.days` does not import the environments.
"""

from __future__ import annotations

import importlib
from typing import Any

from sb3_wsis.registration import ENV_IDS, register_envs

_LAZY = {
    "WSISJointEnv": "sb3_wsis.envs.joint",
    "WSISLowerEnv": "sb3_wsis.envs.lower",
    "WSISUpperEnv": "sb3_wsis.envs.upper",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sb3_wsis.envs' has no attribute {name!r}")


__all__ = [  # noqa: RUF022
    "ENV_IDS",
    "register_envs",
    "WSISJointEnv",
    "WSISLowerEnv",
    "WSISUpperEnv",
]
