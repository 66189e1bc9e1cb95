# Across chapters: reports/reproduction.md (every target of the contract, each chapter's section).


rule reproduction_report:
    """Our numbers beside the thesis's for every target, and whether each claim holds, at the budget in force."""
    input:
        sections=REPRO_SECTIONS,
        targets=f"{REPO}/workflow/targets.yaml",
    output:
        report("reports/reproduction.md", caption="../report/reproduction.rst", category="Report"),
    log:
        f"results/{BUDGET}/report/logs/reproduction_report.log",
    params:
        budget=BUDGET,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.common.reproduction --targets {input.targets} --budget {params.budget}"
        " --sections {input.sections} --evidence {REPO}/evidence --out {output}"


# Aggregation, plots and tables are light: they run where snakemake runs, never as cluster jobs.
localrules:
    reproduction_report,
