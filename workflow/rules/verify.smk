# snakemake -j2 verify: error against run time, and stability on stiff and extreme cases.
from hopper_sim import stability

VERIFY = config["verify"]
VERIFY_RUNS = [
    f"results/verify/discharge/integrator~{i}/safety~{campaign.fmt(s)}/seed~{seed}.json"
    for i in VERIFY["integrators"] for s in VERIFY["safeties"] for seed in VERIFY["seeds"]
] + [
    f"results/verify/discharge/integrator~verlet/safety~{campaign.fmt(VERIFY['reference_safety'])}/seed~{seed}.json"
    for seed in VERIFY["seeds"]
]
STABILITY_CASES = VERIFY["stability_cases"] or list(stability.SLUGS)


rule verify:
    input:
        "results/verification.md",
        "results/verify/work_precision.png",


rule verify_collisions:
    output:
        "results/verify/collisions.csv",
    log:
        "logs/verify/collisions.log",
    params:
        integrators=VERIFY["integrators"],
        safeties=VERIFY["safeties"],
        speeds=VERIFY["speeds"],
        code=PHYSICS_CODE,
    script:
        "../scripts/verify.py"


rule verify_discharge_run:
    output:
        "results/verify/discharge/integrator~{integrator}/safety~{safety}/seed~{seed}.json",
    log:
        "logs/verify/discharge/integrator~{integrator}/safety~{safety}/seed~{seed}.log",
    params:
        scene=VERIFY["scene"],
        code=PHYSICS_CODE,
    script:
        "../scripts/verify.py"


rule verify_discharge:
    input:
        VERIFY_RUNS,
    output:
        runs="results/verify/discharge_runs.csv",
        errors="results/verify/discharge.csv",
    log:
        "logs/verify/discharge.log",
    params:
        reference=VERIFY["reference_safety"],
        code=ANALYSIS_CODE,
    script:
        "../scripts/verify.py"


rule verify_stability_case:
    output:
        "results/verify/stability/{case}.json",
    log:
        "logs/verify/stability/{case}.log",
    params:
        code=PHYSICS_CODE,
    script:
        "../scripts/verify.py"


rule verify_stability:
    input:
        expand("results/verify/stability/{case}.json", case=STABILITY_CASES),
    output:
        "results/verify/stability.csv",
    log:
        "logs/verify/stability.log",
    script:
        "../scripts/verify.py"


rule verify_report:
    input:
        collisions="results/verify/collisions.csv",
        discharge="results/verify/discharge.csv",
        stability="results/verify/stability.csv",
    output:
        report="results/verification.md",
        png=report("results/verify/work_precision.png", caption="../report/work_precision.rst",
                   category="Verification"),
        pdf="results/verify/work_precision.pdf",
    log:
        "logs/verify/report.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/verify.py"
