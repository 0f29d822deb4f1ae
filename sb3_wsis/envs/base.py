"""Shared machinery of the Gymnasium views over the plant simulator.

:class:`WSISEnv` owns the config, the :class:`~sb3_wsis.system.plant.Plant`, the days and the
scalings; subclasses define the spaces and the template methods :meth:`WSISEnv._start` (the
episode's first decisions) and :meth:`WSISEnv.step`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from sb3_wsis.controllers.base import BaseController, EpisodeContext
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.envs.days import DaySource
from sb3_wsis.envs.rendering import render_frame
from sb3_wsis.errors import ConfigError
from sb3_wsis.physics.rewards import LowerRevenue, lower_reward, upper_reward
from sb3_wsis.system.config import PRESETS, WSISConfig, load_config
from sb3_wsis.system.plant import MinuteRecord, Plant
from sb3_wsis.system.spaces import ActionScaling, ObservationScales, checked_vector

ConfigLike = WSISConfig | str | Path | Mapping[str, Any] | None


def step_info(record: MinuteRecord) -> dict[str, Any]:
    """``record`` as the ``info`` of a Gymnasium step: the same dict, not a copy.

    Gymnasium types ``info`` as ``dict[str, Any]``, which a TypedDict is at run time but not for
    a type checker (a plain dict may lose or gain keys).
    """
    return cast("dict[str, Any]", record)


def minute_record(info: dict[str, Any]) -> MinuteRecord:
    """The minute's record that a :class:`~sb3_wsis.envs.lower.WSISLowerEnv` step returned as
    its ``info`` (:func:`step_info`'s inverse: the same dict)."""
    return cast(MinuteRecord, info)


def resolve_config(config: ConfigLike, overrides: Mapping[str, Any] | None = None) -> WSISConfig:
    """A :class:`WSISConfig` from a config, a preset name, a YAML path or a nested mapping.

    :param config: what the user gave (``None`` is the default preset).
    :param overrides: dotted keys applied last.
    """
    if isinstance(config, WSISConfig):
        resolved = config
    elif isinstance(config, Mapping):
        resolved = WSISConfig.from_dict(config, base=load_config(None) if "preset" not in config else None)
    elif config is None or isinstance(config, str | Path):
        resolved = load_config(config)
    else:
        raise ConfigError(
            f"config: must be a WSISConfig, a preset name, a YAML path or a mapping, got {config!r}"
        )
    return resolved.replace(**dict(overrides)) if overrides else resolved


class WSISEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """Base class of the WSIS environments.

    **Episode end.** An episode is one day (``episode.minutes``, 1440 by default, from minute 0
    or a drawn start): it ends by truncation at its last minute (``truncated`` True), never by
    termination (``terminated`` is always False: a day's end is a time limit, not a terminal
    state, so a critic bootstraps through it). The final observation repeats the last minute's
    wind (there is no next minute), with the level's other columns as the minute left them.

    **Starting state.** ``reset(seed=...)`` draws a training day and its turbulence from the
    environment's generator (``days="train"``), or plays the next fixed day (``validation``,
    ``test``, dates, a CSV); ``options`` may name a ``day`` and a ``start`` minute. The battery
    starts at ``battery.e_initial``; the plant ran at greedy inductions before the episode.

    :param config: config, preset name, YAML path or mapping (default: the realistic preset).
    :param days: the days to play, see :class:`~sb3_wsis.envs.days.DaySource`.
    :param config_overrides: dotted keys applied to the config, e.g. ``{"reward.beta1": 1}``.
    :param render_mode: ``None`` or ``"rgb_array"`` (:meth:`render`: the inductions, the state of
        charge and the last hour of grid power inside its allowed band).
    :param learning_defaults: dotted keys applied beneath ``config_overrides`` when ``config`` is
        a preset name or ``None`` (the registered ids pass the reward settings the zoo configs
        train with, :data:`sb3_wsis.registration.LEARNING_DEFAULTS`); a config object, mapping
        or file is taken as it is.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012
    # Gymnasium's are any Space; every WSIS environment's are boxes of float32.
    observation_space: gym.spaces.Box[np.float32]
    action_space: gym.spaces.Box[np.float32]

    def __init__(
        self,
        config: ConfigLike = None,
        days: str | Sequence[WindDay] = "train",
        config_overrides: Mapping[str, Any] | None = None,
        learning_defaults: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        if render_mode not in (None, *self.metadata["render_modes"]):
            allowed = self.metadata["render_modes"]
            raise ConfigError(f"render_mode: one of {allowed} or None, got {render_mode!r}")
        self.render_mode = render_mode
        # What render() draws: kept only when rendering, so stepping costs nothing more otherwise.
        self._last_record: MinuteRecord | None = None
        self._grid_power: list[float] = []
        if learning_defaults and (config is None or (isinstance(config, str) and config in PRESETS)):
            config_overrides = {**learning_defaults, **dict(config_overrides or {})}
        self.config = resolve_config(config, config_overrides)
        self.plant = Plant(self.config)
        self.scales = ObservationScales.from_config(self.config)
        self.scaling = ActionScaling.from_config(self.config)
        self.days = DaySource(self.config, days)
        self.n_turbines = self.plant.n
        self.f = self.config.episode.f
        r = self.config.reward
        self._beta1, self._beta2, self._kappa, self._scale = r.beta1, r.beta2, r.kappa, r.scale
        # Only the battery environment reads reward.lower_revenue: the joint agent controls P_W.
        self._lower_revenue: LowerRevenue = "grid"
        self.context: EpisodeContext | None = None

    # -- observations ---------------------------------------------------------------------------
    def upper_observation(self) -> NDArray[np.float32]:
        """``[U, phi, Pr]`` of the current minute, normalised (seed section 3.2.1)."""
        return self.scales.upper(*self.plant.wind())

    def lower_observation(self) -> NDArray[np.float32]:
        """``[U, phi, Pr, P_G(t-1), P_W(t), soc]`` of the current minute, normalised (section 3.2.2)."""
        plant = self.plant
        soc = plant.energy / self.config.battery.capacity
        return self.scales.lower(*plant.wind(), plant.p_grid_prev, plant.farm_power(), soc)

    def _checked_action(self, action: Any) -> NDArray[np.float64]:
        """``action`` as the action space's finite values, or one :class:`~sb3_wsis.errors.ActionError`.

        Checked before the step touches the plant, so a refused action leaves the state as it was.
        """
        return checked_vector(action, self.action_space.shape[0], f"{type(self).__name__} action")

    def _box(self, size: int, bound: float) -> gym.spaces.Box[np.float32]:
        return gym.spaces.Box(-bound, bound, shape=(size,), dtype=np.float32)

    def _obs_space(self, size: int) -> gym.spaces.Box[np.float32]:
        return self._box(size, self.scales.power_bound)

    # -- rewards -----------------------------------------------------------------------------
    def lower_reward(self, record: MinuteRecord) -> float:
        """Reward of the battery agent for one minute, Eqs. (28)-(29), scaled
        (:func:`~sb3_wsis.physics.rewards.lower_reward` of the minute's record).

        ``Pr * P_G * dt - C_deg - beta1 * P_VG - beta2 * G_L``: Eq. (28)'s
        ``-[C_deg + Pr (P_B - P_W)]`` with the price term in dollars of the minute.
        """
        return lower_reward(
            record["revenue"],
            record["C_deg"],
            record["P_VG"],
            record["G_L"],
            beta1=self._beta1,
            beta2=self._beta2,
            scale=self._scale,
            lower_revenue=self._lower_revenue,
            price=record["price"],
            p_wind=record["P_W"],
        )

    def upper_reward(self, record: MinuteRecord) -> float:
        """One minute's share of the farm agent's reward, Eqs. (26)-(27), scaled
        (:func:`~sb3_wsis.physics.rewards.upper_reward` of the minute's record).

        ``Pr * P_W * dt`` of the minute minus ``kappa`` times the induction clipping distance,
        which the plant reports (``G_U``) on the record of the decision's minute; summed over a
        decision's ``f`` minutes it is Eq. (26).
        """
        return upper_reward(record["price"], record["P_W"], record["G_U"], self._kappa, self._scale)

    # -- episodes ------------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start an episode: draw the day (and start minute), reset the plant and inner controllers.

        :param seed: seeds the environment's generator (training days and turbulence).
        :param options: ``day`` (name or index of a fixed day) and ``start`` (minute).
        """
        super().reset(seed=seed)
        day, start = self.days.draw(self.np_random, options)
        series = day.window(start, self.config.episode.minutes)
        self.context = EpisodeContext(config=self.config, series=series, day=day.name)
        self.plant.reset(series)
        self._last_record, self._grid_power = None, []
        obs = self._start(self.context)
        return obs, {"day": day.name, "start": start, "minutes": len(series)}

    def _start(self, context: EpisodeContext) -> NDArray[np.float32]:
        """Reset inner controllers, take the first decisions, return the first observation."""
        raise NotImplementedError

    def _minute(self, p_request: float) -> MinuteRecord:
        """One minute of the plant with the battery request ``p_request`` (MW): its record."""
        record = self.plant.step(p_request)
        if self.render_mode is not None:
            self._last_record = record
            self._grid_power.append(float(record["P_G"]))
        return record

    def render(self) -> NDArray[np.uint8] | None:
        """The current minute as an RGB frame (``render_mode="rgb_array"``), else ``None``."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() without a render_mode: make the environment with render_mode='rgb_array'"
            )
            return None
        return render_frame(self, self._last_record, self._grid_power)

    @staticmethod
    def _inner(controller: object, default: type[BaseController], level: str) -> BaseController:
        # ``object``: a user may pass anything from untyped code, and this checks it.
        if controller is None:
            return default()
        if not isinstance(controller, BaseController) or controller.level != level:
            raise ConfigError(
                f"expected a controller of the {level} level, got {controller!r}"
                " (wrap learned policies with sb3_wsis.controllers.policy_controller)"
            )
        return controller
