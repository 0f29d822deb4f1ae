"""Rule-based controllers: the smoothing rules (lower level) and the wake-aware static upper level."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_wsis.controllers.base import GreedyUpper, IdleLower, Team
from sb3_wsis.controllers.smoothing import LowPassLower, MovingAverageLower, RampLimiterLower
from sb3_wsis.controllers.wake_steering import (
    REFERENCE_SPEED,
    WakeSteeringUpper,
    optimal_inductions,
    uncapped_farm,
    wake_gain,
)
from sb3_wsis.data.days import WindDay
from sb3_wsis.envs.days import DaySource
from sb3_wsis.errors import ConfigError
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.system.config import WSISConfig, preset

REALISTIC = preset("realistic")
SEED = preset("seed")
# A battery large enough never to bind, so the rules' targets are met exactly.
BIG = {
    "battery.e_min": 0.0,
    "battery.e_max": 6.0,
    "battery.p_charge_max": 30.0,
    "battery.p_discharge_max": 30.0,
}


def synthetic(config: WSISConfig, speed: np.ndarray, name: str = "synthetic") -> WindDay:
    return WindDay(name, None, speed, np.full(speed.size, config.farm.orientation), None, "synthetic")


def gusty(config: WSISConfig, minutes: int, seed: int = 0) -> WindDay:
    rng = np.random.default_rng(seed)
    speed = np.clip(8.0 + np.cumsum(rng.normal(0.0, 0.6, minutes)), 3.5, 14.0)
    return synthetic(config, speed, "gusty")


def frame_of(config: WSISConfig, day: WindDay, lower) -> object:  # type: ignore[no-untyped-def]
    return play_day(config, day, Team(upper=GreedyUpper(), lower=lower)).frame


# -- smoothing rules --------------------------------------------------------------------------------
def test_ramp_limiter_keeps_every_ramp_within_the_set_rate() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 240, **BIG})
    day = gusty(config, 240)
    idle = frame_of(config, day, IdleLower())
    frame = frame_of(config, day, RampLimiterLower(k_soc=0.0))
    assert idle["P_FG"].max() > 3.0  # the day has ramps to smooth
    # The observation is float32: the achieved rate is R_set up to ~1e-6 MW.
    assert frame["P_FG"].max() <= 0.95 * 3.0 + 1e-5
    assert frame["G_L"].sum() == 0.0


def test_ramp_limiter_does_nothing_on_gentle_wind() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 60})
    day = synthetic(config, np.linspace(7.0, 8.0, 60))
    frame = frame_of(config, day, RampLimiterLower())
    # E = E_ref: no feedback, and every ramp is below R_set, so the battery stays idle.
    assert np.abs(frame["P_B"]).max() <= 1e-5


def test_ramp_limiter_with_a_limited_battery_reduces_violations() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 600})
    day = DaySource(config, "test").get("moderate-2")
    idle = play_day(config, day, Team(lower=IdleLower())).metrics
    ramp = play_day(config, day, Team(lower=RampLimiterLower())).metrics
    assert ramp["VO"] < idle["VO"]
    assert ramp["penalty"] < idle["penalty"]


@pytest.mark.parametrize("cls", [RampLimiterLower, MovingAverageLower, LowPassLower])
def test_state_of_charge_feedback_returns_to_the_reference(cls: type) -> None:
    # Steady wind, battery started at 20 % SOC: the feedback recharges it towards 50 %, at most
    # P_soc_max = 1 MW and never beyond the reference.
    config = REALISTIC.replace(**{"episode.minutes": 600, "battery.e_initial": 1.2})
    frame = frame_of(config, synthetic(config, np.full(600, 9.0)), cls())
    energy = frame["E_B"].to_numpy()
    assert energy[-1] > 2.9 and energy.max() <= 3.0 + 1e-6
    assert np.all(np.diff(energy) >= -1e-9)  # monotone recovery
    assert frame["P_B"].max() <= 1.0 + 1e-6


def test_moving_average_grid_power_is_the_trailing_mean() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 120, **BIG})
    frame = frame_of(config, gusty(config, 120, seed=3), MovingAverageLower(window=10, k_soc=0.0))
    p_w = frame["P_W"].to_numpy()
    expected = np.array([p_w[max(0, t - 9) : t + 1].mean() for t in range(p_w.size)])
    np.testing.assert_allclose(frame["P_G"], expected, atol=1e-5)


def test_low_pass_step_response_has_the_time_constant() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 120, **BIG, "battery.e_initial": 3.0})
    speed = np.r_[np.full(10, 7.0), np.full(110, 10.0)]
    frame = frame_of(config, synthetic(config, speed), LowPassLower(tau=15.0, k_soc=0.0))
    p_w, p_g = frame["P_W"].to_numpy(), frame["P_G"].to_numpy()
    low, high = p_w[0], p_w[-1]
    # tau minutes after the step the filter has covered 1 - 1/e of it (63.2 %).
    share = (p_g[10 + 15 - 1] - low) / (high - low)
    assert share == pytest.approx(1.0 - math.exp(-1.0), abs=1e-5)
    assert p_g[9] == pytest.approx(low, abs=1e-5)


@pytest.mark.parametrize(
    ("cls", "kwargs", "match"),
    [
        (RampLimiterLower, {"ramp_fraction": 0.0}, "ramp_fraction"),
        (RampLimiterLower, {"k_soc": -1.0}, "k_soc"),
        (MovingAverageLower, {"window": 0}, "window"),
        (MovingAverageLower, {"window": 2.5}, "window"),
        (LowPassLower, {"tau": 0.0}, "tau"),
        (LowPassLower, {"soc_ref": 1.5}, "soc_ref"),
        (LowPassLower, {"soc_power_max": -1.0}, "soc_power_max"),
    ],
)
def test_bad_parameters_are_answered_clearly(cls: type, kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        cls(**kwargs)


@settings(max_examples=10, deadline=None)
@given(
    cls=st.sampled_from([RampLimiterLower, MovingAverageLower, LowPassLower]),
    seed=st.integers(0, 1000),
    e_initial=st.floats(0.6, 5.4),
    p_limit=st.floats(0.2, 4.0),
)
def test_rules_never_trigger_the_safety_projection(
    cls: type, seed: int, e_initial: float, p_limit: float
) -> None:
    # The rules project their request themselves: the environment never has to clip it beyond
    # the float32 rounding of the observed energy (~4e-7 MWh, ~2e-5 MW at a limit of the window).
    config = REALISTIC.replace(
        **{"episode.minutes": 90, "battery.e_initial": e_initial, "battery.p_charge_max": p_limit}
    )
    frame = frame_of(config, gusty(config, 90, seed), cls())
    assert frame["G_L"].max() <= 1e-4


# -- the wake-aware static upper level -------------------------------------------------------------
def test_wake_steering_gain_on_the_seeds_aligned_row() -> None:
    # Six turbines 5 D apart in a row aligned with the wind, Jensen with k = 0.08 and root-sum-
    # square combination: derating the five upstream turbines to a ~ 0.20-0.23 (the last stays at
    # cos(yaw)/3) gains 13.4 % at 8 m/s. Jensen's deficit 2a/(1 + 2kx/D)^2 is linear in the
    # induction and is known to overstate axial-induction gains (Annoni et al. 2016).
    greedy, optimal = wake_gain(SEED, 270.0)
    assert optimal / greedy - 1.0 == pytest.approx(0.134, abs=0.002)
    alpha = optimal_inductions(SEED, 270.0)
    assert alpha[-1] == pytest.approx(1.0 / 3.0, abs=1e-4)
    assert np.all((alpha[:-1] > 0.18) & (alpha[:-1] < 0.25))


def test_wake_steering_optimum_does_not_depend_on_the_speed_below_rating() -> None:
    farm = uncapped_farm(SEED)
    alpha = optimal_inductions(SEED, 270.0)
    greedy = np.full(farm.n, 1.0 / 3.0)
    ratios = []
    for u in (5.0, REFERENCE_SPEED, 11.0):
        powers = farm.evaluate(np.full(2, u), 270.0, np.vstack([greedy, alpha])).total
        ratios.append(powers[1] / powers[0])
    np.testing.assert_allclose(ratios, ratios[1], rtol=1e-9)


@settings(max_examples=20, deadline=None)
@given(direction=st.floats(0.0, 359.0), seed=st.integers(0, 1000))
def test_wake_steering_is_a_local_optimum_never_worse_than_greedy(direction: float, seed: int) -> None:
    farm = uncapped_farm(REALISTIC)
    alpha = optimal_inductions(REALISTIC, direction)
    assert np.all((alpha >= 0.0) & (alpha <= 0.5))
    greedy, optimal = wake_gain(REALISTIC, direction)
    assert optimal >= greedy - 1e-12
    rng = np.random.default_rng(seed)
    trials = np.clip(alpha + rng.normal(0.0, 0.01, (20, farm.n)), 0.0, 0.5)
    d = farm.table.bin_of(direction) * farm.table.resolution
    powers = farm.evaluate(np.full(21, REFERENCE_SPEED), d, np.vstack([alpha, trials])).total
    assert powers[1:].max() <= powers[0] * (1.0 + 1e-7)


def test_wake_steering_is_greedy_without_wakes_and_cached_per_bin() -> None:
    no_wake = REALISTIC.replace(**{"wake.enabled": False})
    np.testing.assert_allclose(optimal_inductions(no_wake, 205.0), 1.0 / 3.0)
    a = optimal_inductions(REALISTIC, 205.2)
    b = optimal_inductions(REALISTIC, 204.8)  # the same 1-degree bin
    np.testing.assert_array_equal(a, b)
    a[0] = 0.0  # callers get copies: the cache is not theirs to change
    assert optimal_inductions(REALISTIC, 205.0)[0] > 0.0


def test_wake_steering_upper_commands_the_optimum_in_the_environment() -> None:
    config = SEED.replace(**{"episode.minutes": 60})
    day = synthetic(config, np.full(60, 8.0))
    greedy = play_day(config, day, Team(upper=GreedyUpper())).metrics
    steered = play_day(config, day, Team(upper=WakeSteeringUpper())).metrics
    assert steered["energy_mwh"] / greedy["energy_mwh"] - 1.0 == pytest.approx(0.134, abs=0.002)
    with pytest.raises(ConfigError, match="reference_speed"):
        WakeSteeringUpper(reference_speed=0.0)
