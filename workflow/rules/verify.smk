# snakemake -j2 verify: error against run time, and stability on stiff and extreme cases.
from hopper_sim import stability, verification

VERIFY = config["verify"]
VERIFY_RUNS = [
    f"{ROOT}/verify/discharge/integrator~{i}/safety~{campaign.fmt(s)}/seed~{seed}.json"
    for i in VERIFY["integrators"] for s in VERIFY["safeties"] for seed in VERIFY["seeds"]
] + [
    f"{ROOT}/verify/discharge/integrator~verlet/safety~{campaign.fmt(VERIFY['reference_safety'])}/seed~{seed}.json"
    for seed in VERIFY["seeds"]
]
STABILITY_CASES = VERIFY["stability_cases"] or list(stability.SLUGS)
PLATE_RUNS = [
    f"{ROOT}/verify/plates/dt_factor~{campaign.fmt(f)}/seed~{seed}.json"
    for f in verification.PLATE_DT_FACTORS for seed in VERIFY["plates"]["seeds"]
]


rule verify:
    input:
        f"{ROOT}/verification.md",
        f"{ROOT}/verify/work_precision.png",


rule verify_collisions:
    output:
        f"{ROOT}/verify/collisions.csv",
    log:
        f"{LOGS}/verify/collisions.log",
    params:
        integrators=VERIFY["integrators"],
        safeties=VERIFY["safeties"],
        speeds=VERIFY["speeds"],
        code=PHYSICS_CODE,
    script:
        "../scripts/verify_collisions.py"


rule verify_discharge_run:
    output:
        f"{ROOT}/verify/discharge/integrator~{{integrator}}/safety~{{safety}}/seed~{{seed}}.json",
    log:
        f"{LOGS}/verify/discharge/integrator~{{integrator}}/safety~{{safety}}/seed~{{seed}}.log",
    params:
        scene=VERIFY["scene"],
        code=PHYSICS_CODE,
    script:
        "../scripts/verify_discharge_run.py"


rule verify_discharge:
    input:
        VERIFY_RUNS,
    output:
        runs=f"{ROOT}/verify/discharge_runs.csv",
        errors=f"{ROOT}/verify/discharge.csv",
    log:
        f"{LOGS}/verify/discharge.log",
    params:
        reference=VERIFY["reference_safety"],
        code=ANALYSIS_CODE,
    script:
        "../scripts/verify_discharge.py"


rule verify_plate_run:
    output:
        f"{ROOT}/verify/plates/dt_factor~{{dt_factor}}/seed~{{seed}}.json",
    log:
        f"{LOGS}/verify/plates/dt_factor~{{dt_factor}}/seed~{{seed}}.log",
    params:
        scene=VERIFY["plates"]["scene"],
        code=PHYSICS_CODE,
    script:
        "../scripts/verify_plate_run.py"


rule verify_plates:
    input:
        PLATE_RUNS,
    output:
        runs=f"{ROOT}/verify/plate_runs.csv",
        summary=f"{ROOT}/verify/plates.csv",
    log:
        f"{LOGS}/verify/plates.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/verify_plates.py"


rule verify_stability_case:
    output:
        f"{ROOT}/verify/stability/{{case}}.json",
    log:
        f"{LOGS}/verify/stability/{{case}}.log",
    params:
        code=PHYSICS_CODE,
    script:
        "../scripts/verify_stability_case.py"


rule verify_stability:
    input:
        expand(f"{ROOT}/verify/stability/{{case}}.json", case=STABILITY_CASES),
    output:
        f"{ROOT}/verify/stability.csv",
    log:
        f"{LOGS}/verify/stability.log",
    script:
        "../scripts/verify_stability.py"


rule verify_report:
    input:
        collisions=f"{ROOT}/verify/collisions.csv",
        discharge=f"{ROOT}/verify/discharge.csv",
        stability=f"{ROOT}/verify/stability.csv",
        plates=f"{ROOT}/verify/plates.csv",
    output:
        report=f"{ROOT}/verification.md",
        png=report(f"{ROOT}/verify/work_precision.png", caption="../report/work_precision.rst",
                   category="Verification"),
        pdf=f"{ROOT}/verify/work_precision.pdf",
    log:
        f"{LOGS}/verify/report.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/verify_report.py"
