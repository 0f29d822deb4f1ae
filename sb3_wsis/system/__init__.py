"""The model of the wind storage integrated system, below the controllers and the environments.

- :mod:`~sb3_wsis.system.config`: the validated configuration (:class:`WSISConfig`, presets, YAML);
- :mod:`~sb3_wsis.system.plant`: the plant simulator (:class:`Plant`), one minute of the system
  composed from :mod:`sb3_wsis.physics` (its record, :class:`MinuteRecord`), and the farm models
  of a config;
- :mod:`~sb3_wsis.system.engines`: the plant's farm on PyWake (``plant.engine: pywake``);
- :mod:`~sb3_wsis.system.spaces`: observation layouts, their scales and the action scaling.

Controllers plan and act with these, and the Gymnasium environments (:mod:`sb3_wsis.envs`) are
views over them; nothing here imports either.
"""

from sb3_wsis.system.config import WSISConfig, dump_config, load_config, preset
from sb3_wsis.system.plant import RECORD_KEYS, MinuteRecord, Plant, WindSeries

__all__ = [
    "RECORD_KEYS",
    "MinuteRecord",
    "Plant",
    "WSISConfig",
    "WindSeries",
    "dump_config",
    "load_config",
    "preset",
]
