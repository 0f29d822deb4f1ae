"""sb3_wsis: Stable-Baselines3 extension for coordinated power smoothing of wind storage systems.

Importing the package registers the Gymnasium environments ``sb3_wsis/WSIS-v0``,
``sb3_wsis/WSISLower-v0`` and ``sb3_wsis/WSISUpper-v0``.
"""

import sys

from sb3_wsis.common.versions import package_version
from sb3_wsis.registration import register_envs

__version__ = package_version()

register_envs()
if "rl_zoo3" in sys.modules:
    # rl-zoo3 imports its --gym-packages after building its tables: add the algorithms now.
    from sb3_wsis.rl_zoo import register as _register_rl_zoo

    _register_rl_zoo()

__all__ = ["__version__", "register_envs"]
