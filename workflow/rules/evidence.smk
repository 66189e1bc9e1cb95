# The evidence tier (issue 19): each chapter's headline claims over 3 seeds, verdicts with intervals.
#   snakemake evidence --config budget=evidence -c2      (builds every chapter's evidence runs and claims)
#   python -m chapters.common.evidence export --results results/evidence --dest evidence   (ships them)


rule evidence:
    """reports/evidence.md: every chapter's evidence claim table at the budget in force."""
    input:
        sections=EVIDENCE_SECTIONS,
    output:
        report("reports/evidence.md", caption="../report/evidence.rst", category="Report"),
    log:
        f"results/{BUDGET}/report/logs/evidence.log",
    params:
        budget=BUDGET,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.common.evidence report --budget {params.budget}"
        " --sections {input.sections} --out {output}"


localrules:
    evidence,
