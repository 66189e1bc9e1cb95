#!/usr/bin/env bash
# Install SLURM (slurm-wlm: slurmctld, slurmd, sbatch, ...) and munge for the single-node test cluster
# of tests/test_slurm_cluster.py. Idempotent: does nothing when sbatch, slurmctld, slurmd and munged are
# already on the machine. Installation only: .ci/slurm/start.sh starts the daemons, stop.sh stops them.
set -euo pipefail

have_all() {
    local cmd
    for cmd in sbatch slurmctld slurmd munged; do
        PATH="$PATH:/usr/sbin:/sbin" command -v "$cmd" >/dev/null 2>&1 || return 1
    done
}

if have_all; then
    echo "slurm: already installed"
    exit 0
fi

SUDO=()
if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null 2>&1 || { echo "slurm: need root or sudo to install slurm-wlm and munge" >&2; exit 1; }
    SUDO=(sudo)
fi

export DEBIAN_FRONTEND=noninteractive
log="$(mktemp)"
if ! "${SUDO[@]}" apt-get install -y -q slurm-wlm munge >"$log" 2>&1; then
    # a fresh machine may have no package lists yet
    "${SUDO[@]}" apt-get update -q >>"$log" 2>&1 || true
    if ! "${SUDO[@]}" apt-get install -y -q slurm-wlm munge >>"$log" 2>&1; then
        tail -n 30 "$log" >&2
        echo "slurm: apt-get install slurm-wlm munge failed (log: $log)" >&2
        exit 1
    fi
fi
rm -f "$log"
have_all || { echo "slurm: installed, but sbatch/slurmctld/slurmd/munged still missing" >&2; exit 1; }
echo "slurm: installed slurm-wlm $(dpkg-query -W -f='${Version}' slurm-wlm 2>/dev/null || true)"
