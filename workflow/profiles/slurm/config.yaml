# SLURM profile (snakemake-executor-plugin-slurm). Use:
#   snakemake all --config budget=paper --workflow-profile workflow/profiles/slurm
# Set your account and partition below (or with --default-resources on the command line).
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
rerun-incomplete: true
default-resources:
  slurm_account: "your_account"
  slurm_partition: "your_partition"
  mem_mb: 4000
  runtime: 60
  cpus_per_task: 1
