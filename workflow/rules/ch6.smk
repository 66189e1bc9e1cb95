# Chapter 6 (thesis Sec. 6.4-6.5): train -> aggregate (CSV) -> plot. Restyling a figure never retrains.
# A run is named by its method and an optional variant: `sac_reg`, `sac_reg@regulator.lam=0.05`,
# `sac_reg@noise=0.1`; figures list methods, tasks and variants in workflow/config.yaml.
from chapters.ch6_regulator.config import load_config as ch6_load_config
from chapters.ch6_regulator.tasks import TASK_NAMES as CH6_TASKS
from chapters.ch6_regulator.variants import check_variants, parse_run_name, run_name

CH6 = chapter("ch6")
CH6_METHODS = ch6_load_config(repo_path(CH6.method_config))
CH6.check_names("ch6", CH6_METHODS.methods, CH6_TASKS)
check_variants(CH6_METHODS, CH6.figures)
CH6_WORKFLOW_CONFIG = chapter_config_file("ch6")  # what its jobs read: overrides applied
CH6_BUDGET = budget_of("ch6")
CH6_RUNS = "results/{budget}/ch6/runs/{task}/{method}/seed{seed}"
CH6_CURVES = {"fig6_3", "fig6_4", "fig6_6"}  # learning-curve grids: methods x tasks
CH6_TARGETS = [
    "figures/fig6_3.pdf",
    "figures/fig6_4.pdf",
    "figures/fig6_5.pdf",
    "figures/fig6_6.pdf",
    "figures/fig6_7.pdf",
    "tables/table6_1.md",
    "tables/table6_2.md",
    "tables/table6_3.md",
]
REPRO_SECTIONS.append(f"results/{BUDGET}/ch6/reproduction.md")


wildcard_constraints:
    task="[A-Za-z0-9]+",
    method="[^/]+",
    seed="[0-9]+",
    fig="(fig|table)6_[0-9]+|evidence",


def ch6_run_files(fig):
    spec = CH6.spec(fig)  # a figure's runs, or (fig == "evidence") the evidence claims' runs
    names = [run_name(m, v) for m in spec.methods for v in spec.variants]
    return expand(CH6_RUNS + "/train.csv", budget=BUDGET, task=spec.tasks, method=names, seed=CH6_BUDGET.seeds)


def ch6_train_args(wildcards):
    run = parse_run_name(wildcards.method)
    args = [f"--method {run.method}", *(f"--set {o}" for o in run.overrides)]
    return " ".join(args + ([f"--noise {run.noise}"] if run.noise else []))


rule ch6_train:
    """One training run of a chapter-6 method (or variant) on a task with one seed; resumes from its checkpoint."""
    output:
        log=CH6_RUNS + "/train.csv",
        model=CH6_RUNS + "/model.zip",
        provenance=CH6_RUNS + "/provenance.json",
    log:
        "results/{budget}/ch6/logs/{task}_{method}_seed{seed}.log",
    params:
        run=CH6_RUNS,
        args=ch6_train_args,
        version=CH6.env_version,
        method_config=repo_path(CH6.method_config),
        steps=lambda wc: f"{CH6_BUDGET.for_task(wc.task).total_timesteps:,}",
        segment=segment_arg(),
    message:
        f"ch6: train {{wildcards.method}} on {{wildcards.task}}, seed {{wildcards.seed}}:"
        f" {{params.steps}} env steps (budget {BUDGET})"
    threads: 1
    retries: train_retries(CH6, [CH6_BUDGET.for_task(t) for t in CH6_TASKS], CH6_METHODS.methods)
    resources:
        mem_mb=lambda wc: train_mem_mb(CH6_BUDGET.for_task(wc.task)),
        runtime=lambda wc: train_job_runtime(CH6, CH6_BUDGET.for_task(wc.task), parse_run_name(wc.method).method),
        gpu=train_gpu(CH6),
        gres=train_gres(CH6),
        gpu_slots=train_gpu_slots(CH6),
    shell:
        "{PY} -m chapters.ch6_regulator.train {params.args} --task {wildcards.task}"
        " --seed {wildcards.seed} --budget {wildcards.budget} --budget-file {CH6_WORKFLOW_CONFIG}"
        " --config {params.method_config} --env-version {params.version} --threads {threads}"
        " {params.segment} --out '{params.run}' > '{log}' 2>&1"


rule ch6_aggregate:
    """Stack the runs of one figure into a tidy CSV (one row per method, variant, task, seed, logged step)."""
    input:
        lambda wc: ch6_run_files(wc.fig),
    output:
        csv="results/{budget}/ch6/{fig}.csv",
        provenance="results/{budget}/ch6/{fig}.provenance.json",
    log:
        "results/{budget}/ch6/logs/ch6_aggregate_{fig}.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch6_regulator.aggregate --out {output.csv} {input:q}"


rule ch6_learning_curves:
    """Figs. 6.3, 6.4 and 6.6: return, cumulative cost, return/log-cost x tasks, one line per method."""
    input:
        csv=f"results/{BUDGET}/ch6/{{fig}}.csv",
    output:
        pdf=report("figures/{fig}.pdf", caption="../report/ch6_learning_curves.rst", category="Chapter 6"),
        provenance="figures/{fig}.provenance.json",
    log:
        f"results/{BUDGET}/ch6/logs/ch6_learning_curves_{{fig}}.log",
    wildcard_constraints:
        fig="|".join(sorted(CH6_CURVES)),
    params:
        budget=BUDGET,
        tasks=lambda wc: CH6.figures[wc.fig].tasks,
        method_config=repo_path(CH6.method_config),
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch6_regulator.learning_curves --figure {wildcards.fig} --data {input.csv}"
        " --out {output.pdf} --tasks {params.tasks} --budget {params.budget}"
        " --budget-file {CH6_WORKFLOW_CONFIG} --config {params.method_config}"


rule fig6_5:
    """Fig. 6.5: the lambda and beta ablation of SAC-Reg on Ant."""
    input:
        csv=f"results/{BUDGET}/ch6/fig6_5.csv",
    output:
        pdf=report("figures/fig6_5.pdf", caption="../report/fig6_5.rst", category="Chapter 6"),
        provenance="figures/fig6_5.provenance.json",
    log:
        f"results/{BUDGET}/ch6/logs/fig6_5.log",
    params:
        budget=BUDGET,
        method=CH6.figures["fig6_5"].methods[0],
        method_config=repo_path(CH6.method_config),
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch6_regulator.fig6_5 --data {input.csv} --out {output.pdf} --method {params.method}"
        " --budget {params.budget} --budget-file {CH6_WORKFLOW_CONFIG} --config {params.method_config}"


rule ch6_actuation:
    """Sec. 6.5.7: 500 steps of the trained SAC-Reg agent on Ant (first seed): a, rho, rho * a, costs."""
    input:
        model=lambda wc: expand(
            CH6_RUNS + "/model.zip",
            budget=wc.budget,
            task=CH6.figures["fig6_7"].tasks[0],
            method=CH6.figures["fig6_7"].methods[0],
            seed=CH6_BUDGET.seeds[0],
        ),
    output:
        "results/{budget}/ch6/fig6_7_actuation.csv",
    log:
        "results/{budget}/ch6/logs/ch6_actuation.log",
    params:
        algo=lambda wc: parse_run_name(CH6.figures["fig6_7"].methods[0]).method,
        task=CH6.figures["fig6_7"].tasks[0],
        version=CH6.env_version,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch6_regulator.actuation --model {input.model} --algo {params.algo}"
        " --task {params.task} --env-version {params.version} --out {output}"


rule fig6_7:
    """Fig. 6.7: per-joint raw action, regulator weight, scaled action; expected vs actual cost."""
    input:
        f"results/{BUDGET}/ch6/fig6_7_actuation.csv",
    output:
        pdf=report("figures/fig6_7.pdf", caption="../report/fig6_7.rst", category="Chapter 6"),
        provenance="figures/fig6_7.provenance.json",
    log:
        f"results/{BUDGET}/ch6/logs/fig6_7.log",
    params:
        budget=BUDGET,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch6_regulator.fig6_7 --data {input} --out {output.pdf} --budget {params.budget}"
        " --budget-file {CH6_WORKFLOW_CONFIG}"


rule table6_3:
    """Table 6.3: SAC-Reg return and cumulative cost at checkpoints under noise, thesis values beside."""
    input:
        csv=f"results/{BUDGET}/ch6/table6_3.csv",
    output:
        csv="tables/table6_3.csv",
        md="tables/table6_3.md",
        provenance="tables/table6_3.provenance.json",
    log:
        f"results/{BUDGET}/ch6/logs/table6_3.log",
    params:
        budget=BUDGET,
        steps=CH6_BUDGET.total_timesteps,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch6_regulator.table6_3 --data {input.csv} --total-steps {params.steps}"
        " --budget {params.budget} --csv {output.csv} --md {output.md}"


rule tables6_1_2:
    """Tables 6.1 / 6.2: relative return and cost of the baselines vs SAC-Reg / TD3-Reg (first method)."""
    input:
        csv=f"results/{BUDGET}/ch6/{{table}}.csv",
    output:
        csv="tables/{table}.csv",
        md="tables/{table}.md",
        provenance="tables/{table}.provenance.json",
    log:
        f"results/{BUDGET}/ch6/logs/tables6_1_2_{{table}}.log",
    wildcard_constraints:
        table="table6_1|table6_2",
    params:
        budget=BUDGET,
        methods=lambda wc: CH6.figures[wc.table].methods,
        tasks=lambda wc: CH6.figures[wc.table].tasks,
        method_config=repo_path(CH6.method_config),
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch6_regulator.tables6_1_2 --table {wildcards.table} --data {input.csv}"
        " --methods {params.methods} --tasks {params.tasks} --budget {params.budget}"
        " --config {params.method_config} --csv {output.csv} --md {output.md}"


rule ch6:
    """Every chapter-6 target."""
    input:
        CH6_TARGETS,


rule ch6_reproduction:
    """Chapter 6's section of reports/reproduction.md: our numbers beside the thesis's, a verdict per claim."""
    input:
        CH6_TARGETS,
    output:
        "results/{budget}/ch6/reproduction.md",
    log:
        "results/{budget}/ch6/logs/ch6_reproduction.log",
    params:
        method_config=repo_path(CH6.method_config),
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch6_regulator.claims --results results/{wildcards.budget}/ch6 --tables tables"
        " --budget {wildcards.budget} --config {params.method_config} --out {output}"


if CH6.evidence is not None:
    EVIDENCE_SECTIONS.append(f"results/{BUDGET}/ch6/evidence_claims.md")


rule ch6_evidence_claims:
    """The Fig. 6.3 / Tables 6.1-6.2 claim over seeds: per task and baseline, cost and return differences
    with 95 % bootstrap intervals and a verdict (`snakemake evidence --config budget=evidence`)."""
    input:
        csv="results/{budget}/ch6/evidence.csv",
    output:
        csv="results/{budget}/ch6/evidence_claims.csv",
        md="results/{budget}/ch6/evidence_claims.md",
    log:
        "results/{budget}/ch6/logs/ch6_evidence_claims.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch6_regulator.evidence --data {input.csv} --budget {wildcards.budget}"
        " --csv {output.csv} --md {output.md}"


# Aggregation, plots and tables are light: they run where snakemake runs, never as cluster jobs.
localrules:
    ch6_aggregate, ch6_learning_curves, fig6_5, ch6_actuation, fig6_7, table6_3, tables6_1_2, ch6, ch6_reproduction,
    ch6_evidence_claims,
