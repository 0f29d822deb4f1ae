"""``wsis reproduce`` on Dask workers that dask-jobqueue submits as SLURM jobs of their own.

Run on a login node, from the checkout on the shared file system (``pip install
dask-jobqueue``); everything after ``--`` is ``wsis reproduce``'s own arguments:

    python examples/slurm/reproduce_jobqueue.py --nodes 4 --cores 32 --memory 64GB \\
        -- --out runs/reproduce-full --robustness-seeds 3

The scheduler runs in this process; each of the ``--nodes`` jobs holds one node and runs
``--cores`` one-thread workers (``processes`` = ``cores``: a piece owns its process), which
join as SLURM starts them. Leaving (the reproduction done, Ctrl-C, an error) cancels the jobs.
Unlike ``reproduce.sbatch``, this process must outlive the reproduction: run it in ``tmux`` or
``screen``, or in a small batch job of its own.
"""

from __future__ import annotations

import argparse
import sys

from dask_jobqueue import SLURMCluster

from sb3_wsis.cli import main


def run(argv: list[str] | None = None) -> int:
    """Start the SLURM cluster, run the reproduction on it, cancel the jobs."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--nodes", type=int, default=1, help="SLURM jobs of workers, one node each")
    parser.add_argument("--cores", type=int, required=True, help="CPUs per job, one worker each")
    parser.add_argument("--memory", required=True, help="memory per job (64GB), shared by its workers")
    parser.add_argument("--walltime", default="12:00:00", help="time limit of each job")
    parser.add_argument("--queue", help="the partition (default: SLURM's default)")
    parser.add_argument("reproduce", nargs=argparse.REMAINDER, help="-- then wsis reproduce's arguments")
    args = parser.parse_args(argv)
    given = args.reproduce[1:] if args.reproduce[:1] == ["--"] else args.reproduce
    with SLURMCluster(
        cores=args.cores,
        processes=args.cores,
        memory=args.memory,
        walltime=args.walltime,
        queue=args.queue,
        job_name="wsis-workers",
    ) as cluster:
        cluster.scale(jobs=args.nodes)
        return main(["reproduce", *given, "--executor", "dask", "--address", cluster.scheduler_address])


if __name__ == "__main__":
    sys.exit(run())
