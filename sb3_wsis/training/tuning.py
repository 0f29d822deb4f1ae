"""``wsis tune``: Optuna searches over a zoo config of a learned method (docs/tuning.md).

A *study* lives in an Optuna storage (SQLite by default, PostgreSQL or any SQLAlchemy URL of
Optuna's :class:`~optuna.storages.RDBStorage` for several machines). Each *trial* is one
``wsis train`` run: the base config with the trial's values of the method's search space
(:mod:`sb3_wsis.training.search_space`) applied as ``-params`` would, trained for the study's
budget with the study's seed into ``<log-folder>/<study>/trial_<number>/``.

- Scoring: the trainer's own validation evaluations (never the test days), reported to Optuna
  by an SB3 callback (:class:`ValidationReporter`, the trainers' public ``callback`` hook) as
  they happen. An evaluation's score is the mean over the validation days of the objective in
  dollars at the *base config's* penalty weights (:meth:`EvaluationResult.objective_with`), so
  trials that train on other ``beta1``/``beta2`` compare on one scale. The trial's value is the
  score of the evaluation the trainer kept as its best model (``best_model.zip``).
- Pruning: after each evaluation the pruner (median, successive halving or none) may stop the
  trial; its intermediate values stay in the study.
- Resume: a study that exists is joined (Optuna's ``load_if_exists``); rerunning a command runs
  its ``--n-trials`` more. A new study's first trial is the base config's own values, so its
  best is never below the config it started from. Ctrl-C or SIGTERM stops the running trial
  at its next step: it is recorded as failed and queued again with the same values. A process
  killed outright leaves its trial running without heartbeats; the next trial any process
  starts after the grace period (twice ``--heartbeat-interval``) marks it failed and queues it
  again (Optuna's heartbeat and :class:`~optuna.storages.RetryHeartbeatStaleTrialCallback`).
  Finished trials are never rerun.
- Several processes: ``--n-jobs`` starts that many worker processes on this machine; other
  machines join by running the same command with the same ``--storage`` and ``--study-name``.
  A study records what it searches (algorithm, entry, system config, budget, seed, space) and a
  process that would search something else is refused. ``--max-total-trials`` caps the study's
  finished trials exactly: a trial started past the cap by a race ends at once as failed with
  ``surplus`` set, before training.
- Reproducibility: with one process, the same command gives the same trials. Each trial's
  sampler is seeded from ``(--seed, trial number)``, so processes that start together do not
  propose the same values, and a resumed study continues as an uninterrupted one would.
"""

from __future__ import annotations

import contextlib
import copy
import json
import os
import socket
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import optuna
from optuna.distributions import BaseDistribution
from optuna.samplers import BaseSampler
from optuna.storages import RDBStorage, RetryHeartbeatStaleTrialCallback
from optuna.study import Study
from optuna.trial import FrozenTrial, TrialState

from sb3_wsis.common.io import check_output_folder
from sb3_wsis.errors import UserError
from sb3_wsis.training.search_space import OVERRIDES, lookup, space_of
from sb3_wsis.training.zoo import Experiment, load_experiment

#: Samplers of ``--sampler``.
SAMPLERS = ("tpe", "random", "qmc", "gp")
#: Pruners of ``--pruner``.
PRUNERS = ("median", "halving", "none")
#: The study's user attribute that records what it searches.
SPEC_ATTR = "wsis_tune"
#: How many times a trial stopped by a kill or a signal is queued again.
MAX_RETRY = 2


@dataclass(frozen=True)
class TuneSettings:
    """What ``wsis tune`` was asked (its flags; see :func:`plan_study` for the defaults).

    :param config: the base zoo config.
    :param algo: the algorithm (default: the config's).
    :param n_trials: trials this command runs (over all its processes).
    :param max_total_trials: cap on the study's finished trials (``None``: none).
    :param n_jobs: worker processes on this machine.
    :param storage: Optuna storage URL (default ``sqlite:///<log-folder>/study.db``).
    :param study_name: the study (default: the config file's name).
    :param log_folder: root of the studies' folders.
    :param sampler: one of :data:`SAMPLERS`.
    :param pruner: one of :data:`PRUNERS`.
    :param n_startup_trials: trials before TPE/GP model the results and before the median
        pruner prunes.
    :param n_evaluations: validation evaluations per trial (``eval_freq = n_timesteps // it``).
    :param n_timesteps: the budget of each trial (default: the config's).
    :param seed: seed of every trial's training and of the sampler.
    :param params: ``-params`` overrides of the base config (``key:value``), as ``wsis train``'s.
    :param heartbeat_interval: seconds between a running trial's heartbeats.
    :param progress: show the rich progress display.
    """

    config: Path
    algo: str | None = None
    n_trials: int = 20
    max_total_trials: int | None = None
    n_jobs: int = 1
    storage: str | None = None
    study_name: str | None = None
    log_folder: Path = Path("logs/tune")
    sampler: str = "tpe"
    pruner: str = "median"
    n_startup_trials: int = 5
    n_evaluations: int = 5
    n_timesteps: int | None = None
    seed: int = 0
    params: tuple[str, ...] = ()
    heartbeat_interval: int = 60
    progress: bool = True


@dataclass(frozen=True)
class Plan:
    """A checked :class:`TuneSettings` with everything derived (plain data: workers receive it).

    :param settings: the flags.
    :param algo: the algorithm.
    :param env_id: the environment id of the config's entry.
    :param study_name: the study's name.
    :param storage: the storage URL.
    :param folder: the study's folder (trials, ``best.yml``).
    :param entry: the base entry, its system config's path absolute.
    :param budget: the trials' ``n_timesteps``.
    :param eval_freq: the trials' ``eval_freq``.
    :param weights: the base config's ``(beta1, beta2)`` every trial is scored at.
    :param spec: what the study searches (:data:`SPEC_ATTR`).
    :param base_values: the base config's own values of the space (``None`` when one lies
        outside it): a new study's first trial.
    :param command_id: this command's identity in the trials' user attributes.
    """

    settings: TuneSettings
    algo: str
    env_id: str
    study_name: str
    storage: str
    folder: Path
    entry: dict[str, Any]
    budget: int
    eval_freq: int
    weights: tuple[float, float]
    spec: dict[str, Any]
    base_values: dict[str, Any] | None = None
    command_id: str = field(default="")

    def trial_folder(self, number: int) -> Path:
        """Where trial ``number`` trains."""
        return self.folder / f"trial_{number:04d}"

    @property
    def best_config(self) -> Path:
        """The best trial's zoo config."""
        return self.folder / "best.yml"


def _check(settings: TuneSettings) -> None:
    s = settings
    if s.sampler not in SAMPLERS:
        raise UserError(f"--sampler '{s.sampler}': unknown; allowed: {', '.join(SAMPLERS)}")
    if s.pruner not in PRUNERS:
        raise UserError(f"--pruner '{s.pruner}': unknown; allowed: {', '.join(PRUNERS)}")
    for flag, value, low in (
        ("--n-trials", s.n_trials, 0),
        ("--n-jobs", s.n_jobs, 1),
        ("--n-startup-trials", s.n_startup_trials, 0),
        ("--n-evaluations", s.n_evaluations, 1),
        ("--seed", s.seed, 0),
        ("--heartbeat-interval", s.heartbeat_interval, 1),
    ):
        if value < low:
            raise UserError(f"{flag}: must be an integer >= {low}, got {value}")
    if s.max_total_trials is not None and s.max_total_trials < 1:
        raise UserError(f"--max-total-trials: must be an integer >= 1, got {s.max_total_trials}")
    if s.n_timesteps is not None and s.n_timesteps < 1:
        raise UserError(f"-n/--n-timesteps: must be an integer >= 1, got {s.n_timesteps}")
    if s.study_name is not None and not s.study_name.strip():
        raise UserError("--study-name: must not be empty")


def _plain(value: Any) -> Any:
    """``value`` as JSON would return it (tuples become lists), for comparisons."""
    return json.loads(json.dumps(value, sort_keys=True))


def base_values(exp: Experiment) -> dict[str, Any] | None:
    """The values the base config itself gives the search space, or ``None`` when one is not in it.

    A key the config leaves out takes its documented default (its dimension's ``default``, or
    the resolved system config's value for a config override); a shared key that an agent's
    section sets otherwise makes the base config unrepresentable (a trial sets both agents).
    """
    out = {}
    for dim in space_of(exp.algo):
        value = lookup(exp.entry, dim.key)
        if "." not in dim.key:
            for role in ("upper", "lower"):
                section = exp.entry.get(role) or {}
                if dim.key in section and section[dim.key] != value:
                    return None
        if value is None and dim.key.startswith(OVERRIDES):
            value = exp.config.to_dict()
            for part in dim.key[len(OVERRIDES) :].split("."):
                value = value[part]
        if value is None:
            value = dim.default
        if not dim.contains(value):
            return None
        out[dim.key] = value
    return out


def plan_study(settings: TuneSettings) -> Plan:
    """Check the flags and the base config and derive the study's plan (nothing is written).

    :raise UserError: a bad flag or config, naming it and what is allowed.
    """
    _check(settings)
    if not Path(settings.config).is_file():
        raise UserError(f"--config '{settings.config}': not found (a zoo config, e.g. zoo_configs/ddpg.yml)")
    exp = load_experiment(settings.config, settings.algo, list(settings.params))
    budget = settings.n_timesteps if settings.n_timesteps is not None else exp.run["n_timesteps"]
    if budget is None:
        raise UserError(f"n_timesteps: not in '{settings.config}'; give -n STEPS (each trial's budget)")
    entry = copy.deepcopy(exp.entry)
    if exp.run["config"] is not None:
        # Absolute when it is a file: the trials' configs and best.yml are written elsewhere.
        entry.setdefault("env_kwargs", {})["config"] = exp.run["config"]
    comparable = copy.deepcopy(exp.entry)
    # The plant is compared as resolved (below), not by the path of its file on this machine.
    comparable.get("env_kwargs", {}).pop("config", None)
    study_name = settings.study_name or Path(settings.config).stem
    folder = Path(settings.log_folder) / study_name
    check_output_folder(folder, "--log-folder")
    storage = settings.storage or f"sqlite:///{(Path(settings.log_folder) / 'study.db').resolve()}"
    spec = {
        "algo": exp.algo,
        "entry": comparable,
        "system": exp.config.to_dict(),
        "n_timesteps": int(budget),
        "n_evaluations": settings.n_evaluations,
        "seed": settings.seed,
        "space": [d.to_dict() for d in space_of(exp.algo)],
    }
    command_id = f"{socket.gethostname()}:{os.getpid()}:{time.time_ns()}"
    return Plan(
        settings=settings,
        algo=exp.algo,
        env_id=exp.env_id,
        study_name=study_name,
        storage=storage,
        folder=folder,
        entry=entry,
        budget=int(budget),
        eval_freq=max(1, int(budget) // settings.n_evaluations),
        weights=(exp.config.reward.beta1, exp.config.reward.beta2),
        spec=_plain(spec),
        base_values=base_values(exp),
        command_id=command_id,
    )


# -- storage and study ------------------------------------------------------------------------------
def shown_url(url: str) -> str:
    """The URL with its password hidden (messages may end up in logs)."""
    import sqlalchemy

    try:
        return sqlalchemy.engine.make_url(url).render_as_string(hide_password=True)
    except sqlalchemy.exc.ArgumentError:
        return url


def open_storage(url: str, heartbeat_interval: int | None = None) -> RDBStorage:
    """Optuna's RDB storage at ``url``, with heartbeats and retries of killed trials when asked.

    :param url: a SQLAlchemy URL (``sqlite:///path.db``, ``postgresql://user:pw@host:port/db``).
    :param heartbeat_interval: seconds between a running trial's heartbeats (``None``: none,
        for a process that only reads the study).
    :raise UserError: not a URL, no driver for it, or the database cannot be opened.
    """
    import sqlalchemy

    shown = shown_url(url)
    usage = "give an Optuna storage URL: sqlite:///PATH.db or postgresql://USER:PASSWORD@HOST:PORT/DATABASE"
    try:
        parsed = sqlalchemy.engine.make_url(url)
    except sqlalchemy.exc.ArgumentError:
        raise UserError(f"--storage '{shown}': not a database URL; {usage}") from None
    engine_kwargs: dict[str, Any] = {}
    if parsed.get_backend_name() == "sqlite":
        # Several processes on one file wait for its lock rather than fail at once.
        engine_kwargs["connect_args"] = {"timeout": 60}
        database = parsed.database or ""
        if database and database != ":memory:" and not Path(database).parent.is_dir():
            raise UserError(f"--storage '{shown}': the folder of the database file does not exist")
    else:
        # A server may close a connection left idle during a long trial.
        engine_kwargs["pool_pre_ping"] = True
    heartbeat: dict[str, Any] = {}
    if heartbeat_interval is not None:
        heartbeat = {
            "heartbeat_interval": heartbeat_interval,
            "grace_period": 2 * heartbeat_interval,
            "heartbeat_stale_trial_callback": RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY),
        }
    try:
        return _retrying(lambda: RDBStorage(url, engine_kwargs=engine_kwargs, **heartbeat))
    except sqlalchemy.exc.NoSuchModuleError:
        raise UserError(f"--storage '{shown}': no database dialect '{parsed.drivername}'; {usage}") from None
    except ImportError as exc:
        raise UserError(
            f"--storage '{shown}': its database driver is not installed ({exc.__cause__ or exc}); "
            "pip install 'sb3-wsis[tune]' installs PostgreSQL's (psycopg)"
        ) from None
    except sqlalchemy.exc.SQLAlchemyError as exc:
        detail = str(getattr(exc, "orig", None) or exc).strip().splitlines()[0]
        raise UserError(f"--storage '{shown}': cannot open it: {detail}") from None


_T = TypeVar("_T")


def _retrying(make: Callable[[], _T], attempts: int = 3) -> _T:
    """``make()``, again after a short wait when a database race made it fail.

    Processes that open a new storage at the same moment all create its tables; all but one
    can see a table appear under them.
    """
    import sqlalchemy

    for attempt in range(attempts):
        try:
            return make()
        except (
            sqlalchemy.exc.OperationalError,
            sqlalchemy.exc.IntegrityError,
            sqlalchemy.exc.ProgrammingError,
        ):
            if attempt == attempts - 1:
                raise
            time.sleep(0.5 * (attempt + 1))
    raise AssertionError("unreachable")


def trial_seed(seed: int, number: int) -> int:
    """The seed of trial ``number``'s sampler: a function of the study's seed and the number."""
    return int(np.random.SeedSequence([seed, number]).generate_state(1)[0])


class TrialSeededSampler(BaseSampler):
    """A sampler built anew for each trial, seeded with :func:`trial_seed`.

    An Optuna sampler draws from one generator per process, so two processes seeded alike
    propose the same values, and a resumed study draws differently from an uninterrupted one.
    Rebuilt per trial from ``(seed, trial number)``, its draws depend only on the seed, the
    trial's number and the study's history, which every process reads from the storage.

    :param build: makes the sampler for a seed.
    :param seed: the study's seed.
    """

    def __init__(self, build: Callable[[int], BaseSampler], seed: int) -> None:
        self._build = build
        self._seed = seed
        self._inner = build(seed)

    def before_trial(self, study: Study, trial: FrozenTrial) -> None:
        self._inner = self._build(trial_seed(self._seed, trial.number))
        self._inner.before_trial(study, trial)

    def infer_relative_search_space(self, study: Study, trial: FrozenTrial) -> dict[str, BaseDistribution]:
        return self._inner.infer_relative_search_space(study, trial)

    def sample_relative(
        self, study: Study, trial: FrozenTrial, search_space: dict[str, BaseDistribution]
    ) -> dict[str, Any]:
        return self._inner.sample_relative(study, trial, search_space)

    def sample_independent(
        self, study: Study, trial: FrozenTrial, param_name: str, param_distribution: BaseDistribution
    ) -> Any:
        return self._inner.sample_independent(study, trial, param_name, param_distribution)

    def after_trial(
        self, study: Study, trial: FrozenTrial, state: TrialState, values: Sequence[float] | None
    ) -> None:
        self._inner.after_trial(study, trial, state, values)

    def reseed_rng(self) -> None:
        self._inner.reseed_rng()


def make_sampler(kind: str, seed: int, n_startup_trials: int) -> BaseSampler:
    """The sampler of ``--sampler`` (rl-zoo3's TPE settings: multivariate, with startup trials)."""
    if kind == "qmc":
        # Its points are indexed through the storage: one seed gives one sequence in every process.
        return optuna.samplers.QMCSampler(seed=seed, scramble=True)

    def build(s: int) -> BaseSampler:
        if kind == "tpe":
            return optuna.samplers.TPESampler(
                n_startup_trials=n_startup_trials, seed=s, multivariate=True, constant_liar=True
            )
        if kind == "gp":
            return optuna.samplers.GPSampler(seed=s, n_startup_trials=n_startup_trials)
        return optuna.samplers.RandomSampler(seed=s)

    return TrialSeededSampler(build, seed)


def make_pruner(kind: str, n_startup_trials: int, n_evaluations: int) -> optuna.pruners.BasePruner:
    """The pruner of ``--pruner``, as rl-zoo3 configures it."""
    if kind == "median":
        return optuna.pruners.MedianPruner(
            n_startup_trials=n_startup_trials, n_warmup_steps=n_evaluations // 3
        )
    if kind == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(
            min_resource=1, reduction_factor=4, min_early_stopping_rate=0
        )
    return optuna.pruners.NopPruner()


@contextlib.contextmanager
def quiet_optuna() -> Iterator[None]:
    """Optuna's own log lines and experimental-feature warnings off (``wsis tune`` reports)."""
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            yield
    finally:
        optuna.logging.set_verbosity(verbosity)


def _difference(have: Mapping[str, Any], want: Mapping[str, Any]) -> str:
    """The first field where two specs differ, in words."""
    for key in want:
        if have.get(key) != want[key]:
            if key == "entry":
                keys = sorted(
                    k for k in {*have.get(key, {}), *want[key]} if have[key].get(k) != want[key].get(k)
                )
                return f"the config's keys {', '.join(keys)}"
            if key in ("system", "space"):
                return f"the {'system config' if key == 'system' else 'search space'}"
            return f"{key} (the study: {have.get(key)!r}, this command: {want[key]!r})"
    return "nothing"


def open_study(plan: Plan, storage: RDBStorage, create: bool) -> Study:
    """The plan's study: created (or joined) when ``create``, else loaded; its spec checked.

    A study this call creates gets the base config's values (:attr:`Plan.base_values`) as its
    first trial.

    :raise UserError: the study searches something else, or was not made by ``wsis tune``.
    """
    s = plan.settings
    sampler = make_sampler(s.sampler, s.seed, s.n_startup_trials)
    pruner = make_pruner(s.pruner, s.n_startup_trials, s.n_evaluations)
    made: optuna.Study | None = None
    if create:
        # Not load_if_exists: the one process whose creation succeeds (the database's unique
        # study name decides) queues the base config's trial, the others join.
        with contextlib.suppress(optuna.exceptions.DuplicatedStudyError):
            made = _retrying(
                lambda: optuna.create_study(
                    study_name=plan.study_name,
                    storage=storage,
                    sampler=sampler,
                    pruner=pruner,
                    direction="maximize",
                )
            )
    created = made is not None
    if made is not None:
        study = made
    else:
        study = optuna.load_study(study_name=plan.study_name, storage=storage, sampler=sampler, pruner=pruner)
    where = f"study '{plan.study_name}' in {shown_url(plan.storage)}"
    if study.direction != optuna.study.StudyDirection.MAXIMIZE:
        raise UserError(
            f"{where}: minimises; wsis tune maximises the validation score (give another --study-name)"
        )
    have = study.user_attrs.get(SPEC_ATTR)
    if have is None:
        if study.get_trials(deepcopy=False):
            raise UserError(f"{where}: has trials but was not made by wsis tune; give another --study-name")
        study.set_user_attr(SPEC_ATTR, plan.spec)
        have = study.user_attrs[SPEC_ATTR]
    if _plain(have) != plan.spec:
        raise UserError(
            f"{where}: searches another problem (it differs in {_difference(have, plan.spec)}); "
            "rerun with that study's config and flags, or give another --study-name"
        )
    if created and plan.base_values is not None:
        # A study starts from the config it tunes: its best is never worse than that on validation.
        study.enqueue_trial(plan.base_values, user_attrs={"base": True})
    return study


__all__ = [
    "MAX_RETRY",
    "PRUNERS",
    "SAMPLERS",
    "Plan",
    "TrialSeededSampler",
    "TuneSettings",
    "make_pruner",
    "make_sampler",
    "open_storage",
    "open_study",
    "plan_study",
    "quiet_optuna",
    "shown_url",
    "trial_seed",
]
