"""Named baselines: ``name -> factory(config, **options) -> Team``, for ``wsis eval --controller``.

Each entry pairs an upper level (greedy ``cos(yaw)/3`` or the wake-aware static optimum) with a
lower level. Every battery controller uses the wake-aware upper level by default, as the MPC
does, so that differences between them are the battery's alone, and the ``oracle`` (planned for
the same upper level) bounds them all; ``upper="greedy"`` switches any of them to the seed's
"without wake model" ablation (and then ``oracle`` with ``upper="greedy"`` is their bound).

Options are keyword arguments, checked against each entry's allowed set; an unknown name, an
unknown option or a bad value raises :class:`~sb3_wsis.errors.ConfigError` with one message
naming what is allowed. A controller that needs a battery refuses a config whose battery is
disabled or can neither charge nor discharge (both power limits 0 MW): it would silently be
the no-battery plant.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from sb3_wsis.controllers.base import BaseController, GreedyUpper, IdleLower, Team
from sb3_wsis.controllers.forecast import ForecastKind
from sb3_wsis.controllers.lp import require_battery
from sb3_wsis.controllers.mpc import MPCLower, check_horizon
from sb3_wsis.controllers.oracle import OracleLower, OracleTerminal
from sb3_wsis.controllers.smoothing import LowPassLower, MovingAverageLower, RampLimiterLower
from sb3_wsis.controllers.wake_steering import WakeSteeringUpper
from sb3_wsis.errors import ConfigError
from sb3_wsis.system.config import WSISConfig

#: Default cost ($) of one minute above the threshold for ``oracle-vo``: far above what any
#: minute's revenue or penalty can change, so the fewest violations come first.
VO_WEIGHT = 1.0e4

Factory = Callable[..., Team]


@dataclass(frozen=True)
class ControllerSpec:
    """One registry entry.

    :param name: the command-line name.
    :param description: one line for ``--list``.
    :param factory: ``factory(config, **options) -> Team``.
    :param options: allowed option names and their one-line documentation.
    :param needs_battery: whether the controller refuses a config without a usable battery.
    """

    name: str
    description: str
    factory: Factory
    options: Mapping[str, str]
    needs_battery: bool = True


def _upper(kind: object) -> BaseController:
    if kind == "wake":
        return WakeSteeringUpper()
    if kind == "plant-wake":
        return WakeSteeringUpper(model="plant")
    if kind == "greedy":
        return GreedyUpper()
    raise ConfigError(f"controller option 'upper': must be 'wake', 'plant-wake' or 'greedy', got {kind!r}")


_UPPER_DOC = (
    "upper level: 'wake' (wake-aware static optimum on the Jensen model, default), 'plant-wake' "
    "(the same optimum on the plant's own engine) or 'greedy' (cos(yaw)/3)"
)
_SOC_DOCS = {
    "k_soc": "state-of-charge feedback gain (1/h), default 1",
    "soc_ref": "reference state of charge (fraction of capacity), default 0.5",
    "soc_power_max": "largest feedback power (MW), default a third of the smaller power limit",
}
_MPC_DOCS = {
    "upper": _UPPER_DOC,
    "horizon": "planning horizon (minutes, 1..episode length), default 60",
    "terminal_weight": "soft terminal weight ($/MWh), default max price + K_deg",
    "soc_ref": "reference state of charge of the terminal term (fraction of capacity), default 0.5",
    "end": "rule when the horizon reaches the episode's end: 'free' (default) or 'at-least'",
}


def _no_battery(config: WSISConfig, upper: str) -> Team:
    return Team(upper=_upper(upper), lower=IdleLower(), extra={"upper": upper})


def _rule(cls: type[BaseController]) -> Factory:
    def factory(config: WSISConfig, upper: str = "wake", **options: Any) -> Team:
        return Team(upper=_upper(upper), lower=cls(**options), extra={"upper": upper, **options})

    return factory


def _mpc(forecast: ForecastKind) -> Factory:
    def factory(config: WSISConfig, upper: str = "wake", horizon: int = 60, **options: Any) -> Team:
        horizon = check_horizon(horizon, config.episode.minutes)
        lower = MPCLower(horizon=horizon, forecast=forecast, upper=_upper(upper), **options)
        extra = {"upper": upper, "horizon": horizon, "forecast": forecast, **options}
        return Team(upper=_upper(upper), lower=lower, extra=extra)

    return factory


def _oracle(default_vo: float) -> Factory:
    def factory(
        config: WSISConfig,
        upper: str = "wake",
        terminal: OracleTerminal = "free",
        vo_weight: float = default_vo,
    ) -> Team:
        lower = OracleLower(upper=_upper(upper), terminal=terminal, vo_weight=vo_weight)
        extra = {"upper": upper, "terminal": terminal, "vo_weight": vo_weight}
        return Team(upper=_upper(upper), lower=lower, extra=extra)

    return factory


def _specs() -> dict[str, ControllerSpec]:
    specs = [
        ControllerSpec(
            "no-battery",
            "greedy inductions cos(yaw)/3, idle battery: the plant as it is",
            lambda config: _no_battery(config, "greedy"),
            {},
            needs_battery=False,
        ),
        ControllerSpec(
            "no-battery-wake",
            "wake-aware static inductions, idle battery",
            lambda config: _no_battery(config, "wake"),
            {},
            needs_battery=False,
        ),
        ControllerSpec(
            "ramp-limiter",
            "ramp-rate limiter at 0.95 R with state-of-charge recovery",
            _rule(RampLimiterLower),
            {"upper": _UPPER_DOC, "ramp_fraction": "R_set / R, default 0.95", **_SOC_DOCS},
        ),
        ControllerSpec(
            "moving-average",
            "grid target = moving average of the farm power, with SOC feedback",
            _rule(MovingAverageLower),
            {"upper": _UPPER_DOC, "window": "N (minutes), default 15", **_SOC_DOCS},
        ),
        ControllerSpec(
            "low-pass",
            "grid target = first-order low-pass of the farm power, with SOC feedback",
            _rule(LowPassLower),
            {"upper": _UPPER_DOC, "tau": "time constant (minutes), default 10", **_SOC_DOCS},
        ),
        ControllerSpec(
            "mpc",
            "receding-horizon LP (60 min) on a persistence forecast: the seed's MPC",
            _mpc("persistence"),
            _MPC_DOCS,
        ),
        ControllerSpec(
            "mpc-ar1",
            "receding-horizon LP on a causal forecast: the speed reverts to its 10-minute mean",
            _mpc("mean-reverting"),
            _MPC_DOCS,
        ),
        ControllerSpec(
            "mpc-noisy",
            "receding-horizon LP on the true wind plus an AR(1) speed error",
            _mpc("noisy"),
            {
                **_MPC_DOCS,
                "noise_std": "stationary speed error (m/s), default 0.5",
                "noise_rho": "lag-one-minute autocorrelation of the error, default 0.98",
                "rng": "seed (or numpy Generator) of the errors, default 0",
            },
        ),
        ControllerSpec(
            "mpc-perfect",
            "receding-horizon LP on the true future wind (reads ahead)",
            _mpc("perfect"),
            _MPC_DOCS,
        ),
        ControllerSpec(
            "oracle",
            "one LP over the whole episode with the true wind: the upper bound",
            _oracle(0.0),
            {
                "upper": _UPPER_DOC,
                "terminal": "'free' (default, the bound) or 'at-least' (end no emptier than the start)",
                "vo_weight": "cost ($) per minute above the threshold; > 0 solves a MILP, default 0",
            },
        ),
        ControllerSpec(
            "oracle-vo",
            "whole-episode MILP: fewest threshold violations, then the best objective",
            _oracle(VO_WEIGHT),
            {
                "upper": _UPPER_DOC,
                "terminal": "'free' (default) or 'at-least'",
                "vo_weight": f"cost ($) per minute above the threshold, default {VO_WEIGHT:g}",
            },
        ),
    ]
    return {s.name: s for s in specs}


#: The registry, by name.
CONTROLLERS: Mapping[str, ControllerSpec] = MappingProxyType(_specs())


def controller_names() -> list[str]:
    """The registered names, in registry order."""
    return list(CONTROLLERS)


def describe_controllers() -> list[tuple[str, str]]:
    """``(name, one-line description)`` of every entry, for ``wsis eval --list``."""
    return [(s.name, s.description) for s in CONTROLLERS.values()]


def get_spec(name: str) -> ControllerSpec:
    """The entry called ``name``.

    :raises ConfigError: naming the allowed names (and the closest one) if unknown.
    """
    spec = CONTROLLERS.get(name)
    if spec is None:
        close = difflib.get_close_matches(str(name), list(CONTROLLERS), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(f"controller: unknown name {name!r}{hint}; allowed: {', '.join(CONTROLLERS)}")
    return spec


def make_team(name: str, config: WSISConfig, **options: Any) -> Team:
    """The team of the baseline ``name`` for ``config``.

    :param name: a registry name (:func:`controller_names`).
    :param config: the system config the team will play.
    :param options: the entry's options (see ``CONTROLLERS[name].options``).
    :return: the team, named ``name``, with its options in ``extra``.
    :raises ConfigError: unknown name or option, bad option value, or no usable battery.
    """
    spec = get_spec(name)
    unknown = sorted(set(options) - set(spec.options))
    if unknown:
        allowed = ", ".join(spec.options) if spec.options else "none"
        raise ConfigError(f"controller '{name}': unknown option(s) {', '.join(unknown)}; allowed: {allowed}")
    if spec.needs_battery:
        require_battery(config, f"controller '{name}'")
    try:
        team = spec.factory(config, **options)
    except ConfigError as exc:
        raise ConfigError(f"controller '{name}': {exc}") from None
    except (TypeError, ValueError) as exc:  # a value of the wrong kind reaching a constructor
        raise ConfigError(f"controller '{name}': bad option value ({exc})") from None
    team.name = name
    return team


__all__ = [
    "CONTROLLERS",
    "VO_WEIGHT",
    "ControllerSpec",
    "controller_names",
    "describe_controllers",
    "get_spec",
    "make_team",
]
