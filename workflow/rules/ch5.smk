# Chapter 5 (thesis Sec. 5.3-5.5): train -> aggregate (CSV) -> plot / tabulate. Restyling never retrains.
# A run is (env, method, seed); figures list their methods and envs in workflow/config.yaml (ch5.figures).

from chapters.ch5_shield.config import load_config as ch5_load_config

CH5 = chapter("ch5")
_CH5_CFG = ch5_load_config(repo_path(CH5.method_config))
CH5.check_names("ch5", _CH5_CFG.methods, _CH5_CFG.envs)
CH5_WORKFLOW_CONFIG = chapter_config_file("ch5")  # what its jobs read: overrides applied
CH5_BUDGET = budget_of("ch5")
CH5_RUNS = "results/{budget}/ch5/runs/{env}/{method}/seed{seed}"
CH5_CURVES = ["fig5_3", "fig5_4"]
CH5_TARGETS = [
    "figures/fig5_3.pdf",
    "figures/fig5_4.pdf",
    "figures/fig5_5.pdf",
    "tables/table5_failures.md",
]


wildcard_constraints:
    env="[abc]",


def ch5_run_files(fig):
    spec = CH5.spec(fig)  # a figure's runs, or (fig == "evidence") the evidence claims' runs
    return expand(CH5_RUNS + "/train.csv", budget=BUDGET, env=spec.tasks, method=spec.methods, seed=CH5_BUDGET.seeds)


rule ch5_train:
    """One chapter-5 training run (method x environment x seed); resumes the task agent from its checkpoint."""
    output:
        log=CH5_RUNS + "/train.csv",
        model=CH5_RUNS + "/model.zip",
        provenance=CH5_RUNS + "/provenance.json",
    log:
        "results/{budget}/ch5/logs/{env}_{method}_seed{seed}.log",
    params:
        run=CH5_RUNS,
        method_config=repo_path(CH5.method_config),
        steps=f"{CH5_BUDGET.total_timesteps:,}",
        segment=segment_arg(),
    message:
        f"ch5: train {{wildcards.method}} in env {{wildcards.env}}, seed {{wildcards.seed}}:"
        f" {{params.steps}} env steps (budget {BUDGET})"
    threads: 1
    retries: train_retries(CH5, [CH5_BUDGET], _CH5_CFG.methods)
    resources:
        mem_mb=lambda wc: train_mem_mb(CH5_BUDGET, obs_dim=64),
        runtime=lambda wc: train_job_runtime(CH5, CH5_BUDGET, wc.method),
        gpu=train_gpu(CH5),
        gres=train_gres(CH5),
        gpu_slots=train_gpu_slots(CH5),
    shell:
        "{PY} -m chapters.ch5_shield.train --method {wildcards.method} --env {wildcards.env}"
        " --seed {wildcards.seed} --budget {wildcards.budget} --budget-file {CH5_WORKFLOW_CONFIG}"
        " --config {params.method_config} --threads {threads} --no-progress {params.segment}"
        " --out '{params.run}' > '{log}' 2>&1"


rule ch5_aggregate:
    """Stack the runs of one figure or table into a tidy CSV (one row per method, env, seed, logged step)."""
    input:
        lambda wc: ch5_run_files(wc.fig),
    output:
        csv="results/{budget}/ch5/{fig}.csv",
        provenance="results/{budget}/ch5/{fig}.provenance.json",
    log:
        "results/{budget}/ch5/logs/ch5_aggregate_{fig}.log",
    wildcard_constraints:
        fig="fig5_3|fig5_4|table5_failures|evidence",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch5_shield.aggregate --out {output.csv} {input:q}"


rule ch5_curves:
    """Figs. 5.3 and 5.4: accumulated goals/collisions ratio, collisions and goals over training steps."""
    input:
        csv=f"results/{BUDGET}/ch5/{{fig}}.csv",
    output:
        pdf=report("figures/{fig}.pdf", caption="../report/ch5_curves.rst", category="Chapter 5"),
        provenance="figures/{fig}.provenance.json",
    log:
        f"results/{BUDGET}/ch5/logs/ch5_curves_{{fig}}.log",
    wildcard_constraints:
        fig="|".join(CH5_CURVES),
    params:
        budget=BUDGET,
        method_config=repo_path(CH5.method_config),
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch5_shield.{wildcards.fig} --data {input.csv} --out {output.pdf}"
        " --budget {params.budget} --budget-file {CH5_WORKFLOW_CONFIG} --config {params.method_config}"


rule fig5_5:
    """Fig. 5.5 in simulation: a trajectory of the trained ours (first seed) in env (a) and its four weights."""
    input:
        model=expand(
            CH5_RUNS + "/model.zip",
            budget=BUDGET,
            env=CH5.figures["fig5_5"].tasks[0],
            method=CH5.figures["fig5_5"].methods[0],
            seed=CH5_BUDGET.seeds[0],
        ),
    output:
        pdf=report("figures/fig5_5.pdf", caption="../report/fig5_5.rst", category="Chapter 5"),
        csv=f"results/{BUDGET}/ch5/fig5_5_trajectory.csv",
        provenance="figures/fig5_5.provenance.json",
    log:
        f"results/{BUDGET}/ch5/logs/fig5_5.log",
    params:
        budget=BUDGET,
        run=lambda wc, input: os.path.dirname(input.model[0]),
        method_config=repo_path(CH5.method_config),
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch5_shield.fig5_5 --run {params.run} --csv {output.csv} --out {output.pdf}"
        " --budget {params.budget} --budget-file {CH5_WORKFLOW_CONFIG} --config {params.method_config}"


rule table5_failures:
    """Solver failures per 1,000 steps, MPC_TUNED vs the dynamic shield, per env (not in the thesis)."""
    input:
        csv=f"results/{BUDGET}/ch5/table5_failures.csv",
    output:
        csv="tables/table5_failures.csv",
        md="tables/table5_failures.md",
    log:
        f"results/{BUDGET}/ch5/logs/table5_failures.log",
    params:
        budget=BUDGET,
        methods=CH5.figures["table5_failures"].methods,
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch5_shield.table5_failures --data {input.csv} --methods {params.methods}"
        " --budget {params.budget} --csv {output.csv} --md {output.md}"


rule ch5:
    """Every chapter-5 target."""
    input:
        CH5_TARGETS,


REPRO_SECTIONS.append(f"results/{BUDGET}/ch5/reproduction.md")


rule ch5_reproduction:
    """Chapter 5's section of reports/reproduction.md: final goals / collisions and a verdict per claim."""
    input:
        CH5_TARGETS,
    output:
        "results/{budget}/ch5/reproduction.md",
    log:
        "results/{budget}/ch5/logs/ch5_reproduction.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch5_shield.claims --results results/{wildcards.budget}/ch5 --tables tables"
        " --budget {wildcards.budget} --out {output}"


if CH5.evidence is not None:
    EVIDENCE_SECTIONS.append(f"results/{BUDGET}/ch5/evidence_claims.md")


rule ch5_evidence_claims:
    """Fig. 5.3's claims over seeds: collision and goal differences with 95 % bootstrap intervals, verdicts."""
    input:
        csv="results/{budget}/ch5/evidence.csv",
    output:
        csv="results/{budget}/ch5/evidence_claims.csv",
        md="results/{budget}/ch5/evidence_claims.md",
    log:
        "results/{budget}/ch5/logs/ch5_evidence_claims.log",
    shell:
        "exec > '{log}' 2>&1; {PY} -m chapters.ch5_shield.evidence --data {input.csv} --budget {wildcards.budget}"
        " --csv {output.csv} --md {output.md}"


# Aggregation, plots and tables are light: they run where snakemake runs, never as cluster jobs.
localrules:
    ch5_aggregate, ch5_curves, fig5_5, table5_failures, ch5, ch5_reproduction, ch5_evidence_claims,
