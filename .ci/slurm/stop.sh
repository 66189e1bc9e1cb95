#!/usr/bin/env bash
# Stop the daemons that .ci/slurm/start.sh started, found by the pid files in its state directory
# (SLURM_CI_STATE_DIR, default /var/spool/slurm-ci), and nothing else: a pid whose process is gone or is
# another program is skipped. Jobs still in the test cluster are cancelled first, and the slurm.conf that
# start.sh wrote is removed with slurmctld. Safe to run twice.
#   .ci/slurm/stop.sh                     slurmd, slurmctld and munged (if start.sh started it)
#   .ci/slurm/stop.sh slurmd slurmctld    only these
set -euo pipefail
export PATH="$PATH:/usr/sbin:/sbin"
STATE="${SLURM_CI_STATE_DIR:-/var/spool/slurm-ci}"
export SLURM_CONF="${SLURM_CI_CONF_DIR:-/etc/slurm}/slurm.conf"
daemons=("$@")
[ ${#daemons[@]} -gt 0 ] || daemons=(slurmd slurmctld munged)

# a process that exists and is not a zombie (PID 1 of a container may never reap the daemons)
alive() { local st; st="$(awk '{print $3}' "/proc/$1/stat" 2>/dev/null)"; [ -n "$st" ] && [ "$st" != Z ]; }

our_pid() {
    local pid
    pid="$(cat "$STATE/$1.pid" 2>/dev/null || true)"
    [[ "$pid" =~ ^[0-9]+$ ]] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$1" ] && alive "$pid" && echo "$pid"
    return 0
}

# cancel what is left in our cluster, so no job step outlives its slurmd
if [[ " ${daemons[*]} " == *" slurmctld "* ]] && [ -n "$(our_pid slurmctld)" ] && command -v scancel >/dev/null 2>&1; then
    jobs="$(squeue -h -o '%i' 2>/dev/null || true)"
    if [ -n "$jobs" ]; then
        # shellcheck disable=SC2086
        scancel $jobs 2>/dev/null || true
        sleep 1
    fi
fi

for d in "${daemons[@]}"; do
    pid="$(our_pid "$d")"
    if [ -n "$pid" ]; then
        kill -TERM "$pid" 2>/dev/null || true
        for _ in $(seq 100); do alive "$pid" || break; sleep 0.2; done
        if alive "$pid"; then
            kill -KILL "$pid" 2>/dev/null || true
            echo "slurm-ci: $d (pid $pid) killed"
        else
            echo "slurm-ci: $d (pid $pid) stopped"
        fi
    fi
    rm -f "$STATE/$d.pid"
done

# without its controller, a slurm.conf left behind makes every `scontrol` (and so every snakemake start:
# the SLURM plugin asks `scontrol show config` on import) wait ~10 s for it; without one they fail at once
if [[ " ${daemons[*]} " == *" slurmctld "* ]] && [ -z "$(our_pid slurmctld)" ] &&
    grep -qsF "# written by .ci/slurm/start.sh" "$SLURM_CONF"; then
    rm -f "$SLURM_CONF"
fi
