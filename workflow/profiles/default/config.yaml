# Local default profile, picked up automatically by snakemake for this workflow.
rerun-incomplete: true
printshellcmds: true
