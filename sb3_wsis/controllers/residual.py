"""Residual policies: a bounded learned correction on top of a baseline controller.

Residual reinforcement learning (Silver et al. 2018; Johannink et al. 2019): the action played
is the base controller's plus a learned correction, in the level's [-1, 1] box,

.. math::

    a = \\mathrm{clip}(a_{base}(s) + k \\, a_{res}(s'), -1, 1)

where ``k`` converts the correction's physical range (``scale``: MW of battery power for the
lower level, induction units for the upper) into action units. A correction of 0 plays the base
controller exactly, so the learner starts from a deployable controller and only has to learn
what improves on it; the bounded range keeps the critic's exploitable region small.

The learned actor may also see features the base controller already computes (``features``),
appended to the level's observation ``s`` to give ``s'`` (lower level only, all divided by the
grid's ramp limit ``P_FG,max`` except the base power):

- ``ramp``: ``(P_W(t) - P_G(t-1)) / P_FG,max``, the grid ramp if the battery idles;
- ``P_B_base``: the base controller's battery power over the battery's largest power rating;
- ``dP_W``: ``(P_W(t) - P_W(t-1)) / P_FG,max`` (0 in an episode's first minute);
- ``P_W_dev``: ``(P_W(t) - mean(P_W over the last 10 minutes)) / P_FG,max``: the one-minute
  turbulence is mean-reverting (AR(1), docs/data.md), so a deviation from the recent mean
  predicts part of the next minute's change.

:class:`Residual` is the transform (the trainer and the controller use the same instance type,
so training and evaluation see the same observation); :class:`ResidualController` plays a
learned residual policy behind the controller interface.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.controllers.base import BaseController, EpisodeContext, GreedyUpper, Level
from sb3_wsis.controllers.learned import Predictor, predict_local
from sb3_wsis.controllers.smoothing import RampLimiterLower
from sb3_wsis.controllers.wake_steering import WakeSteeringUpper
from sb3_wsis.errors import ConfigError, PolicyError
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.spaces import ActionScaling, ObservationScales

#: Base controllers a residual may sit on, per level.
BASES: dict[str, dict[str, type[BaseController]]] = {
    "lower": {"ramp-limiter": RampLimiterLower},
    "upper": {"wake-steering": WakeSteeringUpper, "greedy": GreedyUpper},
}
#: Extra observation columns of the lower level's residual actor (module docstring).
LOWER_FEATURES = ("ramp", "P_B_base", "dP_W", "P_W_dev")
#: Minutes of the running mean behind ``P_W_dev``.
DEV_WINDOW = 10


@dataclass(frozen=True)
class ResidualSpec:
    """How a learned agent's action is composed with a base controller's.

    :param base: the base controller (:data:`BASES` of the level); ``None``: no base, the
        actor's action is played as it is (the seed's agents).
    :param scale: range of the correction at action +-1, in MW (lower) or induction (upper).
    :param features: append :data:`LOWER_FEATURES` to the actor's observation (lower only).
    :param zero_init: start the actor's last layer at zero, so the untrained agent plays the
        base exactly (Silver et al. 2018 start their residual this way); needs a base.
    """

    base: str | None = None
    scale: float = 1.0
    features: bool = False
    zero_init: bool = False

    @property
    def active(self) -> bool:
        """Whether the agent's action is transformed or its observation extended at all."""
        return self.base is not None or self.features

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None, level: str, where: str) -> ResidualSpec:
        """Validated spec; ``where`` names the config key in messages.

        :raises ConfigError: unknown keys, an unknown base, a non-positive scale.
        """
        if data is None:
            return cls()
        if not isinstance(data, Mapping):
            raise ConfigError(
                f"{where}: must be a mapping with base, scale, features, zero_init; got {data!r}"
            )
        allowed = ("base", "scale", "features", "zero_init")
        for key in data:
            if key not in allowed:
                raise ConfigError(f"{where} key '{key}': unknown; allowed: {', '.join(allowed)}")
        base = data.get("base")
        if base is not None and base not in BASES[level]:
            raise ConfigError(
                f"{where}.base: the {level} level's bases are {sorted(BASES[level])} (or null), got {base!r}"
            )
        scale = data.get("scale", 1.0)
        ok = isinstance(scale, int | float) and not isinstance(scale, bool) and math.isfinite(scale)
        if not ok or scale <= 0:
            unit = "MW" if level == "lower" else "induction"
            raise ConfigError(f"{where}.scale: must be a number > 0 ({unit}), got {scale!r}")
        features = data.get("features", False)
        if not isinstance(features, bool):
            raise ConfigError(f"{where}.features: must be true or false, got {features!r}")
        if features and level != "lower":
            raise ConfigError(f"{where}.features: only the lower (battery) agent has residual features")
        zero_init = data.get("zero_init", False)
        if not isinstance(zero_init, bool):
            raise ConfigError(f"{where}.zero_init: must be true or false, got {zero_init!r}")
        if zero_init and base is None:
            raise ConfigError(f"{where}.zero_init: starts the correction of a base at 0; give a base")
        return cls(base=base, scale=float(scale), features=features, zero_init=zero_init)

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping (what a manifest stores)."""
        return asdict(self)

    def feature_names(self) -> tuple[str, ...]:
        """Columns appended to the level's observation."""
        return LOWER_FEATURES if self.features else ()


class Residual:
    """The observation extension and action composition of one level (see the module docstring).

    Stateful (``dP_W`` and ``P_W_dev`` remember the episode's farm power): call :meth:`reset`
    at each episode's start and :meth:`observe` exactly once per observation, in order.

    :param spec: the composition.
    :param level: ``upper`` or ``lower``.
    """

    def __init__(self, spec: ResidualSpec, level: str) -> None:
        if level not in BASES:
            raise ValueError(f"residual level must be upper or lower, got {level!r}")
        self.spec = spec
        self.level = level
        self.base = BASES[level][spec.base]() if spec.base is not None else None
        self._base_action: NDArray[np.float32] | None = None
        self._history: deque[float] = deque(maxlen=DEV_WINDOW)

    def reset(self, context: EpisodeContext) -> None:
        """Start an episode (resets the base controller and the feature history)."""
        self.configure(context.config)
        if self.base is not None:
            self.base.reset(context)
        self._history.clear()
        self._base_action = None

    def configure(self, config: WSISConfig) -> None:
        """Take the plant's scales and limits (:meth:`reset` does it for every episode)."""
        self.scales = ObservationScales.from_config(config)
        self.scaling = ActionScaling.from_config(config)
        self.ramp = config.grid.ramp_limit
        self.p_max = max(self.scaling.p_high, -self.scaling.p_low, 1e-9)
        if self.level == "lower":
            span = self.scaling.p_high - self.scaling.p_low
        else:
            span = self.scaling.a_high - self.scaling.a_low
        # Physical units of the correction to [-1, 1] action units (the box maps linearly).
        self.gain = 2.0 * self.spec.scale / span if span > 0 else 0.0

    def observe(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """The actor's observation for the level's observation ``obs`` (this minute's)."""
        if self.base is not None:
            self._base_action = np.asarray(self.base.act(obs), dtype=np.float32).reshape(-1)
        if not self.spec.features:
            return np.asarray(obs, dtype=np.float32)
        state = self.scales.decode_lower(obs)
        p_w = state.p_wind
        previous = self._history[-1] if self._history else p_w
        self._history.append(p_w)
        mean = sum(self._history) / len(self._history)
        base_power = (
            self.scaling.battery_power(float(self._base_action[0])) if self._base_action is not None else 0.0
        )
        extra = np.array(
            [
                (p_w - state.p_grid_prev) / self.ramp,
                base_power / self.p_max,
                (p_w - previous) / self.ramp,
                (p_w - mean) / self.ramp,
            ],
            dtype=np.float32,
        )
        return np.concatenate([np.asarray(obs, dtype=np.float32), extra])

    def compose(self, action: NDArray[np.float32]) -> NDArray[np.float32]:
        """The level's action for the actor's ``action`` (after :meth:`observe` of this minute)."""
        a = np.clip(np.asarray(action, dtype=np.float32).reshape(-1), -1.0, 1.0)
        if self.base is None:
            return a
        assert self._base_action is not None, "observe() first"
        return np.clip(self._base_action + np.float32(self.gain) * a, -1.0, 1.0).astype(np.float32)

    def physics_fields(self, config: WSISConfig, n_obs: int) -> dict[str, float | int]:
        """Where the PINN residual finds the base power (the ``P_B_base`` column), if any.

        :param config: the plant.
        :param n_obs: size of the level's own observation (the features follow it).
        """
        if self.level != "lower" or self.base is None:
            return {}
        self.configure(config)
        if not self.spec.features:
            raise ConfigError(
                "lower.residual: the physics term of a residual battery agent reads the base power "
                "from the features; set lower.residual.features: true (or omega_f: 0)"
            )
        return {
            "base_index": n_obs + LOWER_FEATURES.index("P_B_base"),
            "base_power_scale": self.p_max,
            "residual_scale": self.spec.scale,
        }


class ResidualController(BaseController):
    """A learned residual policy acting for one level, deterministically.

    :param model: the actor (SB3 ``predict``); a Dict-observation model acts on ``local``.
    :param level: ``upper`` or ``lower``.
    :param spec: the composition it was trained with.
    :param name: label in reports.
    """

    def __init__(self, model: Predictor, level: Level, spec: ResidualSpec, name: str = "learned") -> None:
        super().__init__()
        if level not in BASES:
            raise PolicyError(f"a residual policy acts for the upper or lower level, not {level!r}")
        self.model = model
        self.level = level
        self.name = name
        self.spec = spec
        self.residual = Residual(spec, level)

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        self.residual.reset(context)

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        return self.residual.compose(predict_local(self.model, self.residual.observe(obs)))


__all__ = ["BASES", "LOWER_FEATURES", "Residual", "ResidualController", "ResidualSpec"]
