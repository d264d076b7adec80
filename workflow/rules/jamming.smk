# snakemake -j2 jamming: J(D/d), the chance that a discharge jams before the hopper empties.
# Its runs are ordinary campaign runs (rule simulate, same layout and scene-hash identity).


rule jamming:
    input:
        study_target("jamming", "jamming", JAM_FILES, JAM_OUTPUTS),


rule jamming_tables:
    input:
        JAM_FILES,
    output:
        runs=f"{ROOT}/tables/jamming_runs.csv",
        intervals=f"{ROOT}/tables/jamming_intervals.csv",
    log:
        f"{LOGS}/analyse/jamming_tables.log",
    params:
        code=ANALYSIS_CODE,
        scenes=expected_scenes(JAM_SCENES),
    script:
        "../scripts/tables.py"


rule jam_probability:
    input:
        runs=f"{ROOT}/tables/jamming_runs.csv",
    output:
        report(f"{ROOT}/tables/jam_probability.csv", caption="../report/tables/jam_probability.rst", category="Jamming"),
    log:
        f"{LOGS}/analyse/jam_probability.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/jam_probability.py"


rule jamming_beverloo:  # kd of the study's own particles, for the power law of tau
    input:
        runs=f"{ROOT}/tables/jamming_runs.csv",
    output:
        f"{ROOT}/tables/jamming_beverloo.csv",
    log:
        f"{LOGS}/analyse/jamming_beverloo.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/beverloo.py"


rule jamming_survival:  # tau and <s> per D/d: time and particles to the first jam, censored at empty
    input:
        intervals=f"{ROOT}/tables/jamming_intervals.csv",
        beverloo=f"{ROOT}/tables/jamming_beverloo.csv",
        runs=f"{ROOT}/tables/jamming_runs.csv",
    output:
        curve=f"{ROOT}/tables/jamming_survival.csv",
        tau=report(f"{ROOT}/tables/jamming_tau.csv", caption="../report/tables/jamming_tau.rst", category="Jamming"),
        law=report(f"{ROOT}/tables/jamming_tau_law.csv", caption="../report/tables/tau_law.rst", category="Jamming"),
    log:
        f"{LOGS}/analyse/jamming_survival.log",
    params:
        code=ANALYSIS_CODE,
        studies="[]",  # JSON, as the survival rule passes its studies
    script:
        "../scripts/survival.py"


rule jamming_flow_laws:
    input:
        intervals=f"{ROOT}/tables/jamming_intervals.csv",
        beverloo=f"{ROOT}/tables/jamming_beverloo.csv",
        runs=f"{ROOT}/tables/jamming_runs.csv",
    output:
        report(f"{ROOT}/tables/jamming_flow_laws.csv", caption="../report/tables/flow_laws.rst", category="Jamming"),
    log:
        f"{LOGS}/analyse/jamming_flow_laws.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/flow_laws.py"


rule jamming_arch_tables:  # the jamming study's arches, and the restricted random walk's J(D/d)
    input:
        runs=JAM_FILES,
        jam_probability=f"{ROOT}/tables/jam_probability.csv",
    output:
        arches=f"{ROOT}/tables/jamming_arches.csv",
        releases=f"{ROOT}/tables/jamming_arch_releases.csv",
        walk=report(f"{ROOT}/tables/jamming_arch_walk.csv", caption="../report/tables/arch_walk.rst",
                    category="Jamming"),
    log:
        f"{LOGS}/analyse/jamming_arch_tables.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/arches.py"
