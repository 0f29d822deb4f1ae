"""A reproduction on several machines, and one of them lost, as network namespaces of this one.

``scripts/netns_cluster.sh`` gives each "host" a namespace with its own interface and address
on a bridge: the scheduler, two workers and the submitting machine reach each other over that
network, never over loopback, and share the file system as lab machines share an NFS mount. A
host is lost as a machine that loses its power: its cable first, then every process it runs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import pytest

from sb3_wsis.reproduce.command import reproduce
from tests.test_executor import JOB_MODULE, TINY, comparable, resumed_from_its_checkpoint, runs, wait_for

pytest.importorskip("distributed")

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "netns_cluster.sh"
HEAD, WORKERS, SUBMIT = 1, (2, 3), 4
SCHEDULER = "tcp://10.212.0.1:8786"
#: A lost host is dropped when its heartbeats stop for worker-ttl (5 minutes by default; 5 s is
#: its floor with few workers) or its connections' TCP keepalive gives up (comm.timeouts.tcp,
#: 30 s), then after trying its nanny for the connect timeout (30 s): shortened, for a short test.
QUICK_LOSS = {
    "DASK_DISTRIBUTED__SCHEDULER__WORKER_TTL": "5s",
    "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "5s",
}

#: Run on the submitting host: the client's side of each test, its findings printed as JSON.
DRIVER = """
import json
import sys
from pathlib import Path

import distributed

from sb3_wsis.reproduce.executors import DaskExecutor
from sb3_wsis.reproduce.jobs import Job, run_jobs


def wait_for_workers(address):
    with distributed.Client(address) as client:
        client.wait_for_workers(2, timeout=120)
        return sorted(client.nthreads())


def executed(address):
    with distributed.Client(address) as client:
        return client.run(lambda dask_worker: dask_worker.state.executed_count)


def tiny(address, out):
    from sb3_wsis.reproduce.command import reproduce
    from tests.test_executor import TINY

    workers = wait_for_workers(address)
    reproduce(Path(out), TINY, executor="dask", address=address)
    return {"workers": workers, "executed": executed(address)}


def lost(address, root):
    workers = wait_for_workers(address)
    jobs = [
        Job("a", "wsis_host_jobs:count", {"name": "a", "root": root}),
        Job("b", "wsis_host_jobs:count", {"name": "b", "root": root}),
        Job("long", "wsis_host_jobs:steps", dict(root=root, total=12, every=3, pause=0.3), deps=("a",)),
        Job("after", "wsis_host_jobs:count", {"name": "after", "root": root}, deps=("long",)),
    ]
    found = {}
    for attempt in ("first", "again"):
        with DaskExecutor(address) as executor:
            found[attempt] = {k: o.status for k, o in run_jobs(jobs, Path(root), executor=executor).items()}
    with distributed.Client(address) as client:
        left = sorted(client.nthreads())
    return {"workers": workers, "left": left, **found}


if __name__ == "__main__":
    print(json.dumps(globals()[sys.argv[1]](*sys.argv[2:])))
"""


def netns(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(SCRIPT), *args], capture_output=True, text=True, timeout=60, check=False)


def netns_permitted() -> str | None:
    """Why this machine cannot run the hosts (not root, no ip, namespaces refused), or ``None``."""
    probe = f"wsisprobe{os.getpid()}"
    try:
        made = subprocess.run(
            ["ip", "netns", "add", probe], capture_output=True, text=True, timeout=30, check=False
        )
    except FileNotFoundError:
        return "no ip command (iproute2)"
    if made.returncode != 0:
        return f"ip netns add is not permitted here: {made.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True, timeout=30, check=False)
    return None


class Hosts:
    """The namespaces of one test and the processes started on them."""

    def __init__(self, name: str, folder: Path, env: dict[str, str]) -> None:
        self.name, self.folder, self.env = name, folder, env
        self.processes: list[subprocess.Popen[str]] = []
        self.logs: list[IO[str]] = []

    def start(self, host: int, *command: str, extra: dict[str, str] | None = None) -> subprocess.Popen[str]:
        """``command`` on ``host``, its output in ``host<N>.log``."""
        log = open(self.folder / f"host{host}.log", "a")  # noqa: SIM115 (open while it runs)
        self.logs.append(log)
        process = subprocess.Popen(
            ["ip", "netns", "exec", f"{self.name}-{host}", *command],
            env={**self.env, **(extra or {})},
            stdout=subprocess.PIPE if host == SUBMIT else log,
            stderr=log,
            text=True,
        )
        self.processes.append(process)
        return process

    def cluster(self, extra: dict[str, str] | None = None) -> None:
        """A scheduler on the head and a one-thread worker on each worker host."""
        dask = (sys.executable, "-m", "dask")
        self.start(
            HEAD, *dask, "scheduler", "--host", "10.212.0.1", "--port", "8786", "--no-dashboard", extra=extra
        )
        for host in WORKERS:
            self.start(host, *dask, "worker", SCHEDULER, "--nthreads", "1", "--no-dashboard")

    def submit(self, *args: str) -> subprocess.Popen[str]:
        return self.start(SUBMIT, sys.executable, "-m", "wsis_hosts_driver", *args)

    def host_of(self, pid: int) -> int:
        """Which host a live process runs on."""
        ns = subprocess.run(["ip", "netns", "identify", str(pid)], capture_output=True, text=True, check=True)
        return int(ns.stdout.strip().rsplit("-", 1)[1])

    def close(self) -> str:
        """Every process gone and every namespace deleted; what ``down`` said if it failed."""
        down = netns("down", self.name)
        for process in self.processes:  # started outside a namespace if ip netns exec failed
            if process.poll() is None:
                process.kill()
            process.wait(timeout=30)
            if process.stdout is not None:
                process.stdout.close()
        for log in self.logs:
            log.close()
        return "" if down.returncode == 0 else down.stderr


@pytest.fixture
def hosts(tmp_path: Path) -> Iterator[Hosts]:
    reason = netns_permitted()
    if reason is not None:
        pytest.skip(f"the hosts are network namespaces: {reason}")
    modules = tmp_path / "modules"
    modules.mkdir()
    (modules / "wsis_hosts_driver.py").write_text(DRIVER)
    (modules / "wsis_host_jobs.py").write_text(JOB_MODULE)
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(modules), *sys.path]),
        # Dask's scratch folders (a lost host leaves its own behind) go with the test's folder.
        "DASK_TEMPORARY_DIRECTORY": str(tmp_path / "scratch"),
    }
    name = f"wsis{uuid.uuid4().hex[:6]}"
    made = netns("up", name, str(SUBMIT))
    the_hosts = Hosts(name, tmp_path, env)
    try:
        assert made.returncode == 0, made.stderr
        yield the_hosts
    finally:
        left = the_hosts.close()
        assert not left, left


def finish(process: subprocess.Popen[str], hosts: Hosts, seconds: float = 180) -> dict[str, Any]:
    out, _ = process.communicate(timeout=seconds)
    logs = "\n".join(p.read_text() for p in sorted(hosts.folder.glob("host*.log")))
    assert process.returncode == 0, logs
    return json.loads(out.strip().splitlines()[-1])


def test_a_reproduction_on_three_hosts_matches_the_local_pool(hosts: Hosts, tmp_path: Path) -> None:
    hosts.cluster()
    cluster = tmp_path / "cluster"
    submitted = hosts.submit("tiny", SCHEDULER, str(cluster))
    pool = tmp_path / "pool"
    reproduce(pool, TINY, workers=2)  # meanwhile, on this machine's own processes
    found = finish(submitted, hosts)
    # Each worker is a host of its own, reached at its own address.
    assert [w.rsplit(":", 1)[0] for w in found["workers"]] == ["tcp://10.212.0.2", "tcp://10.212.0.3"]
    assert all(n > 0 for n in found["executed"].values()) and sum(found["executed"].values()) == 15
    meta = json.loads((cluster / "results.json").read_text())["meta"]
    assert meta["executor"] == f"dask cluster at {SCHEDULER}, 2 workers" and meta["jobs"]["done"] == 15
    expected = comparable(pool)
    assert len(expected) == 15
    assert comparable(cluster) == expected


def test_a_host_lost_during_a_piece_costs_that_piece_its_steps_since_the_checkpoint(
    hosts: Hosts, tmp_path: Path
) -> None:
    hosts.cluster(extra=QUICK_LOSS)
    root = tmp_path / "run"
    root.mkdir()
    submitted = hosts.submit("lost", SCHEDULER, str(root))
    lost: list[int | str] = []

    def lose_the_host_of_the_long_piece() -> None:
        try:
            steps = root / "steps.txt"
            wait_for(lambda: steps.is_file() and len(steps.read_text().split("\n")) > 5, 120, "5 steps")
            host = hosts.host_of(int((root / "attempts.txt").read_text().split()[1]))
            off = netns("off", hosts.name, str(host))
            lost.append(host if off.returncode == 0 else off.stderr)
        except BaseException as exc:  # said by the test, not lost in this thread
            lost.append(repr(exc))

    killer = threading.Thread(target=lose_the_host_of_the_long_piece)
    killer.start()
    found = finish(submitted, hosts)
    killer.join()
    assert found["first"] == dict.fromkeys(("a", "b", "long", "after"), "done")
    assert found["again"] == dict.fromkeys(("a", "b", "long", "after"), "cached")
    (host,) = lost
    assert host in WORKERS, host
    # The scheduler dropped the lost host; the piece went on on the other one, from its checkpoint.
    (survivor,) = (h for h in WORKERS if h != host)
    assert [w.rsplit(":", 1)[0] for w in found["left"]] == [f"tcp://10.212.0.{survivor}"]
    (where_first, where_second), _, _ = resumed_from_its_checkpoint(root, total=12, every=3)
    assert where_first.startswith(f"tcp://10.212.0.{host}:")
    assert where_second.startswith(f"tcp://10.212.0.{survivor}:")
    # Nothing that was done ran again, wherever it had run (the lost host included).
    for name in ("a", "b", "after"):
        assert runs(root, name) == 1, name
