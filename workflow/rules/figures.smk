rule figure_snapshot:
    input:
        snapshot_run(),
    output:
        png=report(f"{ROOT}/figures/snapshot.png", caption="../report/snapshot.rst", category="Configuration snapshot"),
        pdf=f"{ROOT}/figures/snapshot.pdf",
    log:
        f"{LOGS}/figures/snapshot.log",
    params:
        figure="snapshot",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_empty_time:
    input:
        f"{ROOT}/tables/runs.csv",
    output:
        png=report(f"{ROOT}/figures/empty_time.png", caption="../report/empty_time.rst", category="Empty time"),
        pdf=f"{ROOT}/figures/empty_time.pdf",
    log:
        f"{LOGS}/figures/empty_time.log",
    params:
        figure="empty_time",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_beverloo:
    input:
        runs=f"{ROOT}/tables/runs.csv", fit=f"{ROOT}/tables/beverloo.csv",
    output:
        png=report(f"{ROOT}/figures/beverloo.png", caption="../report/beverloo.rst", category="Beverloo"),
        pdf=f"{ROOT}/figures/beverloo.pdf",
    log:
        f"{LOGS}/figures/beverloo.log",
    params:
        figure="beverloo",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_survival:
    input:
        curve=f"{ROOT}/tables/survival.csv", tau=f"{ROOT}/tables/tau.csv",
    output:
        png=report(f"{ROOT}/figures/survival.png", caption="../report/survival.rst", category="Survival"),
        pdf=f"{ROOT}/figures/survival.pdf",
    log:
        f"{LOGS}/figures/survival.log",
    params:
        figure="survival",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_tau:
    input:
        tau=f"{ROOT}/tables/tau.csv", law=f"{ROOT}/tables/tau_law.csv", laws=f"{ROOT}/tables/flow_laws.csv",
    output:
        png=report(f"{ROOT}/figures/tau.png", caption="../report/tau.rst", category="Survival"),
        pdf=f"{ROOT}/figures/tau.pdf",
    log:
        f"{LOGS}/figures/tau.log",
    params:
        figure="tau",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_mean_avalanche:
    input:
        tau=f"{ROOT}/tables/tau.csv", laws=f"{ROOT}/tables/flow_laws.csv",
    output:
        png=report(f"{ROOT}/figures/mean_avalanche.png", caption="../report/mean_avalanche.rst", category="Survival"),
        pdf=f"{ROOT}/figures/mean_avalanche.pdf",
    log:
        f"{LOGS}/figures/mean_avalanche.log",
    params:
        figure="mean_avalanche",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_avalanche_sizes:
    input:
        curve=f"{ROOT}/tables/avalanche_sizes.csv", tail=f"{ROOT}/tables/avalanche_tail.csv",
    output:
        png=report(f"{ROOT}/figures/avalanche_sizes.png", caption="../report/avalanche_sizes.rst", category="Survival"),
        pdf=f"{ROOT}/figures/avalanche_sizes.pdf",
    log:
        f"{LOGS}/figures/avalanche_sizes.log",
    params:
        figure="avalanche_sizes",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_force_chains:
    input:
        runs=RUN_FILES,
    output:
        png=report(f"{ROOT}/figures/force_chains.png", caption="../report/force_chains.rst", category="Force chains"),
        pdf=f"{ROOT}/figures/force_chains.pdf",
    log:
        f"{LOGS}/figures/force_chains.log",
    params:
        figure="force_chains",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule figure_velocity_field:
    input:
        snapshot_run(),
    output:
        png=report(f"{ROOT}/figures/velocity_field.png", caption="../report/velocity_field.rst", category="Velocity field"),
        pdf=f"{ROOT}/figures/velocity_field.pdf",
    log:
        f"{LOGS}/figures/velocity_field.log",
    params:
        figure="flow_field",
        code=ANALYSIS_CODE,
    script:
        "../scripts/figure.py"


rule movie_snapshot:
    input:
        snapshot_run(),
    output:
        report(f"{ROOT}/figures/snapshot.mp4", caption="../report/movie.rst", category="Configuration snapshot"),
    log:
        f"{LOGS}/figures/snapshot_movie.log",
    params:
        width=480,
        code=campaign.code_fingerprint(*campaign.ANALYSIS, "figures/movie.py"),
    script:
        "../scripts/movie.py"
