"""Where the pieces of a reproduction run: this machine's process pool, or a Dask cluster.

:func:`~sb3_wsis.reproduce.jobs.run_jobs` keeps the dependency graph, the cache and the
failures; an :class:`Executor` only runs one piece when asked (:meth:`Executor.submit`, which
returns a :class:`concurrent.futures.Future`) and says how many may run at once
(:meth:`Executor.slots`). Two exist:

- :class:`LocalPool` (``--executor local``, the default): ``spawn`` processes of this machine.
- :class:`DaskExecutor` (``--executor dask``): the workers of a ``dask.distributed`` cluster,
  joined at ``--address`` or, without it, a local cluster of this machine's cores. Dask is
  imported only here and only then, so the default needs none of it
  (``pip install 'sb3_wsis[cluster]'``).

Every piece runs in a process of its own with one torch thread (the workers are the cores), so
a Dask worker must have one thread (``dask worker --nthreads 1 --nworkers N``).
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
import socket
import uuid
from abc import ABC, abstractmethod
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from types import TracebackType
from typing import Any

from sb3_wsis.errors import UserError

#: The ``--executor`` names.
EXECUTORS = ("local", "dask")
#: What to install for a cluster executor (the one-line advice of a missing engine).
CLUSTER_EXTRA = "pip install 'sb3_wsis[cluster]'"
#: The thread counts of the numerical libraries a piece's process loads (OpenMP, OpenBLAS, MKL).
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


class Executor(ABC):
    """Runs pieces for :func:`~sb3_wsis.reproduce.jobs.run_jobs`; a context manager that closes
    what it started.

    :attr threads: torch threads of each piece (``None``: torch's default, every core).
    """

    threads: int | None = None

    @abstractmethod
    def submit(self, name: str, fn: Callable[..., Any], /, *args: Any) -> Future[Any]:
        """Start ``fn(*args)`` somewhere; ``fn`` and ``args`` must pickle by reference.

        :param name: the piece's key (engines show it; it identifies nothing).
        :return: a future that holds ``fn``'s return value or its exception.
        """

    @abstractmethod
    def slots(self) -> int:
        """How many pieces may run at once now (asked again as pieces end: a cluster grows)."""

    @abstractmethod
    def describe(self) -> str:
        """One line for the progress display and the report (``local pool, 2 processes``)."""

    def close(self) -> None:  # noqa: B027 (a pool with nothing to close may keep it)
        """Stop what this executor started (a pool, a local cluster); a joined cluster stays."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


class LocalPool(Executor):
    """``workers`` processes of this machine (``spawn``: no state or torch thread pool leaks from
    the parent); with more than one, each piece uses one torch thread.

    :param workers: processes at a time.
    """

    def __init__(self, workers: int = 1) -> None:
        self.workers = max(workers, 1)
        self.threads = 1 if self.workers > 1 else None
        # The children start with the parent's environment and load OpenBLAS/OpenMP when they
        # import the package, before any piece can set them: so the parent carries one thread
        # while the pool lives (as a Dask nanny does for its workers).
        self._saved_environ = {name: os.environ.get(name) for name in THREAD_VARIABLES}
        if self.threads is not None:
            os.environ.update(dict.fromkeys(THREAD_VARIABLES, str(self.threads)))
        self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"))

    def submit(self, name: str, fn: Callable[..., Any], /, *args: Any) -> Future[Any]:
        try:
            return self._pool.submit(fn, *args)
        except BrokenProcessPool:
            # A process was killed (out of memory, kill -9): the pool failed the pieces it was
            # running and takes no more. A new one runs the rest; the failed ones are rerun by
            # the next reproduction (a cluster's scheduler would rerun them at once).
            self._pool.shutdown(wait=False)
            self._pool = self._new_pool()
            return self._pool.submit(fn, *args)

    def slots(self) -> int:
        return self.workers

    def describe(self) -> str:
        return f"local pool, {self.workers} processes"

    def close(self) -> None:
        self._pool.shutdown(wait=True)
        for name, value in self._saved_environ.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class DaskExecutor(Executor):
    """The workers of a ``dask.distributed`` cluster.

    A worker killed during a piece is replaced by its nanny, and the scheduler reruns the piece
    on another worker (``distributed.scheduler.allowed-failures`` times, 3 by default, then the
    piece fails with ``KilledWorker``); a piece that raises is not rerun by Dask (it is a
    failure for the report).

    :param address: a scheduler (``tcp://host:8786``) or the JSON file ``dask scheduler
        --scheduler-file`` writes; ``None`` starts a local cluster of ``workers`` processes.
    :param workers: processes of the local cluster; with ``address``, the most pieces at a
        time (``None``: every worker of the cluster).
    :raises UserError: Dask is not installed, the address is malformed or nothing answers
        there, or a worker has more than one thread.
    """

    threads = 1

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        try:
            import distributed
        except ImportError:
            raise UserError(f"--executor dask: Dask is not installed; {CLUSTER_EXTRA}") from None
        self._cluster: Any = None
        self._limit = workers if address is not None else None
        if address is None:
            self._cluster = distributed.LocalCluster(
                n_workers=max(workers or 1, 1),
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",  # any free port: another cluster may hold 8787
            )
            self.address = self._cluster.scheduler_address
        else:
            self.address = _scheduler_address(address)
            _check_reachable(self.address, address)
        try:
            self._client = distributed.Client(self._cluster if self._cluster is not None else self.address)
        except (OSError, ValueError) as exc:
            self._close_cluster()
            raise UserError(f"--address '{address}': not a Dask scheduler ({exc})") from None
        wide = {w: n for w, n in self._client.nthreads().items() if n != 1}
        if wide:
            self.close()
            raise UserError(
                f"--address '{address}': workers {', '.join(sorted(wide))} run "
                f"{', '.join(str(n) for n in sorted(set(wide.values())))} threads; a piece needs "
                "a process of its own: start them with dask worker --nthreads 1 --nworkers N"
            )

    def submit(self, name: str, fn: Callable[..., Any], /, *args: Any) -> Future[Any]:
        # A fresh key per submission: a key shared with another client's finished task would
        # hand this one the old outcome (an old error instead of a retry). Two submissions of
        # one piece are kept apart by the piece's lock (jobs._execute), not by the key.
        task = self._client.submit(fn, *args, key=f"{name}-{uuid.uuid4().hex[:8]}", retries=0)
        future: Future[Any] = Future()
        future.set_running_or_notify_cancel()

        def transmit(done: Any) -> None:  # in Dask's callback thread
            try:
                future.set_result(done.result())
            except BaseException as exc:
                future.set_exception(exc)

        task.add_done_callback(transmit)
        return future

    def slots(self) -> int:
        # Asked as pieces end, so workers that joined since are used; with none at all one
        # piece waits at the scheduler for the first worker.
        threads = int(sum(self._client.nthreads().values()))
        return max(min(threads, self._limit) if self._limit else threads, 1)

    def describe(self) -> str:
        where = "local cluster" if self._cluster is not None else "cluster"
        return f"dask {where} at {self.address}, {len(self._client.nthreads())} workers"

    def close(self) -> None:
        self._client.close()
        self._close_cluster()

    def _close_cluster(self) -> None:
        if self._cluster is None:
            return
        # A worker that has imported torch may take longer to exit than the nanny waits, which
        # then kills it with a warning; at this point every piece has ended, so say nothing.
        nanny = logging.getLogger("distributed.nanny")
        level = nanny.level
        nanny.setLevel(logging.ERROR)
        try:
            self._cluster.close()
        finally:
            nanny.setLevel(level)
            self._cluster = None


def _scheduler_address(given: str) -> str:
    """The scheduler's address: ``given``, or the one in the scheduler file ``given`` names."""
    path = Path(given)
    if not path.is_file():
        if "://" not in given and (given.endswith(".json") or "/" in given):
            # A scheduler writes its file once it listens: asked too early (a batch script that
            # does not wait for it) or a mistyped path, say which rather than "no port number".
            raise UserError(
                f"--address '{given}': no scheduler file there (yet): dask scheduler --scheduler-file "
                "writes it once the scheduler listens"
            )
        return given
    try:
        return str(json.loads(path.read_text())["address"])
    except (OSError, ValueError, KeyError, TypeError):
        raise UserError(
            f"--address '{given}': not a scheduler file (dask scheduler --scheduler-file writes one)"
        ) from None


def _check_reachable(address: str, given: str) -> None:
    """Raise one :class:`UserError` unless a TCP connection to the scheduler opens.

    Checked before any client exists: a Dask client that failed to connect complains again,
    with a traceback, when it is collected.
    """
    import dask
    from dask.utils import parse_timedelta
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, location = parse_address(address)
        if scheme not in ("tcp", "tls", "ws", "wss"):
            return  # no plain socket to try (inproc, ucx): the client's own error will say
        host, port = parse_host_port(location)
    except ValueError as exc:
        raise UserError(f"--address '{given}': {exc}; give tcp://host:port or a scheduler file") from None
    timeout = parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"))
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise UserError(
            f"--address '{given}': no Dask scheduler answers at {host}:{port} ({exc.strerror or exc}); "
            "start one with dask scheduler, or leave --address out for a local cluster"
        ) from None


def make_executor(name: str, address: str | None = None, workers: int | None = None) -> Executor:
    """The executor of ``--executor name`` (with ``--address`` and ``--jobs``).

    :param name: one of :data:`EXECUTORS`.
    :param address: a cluster to join (only for ``dask``).
    :param workers: processes of the pool or the local cluster (default: the machine's cores);
        with ``address``, the most pieces at a time.
    :raises UserError: an unknown name, an address for the local pool, or the engine's errors.
    """
    if name not in EXECUTORS:
        raise UserError(f"--executor: '{name}' is not an executor; allowed: {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise UserError(f"--jobs: must be >= 1, got {workers}")
    if name == "local":
        if address is not None:
            raise UserError("--address: joins a cluster, so it needs --executor dask")
        return LocalPool(workers or os.cpu_count() or 1)
    return DaskExecutor(address, workers if address is not None else (workers or os.cpu_count() or 1))
