"""The learning-quality keys of pama_ddpg_plus: each changes what it claims, and nothing when off."""

from __future__ import annotations

import hashlib
import itertools
import platform
from pathlib import Path

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_wsis.controllers.base import Team
from sb3_wsis.controllers.registry import make_team
from sb3_wsis.controllers.residual import LOWER_FEATURES, Residual, ResidualController, ResidualSpec
from sb3_wsis.envs.base import resolve_config
from sb3_wsis.envs.days import DaySource
from sb3_wsis.errors import ConfigError
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.hierarchical import BilevelTrainer, load_policy
from sb3_wsis.hierarchical.shaping import SocShaping
from sb3_wsis.policies.pinn_ddpg import PINNDDPG, PhysicsSpec, power_smoothing_residual
from sb3_wsis.training import load_experiment

REPO = Path(__file__).resolve().parents[1]
ZOO = REPO / "zoo_configs"


class Constant:
    """A predictor that always answers the same action (a trained actor's stand-in)."""

    def __init__(self, value: float, size: int, n_obs: int | None = None) -> None:
        self.value = np.full(size, value, dtype=np.float32)
        self.n_obs = n_obs
        self.seen: list[np.ndarray] = []

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        self.seen.append(np.asarray(observation))
        return self.value, state


@pytest.fixture(scope="module")
def config():
    return resolve_config("realistic", {"episode.minutes": 240})


@pytest.fixture(scope="module")
def day(config):
    return DaySource(config, "test").get("moderate-2")


def test_a_zero_residual_plays_the_base_controller_exactly(config, day) -> None:
    base = play_day(config, day, make_team("ramp-limiter", config)).frame
    spec_lower = ResidualSpec("ramp-limiter", 1.5, features=True)
    spec_upper = ResidualSpec("wake-steering", 0.05)
    team = Team(
        upper=ResidualController(Constant(0.0, config.n_turbines), "upper", spec_upper),
        lower=ResidualController(Constant(0.0, 1), "lower", spec_lower),
    )
    played = play_day(config, day, team).frame
    # The ramp limiter's own team uses the wake-steering upper level too.
    for column in ("P_W", "P_B", "P_G", "E_B", "revenue", "C_deg", "P_VG"):
        np.testing.assert_array_equal(played[column].to_numpy(), base[column].to_numpy(), err_msg=column)


def test_a_residual_moves_the_base_power_by_its_scale(config, day) -> None:
    base = play_day(config, day, make_team("ramp-limiter", config)).frame
    # A constant +1 correction of 0.5 MW: the first minute's request is the base's plus 0.5 MW.
    team = Team(
        upper=make_team("ramp-limiter", config).upper,
        lower=ResidualController(Constant(1.0, 1), "lower", ResidualSpec("ramp-limiter", 0.5)),
    )
    played = play_day(config, day, team).frame
    assert played["P_B_request"].iloc[0] == pytest.approx(base["P_B_request"].iloc[0] + 0.5, abs=1e-5)


def test_the_residual_features_are_the_documented_quantities(config, day) -> None:
    model = Constant(0.0, 1)
    team = Team(
        upper=make_team("ramp-limiter", config).upper,
        lower=ResidualController(model, "lower", ResidualSpec("ramp-limiter", 1.0, features=True)),
    )
    frame = play_day(config, day, team).frame
    seen = np.stack(model.seen)
    assert seen.shape == (len(frame), 6 + len(LOWER_FEATURES))
    ramp = config.grid.ramp_limit
    p_w = frame["P_W"].to_numpy()
    p_g_prev = np.concatenate([[p_w[0]], frame["P_G"].to_numpy()[:-1]])
    cols = {name: seen[:, 6 + i] for i, name in enumerate(LOWER_FEATURES)}
    # The observation is float32: compare at its resolution (15 MW capacity / 2^24).
    np.testing.assert_allclose(cols["ramp"], (p_w - p_g_prev) / ramp, atol=1e-5)
    np.testing.assert_allclose(cols["dP_W"], np.diff(p_w, prepend=p_w[0]) / ramp, atol=1e-5)
    mean10 = np.array([p_w[max(0, t - 9) : t + 1].mean() for t in range(len(p_w))])
    np.testing.assert_allclose(cols["P_W_dev"], (p_w - mean10) / ramp, atol=1e-5)
    np.testing.assert_allclose(cols["P_B_base"], frame["P_B_request"].to_numpy() / 3.0, atol=1e-5)


@settings(max_examples=50, deadline=None)
@given(
    p_w=st.floats(0, 15),
    p_g=st.floats(0, 15),
    a=st.floats(-1, 1),
    base=st.floats(-3, 3),
)
def test_the_hinge_is_zero_under_the_threshold_and_the_square_above(
    p_w: float, p_g: float, a: float, base: float
) -> None:
    spec = PhysicsSpec(4, 3, 15.0, -3.0, 3.0, 3.0, base_index=6, base_power_scale=3.0, residual_scale=0.5)
    obs = th.zeros(1, 7)
    obs[0, 4], obs[0, 3], obs[0, 6] = p_w / 15.0, p_g / 15.0, base / 3.0
    actions = th.tensor([[a]])
    f = float(power_smoothing_residual(obs, actions, spec)[0])
    # The residual policy's battery power: the base's plus the scaled correction.
    assert f == pytest.approx((p_w - (base + 0.5 * a) - p_g) / 3.0, abs=1e-5)
    model = _model(physics_loss="hinge", physics_spec=spec.to_dict())
    hinge = float(model.physics_loss(obs, actions))
    assert hinge == pytest.approx(max(abs(f) - 1.0, 0.0) ** 2, abs=1e-5)
    if abs(f) <= 1.0:
        assert hinge == 0.0


def _model(**kwargs: object) -> PINNDDPG:
    from sb3_wsis.hierarchical.agents import SpacesEnv

    env = SpacesEnv(spaces.Box(-5, 5, (7,), np.float32), spaces.Box(-1, 1, (1,), np.float32))
    kwargs.setdefault("policy_kwargs", {"net_arch": [8]})
    return PINNDDPG("MlpPolicy", env, seed=0, **kwargs)  # type: ignore[arg-type]


def test_soc_shaping_is_potential_based() -> None:
    shaping = SocShaping(k=1000.0, soc_ref=0.5)
    assert shaping.potential(0.5) == 0.0
    assert shaping.potential(0.8) == pytest.approx(-90.0)
    # Moving towards the reference earns, away from it costs; staying put costs (1 - gamma) Phi.
    assert shaping.term(0.8, 0.7, 0.99) == pytest.approx(0.99 * -40.0 + 90.0)
    assert shaping.term(0.5, 0.6, 0.99) == pytest.approx(-9.9)
    # Over a closed loop with gamma = 1 the shaping sums to zero (it cannot change the optimum).
    path = [0.5, 0.8, 0.2, 0.6, 0.5]
    assert sum(shaping.term(a, b, 1.0) for a, b in itertools.pairwise(path)) == pytest.approx(0.0)
    assert not SocShaping().active


def test_td3_keys_delay_the_actor_and_twin_the_critics() -> None:
    model = _model(
        policy_delay=2,
        target_policy_noise=0.2,
        target_noise_clip=0.5,
        policy_kwargs={"net_arch": [8], "n_critics": 2},
        learning_starts=0,
        batch_size=4,
    )
    from stable_baselines3.common.logger import Logger

    for _ in range(20):
        o = np.zeros((1, 7), np.float32)
        model.replay_buffer.add(
            o, o, np.zeros((1, 1), np.float32), np.zeros(1, np.float32), np.zeros(1), [{}]
        )
    model.set_logger(Logger(None, []))
    actor_before = [p.detach().clone() for p in model.actor.parameters()]
    model.train(1, 4)  # update 1: critics only
    assert all(th.equal(a, b) for a, b in zip(actor_before, model.actor.parameters(), strict=True))
    model.train(1, 4)  # update 2: the delayed actor step
    assert not all(th.equal(a, b) for a, b in zip(actor_before, model.actor.parameters(), strict=True))
    assert len(model.critic.q_networks) == 2
    assert (model.policy_delay, model.target_policy_noise, model.target_noise_clip) == (2, 0.2, 0.5)


# Measured at commit 974e3ac (before the learning-quality keys existed) with torch 2.13.0+cpu on
# x86_64: the quick PAMA-DDPG config, seed 3, 300 minutes. The keys off must give the same bits.
GOLDEN = {"upper": ("0188dad33d2eecf8", 48), "lower": ("3992b0cf798815aa", 240)}


@pytest.mark.skipif(
    not th.__version__.startswith("2.13.0") or platform.machine() != "x86_64",
    reason="the golden digests were measured with torch 2.13.0 on x86_64",
)
def test_with_the_new_keys_off_pama_ddpg_trains_update_for_update_as_before() -> None:
    threads = th.get_num_threads()
    th.set_num_threads(1)
    try:
        exp = load_experiment(ZOO / "pama_ddpg_quick.yml", params=["learning_starts:60", "batch_size:16"])
        trainer = BilevelTrainer(exp.config, exp.agents["upper"], exp.agents["lower"], seed=3)
        trainer.learn(300)
    finally:
        th.set_num_threads(threads)
    for role, model in (("upper", trainer.upper), ("lower", trainer.lower)):
        digest = hashlib.sha256()
        for _, value in sorted(model.policy.state_dict().items()):
            digest.update(value.detach().cpu().numpy().tobytes())
        assert (digest.hexdigest()[:16], model._n_updates) == GOLDEN[role], role


def test_a_trained_residual_policy_plays_the_same_after_saving(tmp_path: Path, config, day) -> None:
    exp = load_experiment(
        ZOO / "pama_ddpg_plus_quick.yml",
        params=[
            "learning_starts:60",
            "env_kwargs.config_overrides.episode.minutes:60",
            "lower.soc_shaping:{k: 100}",
        ],
    )
    trainer = BilevelTrainer(
        exp.config, exp.agents["upper"], exp.agents["lower"], seed=1, algo="pama_ddpg_plus"
    )
    trainer.learn(240)
    path = trainer.save(tmp_path / "plus.zip")
    direct = play_day(config, day, trainer.team()).frame
    loaded = load_policy(path)
    assert isinstance(loaded.lower, ResidualController) and isinstance(loaded.upper, ResidualController)
    replayed = play_day(config, day, loaded).frame
    np.testing.assert_array_equal(direct["P_B"].to_numpy(), replayed["P_B"].to_numpy())
    np.testing.assert_array_equal(direct["P_W"].to_numpy(), replayed["P_W"].to_numpy())
    # ... and weights-only loading builds the same controllers.
    safe = load_policy(path, weights_only=True)
    np.testing.assert_array_equal(
        play_day(config, day, safe).frame["P_B"].to_numpy(), direct["P_B"].to_numpy()
    )


def test_bad_learning_quality_keys_are_one_clear_message(tmp_path: Path) -> None:
    def bad(sections: str, match: str) -> None:
        path = tmp_path / "bad.yml"
        path.write_text("default: {algo: pama_ddpg_plus, policy: CentralisedCriticPolicy, " + sections + "}")
        with pytest.raises(ConfigError, match=match):
            load_experiment(path)

    bad("upper: {residual: {base: ramp-limiter}}", "upper level's bases are")
    bad("lower: {residual: {base: ramp-limiter, scale: 0}}", r"scale: must be a number > 0 \(MW\)")
    bad("lower: {residual: {base: ramp-limiter, gain: 2}}", "key 'gain': unknown")
    bad("upper: {residual: {base: greedy, features: true}}", "only the lower")
    bad("upper: {soc_shaping: {k: 10}}", "battery agent")
    bad("lower: {soc_shaping: {k: -1}}", r"soc_shaping.k: must be a number in \[0")
    bad("lower: {physics_loss: cubic}", "physics_loss")
    bad("residual: {base: ramp-limiter}", "key 'residual': unknown")
    bad("policy_delay: 0", "policy_delay")
    bad("lower: {action_l2: -1}", "action_l2")
    bad("lower: {residual: {zero_init: true}}", "zero_init: starts the correction of a base")
    bad("lower: {residual: {base: ramp-limiter, zero_init: 1}}", "zero_init: must be true or false")
    bad("eval_at_start: maybe", "eval_at_start")
    # A residual battery agent with the PINN term needs the base power among its features.
    path = tmp_path / "nofeat.yml"
    path.write_text(
        "default: {algo: pama_ddpg_plus, policy: CentralisedCriticPolicy, "
        "lower: {omega_f: 0.1, residual: {base: ramp-limiter}}}"
    )
    exp = load_experiment(path)
    with pytest.raises(ConfigError, match="features: true"):
        BilevelTrainer(exp.config, exp.agents["upper"], exp.agents["lower"])


def test_the_residual_transform_refuses_to_compose_before_observing(config) -> None:
    residual = Residual(ResidualSpec("ramp-limiter", 1.0), "lower")
    residual.configure(config)
    with pytest.raises(AssertionError, match="observe"):
        residual.compose(np.zeros(1, np.float32))


def test_action_l2_adds_the_mean_squared_action_to_the_actor_loss() -> None:
    plain, regularised = _model(), _model(action_l2=0.3)
    obs = th.randn(16, 7)
    base, _ = plain.actor_loss(obs)
    with th.no_grad():
        actions = regularised.actor(obs)
    loss, _ = regularised.actor_loss(obs)
    # Same seed, same networks: the only difference is the penalty.
    assert float(loss - base) == pytest.approx(0.3 * float(actions.pow(2).mean()), rel=1e-5)


def test_zero_initialised_residuals_start_at_the_base_and_the_start_is_evaluated(
    tmp_path: Path, config, day
) -> None:
    zero = [
        "upper.residual:{base: wake-steering, scale: 0.05, zero_init: true}",
        "lower.residual:{base: ramp-limiter, scale: 1.0, features: true, zero_init: true}",
    ]
    short = ["learning_starts:60", "env_kwargs.config_overrides.episode.minutes:60"]
    exp = load_experiment(ZOO / "pama_ddpg_plus_quick.yml", params=[*short, *zero])
    trainer = BilevelTrainer(
        exp.config,
        exp.agents["upper"],
        exp.agents["lower"],
        seed=2,
        algo="pama_ddpg_plus",
        run_dir=tmp_path / "run",
        eval_freq=120,
        eval_at_start=True,
    )
    # Untrained: the team is the base controllers, minute for minute.
    base = play_day(config, day, make_team("ramp-limiter", config)).frame
    start = play_day(config, day, trainer.team()).frame
    for column in ("P_W", "P_B", "P_G"):
        np.testing.assert_array_equal(start[column].to_numpy(), base[column].to_numpy())
    trainer.learn(240)
    evaluations = np.load(tmp_path / "run" / "evaluations.npz")
    assert evaluations["timesteps"].tolist() == [0, 120, 240]
    # The actor's output layer has moved away from zero: it learns from the base.
    assert any(float(p.detach().abs().sum()) > 0 for p in trainer.lower.actor.mu[-2].parameters())
    # Zeroing draws nothing: the models' other weights are those of a default construction.
    plain = load_experiment(ZOO / "pama_ddpg_plus_quick.yml", params=short)
    fresh = BilevelTrainer(plain.config, plain.agents["upper"], plain.agents["lower"], seed=2)
    zeroed = BilevelTrainer(exp.config, exp.agents["upper"], exp.agents["lower"], seed=2)
    for a, b in zip(fresh.lower.critic.parameters(), zeroed.lower.critic.parameters(), strict=True):
        assert th.equal(a, b)
