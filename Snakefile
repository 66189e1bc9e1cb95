import os

# Top-level workflow: reads workflow/config.yaml and includes the rule files; nothing else lives here.
#   snakemake figures/fig6_3.pdf -c2                      (quick budget, the default)
#   snakemake figures/fig6_3.pdf -c2 --config budget=smoke
#   snakemake figures/fig6_3.pdf --config budget=paper --workflow-profile workflow/profiles/slurm

configfile: os.path.join(workflow.basedir, "workflow", "config.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/ch6.smk"
include: "workflow/rules/ch3.smk"
include: "workflow/rules/ch4.smk"
include: "workflow/rules/ch5.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/evidence.smk"
