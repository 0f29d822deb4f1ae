"""Wake-aware static upper level: the inductions that maximise farm power for a direction.

Axial induction control lowers the thrust of upstream turbines so that the ones behind them see
more wind (seed section 2.2; Annoni et al. 2016). Under the Jensen model of Eqs. (5)-(6) the
deficit a turbine casts is a fraction of the free stream, so with the seed's uncapped actuator
disk (Eqs. 1-4) the farm power is ``U_inf^3`` times a function of the inductions and the
direction alone: the optimal induction vector does not depend on the speed. It is computed
once per direction bin of the wake table by :func:`scipy.optimize.minimize` (L-BFGS-B, bounds
``[0, 1/2]``, central-difference gradients evaluated in one vectorised
:meth:`~sb3_wsis.physics.farm.Farm.evaluate` call, multistart from the greedy ``cos(yaw)/3``)
at a reference speed, and cached in a module-level dictionary shared by every instance.

With rated turbines (region 3) the optimum at the reference speed is still commanded: above
rating each turbine sheds power by its effective induction anyway (the plant's rule), which the
static rule does not try to exploit. The MPC plans with this upper level; the seed's ablation
"without wake model" uses :class:`~sb3_wsis.controllers.base.GreedyUpper`.

``model="plant"`` runs the same optimisation on the plant's own engine (``plant.engine``) instead
of the Jensen planning model: on a PyWake plant (``realistic-hifi``) these are the best static
inductions there are, so the energy they add over the Jensen-planned ones is the most a learned
upper level can gain over MPC's static rule without reading the speed. On a Jensen plant the two
coincide. The direction bins stay the planning model's, so both rules switch at the same minutes.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from sb3_wsis.controllers.base import BaseController, EpisodeContext, Level
from sb3_wsis.errors import ConfigError
from sb3_wsis.physics.engines import FarmEngine
from sb3_wsis.physics.farm import Farm
from sb3_wsis.physics.turbine import INDUCTION_MAX, INDUCTION_MIN
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.plant import build_farm, planning_farm
from sb3_wsis.system.spaces import ObservationScales

#: Default reference free-stream speed (m/s) of the optimisation (below rating, above cut-in).
REFERENCE_SPEED = 8.0
#: Step of the central differences (induction units).
_FD_STEP = 1e-6

_Key = tuple[object, ...]
#: Which farm the optimisation runs on: the Jensen planning model or the plant's engine.
Model = Literal["planning", "plant"]
MODELS: tuple[Model, ...] = ("planning", "plant")
#: (turbine, farm, wake, [plant,] speed) -> direction bin -> optimal inductions.
_CACHE: dict[_Key, dict[int, NDArray[np.float64]]] = {}
_FARMS: dict[_Key, FarmEngine] = {}


def _farm_key(config: WSISConfig, model: Model) -> _Key:
    # The planning key leaves the plant out: every plant of one system plans with one model.
    base = (config.turbine, config.farm, config.wake)
    return base if model == "planning" else (*base, config.plant)


def _key(config: WSISConfig, reference_speed: float, model: Model = "planning") -> _Key:
    return (*_farm_key(config, model), float(reference_speed))


def uncapped_farm(config: WSISConfig) -> Farm:
    """The config's Jensen farm with the seed's uncapped actuator disk (no rated power), cached.

    Always the planning model (:func:`~sb3_wsis.system.plant.planning_farm`), whatever engine
    the plant runs on (``plant.engine``).
    """
    farm = _model_farm(config, "planning")
    assert isinstance(farm, Farm)
    return farm


def _checked_model(model: object) -> Model:
    """``model`` if it is one of :data:`MODELS`.

    :raise ConfigError: any other value (names the allowed ones).
    """
    if model not in MODELS:
        raise ConfigError(f"wake-aware upper level: model must be one of {', '.join(MODELS)}, got {model!r}")
    return model


def _model_farm(config: WSISConfig, model: Model) -> FarmEngine:
    """The uncapped farm the optimisation of ``model`` runs on, cached.

    :raise ConfigError: ``plant`` on a plant whose turbulence changes every minute
        (``plant.ambient_ti: record``): a static optimum needs one.
    """
    if model == "plant" and config.plant.engine != "jensen" and config.plant.ambient_ti == "record":
        raise ConfigError(
            "config key 'plant.ambient_ti': the wake-aware upper level on the plant (upper "
            "'plant-wake') optimises static inductions at one ambient turbulence intensity, and "
            "'record' changes it every minute: set plant.ambient_ti to a number, or use upper 'wake'"
        )
    key = _farm_key(config, model)
    farm = _FARMS.get(key)
    if farm is None:
        uncapped = config.replace(**{"turbine.rated_power": None})
        farm = planning_farm(uncapped) if model == "planning" else build_farm(uncapped)
        _FARMS[key] = farm
    return farm


def _negative_power(
    alpha: NDArray[np.float64], farm: FarmEngine, speed: float, direction: float
) -> tuple[float, NDArray[np.float64]]:
    """``-P_W`` (MW) and its gradient, from one evaluation of ``2n + 1`` induction vectors."""
    n = alpha.size
    steps = _FD_STEP * np.eye(n)
    rows = np.vstack([alpha, alpha + steps, alpha - steps])
    total = farm.evaluate(np.full(rows.shape[0], speed), direction, rows).total
    grad = (total[1 : n + 1] - total[n + 1 :]) / (2.0 * _FD_STEP)
    return -float(total[0]), -grad


def optimal_inductions(
    config: WSISConfig, direction: float, reference_speed: float = REFERENCE_SPEED, model: Model = "planning"
) -> NDArray[np.float64]:
    """Inductions maximising the uncapped farm power at ``reference_speed`` for ``direction``.

    :param config: the system config (layout, turbine, wake settings).
    :param direction: wind direction (deg); the result is that of its wake-table bin.
    :param reference_speed: free-stream speed of the optimisation (m/s).
    :param model: ``planning`` (the Jensen model, Eqs. 5-6) or ``plant`` (the plant's engine).
    :return: one induction per turbine, in ``[0, 1/2]``; never worse than greedy on that model.
    """
    model = _checked_model(model)
    planning = uncapped_farm(config)
    b = int(planning.table.bin_of(direction))
    per_bin = _CACHE.setdefault(_key(config, reference_speed, model), {})
    alpha = per_bin.get(b)
    if alpha is None:
        greedy = np.full(planning.n, planning.turbine.greedy_induction)
        if not planning.table.coef[b].any():
            alpha = greedy  # no turbine waked in this direction: greedy is optimal
        else:
            farm = _model_farm(config, model)
            alpha = _optimise(farm, greedy, b * planning.table.resolution, reference_speed)
        per_bin[b] = alpha
    return alpha.copy()


def _optimise(
    farm: FarmEngine, greedy: NDArray[np.float64], direction: float, speed: float
) -> NDArray[np.float64]:
    best, best_value = greedy, _negative_power(greedy, farm, speed, direction)[0]
    # Two starts: greedy and a uniformly derated farm; both reached the same optimum on every
    # layout tried, the second guards against the flat start of a fully waked row.
    for start in (greedy, np.full(farm.n, 0.75 * farm.turbine.greedy_induction)):
        res = minimize(
            _negative_power,
            start,
            args=(farm, speed, direction),
            jac=True,
            method="L-BFGS-B",
            bounds=[(INDUCTION_MIN, INDUCTION_MAX)] * farm.n,
        )
        if res.fun < best_value:
            best, best_value = np.clip(res.x, INDUCTION_MIN, INDUCTION_MAX), float(res.fun)
    return best


def wake_gain(config: WSISConfig, direction: float, speed: float = REFERENCE_SPEED) -> tuple[float, float]:
    """Uncapped farm power (MW) at ``speed`` of the greedy and the optimal inductions.

    :param config: the system config.
    :param direction: wind direction (deg).
    :param speed: free-stream speed (m/s).
    :return: ``(greedy, optimal)`` farm power.
    """
    farm = uncapped_farm(config)
    greedy = np.full(farm.n, farm.turbine.greedy_induction)
    alpha = optimal_inductions(config, direction)
    rows = np.vstack([greedy, alpha])
    total = farm.evaluate(np.full(2, speed), direction, rows).total
    return float(total[0]), float(total[1])


class WakeSteeringUpper(BaseController):
    """Static wake-aware upper level: :func:`optimal_inductions` of the observed direction.

    Decides on the upper observation ``[U, phi, Pr]`` (seed section 3.2.1) every ``f`` minutes;
    only the direction matters.

    :param reference_speed: free-stream speed of the optimisation (m/s), default 8.
    :param model: ``planning`` (Jensen, default: what MPC plans with) or ``plant`` (the
        plant's own engine: the best static rule on a plant the model does not describe).
    """

    level: Level = "upper"
    name: str = "wake-steering"

    def __init__(self, reference_speed: float = REFERENCE_SPEED, model: Model = "planning") -> None:
        super().__init__()
        if not 0 < reference_speed <= 40:
            raise ConfigError(f"reference_speed: must be in (0, 40] m/s, got {reference_speed!r}")
        self.reference_speed = float(reference_speed)
        self.model = _checked_model(model)
        self._actions: dict[int, NDArray[np.float32]] = {}

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        self._config = context.config
        self._scales = ObservationScales.from_config(context.config)
        self._farm = uncapped_farm(context.config)
        self._actions = {}

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        assert self.scaling is not None, "call reset() first"
        direction = self._scales.decode_upper(obs)[1]
        b = int(self._farm.table.bin_of(direction))
        action = self._actions.get(b)
        if action is None:
            alpha = optimal_inductions(self._config, direction, self.reference_speed, self.model)
            action = self.scaling.induction_action(alpha)
            self._actions[b] = action
        return action


__all__ = ["REFERENCE_SPEED", "WakeSteeringUpper", "optimal_inductions", "uncapped_farm", "wake_gain"]
