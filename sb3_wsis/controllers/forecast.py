"""Farm power forecasts for the MPC, and the exact farm power a given upper level produces.

The seed's MPC forecasts the free-stream speed and maps it to farm power through its wake model
(section 4.1, method 1). A :class:`Forecast` returns, at minute ``t``, the farm power P_W (MW) of minutes
``t .. t+H-1``; minute 0 is the measured P_W(t) of the lower observation. Three kinds:

- :class:`PersistenceForecast`: the speed and direction measured now hold over the horizon
  (causal, what a plant can do without a forecasting service);
- :class:`MeanRevertingForecast`: causal too, the speed relaxes from the measured one to its
  recent mean as an AR(1) fluctuation does (docs/data.md): all the one-minute turbulence
  model lets a forecaster know from the past alone;
- :class:`NoisyForecast`: the true future speed plus an AR(1) error whose spread grows with the
  lead time, from a seeded generator (a forecast of tunable quality);
- :class:`PerfectForecast`: the true future farm power (reads ahead in the episode's series:
  only for bounds and tests).

Speeds become power through :func:`~sb3_wsis.system.plant.planning_farm`'s
:meth:`~sb3_wsis.physics.farm.Farm.evaluate` at the inductions the upper level will hold (the
Jensen model, whatever engine the plant runs on: ``plant.engine``): the
command held since its last decision until its next decision minute, then what it would
command on the current observation. The perfect and noisy forecasts know the future directions
and therefore the future commands exactly (:func:`planned_farm_power`).

:func:`planned_farm_power` is what the oracle plans with: it replays the upper controller's
decisions on the same float32 observations the environment gives it, every ``f`` minutes, and
runs the plant itself with an idle battery (the farm does not depend on the battery), so the
farm power is the plant's to the last bit, wake advection delay included.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter

from sb3_wsis.controllers.base import BaseController, EpisodeContext
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.errors import ConfigError
from sb3_wsis.physics.turbine import clip_induction
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.plant import Plant, planning_farm
from sb3_wsis.system.spaces import ActionScaling, LowerState, ObservationScales

ForecastKind = Literal["persistence", "mean-reverting", "noisy", "perfect"]
#: Relative agreement (of the farm's power scale) under which a forecast's exact P_W(t) is
#: taken for the float32 measurement of the same quantity.
MEASUREMENT_TOL = 1e-5


@dataclass(frozen=True)
class FarmPlan:
    """Farm power of an episode under an upper controller, as the plant will produce it.

    :param commands: inductions commanded in every minute (after the safety rule), shape (T, n).
    :param p_wind: farm power P_W (MW) of every minute, shape (T,).
    :param p_grid_initial: the plant's P_G(-1) (MW), the grid power before the first minute.
    """

    commands: NDArray[np.float64]
    p_wind: NDArray[np.float64]
    p_grid_initial: float


def upper_observations(
    series: WindDay, scales: ObservationScales, default_price: float
) -> NDArray[np.float32]:
    """The upper observations ``[U, phi, Pr]`` of every minute, exactly as the environments build them.

    Same float64 arithmetic then float32 rounding as
    :meth:`~sb3_wsis.envs.base.WSISEnv.upper_observation`, so an upper controller decides on
    bit-identical inputs.

    :param series: the episode's one-minute inputs.
    :param scales: the observation scales.
    :param default_price: the price of a series without its own (the config's ``grid.price``).
    """
    return scales.upper_many(series.speed, series.direction, series.prices(default_price))


def planned_farm_power(config: WSISConfig, series: WindDay, upper: BaseController) -> FarmPlan:
    """Farm power of every minute of ``series`` when ``upper`` commands the inductions.

    ``upper`` decides at minutes ``0, f, 2f, ...`` (Eq. 21) on the upper observation of that
    minute, as in :class:`~sb3_wsis.envs.lower.WSISLowerEnv`. A deep copy is played, so the
    caller's controller keeps its state.

    :param config: the system config.
    :param series: the episode's true one-minute inputs.
    :param upper: an upper-level controller (deterministic, observation-driven).
    :return: commands and P_W per minute.
    """
    if upper.level != "upper":
        raise ConfigError(f"planned_farm_power needs an upper-level controller, got {upper!r}")
    model = copy.deepcopy(upper)
    model.reset(EpisodeContext(config=config, series=series))
    scaling = ActionScaling.from_config(config)
    obs = upper_observations(series, ObservationScales.from_config(config), config.grid.price)
    plant = Plant(config)
    plant.reset(series)
    n_t, f = len(series), config.episode.f
    p_grid_initial = 0.0
    commands = np.empty((n_t, plant.n))
    p_wind = np.empty(n_t)
    for t in range(n_t):
        if t % f == 0:
            plant.command_inductions(scaling.inductions(model.act(obs[t])))
        if t == 0:
            # Read from the plant, not assumed: P_W(0) at the first decision's inductions.
            p_grid_initial = plant.p_grid_prev
        commands[t] = plant.alpha_command
        p_wind[t] = plant.farm_power()
        plant.step(0.0)
    return FarmPlan(commands=commands, p_wind=p_wind, p_grid_initial=p_grid_initial)


class Forecast(ABC):
    """Farm power over a horizon, issued every minute (see the module docstring)."""

    #: What the forecast reads: ``persistence`` only the observation; the others the series.
    kind: ForecastKind

    def reset(self, context: EpisodeContext, upper: BaseController) -> None:
        """Start an episode; ``upper`` is the model of the upper level the plant follows."""
        config = context.config
        self.config = config
        self.series = context.series
        self.f = config.episode.f
        self.scales = ObservationScales.from_config(config)
        self.scaling = ActionScaling.from_config(config)
        # The planning model (Jensen), not the plant's engine: a forecaster does not own the plant.
        self.farm = planning_farm(config)

    @abstractmethod
    def predict(
        self, t: int, horizon: int, obs: NDArray[np.float32], state: LowerState
    ) -> NDArray[np.float64]:
        """P_W (MW) of minutes ``t .. t + horizon - 1``.

        :param t: the minute of the episode (act calls since reset).
        :param horizon: number of minutes.
        :param obs: the lower observation of minute ``t`` (its first three entries are the
            upper observation of the same minute).
        :param state: ``obs`` in physical units.
        """

    def price(self, t: int, horizon: int, state: LowerState) -> NDArray[np.float64]:
        """Price ($/MWh) of minutes ``t .. t + horizon - 1``: the observed one held."""
        return np.full(horizon, state.price)

    def initial_grid_power(self, state: LowerState) -> float:
        """P_G(-1) (MW) at the first minute: the measured one."""
        return state.p_grid_prev

    def rounding(self) -> float:
        """Bound (MW) of the error of ``P_W(t) - P_G(t-1)`` as planned, against the plant's.

        Both are float32 measurements here (P_G(t-1) is the last minute's measured P_W less the
        battery's power), each rounded by up to half the float32 spacing at the observation
        box's bound, so a plan that puts the grid's ramp at the threshold can exceed it on the
        plant by up to this bound (3.6e-6 MW on ``realistic``, 2.6e-5 MW on ``seed``, whose
        high day exceeded it by 1.3e-6 to 2.7e-6 MW before the MPC planned with it).
        """
        return float(np.spacing(np.float32(self.scales.power_bound))) * self.scales.power


class PersistenceForecast(Forecast):
    """The speed and direction measured at minute ``t`` hold over the whole horizon."""

    kind: ForecastKind = "persistence"

    def reset(self, context: EpisodeContext, upper: BaseController) -> None:
        super().reset(context, upper)
        self._upper = copy.deepcopy(upper)
        self._upper.reset(context)
        self._held: NDArray[np.float64] | None = None

    def _command(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        return clip_induction(self.scaling.inductions(self._upper.act(obs[:3])))[0]

    def _commands(self, t: int, horizon: int, obs: NDArray[np.float32]) -> tuple[NDArray[np.float64], int]:
        """The command of the coming decisions and the first lead time it applies from.

        The environment's upper decides on this very observation at decision minutes: track the
        held command (kept in ``self._held``), and assume the same decision at the later
        decision minutes. Lead times ``1 .. until - 1`` are still under the held command.
        """
        now = self._command(obs)
        if t % self.f == 0 or self._held is None:
            self._held = now
        return now, min(horizon, self.f - t % self.f)

    def predict(
        self, t: int, horizon: int, obs: NDArray[np.float32], state: LowerState
    ) -> NDArray[np.float64]:
        now, until = self._commands(t, horizon, obs)
        out = np.empty(horizon)
        out[0] = state.p_wind
        if horizon > 1:
            assert self._held is not None
            rows = np.vstack([self._held, now])
            p = self.farm.evaluate(np.full(2, state.wind_speed), state.wind_direction, rows).total
            out[1:until] = p[0]
            out[until:] = p[1]
        return out


class MeanRevertingForecast(PersistenceForecast):
    """The speed relaxes from the measured one to the mean of the last ``window`` minutes.

    ``U(t + k) = m + rho^k (U(t) - m)``, with ``m`` the mean of the measured speeds of minutes
    ``t - window + 1 .. t``: the conditional mean of an AR(1) fluctuation around a slowly
    varying mean (the synthesis of docs/data.md, lag-one autocorrelation ``data.rho``). The
    direction and the upper level's commands are held as in :class:`PersistenceForecast`.
    Causal: it reads the observations only.

    :param window: minutes of the running mean (1..60), default 10 (the record's block).
    :param rho: lag-one-minute autocorrelation (``None``: the config's ``data.rho``).
    """

    kind: ForecastKind = "mean-reverting"

    def __init__(self, window: int = 10, rho: float | None = None) -> None:
        if not (isinstance(window, int) and not isinstance(window, bool) and 1 <= window <= 60):
            raise ConfigError(f"forecast window: must be an integer in [1, 60] minutes, got {window!r}")
        if rho is not None and not 0 <= rho < 1:
            raise ConfigError(f"forecast rho: must be in [0, 1), got {rho!r}")
        self.window = window
        self.rho_setting = rho

    def reset(self, context: EpisodeContext, upper: BaseController) -> None:
        super().reset(context, upper)
        self.rho = context.config.data.rho if self.rho_setting is None else float(self.rho_setting)
        self._speeds: list[float] = []

    def predict(
        self, t: int, horizon: int, obs: NDArray[np.float32], state: LowerState
    ) -> NDArray[np.float64]:
        self._speeds.append(state.wind_speed)
        recent = self._speeds[-self.window :]
        mean = sum(recent) / len(recent)
        now, until = self._commands(t, horizon, obs)
        out = np.empty(horizon)
        out[0] = state.p_wind
        if horizon > 1:
            assert self._held is not None
            lead = np.arange(1, horizon)
            speed = np.maximum(mean + self.rho**lead * (state.wind_speed - mean), 0.0)
            rows = np.vstack([np.tile(self._held, (until - 1, 1)), np.tile(now, (horizon - until, 1))])
            out[1:] = self.farm.evaluate(speed, state.wind_direction, rows).total
        return out


class _SeriesForecast(Forecast):
    """A forecast that knows the true future directions and commands of the episode."""

    def reset(self, context: EpisodeContext, upper: BaseController) -> None:
        super().reset(context, upper)
        self.plan = planned_farm_power(context.config, context.series, upper)
        #: The episode's true price of every minute ($/MWh).
        self.true_price = context.series.prices(context.config.grid.price)
        #: Whether each of the last two powers read was the measurement (not the exact value).
        self._measured = (False, False)

    def _exact(self, exact: float, measured: float) -> float:
        # The exact value when it is the measured quantity (the float32 observation rounds
        # powers by ~1e-6 MW), the measurement otherwise (a plant that is not the model).
        take = abs(exact - measured) <= MEASUREMENT_TOL * self.scales.power
        self._measured = (self._measured[1], not take)
        return exact if take else measured

    def rounding(self) -> float:
        """0 while the last two powers read (P_W(t), and P_W(t-1) or P_G(-1)) were exact."""
        return super().rounding() if any(self._measured) else 0.0

    def initial_grid_power(self, state: LowerState) -> float:
        return self._exact(self.plan.p_grid_initial, state.p_grid_prev)


class PerfectForecast(_SeriesForecast):
    """The true farm power of the coming minutes (reads ahead: bounds and tests only)."""

    kind: ForecastKind = "perfect"

    def predict(
        self, t: int, horizon: int, obs: NDArray[np.float32], state: LowerState
    ) -> NDArray[np.float64]:
        out = self.plan.p_wind[t : t + horizon].copy()
        out[0] = self._exact(float(out[0]), state.p_wind)  # minute 0 is the measurement
        return out

    def price(self, t: int, horizon: int, state: LowerState) -> NDArray[np.float64]:
        return np.asarray(self.true_price[t : t + horizon], dtype=np.float64)


class NoisyForecast(_SeriesForecast):
    """True future speed plus an AR(1) error growing with the lead time.

    The error of lead ``k`` minutes is ``e_k = rho e_{k-1} + std sqrt(1 - rho^2) eps_k`` with
    ``e_0 = 0`` and standard normal ``eps``: its standard deviation ``std sqrt(1 - rho^(2k))``
    grows from 0 to ``std``. A fresh error path is drawn for every forecast. Directions, the
    upper level's commands and prices are the true ones (the direction's forecast error is not
    modelled); with ``std = 0`` the forecast is :class:`PerfectForecast`'s.

    :param std: stationary standard deviation of the speed error (m/s), default 0.5.
    :param rho: lag-one-minute autocorrelation of the error, default 0.98 (about 50 minutes).
    :param rng: the generator of the errors, or a seed for one.
    """

    kind: ForecastKind = "noisy"

    def __init__(
        self, std: float = 0.5, rho: float = 0.98, rng: np.random.Generator | int | None = 0
    ) -> None:
        if not std >= 0:
            raise ConfigError(f"forecast noise std: must be >= 0 m/s, got {std!r}")
        if not 0 <= rho < 1:
            raise ConfigError(f"forecast noise rho: must be in [0, 1), got {rho!r}")
        self.std = float(std)
        self.rho = float(rho)
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)

    def errors(self, horizon: int) -> NDArray[np.float64]:
        """One error path (m/s) over lead times ``0 .. horizon - 1``."""
        eps = self.rng.standard_normal(horizon)
        eps[0] = 0.0  # lead 0 is the measurement
        gain = self.std * np.sqrt(1.0 - self.rho**2)
        return lfilter([gain], [1.0, -self.rho], eps)

    def predict(
        self, t: int, horizon: int, obs: NDArray[np.float32], state: LowerState
    ) -> NDArray[np.float64]:
        stop = t + horizon
        speed = np.maximum(self.series.speed[t:stop] + self.errors(horizon), 0.0)
        out = self.farm.evaluate(speed, self.series.direction[t:stop], self.plan.commands[t:stop]).total
        out[0] = self._exact(float(self.plan.p_wind[t]), state.p_wind)  # lead 0 is measured
        return out

    def price(self, t: int, horizon: int, state: LowerState) -> NDArray[np.float64]:
        return np.asarray(self.true_price[t : t + horizon], dtype=np.float64)


def make_forecast(
    kind: ForecastKind | Forecast,
    std: float = 0.5,
    rho: float = 0.98,
    rng: np.random.Generator | int | None = 0,
) -> Forecast:
    """A forecast by name (``persistence``, ``noisy``, ``perfect``) or the given instance."""
    if isinstance(kind, Forecast):
        return kind
    if kind == "persistence":
        return PersistenceForecast()
    if kind == "mean-reverting":
        return MeanRevertingForecast()
    if kind == "perfect":
        return PerfectForecast()
    if kind == "noisy":
        return NoisyForecast(std=std, rho=rho, rng=rng)
    raise ConfigError(
        f"forecast: must be one of 'persistence', 'mean-reverting', 'noisy', 'perfect', got {kind!r}"
    )


__all__ = [
    "FarmPlan",
    "Forecast",
    "MeanRevertingForecast",
    "NoisyForecast",
    "PerfectForecast",
    "PersistenceForecast",
    "make_forecast",
    "planned_farm_power",
    "upper_observations",
]
