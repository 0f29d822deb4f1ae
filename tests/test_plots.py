"""Figures: every kind renders from synthetic inputs and from a real evaluation run, files are
valid images written atomically, auto-detection finds the right figures, and every user mistake
gets one message that names it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import ClassVar

import matplotlib

matplotlib.use("Agg")  # no screen on CI; the package itself never needs pyplot

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from sb3_wsis.controllers.base import BaseController, Level, Team
from sb3_wsis.envs.days import DaySource
from sb3_wsis.errors import UserError
from sb3_wsis.evaluation.evaluate import evaluate, write_run
from sb3_wsis.plotting import (
    PlotError,
    SeedCurve,
    aggregate_seeds,
    busiest_window,
    controller_colours,
    load_evaluation_run,
    load_training_log,
    mean_over_seeds,
    plot_checkpoint_curves,
    plot_command,
    plot_day,
    plot_learning_curves,
    plot_relative_bars,
    plot_wind_profiles,
    read_evaluations,
    relative_table,
    save_figure,
)
from sb3_wsis.plotting.command import discover, evaluation_labels, training_groups
from sb3_wsis.system.config import preset
from sb3_wsis.system.spaces import ObservationScales

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------- inputs


def synthetic_records(days: tuple[str, ...] = ("calm", "gusty"), minutes: int = 1440) -> pd.DataFrame:
    """A records table with the columns the figures read: a battery that acts, some violations."""
    rng = np.random.default_rng(0)
    frames = []
    for k, day in enumerate(days):
        t = np.arange(minutes)
        wind = 5.0 + 3.0 * k + 2.0 * np.sin(t / 90.0) + rng.normal(0.0, 0.8 + k, minutes)
        p_w = np.clip(0.02 * wind**3, 0.0, 15.0)
        p_b = np.clip(np.diff(p_w, prepend=p_w[0]) * 0.5, -3.0, 3.0)
        p_g = p_w - p_b
        energy = 3.0 + np.cumsum(p_b) / 60.0
        frames.append(
            pd.DataFrame(
                {
                    "day": day,
                    "minute": t,
                    "wind_speed": wind,
                    "P_W": p_w,
                    "P_B": p_b,
                    "P_B_request": p_b * 1.1,
                    "P_G": p_g,
                    "P_FG": np.abs(np.diff(p_g, prepend=p_g[0])),
                    "E_B": energy,
                    "soc": energy / 6.0,
                }
            )
        )
    return pd.concat(frames, ignore_index=True)


class RampSmoother(BaseController):
    """A tiny battery controller: absorb the part of each farm ramp above 90 % of the limit."""

    level: ClassVar[Level] = "lower"
    name: ClassVar[str] = "smoother"

    def reset(self, context) -> None:  # type: ignore[no-untyped-def]
        super().reset(context)
        self.scales = ObservationScales.from_config(context.config)
        self.limit = 0.9 * context.config.grid.ramp_limit

    def act(self, obs: np.ndarray) -> np.ndarray:
        s = self.scales.decode_lower(obs)
        delta = s.p_wind - s.p_grid_prev
        assert self.scaling is not None
        power = float(np.sign(delta) * max(abs(delta) - self.limit, 0.0))
        return np.array([self.scaling.battery_action(power)], dtype=np.float32)


@pytest.fixture(scope="session")
def eval_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Real run folders of a battery controller and the no-battery plant on two test days."""
    root = tmp_path_factory.mktemp("runs")
    config = preset("realistic")
    source = DaySource(config, "test")
    days = [source.get(n) for n in ("low", "high")]
    plain = evaluate(config, days, lambda: Team(name="no-battery"))
    smooth = evaluate(config, days, lambda: Team(lower=RampSmoother(), name="smoother"))
    plain.baselines = {"no-battery": plain.per_day}
    smooth.baselines = {"no-battery": plain.per_day}
    write_run(root / "no-battery_1", plain)
    write_run(root / "smoother_1", smooth)
    return root


@pytest.fixture
def runs(eval_root: Path, tmp_path: Path) -> Path:
    """A private copy of the run folders that a test may edit."""
    return Path(shutil.copytree(eval_root, tmp_path / "runs"))


def write_progress(folder: Path, steps: np.ndarray, seed: int, eval_every: int = 2) -> None:
    """A progress.csv as SB3's CSV logger writes it: a header of every key, one row per dump, the
    cells of keys not recorded in that dump left empty (``eval/*`` only every ``eval_every`` dumps).

    Written by hand rather than through ``stable_baselines3.common.logger`` to keep torch's
    import out of these tests; the format was checked against files SB3 2.9 wrote.
    """
    rows = []
    for k, step in enumerate(steps):
        row = {
            "time/total_timesteps": int(step),
            "rollout/ep_rew_mean": float(step) / 100.0 + seed,
            "train/actor_loss": 1.0 / (1.0 + k) + 0.1 * seed,
        }
        if k % eval_every == 0:
            row["eval/mean_reward"] = float(step) / 50.0 + seed
        rows.append(row)
    folder.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(folder / "progress.csv", index=False, na_rep="")


@pytest.fixture
def logs(tmp_path: Path) -> Path:
    """Three seeds of ``pama`` logging at offset steps, two of ``ma`` with an evaluations.npz."""
    root = tmp_path / "logs"
    for seed in (1, 2, 3):
        write_progress(root / f"pama_{seed}", np.arange(100, 1100, 100) + 10 * seed, seed)
    for seed in (1, 2):
        folder = root / f"ma_{seed}"
        write_progress(folder, np.arange(100, 1100, 100), seed)
        np.savez(
            folder / "evaluations.npz",
            timesteps=np.array([200, 400, 600]),
            results=np.array([[1.0, 3.0], [2.0, 4.0], [5.0, 7.0]]) * seed,
            ep_lengths=np.full((3, 2), 1440),
        )
    return root


@pytest.fixture
def bilevel_log(tmp_path: Path) -> Path:
    """One bi-level run: an upper and a lower agent, each with its own progress.csv."""
    root = tmp_path / "bilevel_1"
    write_progress(root / "lower", np.arange(100, 600, 100), 0)
    write_progress(root / "upper", np.arange(20, 120, 20), 0)
    return root


@pytest.fixture
def train_root(tmp_path: Path) -> Path:
    """The layout ``wsis train`` writes: ``<algo>/<EnvName>_<N>/`` with ``logs/<agent>[_k]/``,
    a top ``evaluations.npz`` with the seed's metrics per day, ``<EnvName>/wsis_config.yml``."""
    root = tmp_path / "trainlogs"
    for algo in ("pama_ddpg", "ma_ddpg"):
        for seed in (1, 2):
            run = root / algo / f"sb3_wsis-WSISLower-v0_{seed}"
            write_progress(run / "logs" / "lower", np.arange(120, 720, 120), seed)
            write_progress(run / "logs" / "lower_1", np.arange(720, 1320, 120), seed)  # resumed
            write_progress(run / "logs" / "upper", np.arange(24, 264, 24), seed)
            days = np.array([[1.0, 3.0], [2.0, 4.0]]) * seed
            np.savez(
                run / "evaluations.npz",
                timesteps=np.array([600, 1200]),
                results=days,
                ep_lengths=np.full((2, 2), 120),
                FS=days * 10,
                total_profit=days * 100,
            )
            meta = run / "sb3_wsis-WSISLower-v0"
            meta.mkdir()
            (meta / "wsis_config.yml").write_text("name: realistic\n")
            (meta / "config.yml").write_text("!!python/object/apply:collections.OrderedDict\n- []\n")
    return root


def assert_png(path: Path) -> None:
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = mpimg.imread(path)
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200


def n_panels(fig: Figure) -> int:
    return len([ax for ax in fig.axes if ax.get_visible()])


# --------------------------------------------------------------------------- saving


def test_save_figure_writes_valid_files_atomically(tmp_path: Path) -> None:
    fig = plot_wind_profiles(synthetic_records())
    paths = save_figure(fig, tmp_path / "out" / "wind.v1", formats=("png", "pdf"))
    assert [p.name for p in paths] == ["wind.v1.png", "wind.v1.pdf"]
    assert_png(paths[0])
    assert paths[1].read_bytes()[:5] == b"%PDF-"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["wind.v1.pdf", "wind.v1.png"]
    assert save_figure(fig, tmp_path / "svg", "svg")[0].read_text().lstrip().startswith("<?xml")


def test_save_figure_rejects_unknown_format(tmp_path: Path) -> None:
    fig = plot_wind_profiles(synthetic_records(("a",)))
    with pytest.raises(PlotError, match=r"unknown figure format jpeg; choose from png, pdf, svg"):
        save_figure(fig, tmp_path / "x", "png,jpeg")
    assert not list(tmp_path.iterdir())


def test_colours_are_fixed_for_known_and_distinct_for_others() -> None:
    a = controller_colours(["PAMA-DDPG", "mpc", "alpha", "beta", "gamma"])
    b = controller_colours(["gamma", "pama_ddpg", "mpc", "beta", "alpha"])
    assert a["PAMA-DDPG"] == b["pama_ddpg"] == "#1f77b4"
    assert a["mpc"] == b["mpc"]
    assert len(set(a.values())) == 5
    assert controller_colours(["alpha"])["alpha"] == controller_colours(["alpha"])["alpha"]


# --------------------------------------------------------------------------- day and wind


def test_plot_day_whole_day_has_five_panels_with_units() -> None:
    records = synthetic_records()
    fig = plot_day(records, "gusty", ramp_limit=3.0, soc_limits=(0.1, 0.9), controller="x", preset="p")
    assert n_panels(fig) == 5
    for ax in fig.axes:
        assert "(" in ax.get_ylabel() and ")" in ax.get_ylabel()  # every axis names its unit
    assert fig.axes[-1].get_xlabel() == "time of day (h)"
    assert any(isinstance(c, PolyCollection) for c in fig.axes[1].collections)  # the ramp band
    gusty = records[records["day"] == "gusty"]
    vo = int((gusty["P_FG"] > 3.0 + 1e-6).sum())
    assert f"VO = {vo}" in fig.axes[2].get_title()
    assert "preset: p" in fig.get_suptitle()
    legend = [t.get_text() for t in fig.axes[3].get_legend().get_texts()]
    assert "requested" in legend  # requests differ from P_B in the synthetic records


def test_plot_day_window_in_minutes() -> None:
    fig = plot_day(synthetic_records(), "calm", start=600, minutes=100)
    assert fig.axes[-1].get_xlabel() == "minute of the day (min)"
    assert fig.axes[-1].get_xlim() == (599.5, 699.5)
    assert "minutes 600-699" in fig.get_suptitle()
    # A window running past the day's end is cut there.
    fig = plot_day(synthetic_records(minutes=200), "calm", start=150, minutes=100)
    assert "minutes 150-199" in fig.get_suptitle()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"day": "stormy"}, r"day 'stormy' is not in the records; the days are calm, gusty"),
        ({"day": "calm", "start": 2000}, r"start 2000 is after the day's last minute 1439"),
        ({"day": "calm", "start": -1}, r"start must be a minute of the day, 0 or more; got -1"),
        ({"day": "calm", "minutes": 0}, r"minutes must be 1 or more; got 0"),
    ],
)
def test_plot_day_bad_input(kwargs: dict, message: str) -> None:
    with pytest.raises(PlotError, match=message):
        plot_day(synthetic_records(), **kwargs)


def test_plot_day_missing_column() -> None:
    with pytest.raises(PlotError, match=r"the records lack the column\(s\) soc"):
        plot_day(synthetic_records().drop(columns="soc"), "calm")


@pytest.mark.parametrize(("days", "panels"), [(("a",), 1), (("a", "b", "c"), 3), (("a", "b", "c", "d"), 4)])
def test_wind_profiles_one_panel_per_day(days: tuple[str, ...], panels: int) -> None:
    records = synthetic_records(days)
    fig = plot_wind_profiles(records, preset="realistic")
    assert n_panels(fig) == panels
    assert all(ax.get_ylim()[1] >= records["wind_speed"].max() for ax in fig.axes)  # nothing clipped
    assert fig.axes[0].get_xlim() == (0.0, 24.0)
    assert "preset: realistic" in fig.get_suptitle()


def test_wind_profiles_of_chosen_days() -> None:
    fig = plot_wind_profiles(synthetic_records(("a", "b", "c")), days=["c", "a"])
    assert [ax.get_title().split(":")[0] for ax in fig.axes] == ["c", "a"]


# --------------------------------------------------------------------------- relative bars


def metrics_of(runs: Path) -> dict[str, dict]:
    return {
        p.name.split("_")[0]: json.loads((p / "metrics.json").read_text()) for p in sorted(runs.iterdir())
    }


def test_relative_bars_from_stored_ratios(eval_root: Path) -> None:
    metrics = metrics_of(eval_root)
    table = relative_table(metrics, "no-battery")
    stored = metrics["smoother"]["relative"]["no-battery"]
    assert list(table["smoother"]) == ["low", "high", "mean"]
    assert table["smoother"]["high"]["FS"] == pytest.approx(stored["high"]["FS"])
    assert table["smoother"]["mean"]["total_profit"] == pytest.approx(stored["mean"]["total_profit"])
    fig = plot_relative_bars(metrics, "no-battery")
    assert n_panels(fig) == 3
    assert all(ax.get_ylabel() == "ratio to no-battery" for ax in fig.axes)
    assert [t.get_text() for t in fig.axes[-1].get_xticklabels()] == ["low", "high", "mean"]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["no-battery", "smoother"]  # the baseline first
    # The line at 1 is drawn in every panel.
    assert all(any(list(line.get_ydata()) == [1.0, 1.0] for line in ax.lines) for ax in fig.axes)


def test_relative_computed_from_the_baseline_run(eval_root: Path) -> None:
    metrics = metrics_of(eval_root)
    stored = relative_table(metrics, "no-battery", ("total_profit", "FS"))
    for m in metrics.values():
        m["relative"] = {}
    computed = relative_table(metrics, "no-battery", ("total_profit", "FS"))
    for group in ("low", "high", "mean"):
        for metric in ("total_profit", "FS"):
            assert computed["smoother"][group][metric] == pytest.approx(stored["smoother"][group][metric])


def test_relative_undefined_ratio_is_marked_not_drawn() -> None:
    base = {"days": {"d": {"VO": 0, "FS": 2.0}}, "mean": {"VO": 0, "FS": 2.0}}
    other = {"days": {"d": {"VO": 3, "FS": 1.0}}, "mean": {"VO": 3, "FS": 1.0}}
    table = relative_table({"b": base, "o": other}, "b", ("FS", "VO"))
    assert table["o"]["d"]["FS"] == 0.5
    assert np.isnan(table["o"]["d"]["VO"])
    fig = plot_relative_bars({"b": base, "o": other}, "b", ("FS", "VO"))
    assert "n/a" in [t.get_text() for t in fig.axes[1].texts]


def test_relative_missing_baseline(eval_root: Path) -> None:
    with pytest.raises(
        PlotError, match=r"baseline 'mpc' is not available for 'no-battery'.*choose a baseline from"
    ):
        plot_relative_bars(metrics_of(eval_root), "mpc")


# --------------------------------------------------------------------------- learning curves


def test_aggregate_seeds_on_a_common_grid() -> None:
    a = (np.array([0.0, 10.0, 20.0]), np.array([0.0, 1.0, 2.0]))
    b = (np.array([5.0, 15.0, 25.0]), np.array([1.0, 3.0, 5.0]))
    curve = aggregate_seeds([a, b], "std")
    np.testing.assert_allclose(curve.steps, [5.0, 10.0, 15.0, 20.0])
    # a at 5, 10, 15, 20 is 0.5, 1, 1.5, 2; b is 1, 2, 3, 4.
    np.testing.assert_allclose(curve.mean, [0.75, 1.5, 2.25, 3.0])
    np.testing.assert_allclose(curve.high - curve.mean, [0.25, 0.5, 0.75, 1.0])
    spread = aggregate_seeds([a, b], "minmax")
    np.testing.assert_allclose(spread.low, [0.5, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(spread.high, [1.0, 2.0, 3.0, 4.0])
    assert curve.n_seeds == 2


def test_aggregate_seeds_bad_input() -> None:
    with pytest.raises(PlotError, match="do not overlap"):
        aggregate_seeds([(np.array([0.0, 1.0]), np.zeros(2)), (np.array([2.0, 3.0]), np.zeros(2))])
    with pytest.raises(PlotError, match=r"unknown band 'iqr'; choose from std, minmax"):
        aggregate_seeds([(np.array([0.0]), np.zeros(1))], "iqr")


def test_busiest_window_counts_ramps_above_the_limit_as_vo_does() -> None:
    p_fg = np.zeros(300)
    p_fg[150:160] = 4.0  # ten violations
    p_fg[20:40] = 3.0 + 1e-7  # on the limit within VO's tolerance: not violations
    assert busiest_window(p_fg, ramp_limit=3.0) == (60, 100)  # the earliest window holding all ten
    assert busiest_window(p_fg, ramp_limit=3.0, minutes=5) == (150, 5)
    assert busiest_window(p_fg[:40], ramp_limit=2.0) == (0, 40)  # cut to the day; a lower limit counts them


def test_mean_over_seeds_averages_each_day_then_the_days() -> None:
    seeds = [
        {"days": {"low": {"FS": 1.0, "VO": 2.0}, "high": {"FS": 3.0, "VO": 4.0}}},
        {"days": {"low": {"FS": 2.0, "VO": 2.0}, "high": {"FS": 6.0, "VO": 8.0}}},
    ]
    got = mean_over_seeds("pama_ddpg", "seed", seeds)
    assert got["days"] == {"low": {"FS": 1.5, "VO": 2.0}, "high": {"FS": 4.5, "VO": 6.0}}
    assert got["mean"] == {"FS": 3.0, "VO": 4.0}
    assert (got["controller"], got["preset"], got["relative"]) == ("pama_ddpg", "seed", {})


def test_checkpoint_curves_one_panel_per_key_with_the_seed_counts() -> None:
    steps = np.array([0.0, 4000.0, 8000.0])
    curve = SeedCurve(
        steps, np.array([1.0, 2.0, 3.0]), np.array([0.5, 1.5, 2.5]), np.array([1.5, 2.5, 3.5]), 3
    )
    curves = {"pama_ddpg": {"reward": curve, "profit": curve, "FS": curve}, "ma_ddpg": {"reward": curve}}
    fig = plot_checkpoint_curves(curves, "Checkpoints", preset="seed")
    reward, profit, fs = fig.axes
    assert [ax.get_ylabel() for ax in fig.axes] == ["reward ($)", "total profit ($)", "FS (MW)"]
    assert [line.get_label() for line in reward.get_lines()] == ["pama_ddpg (3 seeds)", "ma_ddpg (3 seeds)"]
    assert len(profit.get_lines()) == len(fs.get_lines()) == 1  # ma_ddpg has no profit curve
    np.testing.assert_array_equal(reward.get_lines()[0].get_ydata(), [1.0, 2.0, 3.0])
    assert sum(isinstance(c, PolyCollection) for c in reward.collections) == 2  # a band per method
    colours = controller_colours(curves)
    assert reward.get_lines()[1].get_color() == colours["ma_ddpg"]
    assert "Checkpoints" in fig.get_suptitle() and "seed" in fig.get_suptitle()


def test_progress_gaps_and_evaluations(logs: Path) -> None:
    log = load_training_log(logs / "ma_1")
    steps, values = log.series("eval/mean_reward")  # type: ignore[misc]
    np.testing.assert_allclose(steps, [100, 300, 500, 700, 900])  # every other dump
    table = read_evaluations(logs / "ma_1" / "evaluations.npz")
    np.testing.assert_allclose(table["eval/mean_reward"], [2.0, 3.0, 6.0])
    only_npz = logs / "zoo_1"
    only_npz.mkdir()
    shutil.copy(logs / "ma_1" / "evaluations.npz", only_npz)
    steps, values = load_training_log(only_npz).series("eval/mean_reward")  # type: ignore[misc]
    np.testing.assert_allclose(values, [2.0, 3.0, 6.0])


def test_learning_curves_mean_and_band(logs: Path) -> None:
    runs = {"pama": sorted(logs.glob("pama_*")), "ma": sorted(logs.glob("ma_*"))}
    fig = plot_learning_curves(runs, ["eval/mean_reward", "train/actor_loss"], band="std")
    assert n_panels(fig) == 2
    ax = fig.axes[0]
    # Units, and what a step is: minutes for the battery agent, f-minute decisions for the farm's.
    assert ax.get_xlabel() == "training steps (minutes; ddpg: f-minute decisions)"
    assert ax.get_ylabel() == "return (scaled $)"
    actor = next(a for a in fig.axes if "Actor loss" in a.get_title())
    assert actor.get_xlabel() in (
        "training minutes (battery-agent steps)",
        "farm-agent decisions (one every f minutes)",
        "training steps (minutes; ddpg: f-minute decisions)",
    )
    assert len(ax.lines) == 2 and len(ax.collections) == 2  # a mean and a band per method
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["pama (3 seeds)", "ma (2 seeds)"]
    assert "band: ±1 std" in fig.get_suptitle()
    # pama's seeds log at 110, 120, 130, ...: the common grid starts at the latest first step.
    assert ax.lines[0].get_xdata()[0] == 130


def test_learning_curves_one_panel_per_agent(bilevel_log: Path) -> None:
    fig = plot_learning_curves({"bilevel": [bilevel_log]}, "train/actor_loss", band="minmax")
    assert [ax.get_title() for ax in fig.axes] == ["lower agent: Actor loss", "upper agent: Actor loss"]
    assert len(fig.axes[0].collections) == 0  # one seed: no band


def test_wsis_train_layout(train_root: Path, tmp_path: Path) -> None:
    _, trains = discover([train_root])
    groups = training_groups(trains)
    assert {k: len(v) for k, v in groups.items()} == {"ma_ddpg": 2, "pama_ddpg": 2}  # the algorithm
    log = load_training_log(groups["pama_ddpg"][0])
    assert log.agents == ["", "lower", "upper"]
    assert log.preset == "realistic"
    steps, _ = log.series("train/actor_loss", "lower")  # type: ignore[misc]
    assert steps[0] == 120 and steps[-1] == 1200  # both sessions, in order
    np.testing.assert_allclose(log.series("eval/FS")[1], [20.0, 30.0])  # type: ignore[index]
    fig = plot_learning_curves(groups, ["eval/mean_reward", "eval/total_profit", "train/actor_loss"])
    titles = [ax.get_title() for ax in fig.axes]
    # The team's evaluation once (from evaluations.npz), not again from the lower agent's logger.
    assert titles == [
        "Evaluation return (mean over episodes)",
        "Evaluation total profit",
        "lower agent: Actor loss",
        "upper agent: Actor loss",
    ]
    assert "preset: realistic" in fig.get_suptitle()
    paths = plot_command([train_root], tmp_path / "figs", formats="png")
    assert [p.name for p in paths] == ["learning_curves.png"]
    assert_png(paths[0])


def test_learning_curves_missing_column(logs: Path) -> None:
    with pytest.raises(PlotError, match=r"no training log has the column\(s\) train/physics_loss; they have"):
        plot_learning_curves({"pama": [logs / "pama_1"]}, "train/physics_loss")


# --------------------------------------------------------------------------- loaders and grouping


def test_discover_and_group(logs: Path, runs: Path, bilevel_log: Path) -> None:
    evals, trains = discover([runs, logs, bilevel_log])
    assert [p.name for p in evals] == ["no-battery_1", "smoother_1"]
    assert [p.name for p in trains] == ["ma_1", "ma_2", "pama_1", "pama_2", "pama_3", "bilevel_1"]
    groups = training_groups(trains)
    assert {k: len(v) for k, v in groups.items()} == {"ma": 2, "pama": 3, "bilevel": 1}
    assert list(training_groups([Path("a/pama/seed_1"), Path("a/pama/seed_2")])) == ["pama"]
    assert list(training_groups([Path("x/PPO_1"), Path("y/PPO_1")])) == ["x/PPO", "y/PPO"]


def test_labels_tell_twins_apart(runs: Path) -> None:
    twin = runs / "twin"
    shutil.copytree(runs / "smoother_1", twin)
    data = json.loads((twin / "metrics.json").read_text())
    data["preset"] = "no-wake"
    (twin / "metrics.json").write_text(json.dumps(data))
    loaded = [load_evaluation_run(p) for p in (runs / "smoother_1", twin, runs / "no-battery_1")]
    assert evaluation_labels(loaded) == ["smoother (realistic)", "smoother (no-wake)", "no-battery"]
    run = loaded[0]
    assert run.ramp_limit == 3.0
    assert run.soc_limits == pytest.approx((0.1, 0.9))


# --------------------------------------------------------------------------- the command


def test_command_auto_on_evaluation_runs(runs: Path, tmp_path: Path) -> None:
    out = tmp_path / "figs"
    paths = plot_command([runs], out, baseline="no-battery", formats="png")
    names = sorted(p.name for p in paths)
    assert names == sorted(
        [f"day_{c}_{d}.png" for c in ("no-battery", "smoother") for d in ("low", "high")]
        + ["wind_profiles.png", "relative_no-battery.png"]
    )
    for path in paths:
        assert_png(path)
    assert not [p for p in out.iterdir() if p.suffix == ".tmp" or p.name.startswith(".")]


def test_command_day_window_from_a_real_run(runs: Path, tmp_path: Path) -> None:
    paths = plot_command(
        [runs / "smoother_1" / "records.csv"], tmp_path, kind="day", day="high", start=600, minutes=100
    )
    assert [p.name for p in paths] == ["day_smoother_high_m600-699.png", "day_smoother_high_m600-699.pdf"]
    assert_png(paths[0])
    run = load_evaluation_run(runs / "smoother_1")
    fig = plot_day(run.records, "high", 600, 100, ramp_limit=run.ramp_limit, preset=run.preset)
    assert n_panels(fig) == 5
    assert np.any(fig.axes[3].collections[0].get_paths()[0].vertices[:, 1] != 0)  # the battery acts


def test_command_relative_computes_from_baseline_folder(runs: Path, tmp_path: Path) -> None:
    # The smoother's metrics.json knows no 'smoother' baseline, but that run is an input.
    paths = plot_command([runs], tmp_path, kind="relative", baseline="smoother", formats="png")
    assert [p.name for p in paths] == ["relative_smoother.png"]
    assert_png(paths[0])


def test_command_auto_on_training_logs(logs: Path, tmp_path: Path) -> None:
    paths = plot_command([logs], tmp_path, formats="png")
    assert [p.name for p in paths] == ["learning_curves.png"]
    assert_png(paths[0])
    paths = plot_command([logs / "pama_1", logs / "pama_2"], tmp_path, kind="learning", y="eval/mean_reward")
    assert [p.suffix for p in paths] == [".png", ".pdf"]


def test_command_single_run_without_baseline_still_plots(runs: Path, tmp_path: Path) -> None:
    # One run and the default baseline 'mpc' it does not know: the day and wind figures only.
    paths = plot_command([runs / "smoother_1"], tmp_path, day="low", formats="png")
    assert sorted(p.name for p in paths) == ["day_smoother_low.png", "wind_profiles.png"]


@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        (["missing"], {}, r"missing does not exist; pass an evaluation run folder or a training log folder"),
        (
            ["runs"],
            {"kind": "bars"},
            r"unknown plot kind 'bars'; choose from auto, day, wind, relative, learning",
        ),
        (["empty"], {}, r"nothing to plot in .*empty: no records.csv or metrics.json"),
        (["runs"], {"day": "stormy"}, r"day 'stormy' is not in the records; the days are low, high"),
        (["runs"], {"kind": "relative"}, r"baseline 'mpc' is not available"),
        (["runs"], {"baseline": "oracle"}, r"baseline 'oracle' is not available"),
        (["runs"], {"formats": "png,gif"}, r"unknown figure format gif"),
        (["runs"], {"kind": "learning"}, r"learning curves need training log folders"),
        (["runs"], {"kind": "day", "start": 5000}, r"start 5000 is after the day's last minute 1439"),
        (["note"], {}, r"note.txt is not a folder nor one of records.csv"),
        ([], {}, r"no path given"),
        (["runs"], {"out": "note"}, r"the output .*note.txt is a file; pass a folder"),
    ],
)
def test_command_user_errors(runs: Path, tmp_path: Path, args: list[str], kwargs: dict, message: str) -> None:
    (tmp_path / "empty").mkdir()
    (tmp_path / "note.txt").write_text("hello")
    where = {"runs": runs, "empty": tmp_path / "empty", "note": tmp_path / "note.txt"}
    paths = [where.get(a, tmp_path / a) for a in args]
    out = where[kwargs.pop("out")] if "out" in kwargs else tmp_path / "out"
    with pytest.raises(UserError, match=message):
        plot_command(paths, out, **kwargs)
    # Checked before drawing: a mistake leaves no partial set of figures.
    assert not (tmp_path / "out").exists()


def test_command_bad_files_are_user_errors(runs: Path, tmp_path: Path) -> None:
    (runs / "smoother_1" / "metrics.json").write_text("{not json")
    with pytest.raises(UserError, match=r"metrics.json is not a readable JSON file"):
        plot_command([runs], tmp_path)
    broken = tmp_path / "broken_1"
    broken.mkdir()
    (broken / "evaluations.npz").write_bytes(b"not a zip")
    with pytest.raises(UserError, match=r"evaluations.npz is not a readable evaluations.npz"):
        plot_command([broken], tmp_path)


def test_a_single_seed_is_not_called_a_mean_over_seeds(logs: Path) -> None:
    fig = plot_learning_curves({"pama": sorted(logs.glob("pama_*"))[:1]}, ["eval/mean_reward"])
    texts = (
        " ".join(t.get_text() for t in fig.texts) + " " + (fig._suptitle.get_text() if fig._suptitle else "")
    )
    assert "one seed per method: no band" in texts and "mean over seeds" not in texts
