"""Registration of the environments with Gymnasium, without importing them.

Gymnasium 1.x has no entry-point plugin discovery, so :mod:`sb3_wsis` registers its ids when
imported; the entry points are strings, so importing the package stays light.
"""

from __future__ import annotations

ENV_IDS = {
    "sb3_wsis/WSIS-v0": "sb3_wsis.envs.joint:WSISJointEnv",
    "sb3_wsis/WSISLower-v0": "sb3_wsis.envs.lower:WSISLowerEnv",
    "sb3_wsis/WSISUpper-v0": "sb3_wsis.envs.upper:WSISUpperEnv",
}


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent)."""
    import gymnasium

    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)
