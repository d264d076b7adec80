rule thesis_cost:
    """What config/thesis.yaml asks for (runs, expected particle-steps per part), for the report's
    estimate of the full study's cost."""
    input:
        THESIS_CONFIG,
    output:
        f"{ROOT}/tables/thesis_cost.csv",
    log:
        f"{LOGS}/thesis_cost.log",
    params:
        code=campaign.code_fingerprint("campaign.py", *campaign.PHYSICS),
    script:
        "../scripts/thesis_cost.py"


rule report:
    input:
        runs=f"{ROOT}/tables/runs.csv",
        intervals=f"{ROOT}/tables/intervals.csv",
        beverloo=f"{ROOT}/tables/beverloo.csv",
        tau=f"{ROOT}/tables/tau.csv",
        law=f"{ROOT}/tables/tau_law.csv",
        laws=f"{ROOT}/tables/flow_laws.csv",
        avalanche_tail=f"{ROOT}/tables/avalanche_tail.csv",
        # [] when the preset has no jamming study
        jam_probability=[JAM_TABLES[k] for k in JAM_TABLES if k == "jam_probability"],
        jamming_tau=[JAM_TABLES[k] for k in JAM_TABLES if k == "jamming_tau"],
        jamming_laws=[JAM_TABLES[k] for k in JAM_TABLES if k == "jamming_flow_laws"],
        release_study=RELEASE_TABLE,  # [] when the preset has no release study
        arches=f"{ROOT}/tables/arches.csv",
        arch_releases=f"{ROOT}/tables/arch_releases.csv",
        jamming_arches=[f"{ROOT}/tables/jamming_arches.csv"] if JAM_FILES else [],
        jamming_arch_walk=[f"{ROOT}/tables/jamming_arch_walk.csv"] if JAM_FILES else [],
        full_size=FULL_SIZE_TABLE,  # [] when the preset has no full-size study
        # the cost estimate's measured fraction of the scheduled steps uses these runs too
        release_runs=[RELEASE_RUNS] if RELEASE_FILES else [],
        figures=expand(f"{ROOT}/figures/{{fig}}.png", fig=FIGURES + JAM_FIGURES
                       + (["release_study"] if RELEASE_FILES else [])),
        movie=f"{ROOT}/figures/snapshot.mp4",
        thesis_cost=f"{ROOT}/tables/thesis_cost.csv",
        calibration=lambda wc: calibration_report_inputs(wc),  # [] until snakemake calibrate made them
        model_study=lambda wc: model_study_report_inputs(wc),  # [] until snakemake model_study made it
    output:
        report(f"{ROOT}/report.md", caption="../report/tables/report_md.rst", category="Report"),
    log:
        f"{LOGS}/report.log",
    params:
        config=config,
        code=ANALYSIS_CODE,
    script:
        "../scripts/report.py"


# docs/reference/<preset>/: the preset's report kept as reference results a reader can review
# without running (hopper_sim.reference_results; shown by docs/reference.md). Not part of the
# default target: snakemake -j2 reference --configfile config/thesis.yaml, after its campaign.
rule reference:
    input:
        report=f"{ROOT}/report.md",
    output:
        directory(f"docs/reference/{config['preset']['name']}"),
    log:
        f"{LOGS}/reference.log",
    params:
        preset=config["preset"]["name"],
        command=lambda wc: "snakemake -j2 reference"
        + "".join(f" --configfile {os.path.relpath(str(p))}" for p in (workflow.overwrite_configfiles or [])),
        physics=PHYSICS_CODE,
        analysis=ANALYSIS_CODE,
    script:
        "../scripts/reference.py"
