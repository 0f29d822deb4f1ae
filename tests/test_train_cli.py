"""End to end: ``wsis train`` for each algorithm, the rl-zoo run folder, resume, stop, and configs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from sb3_wsis.envs.days import DaySource
from sb3_wsis.errors import ConfigError
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.hierarchical import CheckpointStore, load, load_policy
from sb3_wsis.training import load_experiment, train

REPO = Path(__file__).resolve().parents[1]
ZOO = REPO / "zoo_configs"
ENV_NAMES = {
    "ddpg": "sb3_wsis-WSIS-v0",
    "ma_ddpg": "sb3_wsis-WSISLower-v0",
    "pama_ddpg": "sb3_wsis-WSISLower-v0",
    "pama_ddpg_plus": "sb3_wsis-WSISLower-v0",
}
# Budgets: two 2-hour episodes (ddpg steps are 5 minutes), one evaluation and one checkpoint midway.
BUDGET = {"ddpg": 48, "ma_ddpg": 240, "pama_ddpg": 240, "pama_ddpg_plus": 240}


def cli_main(argv: list[str]) -> int:
    from sb3_wsis.cli import main

    return main(argv)


@pytest.mark.parametrize("algo", ["ddpg", "ma_ddpg", "pama_ddpg", "pama_ddpg_plus"])
def test_each_algorithm_trains_saves_loads_and_evaluates(algo: str, tmp_path: Path) -> None:
    n = BUDGET[algo]
    params = [f"eval_freq:{n // 2}", f"save_freq:{n // 2}", "learning_starts:24"]
    argv = ["train", "--config", str(ZOO / f"{algo}_quick.yml"), "-n", str(n), "-params", *params]
    assert cli_main([*argv, "--log-folder", str(tmp_path), "--no-progress"]) == 0
    run = tmp_path / algo / f"{ENV_NAMES[algo]}_1"
    env = ENV_NAMES[algo]
    assert run == tmp_path / algo / f"{env}_1"
    for name in (
        f"{env}.zip",
        "best_model.zip",
        "evaluations.npz",
        "0.monitor.csv",
        "checkpoints/latest.json",
    ):
        assert (run / name).is_file(), name
    for name in ("config.yml", "args.yml", "command.txt", "wsis_config.yml"):
        assert (run / env / name).is_file(), name
    assert list((run / "logs").glob("*/progress.csv"))
    assert np.load(run / "evaluations.npz")["timesteps"].tolist() == [n // 2, n]
    # config.yml holds the hyperparameters as run: it parses back to the same experiment.
    saved = yaml.safe_load((run / env / "config.yml").read_text())
    (entry,) = saved.values()
    assert entry["learning_starts"] == 24 and entry["algo"] == algo
    assert load_experiment(None, entry=entry).algo == algo
    # The run folder loads as a policy and plays through the evaluation runner.
    team = load_policy(run)
    assert (team.joint is not None) == (algo == "ddpg")
    cfg = team.extra["config"]
    metrics = play_day(cfg, DaySource(cfg, "test").get("low"), team).metrics
    assert metrics["minutes"] == 120 and np.isfinite(metrics["objective"])
    assert load(run).manifest["algo"] == algo
    # ... and through `wsis eval`, as the baselines are.
    out = ["--out", str(tmp_path / "eval")]
    assert cli_main(["eval", "--policy", str(run), "--days", "low", "--baselines", "none", *out]) == 0


def test_resume_continues_the_run(tmp_path: Path) -> None:
    params = ["save_freq:120", "eval_freq:0", "learning_starts:24"]
    run = train(
        ZOO / "ma_ddpg_quick.yml", n_timesteps=180, params=params, log_folder=tmp_path, progress=False
    )
    assert CheckpointStore(run / "checkpoints").latest().name == "step_180"
    again = train(resume=run, n_timesteps=300, progress=False)
    assert again == run
    latest = CheckpointStore(run / "checkpoints").latest()
    state = json.loads((latest / "trainer.json").read_text())
    assert (latest.name, state["session"], state["lower_steps"]) == ("step_300", 1, 300)
    policy = load(latest, trust_pickle=True)  # the whole model, not only its actor
    assert policy.agents["lower"].replay_buffer is not None
    assert load(run).manifest["num_timesteps"] == 300
    commands = (run / "sb3_wsis-WSISLower-v0" / "command.txt").read_text().splitlines()
    assert len(commands) == 2 and "--resume" in commands[1]


SIGTERM_SCRIPT = """
from sb3_wsis.training import train
train({config!r}, n_timesteps=100000, params=["save_freq:60", "eval_freq:0", "learning_starts:24"],
      log_folder={log!r}, progress=False)
print("RETURNED", flush=True)
"""


def test_sigterm_stops_with_a_final_checkpoint(tmp_path: Path) -> None:
    script = SIGTERM_SCRIPT.format(config=str(ZOO / "pama_ddpg_quick.yml"), log=str(tmp_path))
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env)
    store = CheckpointStore(tmp_path / "pama_ddpg" / "sb3_wsis-WSISLower-v0_1" / "checkpoints")
    try:
        deadline = time.monotonic() + 120
        while store.latest() is None and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert store.latest() is not None, "no checkpoint was written"
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and "RETURNED" in out
    state = json.loads((store.latest() / "trainer.json").read_text())
    assert state["interrupted"] is True and state["lower_steps"] >= 60


def test_config_errors_are_one_clear_message(tmp_path: Path) -> None:
    def bad(text: str, match: str, **kwargs: object) -> None:
        path = tmp_path / "bad.yml"
        path.write_text(text)
        with pytest.raises(ConfigError, match=match):
            load_experiment(path, **kwargs)

    bad("default: {algo: ddpg, learning_rat: 0.01}", "did you mean 'learning_rate'")
    bad("default: {algo: ddpg, policy_kwargs: 'dict(net_arch=[64], activation_fn=eval)'}", "never evaluated")
    bad("default: {algo: ddpg, normalize: true}", "not supported")
    bad("default: {algo: pama_ddpg, policy: CentralisedCriticPolicy}", "omega_f > 0")
    bad("default: {algo: ma_ddpg, policy: CentralisedCriticPolicy, lower: {omega_f: 1}}", "no physics term")
    bad("default: {algo: ddpg, env_kwargs: {days: test}}", "set env_kwargs.config_overrides.data.record")
    bad("default: {algo: ddpg, batch_size: -3}", "batch_size")
    bad("default: {algo: ddpg, env_kwargs: {config_overrides: {battery.nope: 1}}}", "battery.nope")
    bad("default: {algo: nope}", "algo")
    bad("default: {algo: ddpg}", "config entry is for 'ddpg'", algo="ma_ddpg")
    bad("[1, 2]", "must map environment ids")
    with pytest.raises(ConfigError, match="key:value"):
        load_experiment(ZOO / "ddpg_quick.yml", params=["learning_rate=0.1"])


def test_params_reach_nested_keys() -> None:
    params = [
        "lower.omega_f:0.3",
        "upper.noise_std:0.2",
        "policy_kwargs.net_arch:[8, 8]",
        "env_kwargs.config_overrides.episode.minutes:60",
        "learning_rate:lin_0.001",
    ]
    exp = load_experiment(ZOO / "pama_ddpg_quick.yml", params=params)
    assert exp.agents["lower"].model_kwargs["omega_f"] == 0.3
    assert exp.agents["upper"].noise_std == 0.2
    assert exp.agents["upper"].model_kwargs["policy_kwargs"]["net_arch"] == [8, 8]
    assert exp.config.episode.minutes == 60
    assert exp.agents["lower"].model_kwargs["learning_rate"](0.5) == pytest.approx(0.0005)
    # Per-minute keys do not pass to the upper agent (the trainer derives them with f).
    assert "learning_starts" not in exp.agents["upper"].model_kwargs
    assert "gamma" not in exp.agents["upper"].model_kwargs


def test_params_reach_one_key_of_a_residual_or_a_shaping() -> None:
    params = ["lower.residual.scale:0.3", "upper.residual.scale:0.02", "lower.soc_shaping.k:100"]
    exp = load_experiment(ZOO / "pama_ddpg_plus_quick.yml", params=params)
    lower, upper = exp.agents["lower"], exp.agents["upper"]
    # The other keys of the mapping stay the config's.
    assert (lower.residual.base, lower.residual.scale, lower.residual.features) == ("ramp-limiter", 0.3, True)
    assert (upper.residual.base, upper.residual.scale) == ("wake-steering", 0.02)
    assert (lower.soc_shaping.k, lower.soc_shaping.soc_ref) == (100.0, 0.5)
    with pytest.raises(ConfigError, match="may be dotted"):
        load_experiment(ZOO / "pama_ddpg_plus_quick.yml", params=["residual.scale:0.3"])


def test_the_seed_configs_parse() -> None:
    for algo in ("ddpg", "ma_ddpg", "pama_ddpg"):
        exp = load_experiment(ZOO / f"{algo}.yml")
        for agent in exp.agents.values():
            kwargs = agent.model_kwargs
            assert kwargs["policy_kwargs"]["net_arch"] == [400, 300, 400]
            assert (kwargs["batch_size"], kwargs["learning_rate"], kwargs["actor_learning_rate"]) == (
                32,
                0.01,
                1e-4,
            )
            assert kwargs["tau"] == 0.001


def test_the_command_line(tmp_path: Path) -> None:
    code = cli_main(
        [
            "train",
            "--config",
            str(ZOO / "pama_ddpg_quick.yml"),
            "--algo",
            "pama_ddpg",
            "-n",
            "120",
            "--seed",
            "1",
            "-params",
            "eval_freq:0",
            "save_freq:60",
            "--log-folder",
            str(tmp_path),
            "--no-progress",
        ]
    )
    assert code == 0
    run = tmp_path / "pama_ddpg" / "sb3_wsis-WSISLower-v0_1"
    args = yaml.safe_load((run / "sb3_wsis-WSISLower-v0" / "args.yml").read_text())
    assert args["seed"] == 1 and args["params"] == ["eval_freq:0", "save_freq:60"]
    assert cli_main(["train", "--resume", str(run), "-n", "180", "--no-progress"]) == 0
    assert load(run).manifest["num_timesteps"] == 180
    out = ["--out", str(tmp_path / "eval"), "--weights-only"]
    assert cli_main(["eval", "--policy", str(run), "--days", "low", "--baselines", "none", *out]) == 0
    bad = tmp_path / "bad.yml"
    bad.write_text("default: {algo: ddpg, bogus: 1}")
    assert cli_main(["train", "--config", str(bad), "--log-folder", str(tmp_path)]) == 2
    assert (
        cli_main(["train", "--config", str(ZOO / "ddpg_quick.yml"), "--log-folder", str(tmp_path), "oops"])
        == 2
    )


def test_an_experiment_config_is_strict_bounded_yaml(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A 'billion laughs' learning rate: 9**7 strings once its aliases are followed.
    lol = ['l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lol += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 7)]
    laughs = "\n".join(lol) + "\ndefault:\n  algo: ddpg\n  learning_rate: *l6\n"
    twice = "default:\n  algo: ddpg\n  learning_rate: 0.01\n  learning_rate: 0.1\n"
    cases = {
        twice: "key 'learning_rate' appears twice (lines 3 and 4)",
        "default:\n\talgo: ddpg\n": "line 2, column 1",
        laughs: "billion laughs",
    }
    logs = tmp_path / "logs"
    for text, fragment in cases.items():
        path = tmp_path / "ddpg.yml"
        path.write_text(text)
        with pytest.raises(ConfigError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
            load_experiment(path)
        assert cli_main(["train", "-c", str(path), "--log-folder", str(logs), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and len(err) < 600
        assert f"config file '{path}'" in " ".join(err.split()) and fragment in err
        assert not logs.exists()
    with pytest.raises(ConfigError, match="key 'a' appears twice"):
        load_experiment(ZOO / "ddpg_quick.yml", params=["policy_kwargs:{a: 1, a: 2}"])


def test_log_folders_that_cannot_be_written_and_bad_devices_are_one_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def refused(argv: list[str]) -> str:
        assert cli_main(argv) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err[:2000]
        return " ".join(err.split())

    config = str(ZOO / "ddpg_quick.yml")
    a_file = tmp_path / "a_file"
    a_file.write_text("mine\n")
    argv = ["train", "-c", config, "--no-progress", "--log-folder"]
    assert f"--log-folder '{a_file}': is a file, not a folder" in refused([*argv, str(a_file)])
    assert f"lies under the file '{a_file}'" in refused([*argv, str(a_file / "logs")])
    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, m, **kw: False if Path(p).resolve() == tmp_path else real(p, m, **kw)
    )
    monkeypatch.chdir(tmp_path)
    assert "--log-folder 'logs': would be created in '.', which is not writable" in refused(argv[:-1])
    monkeypatch.undo()
    assert a_file.read_text() == "mine\n" and sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    for device in ("bogus", "cuda:x", "3"):
        message = refused(
            ["train", "-c", config, "-params", f"device:{device}", "--log-folder", str(tmp_path)]
        )
        assert "hyperparameter 'device': must be cpu, cuda, cuda:N, mps or auto" in message
    assert not (tmp_path / "ddpg").exists()


class _Plant:
    """Unpickled, it creates the folder ``path``: what a crafted replay buffer could do."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return os.mkdir, (str(self.path),)


def test_resume_refuses_a_replay_buffer_that_is_not_sb3_buffer_data(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pickle

    params = ["save_freq:120", "eval_freq:0", "learning_starts:24", "save_replay_buffer:true"]
    run = train(
        ZOO / "ma_ddpg_quick.yml", n_timesteps=120, params=params, log_folder=tmp_path, progress=False
    )
    checkpoint = CheckpointStore(run / "checkpoints").latest()
    buffer = checkpoint / "lower_replay_buffer.pkl"
    honest = buffer.read_bytes()
    command = run / "sb3_wsis-WSISLower-v0" / "command.txt"
    history = command.read_text()
    marker = tmp_path / "pwned"
    crafted = {
        "code": pickle.dumps(_Plant(marker)),
        "inside": pickle.dumps({"buffer": _Plant(marker)}),
        "a dict": pickle.dumps({"observations": [1, 2]}),
        "not a pickle": b"hello",
    }
    for what, raw in crafted.items():
        buffer.write_bytes(raw)
        assert cli_main(["train", "--resume", str(run), "-n", "240", "--no-progress"]) == 2, what
        err = capsys.readouterr().err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
        assert f"replay buffer '{buffer}'" in " ".join(err.split()) and "ReplayBuffer" in err
        assert not marker.exists() and command.read_text() == history
        assert CheckpointStore(run / "checkpoints").latest() == checkpoint
    buffer.write_bytes(honest)
    assert cli_main(["train", "--resume", str(run), "-n", "180", "--no-progress"]) == 0
    assert CheckpointStore(run / "checkpoints").latest().name == "step_180"


def test_resume_help_says_it_unpickles(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["train", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.replace("│", " ").split())
    assert "UNPICKLES the checkpoint's SB3 model zips and replay buffers" in text
    assert "resume only runs you trust" in text


def test_ctrl_c_during_the_final_save_finishes_the_save_and_says_so(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from sb3_wsis.hierarchical.trainer import BilevelTrainer

    real_save = BilevelTrainer.save
    final = tmp_path / "pama_ddpg" / "sb3_wsis-WSISLower-v0_1" / "sb3_wsis-WSISLower-v0.zip"

    def save_hit_by_ctrl_c(self: BilevelTrainer, path: Path) -> Path:
        if Path(path) == final:
            os.kill(os.getpid(), signal.SIGINT)  # delivered in the middle of the save
        return real_save(self, path)

    monkeypatch.setattr(BilevelTrainer, "save", save_hit_by_ctrl_c)
    run = train(
        ZOO / "pama_ddpg_quick.yml",
        n_timesteps=60,
        params=["eval_freq:0", "save_freq:0", "learning_starts:24"],
        log_folder=tmp_path,
        progress=True,
    )
    assert (run / "sb3_wsis-WSISLower-v0.zip").is_file()
    assert load(run / "sb3_wsis-WSISLower-v0.zip").manifest["num_timesteps"] == 60
    err = capsys.readouterr().err
    assert "SIGINT during the final save: the save was finished first" in " ".join(err.split())


@pytest.mark.parametrize(("algo", "episode"), [("ma_ddpg", 120), ("ddpg", 24)])
def test_a_resume_from_an_older_checkpoint_drops_the_episodes_it_replays(
    algo: str, episode: int, tmp_path: Path
) -> None:
    params = [f"save_freq:{episode}", "eval_freq:0", "learning_starts:24"]
    run = train(
        ZOO / f"{algo}_quick.yml", n_timesteps=3 * episode, params=params, log_folder=tmp_path, progress=False
    )
    monitor = run / "0.monitor.csv"

    def rows() -> list[list[str]]:
        return [line.split(",") for line in monitor.read_text().splitlines()[2:]]

    assert len(rows()) == 3
    # As if killed after the first checkpoint, the later two episodes already in the monitor.
    train(resume=run / "checkpoints" / f"step_{episode}", n_timesteps=3 * episode, progress=False)
    lengths = [int(float(r[1])) for r in rows()]
    assert lengths == [episode] * 3  # 1 kept + 2 replayed, not 5


def test_rl_zoo3_string_policy_kwargs_are_read_without_evaluation(tmp_path: Path) -> None:
    import torch as th

    from sb3_wsis.training.zoo import parse_policy_kwargs

    got = parse_policy_kwargs("dict(net_arch=[64, 64], activation_fn=nn.ReLU, n_critics=2)")
    assert got == {"net_arch": [64, 64], "activation_fn": th.nn.ReLU, "n_critics": 2}
    assert parse_policy_kwargs("{'net_arch': [8], 'optimizer_class': th.optim.Adam}")["optimizer_class"] is (
        th.optim.Adam
    )
    for text, fragment in (
        ("__import__('os').system('true')", "holds"),
        ("dict(net_arch=[8], activation_fn=os.system)", "names 'os.system'"),
        ("dict(net_arch=[8]", "not Python syntax"),
        ("[64, 64]", "is not a dict"),
    ):
        with pytest.raises(ConfigError, match=fragment):
            parse_policy_kwargs(text)
    # An rl-zoo3-style entry trains with wsis train.
    config = tmp_path / "pama_ddpg.yml"  # rl-zoo3 names its files by algorithm
    config.write_text(
        "sb3_wsis/WSISLower-v0:\n  algo: pama_ddpg\n  policy: CentralisedCriticPolicy\n  n_timesteps: 60\n"
        "  policy_kwargs: 'dict(net_arch=[16, 16], activation_fn=nn.Tanh)'\n  learning_starts: 30\n"
        "  lower: {omega_f: 0.1}\n  env_kwargs: {config_overrides: {episode.minutes: 60}}\n"
    )
    exp = load_experiment(config)
    assert exp.agents["lower"].model_kwargs["policy_kwargs"]["activation_fn"] is th.nn.Tanh
