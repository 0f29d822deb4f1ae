"""A small cached job runner: independent pieces in parallel, finished pieces never rerun.

Every job writes into its own folder under the run's root. When it succeeds, ``result.json``
(its return value and the arguments it ran with) is written atomically, last: a folder with a
``result.json`` whose arguments match is done and is not rerun, so a killed reproduction resumes
where it stopped. A job that raises leaves ``error.json`` (the traceback) and its ``log.txt``;
the other jobs go on, and the jobs that depend on it are reported as skipped.

Jobs run where an :class:`~sb3_wsis.reproduce.executors.Executor` puts them: by default in
separate processes of this machine (``spawn``, so no state or torch thread pool leaks from the
parent), at most ``workers`` at a time, or on the workers of a Dask cluster. The graph, the
cache and the failures are handled here, whatever the executor.

Each job holds the lock ``.lock`` of its folder while it runs and first looks again for its
result under it, so two reproductions racing on one folder (two clusters, two terminals) run
each job once: the second waits for the first and takes its result.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import json
import os
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from sb3_wsis.common.io import atomic_write_json, held_lock
from sb3_wsis.reproduce.executors import Executor, LocalPool

Status = Literal["done", "cached", "failed", "skipped"]

#: Seconds between looks at the executor's size while pieces run (a cluster may grow).
POLL_SECONDS = 5.0
#: The lock file in each job's folder.
LOCK = ".lock"


@dataclass(frozen=True)
class Job:
    """One piece of a reproduction.

    :param key: unique name, also the job's folder relative to the root (``train/pama/seed0``).
    :param func: ``module:function`` called as ``function(out_dir, **kwargs) -> dict``.
    :param kwargs: JSON-serialisable arguments.
    :param deps: keys of the jobs whose results this one needs; their results are passed as
        ``deps={key: result}``, each with ``_dir``, the dependency's folder (jobs store paths
        relative to their own folder, so a reproduction can be moved).
    """

    key: str
    func: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    deps: tuple[str, ...] = ()


@dataclass
class Outcome:
    """What became of a job.

    :param status: ``done`` (ran now), ``cached`` (found done), ``failed`` or ``skipped``.
    :param result: the job's return value (done or cached).
    :param error: the error message (failed or skipped).
    :param seconds: wall-clock time of the run (0 when cached).
    """

    status: Status
    result: dict[str, Any] | None = None
    error: str = ""
    seconds: float = 0.0


def _digest(result: Mapping[str, Any]) -> str:
    plain = {k: v for k, v in result.items() if k != "_dir"}  # the folder may move
    return hashlib.sha256(json.dumps(plain, sort_keys=True, default=str).encode()).hexdigest()


def _fingerprint(job: Job, dep_results: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """What a stored result must have been made from: the function, the arguments, and the
    results of the dependencies (so a rerun dependency invalidates everything built on it)."""
    return {
        "func": job.func,
        "kwargs": json.loads(json.dumps(dict(job.kwargs), sort_keys=True, default=str)),
        "deps": {d: _digest(dep_results[d]) for d in job.deps},
    }


def cached_result(
    root: Path, job: Job, dep_results: Mapping[str, Mapping[str, Any]]
) -> dict[str, Any] | None:
    """The stored result of ``job`` if it finished from the same function, arguments and
    dependency results."""
    path = Path(root) / job.key / "result.json"
    if not path.is_file():
        return None
    try:
        stored = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    expected = _fingerprint(job, dep_results)
    found = stored.get("job") or {}
    if "deps" not in found:  # written before dependency digests were recorded
        expected.pop("deps")
    if found != expected:
        return None
    result: dict[str, Any] | None = stored.get("result")
    return result


def stored_outcomes(jobs: Iterable[Job], root: Path) -> dict[str, Outcome]:
    """What the folder holds for each job, without running or checking anything.

    For reporting a reproduction while it runs (``wsis reproduce --report-only``): a finished
    job counts as cached, one with ``error.json`` as failed, the others as not run yet.
    """
    out: dict[str, Outcome] = {}
    for job in jobs:
        folder = Path(root) / job.key
        try:
            out[job.key] = Outcome("cached", json.loads((folder / "result.json").read_text())["result"])
        except (OSError, ValueError, KeyError):
            if (folder / "error.json").is_file():
                out[job.key] = Outcome("failed", error=f"see {folder / 'error.json'}")
            else:
                out[job.key] = Outcome("skipped", error="not run yet")
    return out


def _stamp(path: Path) -> tuple[int, int, int] | None:
    """Which file ``path`` is now (inode, modification time, size), ``None`` if there is none."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns, st.st_size


def _execute(
    root: str,
    job: Job,
    dep_results: dict[str, Any],
    threads: int | None,
    judged: tuple[int, int, int] | None,
) -> tuple[dict[str, Any], float, bool]:
    """Run one job in a worker process, its output captured in ``log.txt``.

    :param judged: the :func:`_stamp` of ``result.json`` when the caller found the job not done;
        a result written since (by a racing submission) is taken instead of running again, the
        judged one never (its dependencies were rerun, say).
    :return: the result, the seconds it took and whether it was taken from a racing submission.
    """
    out = Path(root) / job.key
    with held_lock(out / LOCK):
        written = _stamp(out / "result.json")
        if written is not None and written != judged:
            found = cached_result(Path(root), job, dep_results)
            if found is not None:
                return found, 0.0, True
        return (*_run_one(out, job, dep_results, threads), False)


def _run_one(
    out: Path, job: Job, dep_results: dict[str, Any], threads: int | None
) -> tuple[dict[str, Any], float]:
    (out / "error.json").unlink(missing_ok=True)
    t0 = time.perf_counter()
    with (
        open(out / "log.txt", "a", encoding="utf-8") as log,
        contextlib.redirect_stdout(log),
        contextlib.redirect_stderr(log),
    ):
        if threads is not None:
            os.environ["OMP_NUM_THREADS"] = str(threads)
            with contextlib.suppress(ImportError):
                import torch

                torch.set_num_threads(threads)
        module, _, name = job.func.partition(":")
        fn: Callable[..., dict[str, Any]] = getattr(importlib.import_module(module), name)
        kwargs = dict(job.kwargs)
        if job.deps:
            kwargs["deps"] = dep_results
        try:
            result = fn(out, **kwargs)
        except BaseException as exc:
            atomic_write_json(out / "error.json", {"error": repr(exc), "traceback": traceback.format_exc()})
            print(traceback.format_exc(), file=log)
            raise
    seconds = time.perf_counter() - t0
    record = {"job": _fingerprint(job, dep_results), "result": result, "seconds": seconds}
    atomic_write_json(out / "result.json", record)
    return result, seconds


def run_jobs(
    jobs: Iterable[Job],
    root: Path,
    workers: int = 1,
    on_event: Callable[[str, Outcome], None] | None = None,
    executor: Executor | None = None,
) -> dict[str, Outcome]:
    """Run jobs in dependency order, in parallel where independent, skipping finished ones.

    :param jobs: the jobs (keys unique; dependencies among them).
    :param root: the run's root folder (every worker must see it at the same path).
    :param workers: processes at a time of the local pool used without ``executor``.
    :param on_event: called with ``(key, outcome)`` as each job ends (progress reporting).
    :param executor: where the jobs run (left open); default a :class:`LocalPool` of ``workers``.
    :return: key to outcome, for every job.
    """
    pending = {j.key: j for j in jobs}
    for job in pending.values():
        missing = [d for d in job.deps if d not in pending]
        if missing:
            raise ValueError(f"job {job.key!r} depends on unknown jobs {missing}")
    # Absolute: a cluster's worker does not share the caller's working folder.
    root = Path(root).resolve()
    outcomes: dict[str, Outcome] = {}

    def finish(key: str, outcome: Outcome) -> None:
        outcomes[key] = outcome
        pending.pop(key, None)
        if on_event is not None:
            on_event(key, outcome)

    # A job is cached only on top of cached dependencies: in dependency order, to a fixed point.
    changed = True
    while changed:
        changed = False
        for key, job in list(pending.items()):
            if not all(d in outcomes and outcomes[d].status == "cached" for d in job.deps):
                continue
            result = cached_result(root, job, {d: outcomes[d].result or {} for d in job.deps})
            if result is not None:
                finish(key, Outcome("cached", result))
                changed = True

    if not pending:
        return outcomes
    # What the folder held when these jobs were judged not done; anything newer is a racer's.
    judged = {key: _stamp(root / key / "result.json") for key in pending}
    with contextlib.ExitStack() as stack:
        if executor is None:
            executor = stack.enter_context(LocalPool(workers))
        _schedule(pending, outcomes, finish, root, executor, judged)
    return outcomes


def _schedule(
    pending: dict[str, Job],
    outcomes: dict[str, Outcome],
    finish: Callable[[str, Outcome], None],
    root: Path,
    executor: Executor,
    judged: Mapping[str, tuple[int, int, int] | None],
) -> None:
    """Submit every pending job whose dependencies are done, as the executor has room, until
    none is left."""
    running: dict[Future[tuple[dict[str, Any], float, bool]], str] = {}
    while pending or running:
        room = executor.slots()
        for key, job in list(pending.items()):
            if key in running.values():
                continue
            states = [outcomes.get(d) for d in job.deps]
            if any(s is not None and s.status in ("failed", "skipped") for s in states):
                failed = [
                    d
                    for d, s in zip(job.deps, states, strict=True)
                    if s and s.status in ("failed", "skipped")
                ]
                finish(key, Outcome("skipped", error=f"dependency failed: {', '.join(failed)}"))
                continue
            if all(s is not None for s in states) and len(running) < room:
                deps = {d: {**(outcomes[d].result or {}), "_dir": str(root / d)} for d in job.deps}
                args = (str(root), job, deps, executor.threads, judged[key])
                running[executor.submit(key, _execute, *args)] = key
        if not running:
            if pending:  # only unreachable jobs are left (a cycle)
                for key in list(pending):
                    finish(key, Outcome("skipped", error="dependency cycle"))
            break
        done, _ = wait(running, timeout=POLL_SECONDS, return_when=FIRST_COMPLETED)
        for future in done:
            key = running.pop(future)
            try:
                result, seconds, reused = future.result()
                finish(key, Outcome("cached", result) if reused else Outcome("done", result, seconds=seconds))
            except BaseException as exc:
                finish(key, Outcome("failed", error=f"{type(exc).__name__}: {exc}"))
