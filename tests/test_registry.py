"""The baseline registry behind ``wsis eval --controller NAME`` and ``--list``."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_wsis.controllers.base import GreedyUpper, IdleLower, Team
from sb3_wsis.controllers.mpc import MPCLower
from sb3_wsis.controllers.oracle import OracleLower
from sb3_wsis.controllers.registry import CONTROLLERS, controller_names, describe_controllers, make_team
from sb3_wsis.controllers.wake_steering import WakeSteeringUpper
from sb3_wsis.data.days import WindDay
from sb3_wsis.errors import ConfigError
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.system.config import preset

REALISTIC = preset("realistic")
SHORT = REALISTIC.replace(**{"episode.minutes": 60})
REQUIRED = {
    "no-battery",
    "no-battery-wake",
    "ramp-limiter",
    "moving-average",
    "low-pass",
    "mpc",
    "mpc-noisy",
    "mpc-perfect",
    "oracle",
    "oracle-vo",
}


def gusty(minutes: int) -> WindDay:
    rng = np.random.default_rng(5)
    speed = np.clip(9.0 + np.cumsum(rng.normal(0.0, 0.7, minutes)), 4.0, 14.0)
    return WindDay("gusty", None, speed, np.full(minutes, 205.0), None, "synthetic")


def test_registry_lists_every_required_baseline_with_one_line() -> None:
    assert set(controller_names()) >= REQUIRED
    for name, description in describe_controllers():
        assert description and "\n" not in description and len(description) < 100, name
    assert controller_names() == [n for n, _ in describe_controllers()]


@pytest.mark.parametrize("name", sorted(REQUIRED))
def test_every_team_plays_a_short_episode(name: str) -> None:
    team = make_team(name, SHORT)
    assert isinstance(team, Team) and team.name == name
    assert team.upper is not None and team.upper.level == "upper"
    assert team.lower is not None and team.lower.level == "lower"
    metrics = play_day(SHORT, gusty(60), team).metrics
    assert metrics["minutes"] == 60
    assert all(np.isfinite(v) for v in metrics.values())


def test_pairings() -> None:
    assert isinstance(make_team("no-battery", SHORT).upper, GreedyUpper)
    assert isinstance(make_team("no-battery", SHORT).lower, IdleLower)
    assert isinstance(make_team("no-battery-wake", SHORT).upper, WakeSteeringUpper)
    mpc = make_team("mpc", SHORT)
    assert isinstance(mpc.upper, WakeSteeringUpper) and isinstance(mpc.lower, MPCLower)
    assert mpc.lower.horizon == 60 and mpc.lower.forecast.kind == "persistence"
    assert make_team("mpc-perfect", SHORT).lower.forecast.kind == "perfect"  # type: ignore[union-attr]
    greedy = make_team("oracle", SHORT, upper="greedy")
    assert isinstance(greedy.upper, GreedyUpper) and isinstance(greedy.lower, OracleLower)
    assert isinstance(greedy.lower.upper, GreedyUpper)  # the oracle plans for its team's upper
    assert make_team("oracle-vo", SHORT).lower.vo_weight > 0  # type: ignore[union-attr]
    assert make_team("mpc", SHORT, horizon=30).extra["horizon"] == 30


def test_options_reach_the_controllers() -> None:
    team = make_team("ramp-limiter", SHORT, ramp_fraction=0.8, k_soc=0.5)
    assert (team.lower.ramp_fraction, team.lower.k_soc) == (0.8, 0.5)  # type: ignore[union-attr]
    assert make_team("moving-average", SHORT, window=25).lower.window == 25  # type: ignore[union-attr]
    assert make_team("low-pass", SHORT, tau=20.0).lower.tau == 20.0  # type: ignore[union-attr]
    noisy = make_team("mpc-noisy", SHORT, noise_std=1.0, rng=3).lower.forecast  # type: ignore[union-attr]
    assert noisy.std == 1.0  # type: ignore[attr-defined]


def test_unknown_name_is_answered_with_the_allowed_names() -> None:
    with pytest.raises(ConfigError) as info:
        make_team("mcp", SHORT)
    message = str(info.value)
    assert "unknown name 'mcp'" in message and "did you mean 'mpc'" in message
    for name in REQUIRED:
        assert name in message


def test_unknown_option_is_answered_with_the_allowed_options() -> None:
    with pytest.raises(ConfigError, match=r"unknown option.*horizn.*allowed: upper, horizon"):
        make_team("mpc", SHORT, horizn=30)
    with pytest.raises(ConfigError, match="allowed: none"):
        make_team("no-battery", SHORT, horizon=30)


@pytest.mark.parametrize("horizon", [0, -5, 61, 2.5, True])
def test_bad_horizon_is_answered_with_the_allowed_range(horizon: object) -> None:
    with pytest.raises(ConfigError, match=r"horizon: must be an integer number of minutes in \[1, 60\]"):
        make_team("mpc", SHORT, horizon=horizon)
    # The whole day is fine when the episode is the whole day.
    assert make_team("mpc-perfect", REALISTIC, horizon=1440).lower.horizon == 1440  # type: ignore[union-attr]


@pytest.mark.parametrize(
    ("name", "options", "match"),
    [
        ("mpc", {"upper": "jensen"}, "'wake', 'plant-wake' or 'greedy'"),
        ("mpc", {"end": "never"}, "'free' or 'at-least'"),
        ("mpc", {"terminal_weight": -1.0}, "terminal_weight"),
        ("mpc-noisy", {"noise_rho": 1.0}, "rho"),
        ("oracle", {"terminal": "equal"}, "'free' or 'at-least'"),
        ("oracle", {"vo_weight": -1.0}, "vo_weight"),
        ("moving-average", {"window": 0}, "window"),
    ],
)
def test_bad_option_values_are_answered_clearly(name: str, options: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=f"controller '{name}': .*{match}"):
        make_team(name, SHORT, **options)


@pytest.mark.parametrize(
    "overrides",
    [{"battery.p_charge_max": 0.0, "battery.p_discharge_max": 0.0}, {"battery.enabled": False}],
)
def test_a_controller_that_needs_a_battery_refuses_a_config_without_one(overrides: dict) -> None:
    config = SHORT.replace(**overrides)
    for name in REQUIRED - {"no-battery", "no-battery-wake"}:
        with pytest.raises(ConfigError, match=f"controller '{name}' needs a battery"):
            make_team(name, config)
    # The plant without a battery is still a plant: the no-battery baselines play it.
    assert play_day(config, gusty(60), make_team("no-battery", config)).metrics["discharge_mwh"] == 0.0


def test_a_charge_only_battery_is_allowed() -> None:
    config = SHORT.replace(**{"battery.p_discharge_max": 0.0})
    metrics = play_day(config, gusty(60), make_team("oracle", config)).metrics
    assert metrics["discharge_mwh"] == 0.0 and metrics["charge_mwh"] >= 0.0


def test_registry_is_read_only() -> None:
    with pytest.raises(TypeError):
        CONTROLLERS["mine"] = CONTROLLERS["mpc"]  # type: ignore[index]
