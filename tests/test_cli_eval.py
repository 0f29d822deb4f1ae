"""``wsis eval`` end to end through the command line, and its answers to mistakes."""

from __future__ import annotations

import base64
import json
import os
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import pandas as pd
import pytest
import yaml

from sb3_wsis.cli import main
from sb3_wsis.envs.base import resolve_config
from sb3_wsis.hierarchical import AgentSettings
from sb3_wsis.hierarchical.saved_policy.manifest import EMBEDDED_MANIFEST
from sb3_wsis.training.single import SingleAgentTrainer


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


class _Plant:
    """Unpickled, it creates the folder ``path``: what a crafted policy file could do."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return os.mkdir, (str(self.path),)


def crafted_policy(tmp_path: Path, marker: Path, manifest: bool) -> Path:
    """A joint policy whose SB3 ``data`` runs code when unpickled (with or without its manifest)."""
    cfg = resolve_config("realistic", {"episode.minutes": 60})
    settings = AgentSettings("MlpPolicy", {"policy_kwargs": {"net_arch": [8]}}, "normal", 0.1)
    honest = SingleAgentTrainer(cfg, settings).save(tmp_path / "honest.zip")
    path = tmp_path / ("crafted.zip" if manifest else "bare.zip")
    with zipfile.ZipFile(honest) as src, zipfile.ZipFile(path, "w") as dst:
        for name in src.namelist():
            raw = src.read(name)
            if name == "data":
                data = json.loads(raw)
                payload = base64.b64encode(pickle.dumps(_Plant(marker))).decode()
                data["observation_space"] = {":type:": "<class 'object'>", ":serialized:": payload}
                raw = json.dumps(data).encode()
            if manifest or name != EMBEDDED_MANIFEST:
                dst.writestr(name, raw)
    return path


def test_eval_never_unpickles_a_policy_unless_trusted(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = tmp_path / "pwned"
    cfg = write_short_config(tmp_path)
    argv = ["eval", "--days", "low", "-c", str(cfg), "--baselines", "none"]
    crafted = crafted_policy(tmp_path, marker, manifest=True)
    out = tmp_path / "run"
    assert main([*argv, "--policy", str(crafted), "--out", str(out)]) == 0  # weights only: it plays
    assert not marker.exists() and (out / "run.json").is_file()
    assert main([*argv, "--policy", str(crafted), "--weights-only", "--out", str(out)]) == 0
    assert not marker.exists()
    capsys.readouterr()
    # A bare SB3 zip can only be read by unpickling: refused, with what to do if it is trusted.
    bare = crafted_policy(tmp_path, marker, manifest=False)
    assert main([*argv, "--policy", str(bare), "--out", str(tmp_path / "bare_run")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "pass --trust-pickle" in err and "if the file is trusted" in err
    assert not marker.exists() and not (tmp_path / "bare_run").exists()
    # The payload is real: trusting the file runs it.
    main([*argv, "--policy", str(bare), "--trust-pickle", "--out", str(tmp_path / "trusted")])
    assert marker.is_dir()


def test_eval_help_warns_about_pickle(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.replace("│", " ").split())  # rich draws a box
    assert "--trust-pickle" in text and "UNPICKLES" in text and "Only for files you trust" in text
    assert "--weights-only" in text and "does nothing" in text


def refused(capsys: pytest.CaptureFixture[str]) -> str:
    """The one line ``wsis`` printed for a refused input (never a traceback)."""
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err[:2000]
    return " ".join(err.split())


def unwritable(monkeypatch: pytest.MonkeyPatch, folder: Path) -> None:
    """Make ``folder`` read-only to this process (chmod does not stop root, who runs CI here)."""
    real = os.access

    def access(path: object, mode: int, **kwargs: object) -> bool:
        if Path(str(path)).resolve() == folder.resolve() and mode & os.W_OK:
            return False
        return real(path, mode, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(os, "access", access)


def test_output_folders_that_cannot_be_written_are_one_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = write_short_config(tmp_path)
    argv = ["eval", "--controller", "no-battery", "--days", "low", "-c", str(cfg), "--baselines", "none"]
    a_file = tmp_path / "a_file"
    a_file.write_text("mine\n")
    cases = {
        a_file: "is a file, not a folder",
        a_file / "run": f"lies under the file '{a_file}'",
    }
    for out, fragment in cases.items():
        assert main([*argv, "--out", str(out)]) == 2
        assert f"--out '{out}': {fragment}" in refused(capsys)
        assert a_file.read_text() == "mine\n"
    locked = tmp_path / "locked"
    locked.mkdir()
    unwritable(monkeypatch, locked)
    assert main([*argv, "--out", str(locked / "run")]) == 2
    assert "which is not writable" in refused(capsys)
    # The default folder, in a read-only working directory.
    monkeypatch.chdir(locked)
    assert main(argv) == 2
    assert "the default run folder (give --out) 'runs/eval'" in refused(capsys)
    assert not any(locked.iterdir())


def test_reproduce_refuses_an_output_folder_that_cannot_be_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    a_file = tmp_path / "a_file"
    a_file.write_text("mine\n")
    assert main(["reproduce", "--quick", "--out", str(a_file / "sub")]) == 2
    assert f"--out '{a_file / 'sub'}': lies under the file" in refused(capsys)
    unwritable(monkeypatch, tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--quick"]) == 2
    assert "the default output folder (give --out) 'runs/reproduce-quick'" in refused(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_a_killed_eval_leaves_no_folder_that_looks_complete(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import fcntl

    cfg = write_short_config(tmp_path)
    argv = ["eval", "--controller", "no-battery", "--days", "low", "-c", str(cfg), "--baselines", "none"]
    out = tmp_path / "runs" / "run"

    def killed(*args: object) -> None:  # after records.csv, metrics.json and config.yml
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr("sb3_wsis.evaluation.evaluate.run_info", killed)
        assert main([*argv, "--out", str(out)]) == 130  # interrupted
    assert not out.exists() and not list(out.parent.iterdir())
    # What a SIGKILL leaves (no finally runs): abandoned temporaries, removed by the next run;
    # one still locked by a live writer stays.
    abandoned = out.parent / ".run.x1y2.tmp"
    abandoned.mkdir()
    (abandoned / "records.csv").write_text("day,minute\n")
    busy = out.parent / ".other.z3.tmp"
    busy.mkdir()
    fd = os.open(busy, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        assert main([*argv, "--out", str(out)]) == 0
        assert sorted(p.name for p in out.parent.iterdir()) == [".other.z3.tmp", "run"]
    finally:
        os.close(fd)
    assert sorted(p.name for p in out.iterdir()) == ["config.yml", "metrics.json", "records.csv", "run.json"]
    # A rerun into a folder that holds the user's files too updates it and keeps them.
    (out / "notes.txt").write_text("mine\n")
    (out / ".metrics.json.abc.tmp").write_text("{")  # left by a kill mid-write
    first = json.loads((out / "run.json").read_text())["created"]
    assert main([*argv, "--out", str(out)]) == 0
    assert (out / "notes.txt").read_text() == "mine\n" and not (out / ".metrics.json.abc.tmp").exists()
    assert json.loads((out / "run.json").read_text())["created"] >= first
    assert not [p for p in out.parent.iterdir() if p.name.endswith(".tmp") and p != busy]


def test_a_piped_table_is_not_cut_to_80_columns(tmp_path: Path) -> None:
    cfg = write_short_config(tmp_path)
    out = tmp_path / "run"
    argv = ["eval", "--controller", "no-battery", "--days", "low,high", "-c", str(cfg)]
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    done = subprocess.run(
        [sys.executable, "-m", "sb3_wsis.cli", *argv, "--baselines", "no-battery,mpc", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    metrics = json.loads((out / "metrics.json").read_text())
    assert "…" not in done.stdout
    for day in ("low", "high"):
        assert f"{metrics['days'][day]['total_profit']:,.0f}" in done.stdout
    assert "profit /mpc" in done.stdout and "VO /mpc" in done.stdout


def test_shell_completion_is_offered(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "--install-completion" in text and "--show-completion" in text
