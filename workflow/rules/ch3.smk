# Chapter 3 (thesis Sec. 3.3-3.5): train -> evaluate on 70 goals -> aggregate (CSV) -> Fig. 3.5 / Table 3.3.
# A run is named by its method and an optional variant: `mpc_sac`, `mpc_sac@selector.eps0=0.05` (Fig. 3.5c);
# `{world}` is a scenario of chapters/ch3_mpc_guidance/configs/ch3.yaml (static, dynamic, generalization,
# sim2real). Figures and table blocks list methods, worlds (`tasks`) and variants in workflow/config.yaml.
from chapters.ch3_mpc_guidance.config import load_config as ch3_load_config
from chapters.ch3_mpc_guidance.variants import run_name as ch3_run_name

CH3 = chapter("ch3")
_CH3_CFG = ch3_load_config(repo_path(CH3.method_config))
CH3.check_names("ch3", _CH3_CFG.methods, _CH3_CFG.worlds)
CH3_WORKFLOW_CONFIG = chapter_config_file("ch3")  # what its jobs read: overrides applied
CH3_BUDGET = budget_of("ch3")
CH3_RUNS = "results/{budget}/ch3/runs/{world}/{method}/seed{seed}"
CH3_CONFIG = repo_path(CH3.method_config)
CH3_TABLE_BLOCKS = [name for name in CH3.figures if name.startswith("table3_3")]


def ch3_run_dirs(specs):
    """Run directories (at the budget in force) of the figures / table blocks (or 'evidence') in `specs`."""
    runs = set()
    for name in specs:
        spec = CH3.spec(name)
        for world in spec.tasks:
            for method in spec.methods:
                for variant in spec.variants:
                    for seed in CH3_BUDGET.seeds:
                        runs.add(CH3_RUNS.format(budget=BUDGET, world=world, method=ch3_run_name(method, variant),
                                                 seed=seed))  # fmt: skip
    return sorted(runs)


def ch3_steps(wc):
    b = CH3_BUDGET.for_task(wc.world)
    return f"{b.total_timesteps:,} env steps (= {b.total_timesteps / 1000:,.4g} episodes of 1,000 steps)"


rule ch3_train:
    """One chapter-3 training run (method or eps0 variant x world x seed); resumes from its checkpoint."""
    output:
        log=CH3_RUNS + "/train.csv",
        model=CH3_RUNS + "/model.zip",
        provenance=CH3_RUNS + "/provenance.json",
    log:
        "results/{budget}/ch3/logs/{world}_{method}_seed{seed}.log",
    wildcard_constraints:
        world="[a-z0-9]+",
    params:
        run=CH3_RUNS,
        steps=ch3_steps,
        segment=segment_arg(),
    message:
        f"ch3: train {{wildcards.method}} on {{wildcards.world}}, seed {{wildcards.seed}}: {{params.steps}}"
        f" (budget {BUDGET})"
    threads: 1
    retries: train_retries(CH3, [CH3_BUDGET.for_task(w) for w in _CH3_CFG.worlds], _CH3_CFG.methods)
    resources:
        mem_mb=lambda wc: train_mem_mb(CH3_BUDGET.for_task(wc.world), obs_dim=24),
        runtime=lambda wc: train_job_runtime(CH3, CH3_BUDGET.for_task(wc.world), wc.method.partition("@")[0]),
        gpu=train_gpu(CH3),
        gres=train_gres(CH3),
        gpu_slots=train_gpu_slots(CH3),
    shell:
        "{PY} -m chapters.ch3_mpc_guidance.train --method '{wildcards.method}' --world {wildcards.world}"
        " --seed {wildcards.seed} --budget {wildcards.budget} --budget-file {CH3_WORKFLOW_CONFIG}"
        " --config {CH3_CONFIG} --threads {threads} --no-progress {params.segment} --out '{params.run}'"
        " > '{log}' 2>&1"


rule ch3_eval:
    """Sec. 3.5.1: the trained RL agent alone on the fixed, seeded sequence of 70 goals of its test world."""
    input:
        model=CH3_RUNS + "/model.zip",
        provenance=CH3_RUNS + "/provenance.json",
    output:
        CH3_RUNS + "/eval.json",
    log:
        "results/{budget}/ch3/logs/{world}_{method}_seed{seed}_eval.log",
    wildcard_constraints:
        world="[a-z0-9]+",
    params:
        run=CH3_RUNS,
    shell:
        "{PY} -m chapters.ch3_mpc_guidance.evaluation --run '{params.run}' --budget {wildcards.budget}"
        " --config {CH3_CONFIG} --out '{output}' > '{log}' 2>&1"


rule ch3_aggregate:
    """Stack the training logs of one Fig. 3.5 panel into a tidy CSV (run x logged step)."""
    input:
        lambda wc: [f"{run}/train.csv" for run in ch3_run_dirs([wc.panel])],
    output:
        csv="results/{budget}/ch3/{panel}.csv",
        provenance="results/{budget}/ch3/{panel}.provenance.json",
    log:
        "results/{budget}/ch3/logs/ch3_aggregate_{panel}.log",
    wildcard_constraints:
        panel="fig3_5[abc]",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch3_mpc_guidance.aggregate --kind train --out {output.csv} {input:q}"


rule ch3_aggregate_eval:
    """Stack the goal evaluations of every Table 3.3 run into one CSV (one row per run)."""
    input:
        lambda wc: [f"{run}/eval.json" for run in ch3_run_dirs(CH3_TABLE_BLOCKS)],
    output:
        csv="results/{budget}/ch3/table3_3.csv",
        provenance="results/{budget}/ch3/table3_3.provenance.json",
    log:
        "results/{budget}/ch3/logs/ch3_aggregate_eval.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch3_mpc_guidance.aggregate --kind eval --out {output.csv} {input:q}"


rule fig3_5:
    """Fig. 3.5a/b/c: reward per episode, mean +- standard error over seeds (a static, b dynamic, c eps0)."""
    input:
        csv=f"results/{BUDGET}/ch3/fig3_5{{panel}}.csv",
    output:
        pdf=report("figures/fig3_5{panel}.pdf", caption="../report/fig3_5.rst", category="Chapter 3"),
        provenance="figures/fig3_5{panel}.provenance.json",
    log:
        f"results/{BUDGET}/ch3/logs/fig3_5_{{panel}}.log",
    wildcard_constraints:
        panel="[abc]",
    params:
        budget=BUDGET,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch3_mpc_guidance.fig3_5 --panel {wildcards.panel} --data {input.csv}"
        " --out {output.pdf} --budget {params.budget} --budget-file {CH3_WORKFLOW_CONFIG} --config {CH3_CONFIG}"


rule table3_3:
    """Table 3.3: success / collision / timeout rates per scenario and agent, thesis values beside ours."""
    input:
        csv=f"results/{BUDGET}/ch3/table3_3.csv",
    output:
        csv="tables/table3_3.csv",
        md="tables/table3_3.md",
        provenance="tables/table3_3.provenance.json",
    log:
        f"results/{BUDGET}/ch3/logs/table3_3.log",
    params:
        budget=BUDGET,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch3_mpc_guidance.table3_3 --data {input.csv} --budget {params.budget}"
        " --config {CH3_CONFIG} --csv {output.csv} --md {output.md}"


rule ch3:
    """Every chapter-3 target: Fig. 3.5a-c and Table 3.3."""
    input:
        "figures/fig3_5a.pdf",
        "figures/fig3_5b.pdf",
        "figures/fig3_5c.pdf",
        "tables/table3_3.md",


REPRO_SECTIONS.append(f"results/{BUDGET}/ch3/reproduction.md")


rule ch3_reproduction:
    """Chapter 3's section of reports/reproduction.md: Table 3.3 beside the thesis's, a verdict per claim."""
    input:
        rules.ch3.input,
    output:
        "results/{budget}/ch3/reproduction.md",
    log:
        "results/{budget}/ch3/logs/ch3_reproduction.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch3_mpc_guidance.claims --results results/{wildcards.budget}/ch3 --tables tables"
        " --budget {wildcards.budget} --out {output}"


if CH3.evidence is not None:
    EVIDENCE_SECTIONS.append(f"results/{BUDGET}/ch3/evidence_claims.md")


rule ch3_evidence_aggregate:
    """The evidence runs' goal evaluations in one CSV (one row per run)."""
    input:
        lambda wc: [f"{run}/eval.json" for run in ch3_run_dirs(["evidence"])],
    output:
        csv="results/{budget}/ch3/evidence.csv",
        provenance="results/{budget}/ch3/evidence.provenance.json",
    log:
        "results/{budget}/ch3/logs/ch3_evidence_aggregate.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch3_mpc_guidance.aggregate --kind eval --out {output.csv} {input:q}"


rule ch3_evidence_claims:
    """Table 3.3's claims over seeds: success-rate differences with 95 % bootstrap intervals and verdicts."""
    input:
        csv="results/{budget}/ch3/evidence.csv",
    output:
        csv="results/{budget}/ch3/evidence_claims.csv",
        md="results/{budget}/ch3/evidence_claims.md",
    log:
        "results/{budget}/ch3/logs/ch3_evidence_claims.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch3_mpc_guidance.evidence --data {input.csv} --budget {wildcards.budget}"
        " --csv {output.csv} --md {output.md}"


# Aggregation, plots and tables are light: they run where snakemake runs, never as cluster jobs.
localrules:
    ch3_aggregate, ch3_aggregate_eval, fig3_5, table3_3, ch3, ch3_reproduction, ch3_evidence_aggregate,
    ch3_evidence_claims,
