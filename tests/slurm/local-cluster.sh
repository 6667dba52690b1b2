#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the end-to-end test of `ctopt sweep --slurm`
# (tests/tests/sweep_slurm.rs): installs Debian's slurm-wlm and munge where missing, writes a
# slurm.conf for localhost with this machine's CPUs, and starts munged (unless one already
# answers), slurmctld and one slurmd. Run as root. Idempotent: a running cluster that answers
# `sinfo` is left alone. Only the daemons this script started (their pids are kept in
# /run/ctopt-local-cluster.pids) are ever stopped, and only a slurm.conf it wrote is rewritten.
#
#   tests/slurm/local-cluster.sh          # start (or check) the cluster
#   tests/slurm/local-cluster.sh stop     # stop the daemons it started
set -euo pipefail

CONF_DIR=/etc/slurm
LOG_DIR=/var/log/slurm
PIDS=/run/ctopt-local-cluster.pids
MARK='# Written by tests/slurm/local-cluster.sh'

stop() {
    [ -f "$PIDS" ] || return 0
    local pids
    pids=$(cat "$PIDS")
    for p in $pids; do kill "$p" 2>/dev/null || true; done
    for _ in $(seq 1 50); do
        local alive=0
        for p in $pids; do kill -0 "$p" 2>/dev/null && alive=1; done
        [ "$alive" = 0 ] && break
        sleep 0.2
    done
    for p in $pids; do kill -9 "$p" 2>/dev/null || true; done
    rm -f "$PIDS"
}

# The pid a daemon wrote to its pid file, appended to $PIDS.
remember() {
    for _ in $(seq 1 50); do
        if [ -s "$1" ]; then
            cat "$1" >>"$PIDS"
            return 0
        fi
        sleep 0.1
    done
    echo "local-cluster.sh: $1 did not appear" >&2
    return 1
}

# Runs a daemon without the caller's open files beyond stdin, stdout and stderr: it outlives
# the caller (a test runner, a build holding a lock file) and would otherwise keep them open.
detached() {
    (
        for fd in /proc/"$BASHPID"/fd/*; do
            fd=${fd##*/}
            case $fd in 0 | 1 | 2) ;; *) eval "exec $fd>&-" 2>/dev/null || true ;; esac
        done
        exec "$@"
    )
}

if [ "${1:-}" = "stop" ]; then
    stop
    exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
    echo "local-cluster.sh: must run as root (it installs packages and starts daemons)" >&2
    exit 1
fi

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
    || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null || true
    apt-get install -y -qq slurm-wlm munge >/dev/null
fi

if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
    echo "local-cluster.sh: a Slurm cluster already answers: $(sinfo -h -o '%N %c CPUs %T')"
    exit 0
fi
# Never overwrite a configuration this script did not write (a real cluster's node).
if [ -f "$CONF_DIR/slurm.conf" ] && ! grep -qF "$MARK" "$CONF_DIR/slurm.conf"; then
    echo "local-cluster.sh: $CONF_DIR/slurm.conf exists and was not written by this script; not touching it" >&2
    exit 1
fi
stop

host=$(hostname -s)
# The node's line as slurmd itself measures it (CPUs, sockets, cores, memory).
node=$(slurmd -C | head -n 1)
case "$node" in
    NodeName=*) ;;
    *) echo "local-cluster.sh: 'slurmd -C' printed no node line: $node" >&2; exit 1 ;;
esac
node="NodeName=$host ${node#NodeName=* }"

mkdir -p "$CONF_DIR" "$LOG_DIR" /var/spool/slurmctld /var/spool/slurmd /run/munge \
    /var/lib/munge /var/log/munge
cat > "$CONF_DIR/slurm.conf" <<CONF
$MARK: a one-node cluster for the sweep test.
ClusterName=ctopt-local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOG_DIR/slurmctld.log
SlurmdLogFile=$LOG_DIR/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmdTimeout=60
$node State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    echo "local-cluster.sh: using the munged that is running"
else
    if [ ! -s /etc/munge/munge.key ]; then
        dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
    fi
    chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
    chmod 0700 /etc/munge
    chmod 0400 /etc/munge/munge.key
    rm -f /run/munge/munged.pid
    detached runuser -u munge -- munged || { echo "local-cluster.sh: munged did not start" >&2; exit 1; }
    remember /run/munge/munged.pid
fi
rm -f /run/slurmctld.pid /run/slurmd.pid
detached slurmctld || { echo "local-cluster.sh: slurmctld did not start; see $LOG_DIR/slurmctld.log" >&2; exit 1; }
remember /run/slurmctld.pid
detached slurmd || { echo "local-cluster.sh: slurmd did not start; see $LOG_DIR/slurmd.log" >&2; exit 1; }
remember /run/slurmd.pid

for _ in $(seq 1 60); do
    if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
        echo "local-cluster.sh: up: $(sinfo -h -o '%N %c CPUs %T')"
        exit 0
    fi
    sleep 1
done
echo "local-cluster.sh: the node did not come up within 60 s:" >&2
sinfo >&2 || true
tail -n 20 "$LOG_DIR/slurmctld.log" "$LOG_DIR/slurmd.log" >&2 || true
exit 1
