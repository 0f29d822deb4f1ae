"""Saved policies: round trips, the weights-only path, the runner and evaluate_policy, and errors."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import DDPG
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_wsis.cli import main
from sb3_wsis.envs.base import resolve_config
from sb3_wsis.envs.days import DaySource
from sb3_wsis.envs.joint import WSISJointEnv
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.errors import PolicyError
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.hierarchical import AgentSettings, BilevelTrainer, load, load_policy
from sb3_wsis.hierarchical.saved_policy.manifest import MANIFEST_NAME
from sb3_wsis.policies import PINNDDPG
from sb3_wsis.training.single import SingleAgentTrainer

OVERRIDES = {"episode.minutes": 60, "reward.scale": 0.01}
SMALL = {
    "policy_kwargs": {"net_arch": [16, 16]},
    "batch_size": 16,
    "buffer_size": 1000,
    "learning_starts": 20,
}
COMPARED = ("objective", "total_profit", "FS", "VO", "energy_mwh", "soc_min")


@pytest.fixture(scope="module")
def bilevel() -> BilevelTrainer:
    upper = AgentSettings(
        "CentralisedCriticPolicy", {k: v for k, v in SMALL.items() if k != "learning_starts"}
    )
    lower = AgentSettings("CentralisedCriticPolicy", dict(SMALL, omega_f=0.1))
    return BilevelTrainer("realistic", upper, lower, config_overrides=OVERRIDES).learn(90)


@pytest.fixture(scope="module")
def joint() -> SingleAgentTrainer:
    cfg = resolve_config("realistic", OVERRIDES)
    return SingleAgentTrainer(cfg, AgentSettings("MlpPolicy", dict(SMALL), "normal", 0.1)).learn(36)


def observations(level: str, n: int = 16) -> list[np.ndarray]:
    env = WSISLowerEnv("realistic", days="validation", config_overrides=OVERRIDES)
    obs, _ = env.reset(options={"day": 0})
    out = []
    for _ in range(n):
        out.append(obs[:3] if level == "upper" else obs)
        obs, *_ = env.step(env.action_space.sample())
    return out


def actions(team: object, role: str, obs: list[np.ndarray]) -> np.ndarray:
    return np.stack([getattr(team, role).act(o) for o in obs])


@pytest.mark.parametrize("name", ["policy.zip", "policy_folder"])
@pytest.mark.parametrize("trust_pickle", [False, True])
def test_a_loaded_policy_acts_as_before_saving(
    bilevel: BilevelTrainer, tmp_path: Path, name: str, trust_pickle: bool
) -> None:
    path = bilevel.save(tmp_path / name)
    team = load_policy(path, trust_pickle=trust_pickle)
    before = bilevel.team()
    for role in ("upper", "lower"):
        obs = observations(role)
        assert np.array_equal(actions(team, role, obs), actions(before, role, obs))
    assert team.extra["manifest"]["f"] == 5
    assert team.extra["config"].to_dict() == bilevel.config.to_dict()


def test_manifest_describes_the_layouts(bilevel: BilevelTrainer, tmp_path: Path) -> None:
    path = bilevel.save(tmp_path / "p.zip")
    with zipfile.ZipFile(path) as archive:
        assert sorted(archive.namelist()) == ["lower.zip", "manifest.json", "upper.zip"]
        manifest = json.loads(archive.read(MANIFEST_NAME))
    lower, upper = manifest["agents"]["lower"], manifest["agents"]["upper"]
    assert lower["observation"]["local"] == [
        "wind_speed",
        "wind_direction",
        "price",
        "P_G_prev",
        "P_W",
        "soc",
    ]
    assert lower["observation"]["global"] == [f"alpha_{i}" for i in range(6)]
    assert lower["action"] == {"names": ["P_B"], "physical_low": [-3.0], "physical_high": [3.0]}
    assert upper["gamma"] == pytest.approx(0.99**5) and lower["omega_f"] == 0.1
    assert set(manifest["versions"]) >= {
        "sb3_wsis",
        "stable_baselines3",
        "torch",
        "gymnasium",
        "numpy",
        "python",
    }


def test_weights_only_never_unpickles(
    bilevel: BilevelTrainer, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = bilevel.save(tmp_path / "p.zip")

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("unpickled")

    monkeypatch.setattr("cloudpickle.loads", refuse)
    monkeypatch.setattr("pickle.loads", refuse)
    for team in (load_policy(path), load_policy(path, weights_only=True)):  # the default, and its alias
        assert team.upper is not None and team.lower is not None
    with pytest.raises(PolicyError):
        load_policy(path, trust_pickle=True)  # the full path needs cloudpickle


def test_the_runner_plays_the_loaded_policy_like_the_original(
    bilevel: BilevelTrainer, tmp_path: Path
) -> None:
    path = bilevel.save(tmp_path / "p")
    cfg = bilevel.config
    day = DaySource(cfg, "validation").get(1)
    original = play_day(cfg, day, bilevel.team()).metrics
    loaded = play_day(cfg, day, load_policy(path, config=cfg)).metrics
    assert {k: loaded[k] for k in COMPARED} == {k: original[k] for k in COMPARED}


def test_evaluate_policy_on_make_env_matches_the_runner(bilevel: BilevelTrainer, tmp_path: Path) -> None:
    policy = load(bilevel.save(tmp_path / "p.zip"))
    env = policy.make_env("validation")
    mean, _ = evaluate_policy(policy, env, n_eval_episodes=1, deterministic=True)
    cfg = policy.config
    day = DaySource(cfg, "validation").get(0)
    objective = play_day(cfg, day, policy.team()).metrics["objective"]
    assert mean == pytest.approx(objective * cfg.reward.scale, abs=1e-6)  # Monitor rounds to 1e-6


def test_joint_policy_is_an_sb3_zip_and_a_joint_team(joint: SingleAgentTrainer, tmp_path: Path) -> None:
    path = joint.save(tmp_path / "ddpg.zip")
    stock = DDPG.load(path)  # SB3 ignores the manifest inside
    team = load_policy(path)
    assert team.joint is not None and team.upper is None
    obs = [o for o in observations("lower")]
    ours = actions(team, "joint", obs)
    assert np.array_equal(ours, np.stack([stock.predict(o, deterministic=True)[0] for o in obs]))
    assert np.array_equal(ours, actions(load_policy(path, weights_only=True), "joint", obs))
    cfg = joint.config
    metrics = play_day(cfg, DaySource(cfg, "test").get("low"), team).metrics
    assert metrics["minutes"] == 60


def test_a_bare_sb3_zip_loads_without_a_manifest(tmp_path: Path) -> None:
    env = WSISJointEnv("realistic", days="train", config_overrides=OVERRIDES)
    model = PINNDDPG("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, seed=0)
    model.save(tmp_path / "bare.zip")
    team = load_policy(tmp_path / "bare.zip", trust_pickle=True)
    assert team.joint is not None and team.extra["config"] is None
    for safe in ({}, {"weights_only": True}):
        with pytest.raises(PolicyError, match=r"without a manifest.*pass --trust-pickle"):
            load_policy(tmp_path / "bare.zip", **safe)
    with pytest.raises(PolicyError, match="turbines"):
        load_policy(
            tmp_path / "bare.zip",
            config=resolve_config("realistic", {"farm.n_turbines": 4}),
            trust_pickle=True,
        )


def test_missing_corrupt_and_incompatible_files(bilevel: BilevelTrainer, tmp_path: Path) -> None:
    with pytest.raises(PolicyError, match="not found"):
        load_policy(tmp_path / "nope.zip")
    (tmp_path / "junk.zip").write_bytes(b"not a zip at all")
    with pytest.raises(PolicyError, match="zip"):
        load_policy(tmp_path / "junk.zip")
    good = bilevel.save(tmp_path / "good.zip").read_bytes()
    (tmp_path / "cut.zip").write_bytes(good[: len(good) // 2])
    with pytest.raises(PolicyError):
        load_policy(tmp_path / "cut.zip")
    folder = bilevel.save(tmp_path / "folder")
    manifest = json.loads((folder / MANIFEST_NAME).read_text())
    manifest["agents"]["lower"]["observation"]["local"] = ["wind_speed", "price"]
    (folder / MANIFEST_NAME).write_text(json.dumps(manifest))
    with pytest.raises(PolicyError, match="trained on observations"):
        load_policy(folder)
    manifest["format_version"] = 99
    (folder / MANIFEST_NAME).write_text(json.dumps(manifest))
    with pytest.raises(PolicyError, match="newer"):
        load_policy(folder)
    (folder / "lower.zip").unlink()
    (folder / MANIFEST_NAME).write_text(json.dumps({**manifest, "format_version": 1}))
    with pytest.raises(PolicyError):
        load_policy(folder)
    other = resolve_config("realistic", {**OVERRIDES, "episode.f": 10})
    with pytest.raises(PolicyError, match="decision period"):
        load_policy(tmp_path / "good.zip", config=other)
    (tmp_path / "empty_run").mkdir()
    with pytest.raises(PolicyError, match="checkpoint"):
        load_policy(tmp_path / "empty_run")


def one_message(capsys: pytest.CaptureFixture[str]) -> str:
    """The single line ``wsis`` printed for a refused input (no traceback)."""
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.parametrize("bundle", [False, True])
@pytest.mark.parametrize("file", ["../elsewhere/lower.zip", "ABSOLUTE", "./lower.zip", "a\\lower.zip", 7])
def test_a_manifest_cannot_name_a_file_outside_the_policy(
    bilevel: BilevelTrainer,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    bundle: bool,
    file: object,
) -> None:
    folder = bilevel.save(tmp_path / "policy" / "p")
    elsewhere = tmp_path / "policy" / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "lower.zip").write_bytes((folder / "lower.zip").read_bytes())
    manifest = json.loads((folder / MANIFEST_NAME).read_text())
    manifest["agents"]["lower"]["file"] = str(elsewhere / "lower.zip") if file == "ABSOLUTE" else file
    (folder / MANIFEST_NAME).write_text(json.dumps(manifest))
    path = folder
    if bundle:
        path = tmp_path / "bundle.zip"
        with zipfile.ZipFile(path, "w") as archive:
            for member in ("upper.zip", "lower.zip", MANIFEST_NAME):
                archive.write(folder / member, member)
            archive.write(elsewhere / "lower.zip", "../elsewhere/lower.zip")
    with pytest.raises(PolicyError, match="not a plain relative path inside the policy"):
        load_policy(path)
    assert main(["eval", "--policy", str(path), "--days", "low", "--baselines", "none"]) == 2
    assert "lower model file" in one_message(capsys)


def test_a_symbolic_link_out_of_a_policy_folder_is_refused(bilevel: BilevelTrainer, tmp_path: Path) -> None:
    folder = bilevel.save(tmp_path / "p")
    outside = tmp_path / "outside.zip"
    (folder / "lower.zip").rename(outside)
    (folder / "lower.zip").symlink_to(outside)
    with pytest.raises(PolicyError, match="links outside the policy folder"):
        load_policy(folder)


@pytest.mark.parametrize("agents", [3, "upper", ["upper", "lower"], {"upper": 1, "lower": []}, None])
def test_a_manifest_with_malformed_agents_is_one_message(
    bilevel: BilevelTrainer, tmp_path: Path, capsys: pytest.CaptureFixture[str], agents: object
) -> None:
    folder = bilevel.save(tmp_path / "p")
    manifest = json.loads((folder / MANIFEST_NAME).read_text())
    manifest["agents"] = agents
    (folder / MANIFEST_NAME).write_text(json.dumps(manifest))
    with pytest.raises(PolicyError, match="agent"):
        load_policy(folder)
    assert main(["eval", "--policy", str(folder), "--days", "low", "--baselines", "none"]) == 2
    assert f"policy '{folder}'" in one_message(capsys)
