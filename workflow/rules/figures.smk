rule figure_snapshot:
    input:
        snapshot_run(),
    output:
        png=report("results/figures/snapshot.png", caption="../report/snapshot.rst", category="Configuration snapshot"),
        pdf="results/figures/snapshot.pdf",
    log:
        "logs/figures/snapshot.log",
    params:
        figure="snapshot",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_empty_time:
    input:
        "results/tables/runs.csv",
    output:
        png=report("results/figures/empty_time.png", caption="../report/empty_time.rst", category="Empty time"),
        pdf="results/figures/empty_time.pdf",
    log:
        "logs/figures/empty_time.log",
    params:
        figure="empty_time",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_beverloo:
    input:
        runs="results/tables/runs.csv", fit="results/tables/beverloo.csv",
    output:
        png=report("results/figures/beverloo.png", caption="../report/beverloo.rst", category="Beverloo"),
        pdf="results/figures/beverloo.pdf",
    log:
        "logs/figures/beverloo.log",
    params:
        figure="beverloo",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_survival:
    input:
        curve="results/tables/survival.csv", tau="results/tables/tau.csv",
    output:
        png=report("results/figures/survival.png", caption="../report/survival.rst", category="Survival"),
        pdf="results/figures/survival.pdf",
    log:
        "logs/figures/survival.log",
    params:
        figure="survival",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_tau:
    input:
        tau="results/tables/tau.csv", law="results/tables/tau_law.csv",
    output:
        png=report("results/figures/tau.png", caption="../report/tau.rst", category="Survival"),
        pdf="results/figures/tau.pdf",
    log:
        "logs/figures/tau.log",
    params:
        figure="tau",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_force_chains:
    input:
        runs=lambda wc: [campaign.run_path(r) for r in RUNS],
    output:
        png=report("results/figures/force_chains.png", caption="../report/force_chains.rst", category="Force chains"),
        pdf="results/figures/force_chains.pdf",
    log:
        "logs/figures/force_chains.log",
    params:
        figure="force_chains",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_velocity_field:
    input:
        snapshot_run(),
    output:
        png=report("results/figures/velocity_field.png", caption="../report/velocity_field.rst", category="Velocity field"),
        pdf="results/figures/velocity_field.pdf",
    log:
        "logs/figures/velocity_field.log",
    params:
        figure="velocity_field",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"
