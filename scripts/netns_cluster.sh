#!/usr/bin/env bash
# Several "machines" on this one: network namespaces joined by a bridge, each with its own
# interface and address, so a Dask scheduler and its workers talk over a network and not over
# loopback, and one of them can be lost (its cable pulled, its processes killed) on purpose.
# They share this machine's file system, as lab machines share an NFS mount.
#
# Needs root and iproute2 (ip netns). docs/scaling.md ("Several machines on one") uses it, and
# tests/test_hosts.py runs the reproduction on it.
#
#   scripts/netns_cluster.sh up NAME N       N hosts NAME-1 .. NAME-N at 10.212.0.1 .. 10.212.0.N,
#                                            on a switch NAME-sw (a bridge in a namespace of its
#                                            own, so this machine's own network is not touched)
#   ip netns exec NAME-I COMMAND             run COMMAND on host I
#   scripts/netns_cluster.sh unplug NAME I   pull host I's cable: it drops off the network, its
#                                            processes go on
#   scripts/netns_cluster.sh off NAME I      host I loses power: its cable first (nothing it
#                                            sends on dying reaches the others), then SIGKILL to
#                                            every process it runs
#   scripts/netns_cluster.sh down NAME       every host off, the namespaces deleted (what up made)
#
# The subnet is the same for every NAME: each cluster has a switch of its own, so two of them
# (two test runs) never meet.
set -euo pipefail

SUBNET=10.212.0

usage() {
    sed -n '10,20p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

host_ip() { echo "$SUBNET.$1"; }

members() { ip netns list | awk '{print $1}' | grep -E "^$1-([0-9]+|sw)$" || true; }

kill_all_in() {
    # Every process whose network is the namespace $1, until none is left (a nanny may fork
    # a new worker between two looks).
    local pids
    for _ in 1 2 3 4 5 6 7 8 9 10; do
        pids=$(ip netns pids "$1" 2>/dev/null || true)
        [[ -z "$pids" ]] && return 0
        # shellcheck disable=SC2086 (one argument per pid)
        kill -KILL $pids 2>/dev/null || true
        sleep 0.2
    done
    echo "netns_cluster: processes left in $1: $(ip netns pids "$1" | tr '\n' ' ')" >&2
    return 1
}

up() {
    local name=$1 n=$2 i
    [[ "$n" =~ ^[1-9][0-9]{0,2}$ && "$n" -le 250 ]] || { echo "netns_cluster: N must be 1..250, got '$n'" >&2; exit 2; }
    if [[ -n "$(members "$name")" ]]; then
        echo "netns_cluster: namespaces $name-* exist already (scripts/netns_cluster.sh down $name)" >&2
        exit 2
    fi
    # Half a cluster is worse than none: a failing step takes down what the others made.
    trap 'down "$name" || true' ERR
    ip netns add "$name-sw"
    ip -n "$name-sw" link add br0 type bridge
    ip -n "$name-sw" link set br0 up
    for ((i = 1; i <= n; i++)); do
        ip netns add "$name-$i"
        # The cable: port h$i on the switch, eth0 on the host.
        ip -n "$name-sw" link add "h$i" type veth peer name eth0 netns "$name-$i"
        ip -n "$name-sw" link set "h$i" master br0 up
        ip -n "$name-$i" addr add "$(host_ip "$i")/24" dev eth0
        ip -n "$name-$i" link set eth0 up
        ip -n "$name-$i" link set lo up
    done
}

unplug() {
    # Deleting one end of a veth pair deletes both: the host keeps no interface but lo.
    ip -n "$1-sw" link del "h$2" 2>/dev/null || true
}

off() {
    unplug "$1" "$2"
    kill_all_in "$1-$2"
}

down() {
    local name=$1 ns status=0
    for ns in $(members "$name"); do
        kill_all_in "$ns" || status=1
        ip netns del "$ns" || status=1
    done
    return $status
}

[[ $# -ge 2 ]] || usage
case $1 in
    up) [[ $# -eq 3 ]] || usage; up "$2" "$3" ;;
    unplug) [[ $# -eq 3 ]] || usage; unplug "$2" "$3" ;;
    off) [[ $# -eq 3 ]] || usage; off "$2" "$3" ;;
    down) [[ $# -eq 2 ]] || usage; down "$2" ;;
    *) usage ;;
esac
