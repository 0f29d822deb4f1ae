"""Gymnasium environments over the plant simulator (:mod:`sb3_wsis.system`).

Registered when :mod:`sb3_wsis` is imported:

- ``sb3_wsis/WSIS-v0``: joint single-agent environment (:class:`WSISJointEnv`);
- ``sb3_wsis/WSISLower-v0``: battery agent (:class:`WSISLowerEnv`);
- ``sb3_wsis/WSISUpper-v0``: farm agent (:class:`WSISUpperEnv`).

:func:`parallel_env` is both agents as a PettingZoo ``ParallelEnv`` (extra ``marl``,
:mod:`sb3_wsis.envs.parallel`), under PettingZoo's constructor name.
"""

from __future__ import annotations

from typing import Any

from sb3_wsis.envs.joint import WSISJointEnv
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.envs.upper import WSISUpperEnv
from sb3_wsis.registration import ENV_IDS, register_envs


def parallel_env(**kwargs: Any) -> Any:
    """:func:`sb3_wsis.envs.parallel.parallel_env` (arguments of its ``WSISParallelEnv``)."""
    # Imported here: PettingZoo is an optional extra, and importing the environments must not need it.
    from sb3_wsis.envs.parallel import parallel_env as make

    return make(**kwargs)


__all__ = ["ENV_IDS", "WSISJointEnv", "WSISLowerEnv", "WSISUpperEnv", "parallel_env", "register_envs"]
