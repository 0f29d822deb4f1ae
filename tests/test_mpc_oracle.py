"""MPC and the perfect-foresight oracle, played through the environment.

- the oracle's schedule replayed in the simulator gives the LP's energies and objective;
- MPC with a perfect forecast and a horizon of the whole episode is the oracle;
- the oracle is at least every other controller paired with the same upper level (property);
- no applied plan charges and discharges in the same minute, including a constructed day on
  which the linear relaxation does;
- the terminal rule: why the bound has none.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sb3_wsis.controllers.base import BaseController, GreedyUpper, Team
from sb3_wsis.controllers.forecast import planned_farm_power
from sb3_wsis.controllers.lp import SIMULTANEOUS_TOL, LPPlan
from sb3_wsis.controllers.mpc import MPCLower
from sb3_wsis.controllers.oracle import OracleLower
from sb3_wsis.controllers.registry import controller_names, make_team
from sb3_wsis.controllers.wake_steering import WakeSteeringUpper
from sb3_wsis.data.days import WindDay
from sb3_wsis.envs.days import DaySource
from sb3_wsis.errors import ConfigError
from sb3_wsis.evaluation.runner import EpisodeResult, play_day
from sb3_wsis.physics.grid import VO_TOLERANCE
from sb3_wsis.system.config import WSISConfig, preset

REALISTIC = preset("realistic")


@functools.cache
def evaluation_days(name: str = "realistic") -> dict[str, WindDay]:
    config = preset(name)
    sources = [DaySource(config, "test"), DaySource(config, "validation")]
    return {name: source.get(name) for source in sources for name in source.names}


def window(day: WindDay, start: int, minutes: int) -> WindDay:
    return WindDay(
        name=f"{day.name}@{start}",
        date=day.date,
        speed=day.speed[start : start + minutes],
        direction=day.direction[start : start + minutes],
        price=None,
        source=day.source,
    )


def synthetic(config: WSISConfig, speed: np.ndarray, name: str) -> WindDay:
    n = speed.size
    return WindDay(name, None, speed, np.full(n, config.farm.orientation), None, "synthetic")


def play(
    config: WSISConfig, day: WindDay, lower: BaseController, upper: BaseController | None = None
) -> EpisodeResult:
    return play_day(config, day, Team(upper=upper or WakeSteeringUpper(), lower=lower))


class RecordingMPC(MPCLower):
    """An MPC that keeps every plan it applied."""

    def reset(self, context):  # type: ignore[no-untyped-def]
        super().reset(context)
        self.plans: list[LPPlan] = []

    def act(self, obs):  # type: ignore[no-untyped-def]
        action = super().act(obs)
        assert self.last_plan is not None
        self.plans.append(self.last_plan)
        return action


@pytest.mark.parametrize(
    ("preset_name", "day", "minutes"),
    [("realistic", "moderate-2", 1440), ("realistic", "high", 240), ("seed", "moderate-1", 240)],
)
def test_oracle_schedule_replayed_in_the_simulator_reproduces_the_lp(
    preset_name: str, day: str, minutes: int
) -> None:
    config = preset(preset_name).replace(**{"episode.minutes": minutes})
    oracle = OracleLower()
    result = play(config, evaluation_days(preset_name)[day], oracle)
    plan = oracle.plan
    assert plan is not None and len(plan) == minutes
    frame = result.frame
    np.testing.assert_allclose(frame["P_W"], plan.p_wind, rtol=0, atol=1e-9)
    np.testing.assert_allclose(frame["E_B"], plan.energy[1:], rtol=0, atol=1e-6)
    assert result.metrics["objective"] == pytest.approx(plan.objective, abs=1e-6)
    assert frame["G_L"].sum() <= 1e-9  # the safety projection never acted
    assert result.metrics["VO"] == plan.violations
    assert np.minimum(plan.charge, plan.discharge).max() <= SIMULTANEOUS_TOL


def test_planned_farm_power_is_the_plants() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 300})
    day = evaluation_days()["high"]
    result = play_day(config, day, make_team("no-battery-wake", config))
    farm = planned_farm_power(config, day.window(0, config.episode.minutes), WakeSteeringUpper())
    np.testing.assert_array_equal(result.frame["P_W"].to_numpy(), farm.p_wind)
    alpha = result.frame[[f"alpha_command_{i}" for i in range(config.n_turbines)]].to_numpy()
    np.testing.assert_array_equal(alpha, farm.commands)


@pytest.mark.parametrize(
    ("preset_name", "day"), [("realistic", "moderate-2"), ("realistic", "high"), ("seed", "moderate-1")]
)
def test_mpc_with_perfect_forecast_over_the_whole_episode_is_the_oracle(preset_name: str, day: str) -> None:
    config = preset(preset_name).replace(**{"episode.minutes": 120})
    d = evaluation_days(preset_name)[day]
    oracle = play(config, d, OracleLower()).metrics
    mpc = RecordingMPC(horizon=120, forecast="perfect")
    played = play(config, d, mpc).metrics
    assert played["objective"] == pytest.approx(oracle["objective"], rel=1e-9, abs=1e-6)
    assert all(np.minimum(p.charge, p.discharge).max() <= SIMULTANEOUS_TOL for p in mpc.plans)
    # The horizon shrinks to the episode's end and the first plan covers all of it.
    assert [len(p) for p in mpc.plans] == list(range(120, 0, -1))


def test_noisy_forecast_without_noise_is_the_perfect_one() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 90})
    d = window(evaluation_days()["moderate-1"], 600, 90)
    perfect = play(config, d, MPCLower(horizon=30, forecast="perfect")).metrics
    noiseless = play(config, d, MPCLower(horizon=30, forecast="noisy", noise_std=0.0)).metrics
    assert noiseless["objective"] == pytest.approx(perfect["objective"], rel=1e-12)
    noisy = [
        play(config, d, MPCLower(horizon=30, forecast="noisy", rng=s)).metrics["objective"] for s in (1, 1, 2)
    ]
    assert noisy[0] == noisy[1] != noisy[2]  # seeded


def test_persistence_is_perfect_on_a_steady_wind() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 60, "battery.e_initial": 2.0})
    d = synthetic(config, np.full(60, 9.0), "steady")
    persistence = play(config, d, MPCLower(horizon=20)).metrics
    perfect = play(config, d, MPCLower(horizon=20, forecast="perfect")).metrics
    # Equal up to the float32 rounding of the measured speed the persistence forecast starts from.
    assert persistence["objective"] == pytest.approx(perfect["objective"], rel=1e-6)
    # The soft terminal term recharges from 2 MWh towards the reference 3 MWh (1/3 -> 1/2).
    assert 0.45 < persistence["soc_max"] <= 0.5 + 1e-9


def test_the_mean_reverting_forecast_is_the_ar1_conditional_mean() -> None:
    from sb3_wsis.controllers.base import EpisodeContext
    from sb3_wsis.controllers.forecast import MeanRevertingForecast, PersistenceForecast
    from sb3_wsis.system.spaces import ObservationScales

    config = REALISTIC.replace(**{"episode.minutes": 60})
    d = window(evaluation_days()["moderate-1"], 600, 60)
    series = d.window(0, config.episode.minutes)
    price = series.prices(config.grid.price)
    context = EpisodeContext(config=config, series=series)
    scales = ObservationScales.from_config(config)
    revert, persist, one = MeanRevertingForecast(window=10), PersistenceForecast(), MeanRevertingForecast(1)
    for f in (revert, persist, one):
        f.reset(context, WakeSteeringUpper())
    speeds = []
    for t in range(12):
        # A lower observation with the true wind of minute t (its farm power is not read here).
        obs = scales.lower(series.speed[t], series.direction[t], price[t], 10.0, 10.0, 0.5)
        state = scales.decode_lower(obs)
        speeds.append(state.wind_speed)
        got, same, window1 = (f.predict(t, 8, obs, state) for f in (revert, persist, one))
    # With a one-minute mean the forecast is persistence's.
    np.testing.assert_allclose(window1, same, rtol=1e-12)
    # Otherwise the speed goes from the measurement to the mean of the last 10 minutes at rho^k.
    mean = np.mean(speeds[-10:])
    lead = np.arange(1, 8)
    expected_speed = mean + config.data.rho**lead * (speeds[-1] - mean)
    rows = np.tile(revert._held, (7, 1))
    expected = revert.farm.evaluate(expected_speed, state.wind_direction, rows).total
    np.testing.assert_allclose(got[1:4], expected[:3], rtol=1e-12)  # the held command's leads
    assert got[0] == state.p_wind
    assert "mpc-ar1" in controller_names()
    with pytest.raises(ConfigError, match="window"):
        MeanRevertingForecast(window=0)


def burn_config() -> WSISConfig:
    # No degradation cost, a full battery with a tight window, strong power ratings and a steep
    # penalty: on a steep up-ramp the relaxation absorbs net power by burning it in the losses.
    return REALISTIC.replace(
        **{
            "episode.minutes": 30,
            "degradation.enabled": False,
            "battery.e_initial": 5.4,
            "battery.e_min": 5.35,
            "battery.p_charge_max": 20.0,
            "battery.p_discharge_max": 20.0,
            "grid.nu": 50.0,
        }
    )


def test_oracle_on_a_day_where_the_relaxation_burns_energy_applies_the_exact_schedule() -> None:
    config = burn_config()
    d = synthetic(config, np.clip(5.0 + 3.0 * np.arange(30), 5.0, 11.0), "up-ramp")
    oracle = OracleLower()
    result = play(config, d, oracle)
    plan = oracle.plan
    assert plan is not None
    assert plan.simultaneous > 0 and plan.method == "milp"
    assert np.minimum(plan.charge, plan.discharge).max() <= SIMULTANEOUS_TOL
    np.testing.assert_allclose(result.frame["E_B"], plan.energy[1:], rtol=0, atol=1e-6)
    assert result.metrics["objective"] == pytest.approx(plan.objective, abs=1e-6)
    mpc = RecordingMPC(horizon=10, forecast="perfect")
    play(config, d, mpc)
    assert mpc.simultaneous_decisions > 0 and mpc.milp_decisions > 0
    assert all(np.minimum(p.charge, p.discharge).max() <= SIMULTANEOUS_TOL for p in mpc.plans)


def test_a_terminal_constraint_would_let_a_controller_beat_the_bound() -> None:
    # A steep drop in the last half hour: smoothing it empties the battery a little. The oracle
    # with E_T >= E_0 must buy that energy back at ~Pr/eta; MPC with a perfect forecast (a
    # controller that simply ends the day emptier) then beats it, while the free oracle, the
    # optimum of exactly what the metric scores, still bounds it.
    config = REALISTIC.replace(**{"episode.minutes": 60})
    d = synthetic(config, np.clip(12.0 - 2.5 * np.maximum(np.arange(60) - 30, 0), 4.0, 12.0), "drop")
    at_least = play(config, d, OracleLower(terminal="at-least"))
    free = play(config, d, OracleLower())
    mpc = play(config, d, MPCLower(horizon=60, forecast="perfect"))
    e0 = config.battery.e_initial
    assert at_least.frame["E_B"].iloc[-1] >= e0 - 1e-7
    assert mpc.frame["E_B"].iloc[-1] < e0 - 0.01
    assert mpc.metrics["objective"] > at_least.metrics["objective"] + 1.0
    assert free.metrics["objective"] >= mpc.metrics["objective"] - 1e-6


def test_exact_violation_oracle() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 360})
    d = window(evaluation_days()["moderate-2"], 400, 360)
    lp = play_day(config, d, make_team("oracle", config)).metrics
    vo = play_day(config, d, make_team("oracle-vo", config)).metrics
    assert vo["VO"] <= lp["VO"]
    assert vo["objective"] <= lp["objective"] + 1e-6


def test_oracle_warns_when_paired_with_another_upper_level() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 30})
    d = synthetic(config, np.full(30, 8.0), "aligned")
    with pytest.warns(UserWarning, match="upper level"):
        play(config, d, OracleLower(upper=WakeSteeringUpper()), upper=GreedyUpper())


def test_mpc_refuses_a_horizon_longer_than_the_episode() -> None:
    config = REALISTIC.replace(**{"episode.minutes": 30})
    d = synthetic(config, np.full(30, 8.0), "short")
    with pytest.raises(ConfigError, match=r"horizon: must be an integer number of minutes in \[1, 30\]"):
        play(config, d, MPCLower(horizon=60))


# -- the bound, as a property ---------------------------------------------------------------------
BATTERY_TEAMS = [
    n for n in controller_names() if n not in ("no-battery", "no-battery-wake", "oracle", "oracle-vo")
]


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    day=st.sampled_from(sorted(evaluation_days())),
    start=st.integers(0, 1440 - 90),
    minutes=st.sampled_from([60, 90]),
    beta1=st.floats(0.5, 20.0),
    nu=st.floats(1.0, 30.0),
    e_max=st.floats(1.5, 6.0),
    p_charge=st.floats(0.5, 6.0),
    p_discharge=st.floats(0.0, 6.0),
    degradation=st.booleans(),
    upper=st.sampled_from(["wake", "greedy"]),
)
def test_oracle_is_at_least_every_controller_with_the_same_upper_level(
    day: str,
    start: int,
    minutes: int,
    beta1: float,
    nu: float,
    e_max: float,
    p_charge: float,
    p_discharge: float,
    degradation: bool,
    upper: str,
) -> None:
    config = REALISTIC.replace(
        **{
            "episode.minutes": minutes,
            "reward.beta1": beta1,
            "grid.nu": nu,
            "battery.e_max": e_max,
            "battery.e_initial": (0.6 + e_max) / 2.0,
            "battery.p_charge_max": p_charge,
            "battery.p_discharge_max": p_discharge,
            "degradation.enabled": degradation,
        }
    )
    d = window(evaluation_days()[day], start, minutes)
    bound = play_day(config, d, make_team("oracle", config, upper=upper)).metrics["objective"]
    idle = "no-battery" if upper == "greedy" else "no-battery-wake"
    others = {idle: play_day(config, d, make_team(idle, config)).metrics["objective"]}
    for name in BATTERY_TEAMS:
        options = {"upper": upper, **({"horizon": min(60, minutes)} if name.startswith("mpc") else {})}
        others[name] = play_day(config, d, make_team(name, config, **options)).metrics["objective"]
    tol = 1e-6 * (1.0 + abs(bound))
    beaten = {name: value for name, value in others.items() if value > bound + tol}
    assert not beaten, f"oracle {bound} beaten by {beaten}"


def test_mpc_counts_no_violation_that_is_only_float32_rounding() -> None:
    # Seed preset, high day, around minute 1000: the plans hold the ramp at the threshold while
    # the farm makes 70-75 MW, where the float32 observation of P_W is ~4e-6 MW coarse.
    config = preset("seed").replace(**{"episode.minutes": 120})
    d = window(evaluation_days("seed")["high"], 960, 120)
    frame = play(config, d, MPCLower()).frame
    excess = frame["P_FG"].to_numpy() - config.grid.ramp_limit
    assert np.any(np.abs(excess) < 1e-4)  # the plans do go to the threshold here
    assert not np.any((excess > VO_TOLERANCE) & (excess < 1e-4))
