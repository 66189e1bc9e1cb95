# Chapter 4 (thesis Sec. 4.4-4.6): train stage 1 (empty arena) -> stage 2 (cylinders, from stage 1) ->
# evaluate the stage-2 policies on the test suites -> Tables 4.1-4.5, 4.8; the training logs -> Figs. 4.5, 4.6.
# Figures list methods and stages (`tasks`), tables methods and one test suite, in workflow/config.yaml.
from chapters.ch4_formation.config import load_config as ch4_load_config

CH4 = chapter("ch4")
CH4_WORKFLOW_CONFIG = chapter_config_file("ch4")  # what its jobs read: overrides applied
CH4_BUDGET = budget_of("ch4")
CH4_CONFIG = repo_path(CH4.method_config)
CH4_CFG = ch4_load_config(CH4_CONFIG)
CH4_SUITES = ["goal_empty", "goal_cylinders", "obstacles", "spath", "configs", "teams"]
CH4.check_names("ch4", CH4_CFG.methods, [*CH4_CFG.stages, *CH4_SUITES])  # figures: stages, tables: suites
CH4_EVAL_SIZES = CH4_CFG.for_budget(BUDGET).evaluation
CH4_RUNS = "results/{budget}/ch4/runs/{stage}/{method}/seed{seed}"
CH4_EVAL = "results/{budget}/ch4/eval/{suite}/{method}/seed{seed}.csv"
CH4_CURVES = ["fig4_5", "fig4_6"]
CH4_TABLES = ["table4_1", "table4_2", "table4_3", "table4_4", "table4_5", "table4_8"]
CH4_TARGETS = [f"figures/{f}.pdf" for f in CH4_CURVES] + [f"tables/{t}.md" for t in CH4_TABLES]
CH4_TRAINED = [m for m, v in CH4_CFG.methods.items() if v.trained]


wildcard_constraints:
    stage="stage[0-9]+",
    suite="|".join(CH4_SUITES),


def ch4_init(wc):
    """The previous stage's final model for a stage that starts from one (Sec. 4.6.2), else nothing."""
    prev = CH4_CFG.stage(wc.stage).init_from
    if prev is None:
        return []
    return CH4_RUNS.format(budget=wc.budget, stage=prev, method=wc.method, seed=wc.seed) + "/model.pt"


def ch4_policy_model(wc):
    """The stage-2 model an evaluation loads: the method's own, or its `policy_from` source's; DMPC none."""
    m = CH4_CFG.method(wc.method)
    source = m.policy_from or wc.method
    if not CH4_CFG.method(source).trained:
        return []
    return CH4_RUNS.format(budget=wc.budget, stage=CH4_CFG.final_stage, method=source, seed=wc.seed) + "/model.pt"


def ch4_eval_files(table):
    """Per-trial CSVs of one table: every method x its seeds (DMPC is deterministic: the first seed only)."""
    spec = CH4.figures[table]
    files = []
    for method in spec.methods:
        seeds = CH4_BUDGET.seeds if (CH4_CFG.method(method).policy_from or CH4_CFG.method(method).trained) else CH4_BUDGET.seeds[:1]
        files += expand(CH4_EVAL, budget=BUDGET, suite=spec.tasks, method=method, seed=seeds)
    return files


def ch4_run_files(fig):
    spec = CH4.spec(fig)  # a figure's runs, or (fig == "evidence") the evidence claims' runs
    return expand(CH4_RUNS + "/train.csv", budget=BUDGET, stage=spec.tasks, method=spec.methods, seed=CH4_BUDGET.seeds)


def ch4_scale(wc):
    b = CH4_BUDGET
    eps = f", at most {b.total_episodes:,} episodes" if b.total_episodes else ""
    return f"{b.total_timesteps:,} env steps{eps} of <= {b.max_episode_steps or 1500:,} steps"


rule ch4_train:
    """One chapter-4 training run (method x stage x seed); stage 2 starts from stage 1; resumes from its checkpoint."""
    input:
        init=ch4_init,
    output:
        log=CH4_RUNS + "/train.csv",
        model=CH4_RUNS + "/model.pt",
        provenance=CH4_RUNS + "/provenance.json",
    log:
        "results/{budget}/ch4/logs/{stage}_{method}_seed{seed}.log",
    params:
        run=CH4_RUNS,
        init=lambda wc, input: f"--init '{input.init}'" if input.init else "",
        scale=ch4_scale,
        segment=segment_arg(),
    message:
        f"ch4: train {{wildcards.method}}, {{wildcards.stage}}, seed {{wildcards.seed}}: {{params.scale}}"
        f" (budget {BUDGET})"
    threads: 1
    retries: train_retries(CH4, [CH4_BUDGET], CH4_TRAINED)
    resources:
        mem_mb=lambda wc: train_mem_mb(CH4_BUDGET, obs_dim=3 * 52),
        runtime=lambda wc: train_job_runtime(CH4, CH4_BUDGET, wc.method),
        gpu=train_gpu(CH4),
        gres=train_gres(CH4),
        gpu_slots=train_gpu_slots(CH4),
    shell:
        "{PY} -m chapters.ch4_formation.train --method {wildcards.method} --stage {wildcards.stage}"
        " --seed {wildcards.seed} --budget {wildcards.budget} --budget-file {CH4_WORKFLOW_CONFIG}"
        " --config {CH4_CONFIG} {params.init} --threads {threads} --no-progress {params.segment}"
        " --out '{params.run}' > '{log}' 2>&1"


rule ch4_eval:
    """One method on one test suite (Sec. 4.6.2-4.6.6): a CSV row per trial."""
    input:
        model=ch4_policy_model,
    output:
        CH4_EVAL,
    log:
        "results/{budget}/ch4/logs/eval_{suite}_{method}_seed{seed}.log",
    params:
        model=lambda wc, input: f"--model '{input.model}'" if input.model else "",
        trials=lambda wc: f"{CH4_EVAL_SIZES.n_trials(wc.suite):,}",
    message:
        f"ch4: evaluate {{wildcards.method}} (seed {{wildcards.seed}}) on {{wildcards.suite}}:"
        f" {{params.trials}} trials (budget {BUDGET})"
    threads: 1
    resources:
        runtime=60,
    shell:
        "{PY} -m chapters.ch4_formation.evaluation --method {wildcards.method} --suite {wildcards.suite}"
        " --seed {wildcards.seed} {params.model} --budget {wildcards.budget} --config {CH4_CONFIG}"
        " --no-progress --out {output} > '{log}' 2>&1"


rule ch4_aggregate:
    """Stack the training logs of one figure into a tidy CSV (one row per method, stage, seed, episode)."""
    input:
        lambda wc: ch4_run_files(wc.fig),
    output:
        csv="results/{budget}/ch4/{fig}.csv",
        provenance="results/{budget}/ch4/{fig}.provenance.json",
    log:
        "results/{budget}/ch4/logs/ch4_aggregate_{fig}.log",
    wildcard_constraints:
        fig="|".join([*CH4_CURVES, "evidence"]),
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch4_formation.aggregate --out {output.csv} {input:q}"


rule ch4_curves:
    """Figs. 4.5 (formation error, goals per episode) and 4.6 (MPC-deviation penalty) over training episodes."""
    input:
        csv=f"results/{BUDGET}/ch4/{{fig}}.csv",
    output:
        pdf=report("figures/{fig}.pdf", caption="../report/ch4_curves.rst", category="Chapter 4"),
        provenance="figures/{fig}.provenance.json",
    log:
        f"results/{BUDGET}/ch4/logs/ch4_curves_{{fig}}.log",
    wildcard_constraints:
        fig="|".join(CH4_CURVES),
    params:
        budget=BUDGET,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch4_formation.curves --figure {wildcards.fig} --data {input.csv} --out {output.pdf}"
        " --budget {params.budget} --budget-file {CH4_WORKFLOW_CONFIG} --config {CH4_CONFIG}"


rule ch4_table:
    """Tables 4.1-4.5 and 4.8: our rates beside the thesis's."""
    input:
        lambda wc: ch4_eval_files(wc.table),
    output:
        csv="tables/{table}.csv",
        md=report("tables/{table}.md", caption="../report/ch4_tables.rst", category="Chapter 4"),
    log:
        f"results/{BUDGET}/ch4/logs/ch4_table_{{table}}.log",
    wildcard_constraints:
        table="|".join(CH4_TABLES),
    params:
        budget=BUDGET,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch4_formation.tables --table {wildcards.table} --budget {params.budget}"
        " --budget-file {CH4_WORKFLOW_CONFIG} --config {CH4_CONFIG} --csv {output.csv} --md {output.md} {input:q}"


rule ch4:
    """Every chapter-4 target."""
    input:
        CH4_TARGETS,


REPRO_SECTIONS.append(f"results/{BUDGET}/ch4/reproduction.md")


rule ch4_reproduction:
    """Chapter 4's section of reports/reproduction.md: our tables beside the thesis and a verdict per claim."""
    input:
        CH4_TARGETS,
        f"results/{BUDGET}/ch4/fig4_5.csv",
        f"results/{BUDGET}/ch4/fig4_6.csv",
    output:
        "results/{budget}/ch4/reproduction.md",
    log:
        "results/{budget}/ch4/logs/ch4_reproduction.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch4_formation.claims --results results/{wildcards.budget}/ch4 --tables tables"
        " --budget {wildcards.budget} --out {output}"


if CH4.evidence is not None:
    EVIDENCE_SECTIONS.append(f"results/{BUDGET}/ch4/evidence_claims.md")


rule ch4_evidence_claims:
    """Sec. 4.6.1's claims over seeds: training collisions, formation error, goals, with intervals, verdicts."""
    input:
        csv="results/{budget}/ch4/evidence.csv",
    output:
        csv="results/{budget}/ch4/evidence_claims.csv",
        md="results/{budget}/ch4/evidence_claims.md",
    log:
        "results/{budget}/ch4/logs/ch4_evidence_claims.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch4_formation.evidence --data {input.csv} --budget {wildcards.budget}"
        " --csv {output.csv} --md {output.md}"


# Aggregation, plots and tables are light: they run where snakemake runs, never as cluster jobs.
localrules:
    ch4_aggregate, ch4_curves, ch4_table, ch4, ch4_reproduction, ch4_evidence_claims,
