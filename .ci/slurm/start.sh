#!/usr/bin/env bash
# Start a single-node SLURM test cluster on this machine (munged, slurmctld, slurmd; no accounting) and
# wait until its node is idle. Used by tests/test_slurm_cluster.py; .ci/slurm/stop.sh stops it again.
#
#   SLURM_CI_CONF_DIR   where slurm.conf is written       (default /etc/slurm; another directory needs
#                       `export SLURM_CONF=$SLURM_CI_CONF_DIR/slurm.conf` for sbatch, sinfo, snakemake)
#   SLURM_CI_STATE_DIR  state, spool, logs and pid files  (default /var/spool/slurm-ci)
#   SLURM_CI_PARTITION  the one partition                 (default debug)
#   SLURM_CI_TIMEOUT    seconds to wait for an idle node   (default 60)
#
# Idempotent: daemons it started before (pid files in the state dir) that still run with the same
# slurm.conf are kept; with another slurm.conf they are restarted. A munged that already answers (the
# system's) is used as it is and never stopped by stop.sh. Run as root (slurmd runs jobs as their user).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
export PATH="$PATH:/usr/sbin:/sbin"

CONF_DIR="${SLURM_CI_CONF_DIR:-/etc/slurm}"
STATE="${SLURM_CI_STATE_DIR:-/var/spool/slurm-ci}"
PARTITION="${SLURM_CI_PARTITION:-debug}"
TIMEOUT="${SLURM_CI_TIMEOUT:-60}"
CONF="$CONF_DIR/slurm.conf"
MARK="# written by .ci/slurm/start.sh"
export SLURM_CONF="$CONF"

die() { echo "slurm-ci: $*" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || die "run as root (slurmctld/slurmd/munged need it)"
for cmd in slurmctld slurmd sinfo scontrol munged munge unmunge; do
    command -v "$cmd" >/dev/null 2>&1 || die "$cmd not found: run .ci/slurm/install.sh first"
done

# pid of daemon $1 from its pid file in $STATE if that process is alive and is that daemon, else empty
our_pid() {
    local pid
    pid="$(cat "$STATE/$1.pid" 2>/dev/null || true)"
    [[ "$pid" =~ ^[0-9]+$ ]] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$1" ] &&
        [ "$(awk '{print $3}' "/proc/$pid/stat" 2>/dev/null)" != Z ] && echo "$pid"
    return 0
}

show_logs() {
    local f
    for f in "$STATE/slurmctld.log" "$STATE/slurmd.log" /var/log/munge/munged.log; do
        [ -f "$f" ] && { echo "---- tail of $f"; tail -n 40 "$f"; }
    done >&2
    return 0
}

mkdir -p "$STATE/ctld" "$STATE/slurmd" "$CONF_DIR"

# --- munge ------------------------------------------------------------------------------------------
munge_ok() { munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }
if munge_ok; then
    if [ -n "$(our_pid munged)" ]; then echo "slurm-ci: munged already running (ours)"
    else echo "slurm-ci: munged already running (not ours: left alone by stop.sh)"; fi
else
    key=/etc/munge/munge.key
    muser=root
    id munge >/dev/null 2>&1 && muser=munge
    if [ ! -s "$key" ]; then
        mkdir -p /etc/munge
        dd if=/dev/urandom of="$key" bs=1 count=1024 status=none
        echo "slurm-ci: created $key"
    fi
    mkdir -p /run/munge /var/lib/munge /var/log/munge
    chown "$muser:" "$key" /run/munge /var/lib/munge /var/log/munge
    chmod 0400 "$key"
    chmod 0755 /run/munge
    chmod 0700 /etc/munge /var/lib/munge /var/log/munge
    if [ "$muser" = munge ]; then
        runuser -u munge -- munged
    else
        munged --force
    fi
    for _ in $(seq 50); do munge_ok && break; sleep 0.1; done
    munge_ok || { show_logs; die "munged did not start"; }
    cp /run/munge/munged.pid "$STATE/munged.pid"
    echo "slurm-ci: started munged (pid $(cat "$STATE/munged.pid"))"
fi

# --- slurm.conf ---------------------------------------------------------------------------------------
node_line="$(slurmd -C | head -n 1)"        # NodeName=<host> CPUs=.. Boards=.. ... RealMemory=..
node="$(sed -n 's/^NodeName=\([^ ]*\).*/\1/p' <<<"$node_line")"
[ -n "$node" ] || die "could not read the node from 'slurmd -C': $node_line"
conf="$(cat <<CONF
$MARK: a single-node test cluster, no accounting
ClusterName=ci
SlurmctldHost=$(hostname -s)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/slurmd
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/slurmctld.log
SlurmdLogFile=$STATE/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
ReturnToService=2
MinJobAge=300
KillWait=10
InactiveLimit=0
$node_line State=UNKNOWN
PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
)"

if [ -f "$CONF" ] && ! grep -qF "$MARK" "$CONF"; then
    die "$CONF exists and was not written by this script; set SLURM_CI_CONF_DIR to another directory"
fi

ctld="$(our_pid slurmctld)"
slurmd_pid="$(our_pid slurmd)"
if [ -n "$ctld" ] && [ -n "$slurmd_pid" ] && [ "$(cat "$CONF")" = "$conf" ]; then
    echo "slurm-ci: slurmctld ($ctld) and slurmd ($slurmd_pid) already running with this slurm.conf"
else
    "$here/stop.sh" slurmd slurmctld          # ours from an earlier run, if any
    for d in slurmctld slurmd; do
        for pid in $(pgrep -x "$d" || true); do   # zombies (never reaped in some containers) do not count
            [ "$(awk '{print $3}' "/proc/$pid/stat" 2>/dev/null || echo Z)" = Z ] ||
                die "a $d not started by this script is running (pid $pid): stop it first"
        done
    done
    printf '%s\n' "$conf" >"$CONF"
    for f in "$STATE/slurmctld.log" "$STATE/slurmd.log"; do [ -f "$f" ] && mv -f "$f" "$f.old"; done
    slurmctld -c -f "$CONF" || { show_logs; die "slurmctld failed to start"; }
    slurmd -c -f "$CONF" || { show_logs; die "slurmd failed to start"; }
    echo "slurm-ci: started slurmctld and slurmd ($CONF, state in $STATE)"
fi

# --- wait for the node ------------------------------------------------------------------------------
state=""
for _ in $(seq $((TIMEOUT * 2))); do
    state="$(sinfo -h -n "$node" -o '%T' 2>/dev/null | head -n 1 || true)"
    case "$state" in
        idle | mixed | allocated) break ;;
        down* | drain* | fail*) scontrol update nodename="$node" state=resume >/dev/null 2>&1 || true ;;
    esac
    sleep 0.5
done
case "$state" in
    idle | mixed | allocated) ;;
    *) show_logs; die "node $node not idle after ${TIMEOUT}s (state: '${state:-no answer from slurmctld}')" ;;
esac
echo "slurm-ci: node $node is $state in partition $PARTITION"
[ "$CONF" = /etc/slurm/slurm.conf ] || echo "slurm-ci: export SLURM_CONF=$CONF"
