"""``wsis tune``: studies that resume, prune on the validation evaluations, are shared by processes
on SQLite and on a real PostgreSQL server, survive a kill, and write a config ``wsis train`` takes.

Trials are the quick configs with tiny budgets (``-n 60``: two validation evaluations of one
2-hour validation day) and ``learning_starts: 20`` so that the agents learn something and
trials differ.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import optuna
import pytest
import yaml

from sb3_wsis.cli import main
from sb3_wsis.controllers.base import Team
from sb3_wsis.controllers.smoothing import RampLimiterLower
from sb3_wsis.envs.base import resolve_config
from sb3_wsis.hierarchical.evaluation import EvaluationResult, ValidationEvaluator
from sb3_wsis.training import load_experiment
from sb3_wsis.training.search_space import SPACES, markdown_table, sample
from sb3_wsis.training.tuning import TuneSettings, plan_study, trial_seed
from sb3_wsis.training.tuning_trials import trial_entry, validation_score

REPO = Path(__file__).resolve().parents[1]
ZOO = REPO / "zoo_configs"
FINISHED = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)


def tune_args(tmp: Path, config: str = "pama_ddpg_quick", *extra: str, budget: int = 60) -> list[str]:
    """A tiny study's flags: its budget, two evaluations, one random startup trial."""
    return [
        "tune",
        "--config",
        str(ZOO / f"{config}.yml"),
        "-n",
        str(budget),
        "--n-evaluations",
        "2",
        "--n-startup-trials",
        "1",
        "--log-folder",
        str(tmp),
        "--no-progress",
        *extra,
        "-params",
        "learning_starts:20",
    ]


def load(tmp: Path, name: str = "pama_ddpg_quick", storage: str | None = None) -> optuna.Study:
    url = storage or f"sqlite:///{tmp / 'study.db'}"
    return optuna.load_study(study_name=name, storage=url)


def subprocess_env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO), "COLUMNS": "200"}


def start(argv: list[str]) -> subprocess.Popen[str]:
    """``wsis`` in its own process, as a second machine or terminal would run it."""
    return subprocess.Popen(
        [sys.executable, "-m", "sb3_wsis.cli", *argv],
        env=subprocess_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def finish(procs: list[subprocess.Popen[str]], timeout: float = 300) -> list[str]:
    outs = []
    try:
        for proc in procs:
            out, _ = proc.communicate(timeout=timeout)
            outs.append(out)
            assert proc.returncode == 0, out
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
    return outs


def check_recorded_once(study: optuna.Study, folder: Path) -> list[optuna.trial.FrozenTrial]:
    """Every trial once: numbers 0..n-1, one run folder each, holding the trial's values."""
    trials = study.get_trials()
    assert [t.number for t in trials] == list(range(len(trials)))
    runs = sorted(folder.glob("trial_*/*/*/evaluations.npz"))
    finished = [t for t in trials if t.state in FINISHED]
    assert len(runs) == len(finished)
    for t in finished:
        (run,) = (folder / f"trial_{t.number:04d}").glob("*/*_1")
        assert t.user_attrs["run"] == str(run)
        saved = yaml.safe_load((run / "sb3_wsis-WSISLower-v0" / "config.yml").read_text())
        (entry,) = saved.values()
        assert entry["learning_rate"] == t.params["learning_rate"]
        assert entry["batch_size"] == t.params["batch_size"]
    assert len({tuple(sorted(t.params.items())) for t in finished}) == len(finished), "a trial repeated"
    return trials


def test_a_resumed_study_continues_as_an_uninterrupted_one_and_its_best_config_trains(tmp_path: Path) -> None:
    resumed, straight = tmp_path / "resumed", tmp_path / "straight"
    for _ in range(2):  # the same command twice: the study grows by one trial each time
        assert main(tune_args(resumed, "pama_ddpg_quick", "--n-trials", "1")) == 0
    assert main(tune_args(straight, "pama_ddpg_quick", "--n-trials", "2")) == 0
    a = check_recorded_once(load(resumed), resumed / "pama_ddpg_quick")
    b = check_recorded_once(load(straight), straight / "pama_ddpg_quick")
    assert len(a) == len(b) == 2
    # Same seed, same trials: the second was sampled from the first's result either way.
    assert [(t.params, t.state, t.value) for t in a] == [(t.params, t.state, t.value) for t in b]
    assert a[0].params != a[1].params
    # best.yml is the best complete trial on the base config, and wsis train takes it as it is.
    best_path = resumed / "pama_ddpg_quick" / "best.yml"
    best = max((t for t in a if t.state == optuna.trial.TrialState.COMPLETE), key=lambda t: t.value)
    assert f"trial {best.number} of 2 finished" in best_path.read_text()
    exp = load_experiment(best_path)
    lower = exp.agents["lower"].model_kwargs
    assert exp.algo == "pama_ddpg" and exp.n_timesteps == 1200  # the base config's budget
    assert lower["learning_rate"] == best.params["learning_rate"]
    assert lower["omega_f"] == best.params["lower.omega_f"]
    assert exp.config.reward.beta1 == best.params["env_kwargs.config_overrides.reward.beta1"]
    assert exp.config.episode.minutes == 120 and lower["learning_starts"] == 20
    out = tmp_path / "train"
    assert (
        main(["train", "--config", str(best_path), "-n", "30", "--log-folder", str(out), "--no-progress"])
        == 0
    )
    assert (out / "pama_ddpg" / "sb3_wsis-WSISLower-v0_1" / "sb3_wsis-WSISLower-v0.zip").is_file()


def test_trials_report_their_validation_evaluations_and_the_median_pruner_prunes_on_them(
    tmp_path: Path,
) -> None:
    assert main(tune_args(tmp_path, "pama_ddpg_quick", "--n-trials", "4", "--pruner", "median")) == 0
    study = load(tmp_path)
    trials = check_recorded_once(study, tmp_path / "pama_ddpg_quick")
    plan = plan_study(TuneSettings(config=ZOO / "pama_ddpg_quick.yml", log_folder=tmp_path))
    weights = plan.weights
    pruned = [t for t in trials if t.state == optuna.trial.TrialState.PRUNED]
    assert pruned, "no trial was pruned"
    # Trial 0 is the base config itself: the same evaluations as wsis train gives it.
    assert trials[0].user_attrs["base"] and trials[0].params == plan.base_values
    own = tmp_path / "own"
    run_keys = ["eval_freq:30", "save_freq:0", "save_replay_buffer:false", "keep_checkpoints:1"]
    train = ["train", "-c", str(ZOO / "pama_ddpg_quick.yml"), "-n", "60", "--log-folder", str(own)]
    assert main([*train, "--no-progress", "-params", "learning_starts:20", *run_keys]) == 0
    base_run = np.load(own / "pama_ddpg" / "sb3_wsis-WSISLower-v0_1" / "evaluations.npz")
    trial_run = np.load(Path(trials[0].user_attrs["run"]) / "evaluations.npz")
    assert np.array_equal(base_run["results"], trial_run["results"])
    for t in trials:
        # The intermediate values are the run's validation evaluations, at the base weights.
        evaluations = np.load(Path(t.user_attrs["run"]) / "evaluations.npz")
        steps = (evaluations["timesteps"] // 30).tolist()
        assert sorted(t.intermediate_values) == steps  # nothing evaluated after a pruning
        for i, step in enumerate(steps):
            result = EvaluationResult(
                int(evaluations["timesteps"][i]),
                evaluations["results"][i].tolist(),
                evaluations["ep_lengths"][i].tolist(),
                {k: evaluations[k][i].tolist() for k in ("total_profit", "P_VG_sum", "G_L_sum")},
            )
            assert t.intermediate_values[step] == pytest.approx(validation_score(result, weights))
        # Optuna's median rule, replayed: prune at the first evaluation whose best so far is below
        # the median of the trials completed before this one, at that evaluation.
        done = [u for u in trials if u.number < t.number and u.state == optuna.trial.TrialState.COMPLETE]
        expected = None
        if done:
            for step in steps:
                median = np.median([u.intermediate_values[step] for u in done])
                if max(t.intermediate_values[s] for s in steps if s <= step) < median:
                    expected = step
                    break
        assert (t.state == optuna.trial.TrialState.PRUNED) == (expected is not None), t.number
        if expected is not None:
            assert max(t.intermediate_values) == expected
        else:
            # Complete: every evaluation ran, and the value is that of the kept best model (the
            # first best of the trial's own rewards).
            assert steps == [1, 2]
            kept = int(np.argmax(evaluations["results"].mean(axis=1)))
            assert t.value == t.intermediate_values[steps[kept]]


@pytest.mark.parametrize(
    ("algo", "sampler", "pruner"),
    [("ddpg", "qmc", "none"), ("ma_ddpg", "gp", "halving"), ("pama_ddpg_plus", "random", "median")],
)
def test_every_learned_method_tunes_and_its_best_config_trains(
    algo: str, sampler: str, pruner: str, tmp_path: Path
) -> None:
    budget = 24 if algo == "ddpg" else 60  # ddpg's steps are 5-minute decisions
    flags = ["--n-trials", "2", "--sampler", sampler, "--pruner", pruner]
    assert main(tune_args(tmp_path, f"{algo}_quick", *flags, budget=budget)) == 0
    base, sampled = load(tmp_path, f"{algo}_quick").get_trials()
    assert base.user_attrs["base"] and "base" not in sampled.user_attrs
    for trial in (base, sampled):
        assert trial.state in FINISHED
        assert sorted(trial.params) == sorted(d.key for d in SPACES[algo])
        assert all(d.contains(trial.params[d.key]) for d in SPACES[algo])
    assert base.params != sampled.params and len(base.intermediate_values) == 2
    best = tmp_path / f"{algo}_quick" / "best.yml"
    winner = max(
        (t for t in (base, sampled) if t.state == optuna.trial.TrialState.COMPLETE), key=lambda t: t.value
    )
    for agent in load_experiment(best).agents.values():
        assert agent.model_kwargs["batch_size"] == winner.params["batch_size"]
        assert agent.noise_std == winner.params["noise_std"]
    out = tmp_path / "train"
    assert main(["train", "--config", str(best), "-n", "12", "--log-folder", str(out), "--no-progress"]) == 0


def test_two_commands_one_with_two_workers_share_a_sqlite_study_and_record_every_trial_once(
    tmp_path: Path,
) -> None:
    argv = tune_args(tmp_path, "pama_ddpg_quick", "--n-trials", "2")
    other = start([*argv, "--n-jobs", "2"])  # a command of two worker processes ...
    assert main(argv) == 0  # ... and this one, at the same time
    (out,) = finish([other])
    study = load(tmp_path)
    trials = check_recorded_once(study, tmp_path / "pama_ddpg_quick")
    assert len(trials) == 4 and all(t.state in FINISHED for t in trials)
    commands = {t.user_attrs["command"] for t in trials}
    assert len(commands) == 2 and "trial" in out
    assert sum(bool(t.user_attrs.get("base")) for t in trials) == 1


@pytest.fixture(scope="module")
def postgres_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A PostgreSQL server of its own (pgserver's binaries), on a Unix socket in a temporary folder."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # platformdirs: no XDG_RUNTIME_DIR in a container
        import pgserver

        server = pgserver.get_server(tmp_path_factory.mktemp("postgres") / "data", cleanup_mode="delete")
    try:
        yield server.get_uri()
    finally:
        server.cleanup()


def test_two_processes_share_a_postgresql_study_up_to_its_total(tmp_path: Path, postgres_url: str) -> None:
    argv = tune_args(
        tmp_path,
        "pama_ddpg_quick",
        "--n-trials",
        "3",
        "--max-total-trials",
        "3",
        "--storage",
        postgres_url,
        "--study-name",
        "shared",
    )
    finish([start(argv), start(argv)])
    study = load(tmp_path, "shared", postgres_url)
    trials = check_recorded_once(study, tmp_path / "shared")
    assert sum(t.state in FINISHED for t in trials) == 3
    # A trial that raced past the total ends at once, untrained and said so.
    assert all(t.user_attrs.get("surplus") for t in trials if t.state not in FINISHED)
    assert (tmp_path / "shared" / "best.yml").is_file()


def wait_for_training(folder: Path, proc: subprocess.Popen[str], timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not list(folder.glob("*/*/logs")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert list(folder.glob("*/*/logs")), "the trial did not start training"
    time.sleep(0.3)


def test_a_stopped_or_killed_trial_is_failed_and_run_again_with_its_values(tmp_path: Path) -> None:
    argv = tune_args(tmp_path, "pama_ddpg_quick", "--n-trials", "3", "--heartbeat-interval", "1", budget=1200)
    folder = tmp_path / "pama_ddpg_quick"
    # SIGTERM: the trial stops at its next step, fails, and is queued again at once.
    proc = start(argv)
    wait_for_training(folder / "trial_0000", proc)
    proc.send_signal(signal.SIGTERM)
    (out,) = finish([proc])
    assert "queued again" in out
    states = [t.state for t in load(tmp_path).get_trials()]
    assert states == [optuna.trial.TrialState.FAIL, optuna.trial.TrialState.WAITING]
    # SIGKILL: no goodbye; the trial keeps "running" until its heartbeat is stale.
    proc = start(argv)
    wait_for_training(folder / "trial_0001", proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert load(tmp_path).get_trials()[1].state == optuna.trial.TrialState.RUNNING
    time.sleep(3)  # twice the heartbeat interval
    short = tune_args(tmp_path, "pama_ddpg_quick", "--n-trials", "1", "--heartbeat-interval", "1", budget=60)
    # A different budget is another problem: refused, the study untouched.
    assert main(short) == 2
    again = tune_args(
        tmp_path, "pama_ddpg_quick", "--n-trials", "1", "--heartbeat-interval", "1", budget=1200
    )
    assert main(again) == 0
    trials = load(tmp_path).get_trials()
    assert [t.state for t in trials] == [
        optuna.trial.TrialState.FAIL,
        optuna.trial.TrialState.FAIL,
        optuna.trial.TrialState.COMPLETE,
    ]
    assert trials[2].system_attrs["retry_history"] == [0, 1]
    assert trials[0].params == trials[1].params == trials[2].params


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--sampler", "annealing"], "--sampler 'annealing': unknown; allowed: tpe, random, qmc, gp"),
        (["--pruner", "hyperband"], "--pruner 'hyperband': unknown; allowed: median, halving, none"),
        (["--storage", "not a url"], "--storage 'not a url': not a database URL"),
        (["--storage", "nosuchdb://host/x"], "no database dialect 'nosuchdb'"),
        (
            ["--storage", "sqlite:////nonexistent/folder/x.db"],
            "the folder of the database file does not exist",
        ),
        (["--storage", "postgresql://nobody@127.0.0.1:9/none"], "cannot open it"),
        (["--n-jobs", "0"], "--n-jobs: must be an integer >= 1"),
        (["-params", "learning_rat:0.1"], "did you mean 'learning_rate'"),
    ],
)
def test_bad_flags_are_one_line_and_exit_2(
    extra: list[str], fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*tune_args(tmp_path, "pama_ddpg_quick", "--n-trials", "0"), *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and fragment in err, err


def test_an_unknown_config_and_another_problem_in_a_study_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = tune_args(tmp_path, "pama_ddpg_quick", "--n-trials", "0")
    assert main(["tune", "--config", str(tmp_path / "nope.yml")]) == 2
    assert "--config" in capsys.readouterr().err
    assert main(args) == 0  # --n-trials 0 creates the study, trains nothing
    capsys.readouterr()
    other = tune_args(tmp_path, "pama_ddpg_plus_quick", "--n-trials", "0", "--study-name", "pama_ddpg_quick")
    assert main(other) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "searches another problem" in err and "algo" in err


@pytest.mark.parametrize("algo", list(SPACES))
def test_the_search_space_gives_configs_that_parse(algo: str, tmp_path: Path) -> None:
    plan = plan_study(TuneSettings(config=ZOO / f"{algo}_quick.yml", log_folder=tmp_path))
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3), direction="maximize")
    for _ in range(15):
        trial = study.ask()
        values = sample(trial, algo)
        exp = load_experiment(None, entry=trial_entry(plan, values))
        assert exp.algo == algo
        for dim in SPACES[algo]:
            value = values[dim.key]
            if dim.kind == "categorical":
                assert value in dim.choices
            else:
                assert dim.low <= value <= dim.high
        study.tell(trial, 0.0)
    if algo == "pama_ddpg_plus":
        lower = exp.agents["lower"]
        assert (
            lower.residual.base == "ramp-limiter" and lower.residual.scale == values["lower.residual.scale"]
        )


def test_the_docs_show_the_search_space_of_the_code() -> None:
    assert markdown_table() in (REPO / "docs" / "tuning.md").read_text()


def test_processes_started_alike_seed_their_trials_apart() -> None:
    seeds = {trial_seed(0, n) for n in range(100)}
    assert len(seeds) == 100 and trial_seed(0, 5) == trial_seed(0, 5) != trial_seed(1, 5)


def test_an_evaluation_scores_at_other_penalty_weights() -> None:
    cfg = resolve_config("realistic", {"episode.minutes": 120})
    result = ValidationEvaluator(cfg, 2).evaluate(Team(lower=RampLimiterLower(), name="ramp"), 0)
    own = result.objective_with(cfg.reward.beta1, cfg.reward.beta2)
    assert own == pytest.approx(result.metrics["objective"])
    assert result.metrics["P_VG_sum"][0] > 0
    lighter = result.objective_with(0.0, 0.0)
    assert lighter == pytest.approx(result.metrics["total_profit"])
