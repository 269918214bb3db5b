#!/usr/bin/env bash
# A one-node Slurm cluster for the tests, all of it under one folder: `cluster.sh start DIR`
# writes DIR/slurm.conf and a munge key, starts munged, slurmctld and slurmd (as root, from
# Debian's slurmctld, slurmd, slurm-client and munge packages) and waits until `sinfo` shows the
# node idle; `cluster.sh stop DIR` ends exactly the daemons it started, by their pid files.
# Clients reach the cluster with SLURM_CONF=DIR/slurm.conf. `cluster.sh start DIR OWNER` also
# leaves a watcher that stops the cluster and removes DIR once process OWNER has exited (a test
# binary, however it ends: a failed test, a kill). Exit 1 with the reason on stderr (and what
# the daemons logged) when the cluster cannot start; `start` then stops what it began.
set -euo pipefail

usage() { echo "usage: $0 start DIR [OWNER_PID] | stop DIR" >&2; exit 2; }
[ $# -ge 2 ] && [ $# -le 3 ] || usage
action=$1
dir=$(cd "$2" 2>/dev/null && pwd) || { echo "$2: no such folder" >&2; exit 2; }
owner=${3:-}
self="$(cd "$(dirname "$0")" && pwd)/$(basename "$0")"
node=localnode
# The daemons, in the order they start; stopped in reverse.
daemons=(munged slurmctld slurmd)

fail() {
    echo "slurm test cluster: $*" >&2
    for log in "$dir"/*.log; do
        [ -s "$log" ] && { echo "--- $log (last lines)" >&2; tail -n 15 "$log" >&2; }
    done
    stop
    exit 1
}

# A TCP port from $1 up that nothing on this machine listens on.
free_port() {
    local port=$1
    while (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; do port=$((port + 1)); done
    echo "$port"
}

# The pid in DIR/NAME.pid if that process is still the daemon started here: its command line
# names this folder (a pid the system reused for another process is left alone).
pid_of() {
    local file="$dir/$1.pid" pid
    [ -s "$file" ] || return 1
    pid=$(tr -dc 0-9 <"$file")
    [ -n "$pid" ] && tr '\0' ' ' <"/proc/$pid/cmdline" 2>/dev/null | grep -qF "$dir" || return 1
    echo "$pid"
}

write_config() {
    mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
    chmod 700 "$dir/munge"
    head -c 1024 /dev/urandom >"$dir/munge/munge.key"
    chmod 400 "$dir/munge/munge.key"
    local ctld_port slurmd_port
    ctld_port=$(free_port 16817)
    slurmd_port=$(free_port $((ctld_port + 1)))
    cat >"$dir/slurm.conf" <<CONF
ClusterName=stickslip
SlurmctldHost=$(hostname)(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
NodeName=$node NodeHostname=$(hostname) NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
}

start() {
    for tool in munged slurmctld slurmd sinfo; do
        command -v "$tool" >/dev/null || fail "$tool is not installed (apt-get install slurmctld slurmd slurm-client munge)"
    done
    [ "$(id -u)" -eq 0 ] || fail "the daemons run as root here, and this is $(id -un)"
    write_config
    export SLURM_CONF="$dir/slurm.conf"
    munged --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
        --pid-file="$dir/munged.pid" --log-file="$dir/munged.log" --seed-file="$dir/munge/seed" \
        || fail "munged does not start"
    slurmctld -f "$SLURM_CONF" || fail "slurmctld does not start"
    slurmd -f "$SLURM_CONF" -N "$node" || fail "slurmd does not start"
    for _ in $(seq 120); do
        if [ "$(sinfo -h -n "$node" -o %t 2>/dev/null)" = idle ]; then
            [ -z "$owner" ] || watch_owner
            echo "SLURM_CONF=$SLURM_CONF"
            return 0
        fi
        sleep 0.5
    done
    fail "the node is not idle after 60 s: sinfo shows '$(sinfo -h -n "$node" -o '%t %E' 2>&1)'"
}

# Stops the cluster and removes its folder once process $owner has exited; in a session of its
# own, with no standard stream of the caller's, so that nothing waits for it.
watch_owner() {
    setsid bash -c 'while kill -0 "$1" 2>/dev/null; do sleep 1; done; "$2" stop "$3"; rm -rf "$3"' \
        watcher "$owner" "$self" "$dir" </dev/null >/dev/null 2>&1 &
}

stop() {
    if [ -f "$dir/slurm.conf" ] && command -v scancel >/dev/null; then
        SLURM_CONF="$dir/slurm.conf" timeout 10 scancel --quiet --user="$(id -un)" 2>/dev/null || true
    fi
    local i pid
    for ((i = ${#daemons[@]} - 1; i >= 0; i--)); do
        pid=$(pid_of "${daemons[i]}") || continue
        kill -TERM "$pid" 2>/dev/null || continue
        for _ in $(seq 50); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.2
        done
        kill -KILL "$pid" 2>/dev/null || true
    done
}

case $action in
start) start ;;
stop) stop ;;
*) usage ;;
esac
