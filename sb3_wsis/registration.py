"""Registration of the environments with Gymnasium, without importing them.

Gymnasium 1.x has no entry-point plugin discovery, so :mod:`sb3_wsis` registers its ids when
imported; the entry points are strings, so importing the package stays light.

The registered ids train on the reward settings the zoo configs use (:data:`LEARNING_DEFAULTS`:
rewards in hundreds of dollars, and the battery's reward without the farm's exogenous revenue;
docs/learning.md measured the unscaled dollars, 41,375 a day, to break the critic), so that a
plain SB3 or rl-zoo3 run starts from what learns. They apply when ``config`` is a preset name or
omitted, beneath any ``config_overrides``; the environment classes themselves keep the presets
as they are.
"""

from __future__ import annotations

ENV_IDS = {
    "sb3_wsis/WSIS-v0": "sb3_wsis.envs.joint:WSISJointEnv",
    "sb3_wsis/WSISLower-v0": "sb3_wsis.envs.lower:WSISLowerEnv",
    "sb3_wsis/WSISUpper-v0": "sb3_wsis.envs.upper:WSISUpperEnv",
}

#: Reward settings of the zoo configs, per registered id (``env_kwargs.config_overrides``).
LEARNING_DEFAULTS: dict[str, dict[str, object]] = {
    "sb3_wsis/WSIS-v0": {"reward.scale": 0.01},
    "sb3_wsis/WSISLower-v0": {"reward.scale": 0.01, "reward.lower_revenue": "battery"},
    "sb3_wsis/WSISUpper-v0": {"reward.scale": 0.01},
}


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent)."""
    import gymnasium

    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point=entry_point, kwargs={"learning_defaults": LEARNING_DEFAULTS[env_id]}
            )
