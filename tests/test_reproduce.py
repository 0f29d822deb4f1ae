"""``wsis reproduce`` end to end at a smoke size: every table and figure, caching, failures."""

from __future__ import annotations

import io
import json
import shutil
from dataclasses import replace
from pathlib import Path

import matplotlib.image as mpimg
import pandas as pd
import pytest
from rich.console import Console

from sb3_wsis.cli import main
from sb3_wsis.reproduce import figures as figures_module
from sb3_wsis.reproduce.collect import Collected
from sb3_wsis.reproduce.command import reproduce, settings_for
from sb3_wsis.reproduce.plan import build_jobs
from sb3_wsis.reproduce.settings import FULL, QUICK, Settings
from sb3_wsis.reproduce.tables import convergence

SMOKE = Settings(
    name="smoke",
    seeds=1,
    robustness_seeds=1,
    minutes=240,
    config_suffix="_quick",
    curve_points=2,
    test_days="low,high",
    test_minutes=60,
    extra_params=("eval_freq:0",),
)
#: Every row of the comparison: the baselines, the seed's learned methods and the new one.
METHODS = ("no-battery", "ramp-limiter", "mpc", "oracle", "ddpg", "ma_ddpg", "pama_ddpg", "pama_ddpg_plus")
FIGURES = (
    "fig4_wind.png",
    "fig5_comparison.png",
    "fig6_completeness.png",
    "fig7_pinn.png",
    "fig8_battery_low.png",
    "fig8_battery_high.png",
)


def results_of(run: Path) -> dict:
    return json.loads((run / "results.json").read_text())


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reproduce")
    reproduce(out, SMOKE, workers=2)
    return out


def test_every_table_and_figure(smoke_run: Path) -> None:
    report = (smoke_run / "report.md").read_text()
    for heading in (
        "## 1. Comparison",
        "## 2. Model completeness",
        "## 3. PINN efficiency",
        "## 4. Robustness",
    ):
        assert heading in report
    for method in METHODS:
        assert f"| {method} |" in report
    # The new method has a row in the where-the-profit-goes table and a learning curve too.
    assert "pama_ddpg_plus" in {r["method"] for r in results_of(smoke_run)["breakdown"]}
    assert "pama_ddpg_plus" in {r["method"] for r in results_of(smoke_run)["pinn"]}
    results = json.loads((smoke_run / "results.json").read_text())
    assert not results["failures"]
    assert len(results["robustness_beta1"]) == 5 and len(results["robustness_eta"]) == 3
    # The breakdown's revenue minus degradation is the comparison's profit.
    profit = {r["method"]: r["total_profit"] for r in results["comparison"]}
    for row in results["breakdown"]:
        if row["method"] in ("mpc", "oracle", "no-battery"):
            assert row["revenue"] - row["degradation_cost"] == pytest.approx(profit[row["method"]])
    assert {"pama_ddpg (no-wake)", "pama_ddpg (no-degradation)"} <= {
        r["method"] for r in results["breakdown"]
    }
    for name in FIGURES:
        image = mpimg.imread(smoke_run / "figures" / name)
        assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200
    assert "Failed pieces" not in report


def test_a_finished_piece_is_not_recomputed(smoke_run: Path) -> None:
    stamps = {p: p.stat().st_mtime_ns for p in smoke_run.glob("*/**/result.json")}
    assert len(stamps) == len(build_jobs(SMOKE))
    log = io.StringIO()
    reproduce(smoke_run, SMOKE, workers=1, console=Console(file=log, width=200))
    assert {p: p.stat().st_mtime_ns for p in smoke_run.glob("*/**/result.json")} == stamps
    # Not a terminal: one line per piece, so a log file shows how far the run got.
    lines = [line for line in log.getvalue().splitlines() if " cached " in line]
    assert len(lines) == len(stamps) and lines[-1].startswith(f"{len(stamps)}/{len(stamps)} cached")


def test_a_failure_is_reported_with_its_log_and_others_survive(smoke_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "copy"
    shutil.copytree(smoke_run, out)
    # Break one trained policy: its test must fail, everything else stays cached.
    trained = out / "train" / "comparison" / "ddpg" / "seed0"
    for model in trained.rglob("*.zip"):
        model.write_bytes(b"not a zip")
    (out / "test" / "comparison" / "ddpg" / "seed0" / "result.json").unlink()
    reproduce(out, SMOKE, workers=1)
    results = json.loads((out / "results.json").read_text())
    assert list(results["failures"]) == ["test/comparison/ddpg/seed0"]
    assert (out / "test" / "comparison" / "ddpg" / "seed0" / "log.txt").read_text()
    assert json.loads((out / "test" / "comparison" / "ddpg" / "seed0" / "error.json").read_text())[
        "traceback"
    ]
    report = (out / "report.md").read_text()
    assert "## Failed pieces" in report and "test/comparison/ddpg/seed0" in report
    assert "| pama_ddpg | 1 |" in report  # the others are still reported


def test_settings_and_cli_mistakes(capsys: pytest.CaptureFixture[str]) -> None:
    assert settings_for(True, None) == QUICK
    assert settings_for(False, 7).seeds == 7 and FULL.seeds == 5
    full = settings_for(False, None, 3)
    assert (full.seeds, full.robustness_seeds) == (5, 3)
    assert main(["reproduce", "--quick", "--seeds", "0"]) == 2
    assert "--seeds: must be >= 1" in capsys.readouterr().err
    assert main(["reproduce", "--quick", "--robustness-seeds", "0"]) == 2
    assert "--robustness-seeds: must be >= 1" in capsys.readouterr().err
    assert main(["reproduce", "--quick", "--jobs", "0", "--out", "/tmp/never-used"]) == 2
    assert "--jobs: must be >= 1" in capsys.readouterr().err
    assert main(["reproduce", "--quick", "--preset", "wfsim", "--out", "/tmp/never-used"]) == 2
    assert (
        "--preset: 'wfsim' is not a preset; allowed: seed, realistic, realistic-hifi"
        in capsys.readouterr().err
    )
    assert main(["reproduce", "--quick", "--parts", "comparison,tables", "--out", "/tmp/never-used"]) == 2
    err = capsys.readouterr().err
    assert "--parts: tables is not a part" in err and "comparison, completeness, robustness" in err
    hifi = settings_for(True, None, None, "realistic-hifi", "completeness, comparison")
    assert (hifi.name, hifi.preset, hifi.parts) == (
        "quick-realistic-hifi",
        "realistic-hifi",
        ("comparison", "completeness"),
    )


def test_every_zoo_config_trains_on_the_preset_the_plan_assumes() -> None:
    # build_jobs passes env_kwargs.config only for other presets than ZOO_PRESET.
    import yaml

    from sb3_wsis.reproduce.settings import ZOO_PRESET

    for path in sorted((Path(__file__).resolve().parents[1] / "zoo_configs").glob("*.yml")):
        entry = yaml.safe_load(path.read_text())["default"]
        assert entry["env_kwargs"]["config"] == ZOO_PRESET, path.name


def test_parts_and_presets_choose_the_jobs() -> None:
    every = build_jobs(QUICK)
    only = build_jobs(replace(QUICK, parts=("comparison",)))
    keys = {j.key for j in only}
    assert {j.key for j in every if j.key.startswith(("baseline/", "train/comparison/"))} <= keys
    assert not any("no-wake" in k or "beta1" in k or "eta-" in k for k in keys)
    # The default preset's trainings keep their arguments (a finished reproduction stays cached);
    # another preset is given to every training.
    assert not any("env_kwargs.config:" in p for j in every for p in j.kwargs.get("params", ()))
    hifi = build_jobs(replace(QUICK, preset="realistic-hifi", parts=("comparison",)))
    trainings = [j for j in hifi if j.key.startswith("train/")]
    assert trainings and all("env_kwargs.config:realistic-hifi" in j.kwargs["params"] for j in trainings)
    assert all(
        j.kwargs["preset"] == "realistic-hifi" for j in hifi if j.key.startswith(("test/", "baseline/"))
    )


def test_a_reproduction_on_the_pywake_plant(tmp_path: Path) -> None:
    pytest.importorskip("py_wake")
    settings = replace(
        SMOKE, name="smoke-hifi", preset="realistic-hifi", parts=("comparison",), test_days="low"
    )
    report = reproduce(tmp_path, settings, workers=2).read_text()
    assert "preset `realistic-hifi`" in report and "Failed pieces" not in report
    assert report.count("Not run in this reproduction (`--parts comparison`)") == 2
    results = results_of(tmp_path)
    assert {r["method"] for r in results["comparison"]} == set(METHODS)
    (run,) = (tmp_path / "train" / "comparison" / "pama_ddpg_plus" / "seed0" / "pama_ddpg_plus").iterdir()
    trained_on = (run / "sb3_wsis-WSISLower-v0" / "wsis_config.yml").read_text()
    assert "engine: pywake" in trained_on


def test_convergence_rule() -> None:
    points = [
        {"step": s, "reward": r}
        for s, r in [(0, 0.0), (10, 5.0), (20, 9.6), (30, 10.0), (40, 10.0), (50, 10.0)]
    ]
    assert convergence(points) == (20, 9.6)
    falling = [
        {"step": s, "reward": -r} for s, r in [(0, 0.0), (10, 9.0), (20, 10.0), (30, 10.0), (40, 10.0)]
    ]
    assert convergence(falling) == (20, -10.0)


def test_fig8_names_the_seed_it_draws_when_seed_0_failed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for name, p_fg in (("base", [0.0, 5.0, 0.0]), ("seed1", [0.0, 1.0, 0.0])):
        (tmp_path / name).mkdir()
        lines = ["day,minute,P_FG", *(f"low,{m},{v}" for m, v in enumerate(p_fg))]
        (tmp_path / name / "records.csv").write_text("\n".join(lines) + "\n")
    drawn = []

    def plot_day(records: pd.DataFrame, day: str, **kwargs: object) -> object:
        drawn.append((records["P_FG"].tolist(), day, kwargs))
        return object()  # a figure never saved: save_figure is replaced too

    monkeypatch.setattr(figures_module, "plot_day", plot_day)
    monkeypatch.setattr(figures_module, "save_figure", lambda fig, path, formats: [path])
    c = Collected(
        baselines={"no-battery": {"_dir": str(tmp_path), "run": "base"}},
        learned={("comparison", "pama_ddpg"): [None, {"_dir": str(tmp_path), "run": "seed1"}]},
        curves={},
        failures={"test/comparison/pama_ddpg/seed0": "boom"},
    )
    paths = figures_module._day_figures(replace(SMOKE, preset="seed"), c, tmp_path)
    assert paths == [tmp_path / "fig8_battery_low"]
    ((p_fg, day, kwargs),) = drawn
    assert p_fg == [0.0, 1.0, 0.0] and day == "low"  # seed 1's records, not the baseline's
    assert kwargs == {"start": 0, "minutes": 3, "ramp_limit": 3.0, "controller": "pama_ddpg (seed 1)"}


def test_the_quick_reproduction_through_the_command_line(tmp_path: Path) -> None:
    # The README's main job (make demo), end to end: about 1.5 minutes on 2 cores.
    out = tmp_path / "quick"
    assert main(["reproduce", "--quick", "--out", str(out), "--jobs", "2"]) == 0
    report = (out / "report.md").read_text()
    assert "# Reproduction (quick)" in report and "Failed pieces" not in report
    results = json.loads((out / "results.json").read_text())
    assert {r["method"] for r in results["comparison"]} == set(METHODS)
    assert all(r["seeds"] == QUICK.seeds for r in results["comparison"] if r["seeds"] != "-")
    assert {Path(p).name for p in results["figures"]} == set(FIGURES)


def test_a_killed_training_resumes_from_its_checkpoint(smoke_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "copy"
    shutil.copytree(smoke_run, out)
    job = out / "train" / "comparison" / "pama_ddpg" / "seed0"
    (run,) = (job / "pama_ddpg").iterdir()
    # As if killed after its checkpoint of step 120: no final model, no best model, no result.
    for model in run.glob("*.zip"):
        model.unlink()
    (job / "result.json").unlink()
    checkpoints = sorted((run / "checkpoints").glob("step_*"), key=lambda p: int(p.name.split("_")[1]))
    for later in checkpoints[1:]:
        shutil.rmtree(later)
    (run / "checkpoints" / "latest.json").unlink()
    reproduce(out, SMOKE, workers=1)
    assert list((job / "pama_ddpg").iterdir()) == [run]  # the same run folder went on
    assert "--resume" in (run / "sb3_wsis-WSISLower-v0" / "command.txt").read_text()
    result = json.loads((job / "result.json").read_text())["result"]
    assert result["checkpoints"][-1].endswith(f"step_{SMOKE.minutes}")
    # Its dependents were rerun on top of it; the rest stayed cached.
    assert not json.loads((out / "results.json").read_text())["failures"]
