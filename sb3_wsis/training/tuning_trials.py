"""The trials of ``wsis tune``: one trial's training, a worker's loop, the best trial's config.

- :class:`Objective` is one trial: the method's values sampled (:mod:`~sb3_wsis.training.search_space`),
  the base config with them written to ``trial_<number>/config.yml``, ``wsis train`` run on it
  with a :class:`ValidationReporter` as its callback, which reports every validation evaluation
  to Optuna and stops the training when the pruner says so;
- :func:`run_worker` runs trials until the command's budget (:class:`TrialBudget`, shared by
  its worker processes), the study's cap, a signal, or :data:`MAX_FAILURES` failures in a row;
- :func:`write_best_config` writes the best trial as a zoo config ``wsis train`` takes as it is.
"""

from __future__ import annotations

import copy
import shlex
import socket
import threading
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import yaml
from optuna.storages import RetryHeartbeatStaleTrialCallback
from optuna.study import Study
from optuna.trial import FrozenTrial, TrialState
from stable_baselines3.common.callbacks import BaseCallback

from sb3_wsis.common.io import atomic_write_text
from sb3_wsis.hierarchical.base_trainer import BaseTrainer
from sb3_wsis.hierarchical.evaluation import EvaluationResult
from sb3_wsis.hierarchical.signals import GracefulStop
from sb3_wsis.training.run import train
from sb3_wsis.training.search_space import sample
from sb3_wsis.training.tuning import MAX_RETRY, Plan, open_storage, open_study, quiet_optuna, shown_url
from sb3_wsis.training.zoo import set_override

#: A process stops after this many trials in a row failed by an error.
MAX_FAILURES = 3
#: Trial states that count towards ``--max-total-trials`` (finished, or going to be).
COUNTED = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING, TrialState.WAITING)


class TrialError(Exception):
    """A trial's training failed (the trial is recorded as failed; the study goes on)."""


class Surplus(Exception):
    """A trial started past ``--max-total-trials`` (recorded as failed, nothing trained)."""


class Interrupted(Exception):
    """Ctrl-C or SIGTERM stopped the trial's training (recorded as failed and queued again)."""


def validation_score(result: EvaluationResult, weights: tuple[float, float]) -> float:
    """An evaluation's score: its mean objective over the days ($) at the penalty ``weights``."""
    return float(np.mean(result.objective_with(*weights)))


class SlotBoard:
    """What each local worker trains now: ``(trial number, steps)`` per slot, for the display.

    :param array: shared integers, two per slot (a ``multiprocessing`` array, or a list in one
        process).
    """

    def __init__(self, array: Any) -> None:
        self.array = array

    @property
    def slots(self) -> int:
        """How many workers."""
        return len(self.array) // 2

    def set(self, slot: int, number: int, steps: int) -> None:
        """Worker ``slot`` trains trial ``number`` and has done ``steps``."""
        self.array[2 * slot], self.array[2 * slot + 1] = number, steps

    def clear(self, slot: int) -> None:
        """Worker ``slot`` trains nothing."""
        self.set(slot, -1, 0)

    def get(self, slot: int) -> tuple[int, int]:
        """``(trial number or -1, steps)`` of worker ``slot``."""
        return int(self.array[2 * slot]), int(self.array[2 * slot + 1])


class ValidationReporter(BaseCallback):
    """Reports each validation evaluation of a trial's training to Optuna, and prunes.

    Runs as the trainer's SB3 callback, after each step's evaluation (if any) is in the
    trainer's history; ``on_step()`` returns ``False`` to stop the training when the pruner
    says so. The step Optuna sees is the evaluation's index (``timesteps // eval_freq``; 0 is an
    evaluation before training), as rl-zoo3 reports them.

    :param trainer: the trial's trainer.
    :param trial: the Optuna trial.
    :param eval_freq: the trainer's evaluation period.
    :param weights: the penalty weights of the score (:func:`validation_score`).
    :param board: where the step count is shown.
    :param slot: this worker's slot on the board.
    """

    def __init__(
        self,
        trainer: BaseTrainer,
        trial: optuna.Trial,
        eval_freq: int,
        weights: tuple[float, float],
        board: SlotBoard,
        slot: int,
    ) -> None:
        super().__init__()
        self.trainer = trainer
        self.trial = trial
        self.eval_freq = eval_freq
        self.weights = weights
        self.board = board
        self.slot = slot
        self.best: float | None = None
        self.pruned_at: int | None = None
        self._seen = 0

    def _on_step(self) -> bool:
        history = self.trainer.evaluator.history
        while self._seen < len(history):
            result = history[self._seen]
            self._seen += 1
            score = validation_score(result, self.weights)
            step = result.timesteps // self.eval_freq
            self.trial.report(score, step)
            if result.is_best:
                self.best = score
            if self.trial.should_prune():
                self.pruned_at = step
                return False
        self.board.set(self.slot, self.trial.number, self.num_timesteps)
        return True


def trial_entry(plan: Plan, values: Mapping[str, Any]) -> dict[str, Any]:
    """The base entry with a trial's values, as ``-params`` would set them (run keys untouched).

    A shared key reaches both agents: an agent's own value of it in its section is dropped.
    """
    entry = copy.deepcopy(plan.entry)
    for key, value in values.items():
        if "." not in key:
            for role in ("upper", "lower"):
                section = entry.get(role)
                if isinstance(section, dict):
                    section.pop(key, None)
        set_override(entry, key, value)
    return entry


def _earlier(study: Study, number: int) -> int:
    """Trials numbered below ``number`` that are finished or will be."""
    return sum(1 for t in study.get_trials(deepcopy=False, states=COUNTED) if t.number < number)


class Objective:
    """One trial: sample, write its config, train, return the validation score.

    :param plan: the study's plan.
    :param board: the local workers' board.
    :param slot: this worker's slot.
    """

    def __init__(self, plan: Plan, board: SlotBoard, slot: int) -> None:
        self.plan = plan
        self.board = board
        self.slot = slot
        self.last: int | None = None

    def forget(self) -> None:
        """No trial yet: the next ``study.optimize`` call sets :attr:`last` when its trial begins."""
        self.last = None

    def __call__(self, trial: optuna.Trial) -> float:
        plan = self.plan
        self.last = trial.number
        cap = plan.settings.max_total_trials
        if cap is not None and _earlier(trial.study, trial.number) >= cap:
            trial.set_user_attr("surplus", True)
            raise Surplus(f"the study has its {cap} trials")
        values = sample(trial, plan.algo)
        folder = plan.trial_folder(trial.number)
        entry = trial_entry(plan, values)
        entry.update(
            n_timesteps=plan.budget,
            eval_freq=plan.eval_freq,
            save_freq=0,
            save_replay_buffer=False,
            keep_checkpoints=1,
        )
        config = folder / "config.yml"
        atomic_write_text(config, zoo_config_text(plan.env_id, entry))
        trial.set_user_attr("host", socket.gethostname())
        trial.set_user_attr("folder", str(folder.resolve()))
        trial.set_user_attr("command", plan.command_id)
        reporter: list[ValidationReporter] = []

        def make_callback(trainer: BaseTrainer) -> BaseCallback:
            reporter.append(
                ValidationReporter(trainer, trial, plan.eval_freq, plan.weights, self.board, self.slot)
            )
            return reporter[0]

        self.board.set(self.slot, trial.number, 0)
        try:
            run = train(
                config_path=config,
                n_timesteps=plan.budget,
                seed=plan.settings.seed,
                log_folder=folder,
                progress=False,
                make_callback=make_callback,
            )
        except Exception as exc:  # the trial failed; the study goes on (a diverged run, a bug)
            message = " ".join(f"{type(exc).__name__}: {exc}".split())[:500]
            trial.set_user_attr("error", message)
            raise TrialError(message) from exc
        finally:
            self.board.clear(self.slot)
        trial.set_user_attr("run", str(Path(run).resolve()))
        report = reporter[0]
        if report.trainer.interrupted:
            raise Interrupted("stopped by a signal")
        if report.pruned_at is not None:
            raise optuna.TrialPruned(f"at evaluation {report.pruned_at}")
        if report.best is None:
            trial.set_user_attr("error", "no validation evaluation")
            raise TrialError("no validation evaluation")
        return report.best


# -- a worker ------------------------------------------------------------------------------------
class _LocalCount:
    """A ``multiprocessing.Value`` for one process: a number and a thread lock."""

    def __init__(self, value: int) -> None:
        self.value = value
        self._lock = threading.Lock()

    def get_lock(self) -> threading.Lock:
        return self._lock


class TrialBudget:
    """The trials a command may still start, shared by its workers.

    :param value: a shared integer (``multiprocessing`` ``Value``) holding the trials left.
    """

    def __init__(self, value: Any) -> None:
        self.value = value

    @classmethod
    def local(cls, trials: int) -> TrialBudget:
        """A budget for one process (no semaphore to leak when the process is killed)."""
        return cls(_LocalCount(trials))

    def claim(self) -> bool:
        """Take one trial; ``False`` when none is left."""
        with self.value.get_lock():
            if self.value.value <= 0:
                return False
            self.value.value -= 1
            return True

    def give_back(self) -> None:
        """Return a claimed trial that was not started."""
        with self.value.get_lock():
            self.value.value += 1


@dataclass
class WorkerResult:
    """How a worker ended.

    :param status: 0 done, 1 too many failed trials, 2 a user error, 130 stopped by a signal.
    :param message: what to tell the user (empty when done).
    """

    status: int = 0
    message: str = ""


def _frozen(study: Study, number: int) -> FrozenTrial:
    return next(t for t in study.get_trials(deepcopy=False) if t.number == number)


def _counted(study: Study) -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        # A killed process's trial counts as running until its heartbeat is judged stale.
        optuna.storages.fail_stale_trials(study)
    return len(study.get_trials(deepcopy=False, states=COUNTED))


def run_worker(plan: Plan, board: SlotBoard, slot: int, budget: TrialBudget) -> WorkerResult:
    """Run trials until the command's budget, the study's cap, a signal or repeated failures.

    :param plan: the study's plan (the study exists).
    :param board: the local workers' board.
    :param slot: this worker's slot.
    :param budget: the command's remaining trials.
    """
    settings = plan.settings
    with quiet_optuna():
        storage = open_storage(plan.storage, settings.heartbeat_interval)
        study = open_study(plan, storage, create=False)
        objective = Objective(plan, board, slot)
        failures = 0
        retry = RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)
        with GracefulStop() as stop:
            while not stop.requested and budget.claim():
                cap = settings.max_total_trials
                if cap is not None and _counted(study) >= cap:
                    budget.give_back()
                    break
                objective.forget()
                try:
                    study.optimize(objective, n_trials=1, catch=(TrialError, Surplus), gc_after_trial=True)
                except (Interrupted, KeyboardInterrupt):
                    if objective.last is not None:
                        retry(study, _frozen(study, objective.last))
                    return WorkerResult(130, "stopped: the running trial is queued again; rerun to continue")
                if objective.last is None:  # the study was stopped before a trial began
                    break
                trial = _frozen(study, objective.last)
                if trial.user_attrs.get("surplus"):
                    break
                if trial.state == TrialState.FAIL:
                    failures += 1
                    if failures >= MAX_FAILURES:
                        error = trial.user_attrs.get("error", "unknown error")
                        return WorkerResult(1, f"{failures} trials in a row failed; the last: {error}")
                else:
                    failures = 0
            if stop.requested:
                return WorkerResult(130, "stopped between trials; rerun to continue")
    return WorkerResult()


def zoo_config_text(env_id: str, entry: Mapping[str, Any]) -> str:
    """A zoo config file holding ``entry`` as ``default`` and under ``env_id`` (an alias of it).

    ``wsis train`` reads it whatever the file's name, rl-zoo3 under the environment id.
    """
    entry = dict(entry)
    return yaml.safe_dump({"default": entry, env_id: entry}, sort_keys=False)


def command_line(plan: Plan) -> str:
    """The ``wsis tune`` command of a plan (in ``best.yml``'s header)."""
    s = plan.settings
    parts = ["wsis", "tune", "--config", str(s.config)]
    if s.algo:
        parts += ["--algo", s.algo]
    parts += ["--study-name", plan.study_name, "--storage", shown_url(plan.storage)]
    parts += ["--log-folder", str(s.log_folder), "-n", str(plan.budget), "--seed", str(s.seed)]
    parts += ["--sampler", s.sampler, "--pruner", s.pruner, "--n-evaluations", str(s.n_evaluations)]
    parts += ["--n-startup-trials", str(s.n_startup_trials), "--n-trials", str(s.n_trials)]
    for item in s.params:
        parts += ["-params", item]
    if s.max_total_trials is not None:
        parts += ["--max-total-trials", str(s.max_total_trials)]
    if s.n_jobs != 1:
        parts += ["--n-jobs", str(s.n_jobs)]
    return " ".join(shlex.quote(p) for p in parts)


def best_config_text(plan: Plan, trial: FrozenTrial, finished: int) -> str:
    """The best trial as a zoo config that ``wsis train`` takes as it is.

    The base config with the trial's values; the run keys (``n_timesteps``, ``eval_freq``,
    checkpoints) stay the base config's. A header says where it comes from.
    """
    entry = trial_entry(plan, trial.params)
    values = "\n".join(f"#   {k}: {v!r}" for k, v in trial.params.items())
    header = (
        f"# Best trial of the wsis tune study '{plan.study_name}': trial {trial.number} of {finished} "
        f"finished, validation score {trial.value:,.2f} $\n"
        f"# (the mean objective per validation day, each played for the config's episode length, at\n"
        f"# the base config's penalty weights beta1 = {plan.weights[0]:g}, beta2 = {plan.weights[1]:g}), "
        f"trained for {plan.budget} steps with seed {plan.settings.seed}.\n"
        f"# Its values over the base config {plan.settings.config}:\n{values}\n"
        f"# The run keys (n_timesteps, eval_freq, checkpoints) are the base config's.\n"
        f"# Found by: {command_line(plan)}\n"
        f"# Train it: wsis train --config {plan.best_config}\n"
    )
    return header + zoo_config_text(plan.env_id, entry)


def write_best_config(plan: Plan, study: Study) -> FrozenTrial | None:
    """Write the study's best trial to :attr:`Plan.best_config`, atomically.

    :return: the best trial; ``None`` (and nothing written) when no trial is complete.
    """
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not complete:
        return None
    best = max(complete, key=lambda t: (t.value, -t.number))
    finished = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED)))
    atomic_write_text(plan.best_config, best_config_text(plan, best, finished))
    return best


__all__ = [
    "MAX_FAILURES",
    "Interrupted",
    "Objective",
    "SlotBoard",
    "Surplus",
    "TrialBudget",
    "TrialError",
    "ValidationReporter",
    "WorkerResult",
    "best_config_text",
    "run_worker",
    "trial_entry",
    "validation_score",
    "write_best_config",
    "zoo_config_text",
]
