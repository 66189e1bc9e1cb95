# Workflow config the SLURM profile adds (its `configfile:` entry): every training job asks for at most one
# day, runs longer than that train in resumable segments. `--config max_job_minutes=2880` changes the cap,
# `--config max_job_minutes=null` drops it. A `--configfile` of your own replaces this file: give the cap there.
max_job_minutes: 1440
