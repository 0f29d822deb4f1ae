#!/usr/bin/env bash
# A SLURM cluster of one node, this machine, to try docs/scaling.md's SLURM recipes for real:
# Debian's slurm-wlm and munge, a munge key, a minimal slurm.conf with this machine as the only
# node (its CPUs and memory as `slurmd -C` reports them), slurmctld and slurmd.
#
# Needs root on Debian or Ubuntu, and no SLURM of its own already (a slurm.conf it did not
# write is left alone and refused). No systemd needed: the daemons are started directly.
#
#   scripts/slurm_single_node.sh start   install what is missing, write the config, start
#                                        munged, slurmctld and slurmd; wait for the node
#   scripts/slurm_single_node.sh stop    stop slurmd, slurmctld and munged (the config stays)
#   scripts/slurm_single_node.sh status  sinfo and the daemons' pids
#
# Logs: /var/log/slurm/slurmctld.log and slurmd.log.
set -euo pipefail

CONF=/etc/slurm/slurm.conf
MARK="# written by sb3_wsis scripts/slurm_single_node.sh"
PIDS=/run/slurm
MUNGE_PID=/run/munge/munged.pid

say() { echo "slurm_single_node: $*" >&2; }

install_packages() {
    command -v slurmctld >/dev/null && command -v munged >/dev/null && return 0
    say "installing slurm-wlm and munge (apt-get)"
    DEBIAN_FRONTEND=noninteractive apt-get install -y slurm-wlm munge >/dev/null
}

alive() { [[ -f "$1" ]] && kill -0 "$(cat "$1")" 2>/dev/null; }

start_munge() {
    if [[ ! -s /etc/munge/munge.key ]]; then
        mungekey --create --keyfile /etc/munge/munge.key
        chown munge:munge /etc/munge/munge.key
        chmod 400 /etc/munge/munge.key
    fi
    mkdir -p /run/munge && chown munge:munge /run/munge
    alive "$MUNGE_PID" || runuser -u munge -- /usr/sbin/munged
    munge -n | unmunge >/dev/null # a credential made and read back: the key works
}

write_config() {
    if [[ -f "$CONF" ]] && ! grep -qxF "$MARK" "$CONF"; then
        say "$CONF exists and was not written by this script; not touching it"
        exit 2
    fi
    local node
    node=$(slurmd -C | head -n 1) # NodeName=... CPUs=... RealMemory=...
    mkdir -p /var/lib/slurm/slurmctld /var/lib/slurm/slurmd /var/log/slurm "$PIDS"
    chown slurm:slurm /var/lib/slurm/slurmctld /var/log/slurm "$PIDS"
    cat >"$CONF" <<EOF
$MARK
ClusterName=single
SlurmctldHost=$(hostname -s)
SlurmUser=slurm
AuthType=auth/munge
MpiDefault=none
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/lib/slurm/slurmd
SlurmctldPidFile=$PIDS/slurmctld.pid
SlurmdPidFile=$PIDS/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
# No cgroups: processes are tracked through /proc, so this works in a container too.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
$node State=UNKNOWN
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
}

start() {
    install_packages
    start_munge
    write_config
    alive "$PIDS/slurmctld.pid" || slurmctld
    alive "$PIDS/slurmd.pid" || slurmd
    for _ in $(seq 60); do
        if sinfo --noheader --format=%t 2>/dev/null | grep -qx idle; then
            sinfo
            return 0
        fi
        sleep 1
    done
    say "the node did not come up idle; see /var/log/slurm/slurmctld.log and slurmd.log"
    sinfo || true
    exit 1
}

stop_one() {
    local pidfile=$1 name=$2 pid
    alive "$pidfile" || return 0
    pid=$(cat "$pidfile")
    kill "$pid"
    for _ in $(seq 30); do
        kill -0 "$pid" 2>/dev/null || return 0
        sleep 0.5
    done
    say "$name ($pid) did not stop after SIGTERM"
    return 1
}

stop() {
    stop_one "$PIDS/slurmd.pid" slurmd
    stop_one "$PIDS/slurmctld.pid" slurmctld
    stop_one "$MUNGE_PID" munged
}

status() {
    sinfo || true
    for f in "$PIDS/slurmctld.pid" "$PIDS/slurmd.pid" "$MUNGE_PID"; do
        if alive "$f"; then echo "$(basename "$f" .pid): $(cat "$f")"; else echo "$(basename "$f" .pid): not running"; fi
    done
}

[[ $EUID -eq 0 ]] || { say "needs root"; exit 2; }
case ${1:-} in
    start) start ;;
    stop) stop ;;
    status) status ;;
    *) sed -n '9,12p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2 ;;
esac
