#!/bin/bash
# wsis reproduce in one SLURM job: a Dask scheduler, one one-thread worker per CPU of every
# node, and the reproduction submitted to them (docs/scaling.md, "SLURM"). Submit it from the
# checkout on the shared file system, with the reproduction's own arguments:
#
#   sbatch examples/slurm/reproduce.sbatch --out runs/reproduce-full --robustness-seeds 3
#
# Resubmit the same command if the job's time runs out: finished pieces are kept and the
# trainings that were running resume from their checkpoints. VENV (default: .venv of the
# checkout) is the environment the job activates.
#SBATCH --job-name=wsis-reproduce
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=32
#SBATCH --time=12:00:00
set -uo pipefail
cd "$SLURM_SUBMIT_DIR" || exit 1
# shellcheck disable=SC1091 (the checkout's venv, made by make install)
source "${VENV:-$SLURM_SUBMIT_DIR/.venv}/bin/activate" || exit 1
mkdir -p runs
SCHEDULER=$PWD/runs/scheduler-$SLURM_JOB_ID.json
dask scheduler --scheduler-file "$SCHEDULER" &
scheduler=$!
srun dask worker --scheduler-file "$SCHEDULER" --nthreads 1 --nworkers "$SLURM_CPUS_PER_TASK" &
workers=$!
# SLURM ends the job with this script, but finds a process that outlived its shell only if it
# tracks them by cgroup (proctrack/cgroup): with proctrack/linuxproc the scheduler was left
# running after the job. However this script ends, it takes them with it.
trap 'kill "$workers" "$scheduler" 2>/dev/null' EXIT
# The scheduler writes its file once it listens; asked before, --address would not find it.
for _ in $(seq 120); do [[ -s "$SCHEDULER" ]] && break; sleep 1; done
wsis reproduce --executor dask --address "$SCHEDULER" "$@"
status=$?
# The scheduler closes its workers, so their step ends as finished, not as killed.
python -c 'import sys, distributed; distributed.Client(scheduler_file=sys.argv[1]).shutdown()' "$SCHEDULER"
wait
exit $status
