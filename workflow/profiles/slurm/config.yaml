# SLURM profile (executor plugin snakemake-executor-plugin-slurm, a dependency of the package). Use:
#   export SBATCH_ACCOUNT=<your account> SBATCH_PARTITION=<your partition>   # both optional
#   snakemake all --config budget=paper --workflow-profile workflow/profiles/slurm
#
# Account and partition come from the environment, never from this file: it is tracked, and an edited
# tracked file marks the git state of every run's provenance.json dirty. SBATCH_ACCOUNT and
# SBATCH_PARTITION are the variables sbatch itself reads; the YTE block below (`?...` is Python,
# evaluated when snakemake reads the profile) turns them into the default resources slurm_account and
# slurm_partition, so the plugin passes them on as `sbatch -A ... -p ...`. Left unset, the plugin's own
# defaults apply: it guesses an account from `sacct` (or submits without one) and takes the cluster's
# default partition. A rule's own slurm_* resources or `--set-resources` still win.
# (Snakemake does expand `$VAR` in profile values, and again in default-resources values, but an unset
# variable stays the literal text `$VAR` and would reach sbatch as `-A '$VAR'`; hence YTE.)
#
# Status checks: the plugin asks `sacct` by default, which answers nothing on a cluster without job
# accounting (slurmdbd), so jobs would never be seen to finish. `squeue --states=all` works on every
# cluster whose MinJobAge is at least 2 minutes (the SLURM default is 5); the plugin itself falls back to
# sacct where MinJobAge is shorter. On a cluster with accounting, `--slurm-status-command sacct` on the
# command line overrides this.
#
# Job time limit: the `configfile:` entry adds max_job_minutes.yaml (max_job_minutes: 1440) to the workflow
# config, so every training job asks for at most a day and longer runs train in resumable segments. A
# `config:` entry would not do: snakemake replaces a profile's `config:` list wholesale with the command
# line's `--config`, so `--config budget=paper` would silently drop the cap. Config files merge instead:
# workflow/config.yaml, then this file, then `--config` on top (`--config max_job_minutes=2880` changes the
# cap, `max_job_minutes=null` drops it); only a `--configfile` of your own replaces this file.
__use_yte__: true
__definitions__:
  - import os
executor: slurm
slurm-status-command: squeue
configfile: max_job_minutes.yaml  # read from this folder: max_job_minutes 1440 (see above)
jobs: 100                     # jobs queued or running at once
latency-wait: 60              # seconds to wait for outputs on a shared file system to appear
retries: 1                    # one resubmission; a training run resumes from its checkpoint
rerun-incomplete: true
printshellcmds: true
default-resources:            # rules set their own mem_mb and runtime (training: from the budget)
  ?if os.environ.get("SBATCH_ACCOUNT"):
    slurm_account: ?os.environ["SBATCH_ACCOUNT"]
  ?if os.environ.get("SBATCH_PARTITION"):
    slurm_partition: ?os.environ["SBATCH_PARTITION"]
  mem_mb: 4000
  runtime: 60                 # minutes
  # no cpus_per_task: the plugin then requests each rule's `threads` (a default would override them)
