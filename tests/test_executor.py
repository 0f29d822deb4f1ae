"""Where the pieces of ``wsis reproduce`` run: the local pool and a Dask cluster.

The cluster of the robustness tests is started as docs/scaling.md starts one (``dask scheduler``
and ``dask worker`` processes on this machine) and joined by address; the reproduction starts
its own local cluster, as ``wsis reproduce --executor dask`` does without ``--address``.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pytest

from sb3_wsis.cli import main
from sb3_wsis.errors import UserError
from sb3_wsis.reproduce.command import reproduce
from sb3_wsis.reproduce.executors import DaskExecutor, LocalPool
from sb3_wsis.reproduce.jobs import Job, run_jobs
from tests.test_reproduce import SMOKE

distributed = pytest.importorskip("distributed")

#: The smallest reproduction with every kind of piece (baselines, trainings, tests, curves):
#: test_reproduce's smoke settings on one test day, the comparison part only.
TINY = replace(SMOKE, name="tiny", test_days="low", parts=("comparison",))

#: The fake pieces, for a local pool, a local cluster and the hosts of tests/test_hosts.py: each
#: records where it ran (a Dask worker's address, else ``pool``), once a line per run.
JOB_MODULE = """
import json
import os
import time
from pathlib import Path


def where():
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):  # not in a Dask worker
        return "pool"


def count(out_dir, name, root, pause=0.0, deps=None):
    with open(Path(root) / f"{name}.runs", "a") as f:
        f.write(where() + "\\n")
    time.sleep(pause)
    return {"value": len(name) + sum(d["value"] for d in (deps or {}).values())}


def die(out_dir):
    import signal

    os.kill(os.getpid(), signal.SIGKILL)


def steps(out_dir, root, total, every, pause, deps=None):
    # A training in miniature: it checkpoints every `every` steps and resumes from its checkpoint.
    checkpoint = Path(out_dir) / "checkpoint.json"
    start = json.loads(checkpoint.read_text())["step"] if checkpoint.exists() else 0
    with open(Path(root) / "attempts.txt", "a") as f:
        f.write(f"{where()} {os.getpid()} {start}\\n")
    for step in range(start, total):
        time.sleep(pause)
        with open(Path(root) / "steps.txt", "a") as f:
            f.write(f"{os.getpid()} {step}\\n")
        if (step + 1) % every == 0:
            tmp = checkpoint.with_suffix(".tmp")
            tmp.write_text(json.dumps({"step": step + 1}))
            os.replace(tmp, checkpoint)
    return {"value": total}
"""
MODULE = "wsis_executor_jobs"
#: Options of the cluster's processes: on this machine only, and workers as docs/scaling.md has them.
LOOPBACK = ("--host", "127.0.0.1", "--no-dashboard")
ONE_THREAD_EACH = ("--nthreads", "1", "--nworkers", "2")


@dataclass(frozen=True)
class Cluster:
    """A Dask scheduler and two one-thread workers, started as separate processes."""

    address: str
    scheduler_file: Path
    modules: Path


def wait_for(check: Any, seconds: float, what: str) -> Any:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        found = check()
        if found:
            return found
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    folder = tmp_path_factory.mktemp("cluster")
    modules = folder / "modules"
    modules.mkdir()
    (modules / f"{MODULE}.py").write_text(JOB_MODULE)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(modules), *sys.path])}
    scheduler_file = folder / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    log = open(folder / "cluster.log", "w")  # noqa: SIM115 (open while the cluster lives)
    processes = [
        subprocess.Popen(
            [*dask, "scheduler", "--scheduler-file", str(scheduler_file), *LOOPBACK, "--port", "0"],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    ]
    try:
        wait_for(scheduler_file.is_file, 60, "the scheduler")
        processes.append(
            subprocess.Popen(
                [*dask, "worker", "--scheduler-file", str(scheduler_file), *LOOPBACK, *ONE_THREAD_EACH],
                env=env,
                stdout=log,
                stderr=subprocess.STDOUT,
            )
        )
        address = json.loads(scheduler_file.read_text())["address"]
        with distributed.Client(address) as client:
            client.wait_for_workers(2, timeout=120)
        yield Cluster(address, scheduler_file, modules)
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            process.wait(timeout=60)
        log.close()


@pytest.fixture
def job_module(cluster: Cluster, monkeypatch: pytest.MonkeyPatch) -> str:
    """The fake pieces, importable here, in the cluster's workers and in a local pool's."""
    monkeypatch.syspath_prepend(str(cluster.modules))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(cluster.modules), *sys.path]))
    return MODULE


def runs(root: Path, name: str) -> int:
    path = root / f"{name}.runs"
    return len(path.read_text().splitlines()) if path.exists() else 0


def resumed_from_its_checkpoint(root: Path, total: int, every: int) -> tuple[list[str], int, int]:
    """Check the ``steps`` piece ran twice, the second time from the first one's last checkpoint
    (only the steps after it redone); return where each attempt ran and the two processes."""
    attempts = [line.split() for line in (root / "attempts.txt").read_text().splitlines()]
    (where_first, first, start), (where_second, second, resumed) = attempts
    assert int(start) == 0 and second != first
    ran = [tuple(map(int, line.split())) for line in (root / "steps.txt").read_text().splitlines()]
    before = [s for pid, s in ran if pid == int(first)]
    assert int(resumed) > 0 and int(resumed) % every == 0
    assert [s for pid, s in ran if pid == int(second)] == list(range(int(resumed), total))
    assert before == list(range(len(before))) and 0 <= len(before) - int(resumed) < every
    return [where_first, where_second], int(first), int(second)


def comparable(run: Path) -> dict[str, Any]:
    """Every piece's fingerprint and result, without wall-clock timings and the folder's path."""

    def clean(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items() if not k.startswith("decision_ms")}
        if isinstance(value, list):
            return [clean(v) for v in value]
        return value.replace(str(run.resolve()), "<root>") if isinstance(value, str) else value

    out = {}
    for path in sorted(run.glob("*/**/result.json")):
        stored = json.loads(path.read_text())
        out[str(path.parent.relative_to(run))] = clean({"job": stored["job"], "result": stored["result"]})
    return out


def test_a_reproduction_on_a_local_dask_cluster_matches_the_local_pool(tmp_path: Path) -> None:
    pool, dask = tmp_path / "pool", tmp_path / "dask"
    reproduce(pool, TINY, workers=2)
    reproduce(dask, TINY, workers=2, executor="dask")
    assert not json.loads((dask / "results.json").read_text())["failures"]
    expected = comparable(pool)
    assert len(expected) == 15  # 4 baselines, and 4 methods trained, tested, 3 of them on curves
    assert comparable(dask) == expected
    meta = json.loads((dask / "results.json").read_text())["meta"]
    assert meta["executor"].startswith("dask local cluster at tcp://") and meta["jobs"]["done"] == 15
    # The same folder through the other executor: every piece is found done.
    report = reproduce(dask, TINY, workers=2).read_text()
    assert json.loads((dask / "results.json").read_text())["meta"]["jobs"] == {
        "done": 0,
        "cached": 15,
        "failed": 0,
        "skipped": 0,
    }
    assert "Failed pieces" not in report


def test_a_worker_killed_during_a_piece_costs_that_piece_its_steps_since_the_checkpoint(
    cluster: Cluster, job_module: str, tmp_path: Path
) -> None:
    root = tmp_path / "run"
    root.mkdir()
    total, every = 12, 3
    jobs = [
        Job("a", f"{job_module}:count", {"name": "a", "root": str(root)}),
        Job("b", f"{job_module}:count", {"name": "b", "root": str(root)}),
        Job(
            "long",
            f"{job_module}:steps",
            {"root": str(root), "total": total, "every": every, "pause": 0.3},
            deps=("a",),
        ),
        Job("after", f"{job_module}:count", {"name": "after", "root": str(root)}, deps=("long",)),
    ]
    killed: list[int] = []

    def kill_during_the_long_piece() -> None:
        steps = root / "steps.txt"
        wait_for(lambda: steps.is_file() and len(steps.read_text().split("\n")) > 5, 120, "5 steps")
        pid = int((root / "attempts.txt").read_text().split()[1])
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    killer = threading.Thread(target=kill_during_the_long_piece)
    killer.start()
    with DaskExecutor(cluster.address) as executor:
        out = run_jobs(jobs, root, executor=executor)
    killer.join()
    assert {k: o.status for k, o in out.items()} == dict.fromkeys(("a", "b", "long", "after"), "done")
    # The second attempt went on from the last checkpoint: only the steps after it are redone.
    _, first, _ = resumed_from_its_checkpoint(root, total, every)
    assert [first] == killed
    # Nothing else was lost or run twice, and a second submission finds everything done.
    assert runs(root, "a") == runs(root, "b") == runs(root, "after") == 1
    with DaskExecutor(cluster.address) as executor:
        again = run_jobs(jobs, root, executor=executor)
    assert {o.status for o in again.values()} == {"cached"}
    assert len((root / "attempts.txt").read_text().splitlines()) == 2


def test_the_local_pool_goes_on_after_one_of_its_processes_is_killed(job_module: str, tmp_path: Path) -> None:
    # Without a scheduler to rerun it, the killed piece fails (the next run retries it); the
    # pool that lost a process is replaced instead of ending the reproduction with a traceback.
    root = tmp_path / "run"
    root.mkdir()
    jobs = [
        Job("dies", f"{job_module}:die"),
        Job("after", f"{job_module}:count", {"name": "after", "root": str(root)}, deps=("dies",)),
        Job("later", f"{job_module}:count", {"name": "later", "root": str(root), "pause": 1.0}),
    ]
    out = run_jobs(jobs, root, workers=1)
    assert out["dies"].status == "failed" and "BrokenProcessPool" in out["dies"].error
    assert out["after"].status == "skipped" and out["later"].status == "done"
    assert runs(root, "later") == 1


def test_two_submissions_racing_on_one_folder_run_each_piece_once(
    cluster: Cluster, job_module: str, tmp_path: Path
) -> None:
    root = tmp_path / "run"
    root.mkdir()
    names = ("p", "q", "r")
    jobs = [Job(n, f"{job_module}:count", {"name": n, "root": str(root), "pause": 1.5}) for n in names]
    jobs.append(Job("sum", f"{job_module}:count", {"name": "sum", "root": str(root)}, deps=names))
    outcomes: dict[str, dict] = {}

    def on_the_cluster() -> None:
        with DaskExecutor(str(cluster.scheduler_file)) as executor:  # joined through its file
            outcomes["cluster"] = run_jobs(jobs, root, executor=executor)

    first = threading.Thread(target=on_the_cluster)
    first.start()
    # The second submission starts while the cluster runs pieces it will also find not done.
    wait_for(lambda: any(runs(root, n) for n in names), 60, "a piece to start")
    with LocalPool(2) as pool:
        outcomes["pool"] = run_jobs(jobs, root, executor=pool)
    first.join()
    for job in jobs:
        assert runs(root, job.key) == 1, job.key
        statuses = sorted(o[job.key].status for o in outcomes.values())
        assert statuses == ["cached", "done"], job.key
        assert outcomes["cluster"][job.key].result == outcomes["pool"][job.key].result
    assert outcomes["pool"]["sum"].result == {"value": 3 + 3}


def test_a_cluster_of_many_thread_workers_is_refused() -> None:
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address="127.0.0.1:0"
    ) as local:
        address = local.scheduler_address
        with pytest.raises(UserError, match=r"run 2 threads; .* dask worker --nthreads 1 --nworkers N"):
            DaskExecutor(address)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_command_line_mistakes_and_a_missing_engine(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = str(tmp_path / "never-run")
    assert main(["reproduce", "--quick", "--out", out, "--executor", "ray"]) == 2
    assert "--executor: 'ray' is not an executor; allowed: local, dask" in capsys.readouterr().err
    assert main(["reproduce", "--quick", "--out", out, "--address", "tcp://127.0.0.1:8786"]) == 2
    assert "--address: joins a cluster, so it needs --executor dask" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if it were not installed
    assert main(["reproduce", "--quick", "--out", out, "--executor", "dask"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: --executor dask: Dask is not installed; pip install 'sb3_wsis[cluster]'"
    assert not (tmp_path / "never-run").exists()


def test_an_address_where_no_scheduler_answers_is_one_line_and_status_2(tmp_path: Path) -> None:
    address = f"tcp://127.0.0.1:{free_port()}"
    command = [sys.executable, "-m", "sb3_wsis.cli", "reproduce", "--quick", "--out", str(tmp_path / "x")]
    done = subprocess.run(
        [*command, "--executor", "dask", "--address", address],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith(f"error: --address '{address}': no Dask scheduler answers at 127.0.0.1:")
    assert line.endswith("start one with dask scheduler, or leave --address out for a local cluster")


def test_a_malformed_address_is_one_message(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = str(tmp_path / "never-run")
    assert main(["reproduce", "--quick", "--out", out, "--executor", "dask", "--address", "nonsense"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--address 'nonsense'" in err
    assert "give tcp://host:port or a scheduler file" in err
    (tmp_path / "scheduler.json").write_text("{}")
    scheduler_file = str(tmp_path / "scheduler.json")
    assert (
        main(["reproduce", "--quick", "--out", out, "--executor", "dask", "--address", scheduler_file]) == 2
    )
    assert "not a scheduler file (dask scheduler --scheduler-file writes one)" in capsys.readouterr().err
    missing = str(tmp_path / "scheduler-7.json")  # a batch job's, asked before its scheduler wrote it
    assert main(["reproduce", "--quick", "--out", out, "--executor", "dask", "--address", missing]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"error: --address '{missing}': no scheduler file there (yet): dask scheduler --scheduler-file "
        "writes it once the scheduler listens"
    )
