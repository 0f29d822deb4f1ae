"""Gymnasium environments over the plant simulator (:mod:`sb3_wsis.system`).

Registered when :mod:`sb3_wsis` is imported:

- ``sb3_wsis/WSIS-v0``: joint single-agent environment (:class:`WSISJointEnv`);
- ``sb3_wsis/WSISLower-v0``: battery agent (:class:`WSISLowerEnv`);
- ``sb3_wsis/WSISUpper-v0``: farm agent (:class:`WSISUpperEnv`).
"""

from __future__ import annotations

from sb3_wsis.envs.joint import WSISJointEnv
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.envs.upper import WSISUpperEnv
from sb3_wsis.registration import ENV_IDS, register_envs

__all__ = ["ENV_IDS", "WSISJointEnv", "WSISLowerEnv", "WSISUpperEnv", "register_envs"]
