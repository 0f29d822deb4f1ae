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
"""

from __future__ import annotations

import math

from sb3_wsis.errors import ConfigError
from sb3_wsis.physics.engines import FarmEngine
from sb3_wsis.physics.turbine import TurbineModel
from sb3_wsis.system.config import WSISConfig

_PYWAKE_FARMS: dict[tuple[object, ...], FarmEngine] = {}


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
        ambient_ti=p.ambient_ti,
        k=w.k,
        superposition=w.combination,
        rotor_average=w.overlap,
        wake=w.enabled,
    )
    _PYWAKE_FARMS[key] = farm
    return farm
