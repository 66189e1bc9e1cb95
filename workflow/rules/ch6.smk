# Chapter 6 (thesis Sec. 6.4-6.5): train -> aggregate (CSV) -> plot. Restyling a figure never retrains.

CH6 = chapter("ch6")
CH6_BUDGET = budget_of("ch6")
CH6_RUNS = "results/{budget}/ch6/runs/{task}/{method}/seed{seed}"


def ch6_run_files(fig):
    spec = CH6.figures[fig]
    return expand(
        CH6_RUNS + "/train.csv",
        budget=BUDGET,
        task=spec.tasks,
        method=spec.methods,
        seed=CH6_BUDGET.seeds,
    )


rule ch6_train:
    """One training run of a chapter-6 method on a task with one seed (resumes from its checkpoint)."""
    output:
        log=CH6_RUNS + "/train.csv",
        model=CH6_RUNS + "/model.zip",
        provenance=CH6_RUNS + "/provenance.json",
    log:
        "results/{budget}/ch6/logs/{task}_{method}_seed{seed}.log",
    params:
        run=CH6_RUNS,
        version=CH6.env_version,
        method_config=repo_path(CH6.method_config),
    message:
        f"ch6: train {{wildcards.method}} on {{wildcards.task}}, seed {{wildcards.seed}}:"
        f" {CH6_BUDGET.total_timesteps:,} env steps (budget {BUDGET})"
    threads: 1
    resources:
        mem_mb=lambda wc: train_mem_mb(CH6_BUDGET),
        runtime=lambda wc: train_runtime_min(CH6_BUDGET),
        gpu=CH6.train_gpus,
    shell:
        "{PY} -m chapters.ch6_regulator.train --method {wildcards.method} --task {wildcards.task}"
        " --seed {wildcards.seed} --budget {wildcards.budget} --budget-file {WORKFLOW_CONFIG}"
        " --config {params.method_config} --env-version {params.version} --threads {threads}"
        " --out {params.run} > {log} 2>&1"


rule ch6_aggregate:
    """Stack the runs of one figure into a tidy CSV (one row per method, task, seed, logged step)."""
    input:
        lambda wc: ch6_run_files(wc.fig),
    output:
        csv="results/{budget}/ch6/{fig}.csv",
        provenance="results/{budget}/ch6/{fig}.provenance.json",
    wildcard_constraints:
        fig="fig6_[0-9]+",
    shell:
        "{PY} -m chapters.ch6_regulator.aggregate --out {output.csv} {input}"


rule fig6_3:
    """Fig. 6.3: return, cumulative cost, return/log-cost x the five velocity tasks."""
    input:
        csv=f"results/{BUDGET}/ch6/fig6_3.csv",
    output:
        pdf=report("figures/fig6_3.pdf", caption="../report/fig6_3.rst", category="Chapter 6"),
        provenance="figures/fig6_3.provenance.json",
    params:
        budget=BUDGET,
        tasks=CH6.figures["fig6_3"].tasks,
        method_config=repo_path(CH6.method_config),
    shell:
        "{PY} -m chapters.ch6_regulator.fig6_3 --data {input.csv} --out {output.pdf}"
        " --tasks {params.tasks} --budget {params.budget} --budget-file {WORKFLOW_CONFIG}"
        " --config {params.method_config}"


rule ch6:
    """Every chapter-6 target that exists so far."""
    input:
        "figures/fig6_3.pdf",
