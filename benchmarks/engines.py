"""What a distributed engine costs and does on this machine: Dask against Ray (docs/scaling.md).

    python benchmarks/engines.py dask [--repeats 3]
    PYTHONPATH=/tmp/ray-target python benchmarks/engines.py ray   # Ray is not a project dependency

For each repeat, in a fresh process: the import time of the engine, the start of a local
cluster of two one-thread workers up to the result of a first task, the round trip of a
trivial task (mean of 50 in a row), the time to the result of a 3-second task whose worker was
SIGKILLed after 1.5 s (the engine reruns it elsewhere, so this is the rerun's 3 s plus the
detection), and the cluster's shutdown. Prints one line per repeat.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TASK_SECONDS = 3.0
KILL_AFTER = 1.5


def pid_after(seconds: float, mark: str) -> int:
    """Note this process's id in ``mark``, sleep, return the id."""
    with open(mark, "a") as f:
        f.write(f"{os.getpid()}\n")
    time.sleep(seconds)
    return os.getpid()


def whoami() -> int:
    return os.getpid()


def _kill_first(mark: Path) -> int:
    """SIGKILL the process that started the task (the first id written to ``mark``)."""
    deadline = time.monotonic() + 60
    while not (mark.is_file() and mark.read_text().strip()):
        if time.monotonic() > deadline:
            raise RuntimeError("the task never started")
        time.sleep(0.05)
    time.sleep(max(KILL_AFTER - 0.05, 0))
    victim = int(mark.read_text().split()[0])
    os.kill(victim, signal.SIGKILL)
    return victim


def measure_dask(mark: Path) -> dict[str, float]:
    t0 = time.perf_counter()
    from distributed import Client, LocalCluster

    imported = time.perf_counter() - t0
    t0 = time.perf_counter()
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0"
    )
    client = Client(cluster)
    client.submit(whoami, pure=False).result()
    started = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(50):
        client.submit(whoami, pure=False).result()
    task = (time.perf_counter() - t0) / 50
    future = client.submit(pid_after, TASK_SECONDS, str(mark), pure=False)
    victim = _kill_first(mark)
    t0 = time.perf_counter()
    rerun_on = future.result()
    recovered = time.perf_counter() - t0
    t0 = time.perf_counter()
    client.close()
    cluster.close()
    closed = time.perf_counter() - t0
    assert rerun_on != victim
    return {"import": imported, "start": started, "task": task, "recover": recovered, "close": closed}


def measure_ray(mark: Path) -> dict[str, float]:
    t0 = time.perf_counter()
    import ray

    imported = time.perf_counter() - t0
    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    remote_whoami = ray.remote(num_cpus=1)(whoami)
    remote_pid_after = ray.remote(num_cpus=1, max_retries=3)(pid_after)
    ray.get(remote_whoami.remote())
    started = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(50):
        ray.get(remote_whoami.remote())
    task = (time.perf_counter() - t0) / 50
    ref = remote_pid_after.remote(TASK_SECONDS, str(mark))
    victim = _kill_first(mark)
    t0 = time.perf_counter()
    rerun_on = ray.get(ref)
    recovered = time.perf_counter() - t0
    t0 = time.perf_counter()
    ray.shutdown()
    closed = time.perf_counter() - t0
    assert rerun_on != victim
    return {"import": imported, "start": started, "task": task, "recover": recovered, "close": closed}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("engine", choices=("dask", "ray"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--once", action="store_true", help=argparse.SUPPRESS)  # one measurement
    args = parser.parse_args(argv)
    if args.once:
        with tempfile.TemporaryDirectory() as folder:
            measure = measure_dask if args.engine == "dask" else measure_ray
            m = measure(Path(folder) / "mark.txt")
        print(
            f"{args.engine}: import {m['import']:.2f} s, local cluster up to a first result "
            f"{m['start']:.2f} s, trivial task {m['task'] * 1000:.1f} ms, {TASK_SECONDS:.0f}-s task "
            f"with its worker killed at {KILL_AFTER} s: result {m['recover']:.2f} s after the kill, "
            f"shutdown {m['close']:.2f} s",
            flush=True,
        )
        return 0
    for _ in range(args.repeats):  # a fresh process each: the import is measured cold of the engine
        done = subprocess.run(
            [sys.executable, __file__, args.engine, "--once"],
            capture_output=True,
            text=True,
            check=False,
        )
        if done.returncode:
            print(done.stderr, file=sys.stderr)
            return done.returncode
        print(done.stdout.strip())
    return 0


if __name__ == "__main__":
    sys.exit(main())
