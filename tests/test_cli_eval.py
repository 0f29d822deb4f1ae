"""``wsis eval`` end to end through the command line, and its answers to mistakes."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml

from sb3_wsis.cli import main


def write_short_config(tmp_path: Path) -> Path:
    path = tmp_path / "short.yml"
    path.write_text(yaml.safe_dump({"preset": "realistic", "episode": {"minutes": 180}}))
    return path


def test_eval_writes_a_run_folder_and_compares(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = write_short_config(tmp_path)
    out = tmp_path / "run"
    argv = ["eval", "--controller", "ramp-limiter", "--days", "moderate-2,high", "-c", str(cfg)]
    code = main([*argv, "--baselines", "no-battery,mpc,oracle", "--out", str(out), "--format", "json"])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    written = json.loads((out / "metrics.json").read_text())
    assert printed == written
    assert set(written["days"]) == {"moderate-2", "high"}
    assert set(written["relative"]) == {"no-battery", "mpc", "oracle"}
    # The oracle bounds the ramp limiter's objective on every day (same upper level).
    for day in written["days"]:
        assert written["relative"]["oracle"][day]["objective"] <= 1.0 + 1e-9
    records = pd.read_csv(out / "records.csv")
    assert len(records) == 2 * 180
    assert {"alpha_0", "turbine_speed_5", "turbine_power_5", "P_G", "soc"} <= set(records.columns)
    resolved = yaml.safe_load((out / "config.yml").read_text())
    assert len(resolved["farm"]["x"]) == 6
    run = json.loads((out / "run.json").read_text())
    assert run["controller"] == "ramp-limiter" and run["preset"] == "realistic"


def test_eval_table_and_list(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = write_short_config(tmp_path)
    code = main(
        ["eval", "--controller", "no-battery", "--days", "low", "-c", str(cfg), "--out", str(tmp_path / "r")]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "no-battery" in text and "low" in text and "mean" in text
    assert main(["eval", "--list"]) == 0
    listed = capsys.readouterr().out
    for name in ("no-battery", "ramp-limiter", "mpc", "oracle"):
        assert name in listed


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--controller", "mcp"], "unknown name 'mcp' (did you mean 'mpc'?)"),
        (["--controller", "mpc", "-o", "horizon=0"], "MPC horizon: must be an integer number of minutes"),
        (["--controller", "mpc", "-o", "horizon=100000"], "MPC horizon"),
        (["--controller", "mpc", "-o", "horizon"], "write it as key=value"),
        (["--controller", "mpc", "-o", "speed=3"], "unknown option(s) speed"),
        (["--controller", "mpc", "--days", "2030-01-01"], "2030-01-01"),
        (["--controller", "mpc", "--days", "lowish"], "unknown day 'lowish'"),
        (["--controller", "mpc", "--format", "xml"], "--format: must be 'table' or 'json'"),
        (["--controller", "mpc", "--baselines", "nobattery"], "unknown name 'nobattery'"),
        ([], "give exactly one of --controller NAME or --policy PATH"),
        (["--policy", "/nonexistent/policy.zip"], "/nonexistent/policy.zip"),
        (["--controller", "mpc", "-c", "battery.yml"], "config file 'battery.yml': not found"),
        (["--controller", "mpc", "--days", "train"], "days 'train': the training pool"),
        (["--controller", "mpc-noisy", "-o", "rng=-1"], "controller 'mpc-noisy': bad option value"),
    ],
)
def test_eval_mistakes_get_one_message(
    args: list[str], fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["eval", *args]) == 2
    err = capsys.readouterr().err
    assert fragment in " ".join(err.split())
    assert "Traceback" not in err


def test_infeasible_battery_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "nobat.yml"
    path.write_text(yaml.safe_dump({"battery": {"p_charge_max": 0.0, "p_discharge_max": 0.0}}))
    assert main(["eval", "--controller", "mpc", "-c", str(path), "--days", "low"]) == 2
    assert "battery" in capsys.readouterr().err


def test_a_policy_plays_whole_days_whatever_its_training_episodes(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    config = Path(__file__).resolve().parents[1] / "zoo_configs" / "pama_ddpg_quick.yml"
    argv = ["train", "-c", str(config), "-n", "150", "--log-folder", str(logs), "--no-progress"]
    assert main([*argv, "-params", "eval_freq:0"]) == 0
    run = next((logs / "pama_ddpg").iterdir())
    out = tmp_path / "eval"
    assert (
        main(["eval", "--policy", str(run), "--days", "low", "--baselines", "none", "--out", str(out)]) == 0
    )
    records = pd.read_csv(out / "records.csv")
    assert len(records) == 1440  # the quick config trains on 2-hour episodes
    assert json.loads((out / "run.json").read_text())["preset"] == "realistic"


def test_more_mistakes_of_other_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    binary = tmp_path / "binary.yml"
    binary.write_bytes(b"\xff\xfe\x00battery")
    assert main(["eval", "--controller", "mpc", "-c", str(binary)]) == 2
    assert "not UTF-8 text" in capsys.readouterr().err
    assert main(["demo", "--days", "train"]) == 2
    assert "days 'train'" in capsys.readouterr().err
    config = Path(__file__).resolve().parents[1] / "zoo_configs" / "ddpg_quick.yml"
    logs = tmp_path / "logs"
    assert main(["train", "-c", str(config), "--seed", "-1", "--log-folder", str(logs), "--no-progress"]) == 2
    assert "--seed: must be a non-negative integer" in capsys.readouterr().err
    assert not (logs / "ddpg").exists()  # refused before any run folder is made
