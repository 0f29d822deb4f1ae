"""The plant's farm, built through the engine the config chooses (``plant.engine``).

Two farms exist for one config, and the split is explicit:

- :func:`sb3_wsis.system.plant.build_farm` (through :func:`pywake_farm` for PyWake): the farm the
  :class:`~sb3_wsis.system.plant.Plant` simulates, on ``plant.engine`` (our Jensen model or
  PyWake);
- :func:`sb3_wsis.system.plant.planning_farm`: always our Jensen model (Eqs. 5-6), what every
  controller that plans with a model uses (the wake-aware upper level, the MPC's causal and
  noisy forecasts). Only the perfect forecast and the oracle replay the plant itself.

PyWake farms are cached per physical setting (turbine, layout, wake, engine), so every plant
of one config shares one farm and its memo of computed blocks.

With ``plant.ambient_ti: record`` the farm has no ambient intensity of its own: the plant
passes each minute's from the day's record, clipped by :func:`plant_turbulence_intensity`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_wsis.errors import ConfigError
from sb3_wsis.physics.engines import FarmEngine
from sb3_wsis.physics.turbine import TurbineModel
from sb3_wsis.system.config import WSISConfig

_PYWAKE_FARMS: dict[tuple[object, ...], FarmEngine] = {}

#: The range (inclusive) the record's turbulence intensity is clipped to for the plant
#: (``plant.ambient_ti: record``). On the shipped record's valid days the lower end lies below
#: every 10-minute period above 1 m/s (least 0.027): it catches only cups at rest in a calm
#: (600 periods below 1 m/s, std near 0). The upper end is the largest number
#: ``plant.ambient_ti`` takes; std / speed grows as the speed falls, and above the 3 m/s
#: cut-in only 18 of 83,103 periods exceed it (a period of mean speed 0, possible in a user's
#: record, has an infinite ratio and gets it too).
RECORD_TI_RANGE = (0.02, 0.5)


def plant_turbulence_intensity(record_ti: ArrayLike) -> NDArray[np.float64]:
    """The ambient turbulence intensity the plant passes to its engine: ``record_ti`` clipped.

    :param record_ti: the record's speed standard deviation over the mean speed, per minute
        (:attr:`~sb3_wsis.data.wind_day.WindDay.turbulence_intensity`).
    :return: the same clipped to :data:`RECORD_TI_RANGE`.
    """
    lo, hi = RECORD_TI_RANGE
    return np.clip(np.asarray(record_ti, dtype=np.float64), lo, hi)


def pywake_available() -> bool:
    """Whether py_wake can be imported (the ``hifi`` extra is installed)."""
    try:
        import py_wake  # noqa: F401
    except ImportError:
        return False
    return True


def pywake_farm(config: WSISConfig, turbine: TurbineModel) -> FarmEngine:
    """The config's farm on PyWake (``plant.engine: pywake``), cached.

    :param config: the config (layout, wake and ``plant`` settings; the cache key).
    :param turbine: its turbine model, :func:`sb3_wsis.system.plant.turbine_model` of ``config``
        (given by the plant, which this module does not import).
    :raise ConfigError: py_wake is not installed (names the extra to install).
    """
    key = (config.turbine, config.farm, config.wake, config.plant)
    farm = _PYWAKE_FARMS.get(key)
    if farm is not None:
        return farm
    try:  # py_wake is the optional hifi extra: imported only by a plant that runs on it
        import py_wake  # noqa: F401

        from sb3_wsis.physics.engines.pywake import PyWakeFarm
    except ImportError as exc:
        raise ConfigError(
            "config key 'plant.engine': 'pywake' needs PyWake, which is not installed "
            f"({exc}); install the hifi extra: pip install 'sb3-wsis[hifi]' "
            "(or pip install -e '.[hifi]' in a checkout), or use plant.engine: jensen"
        ) from None
    xs, ys = config.farm.coordinates(config.turbine.diameter)
    p, w = config.plant, config.wake
    assert math.isclose(config.turbine.yaw, 0.0)  # the config refuses yaw with this engine
    farm = PyWakeFarm(
        xs,
        ys,
        turbine,
        deficit=p.deficit,
        turbulence=p.turbulence,
        ambient_ti=None if p.ambient_ti == "record" else p.ambient_ti,
        k=w.k,
        superposition=w.combination,
        rotor_average=w.overlap,
        wake=w.enabled,
    )
    _PYWAKE_FARMS[key] = farm
    return farm
