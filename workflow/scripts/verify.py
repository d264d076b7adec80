"""The verify stage's jobs, one branch per rule (all thin: the logic is in hopper_sim)."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    import pandas as pd

    from hopper_sim import stability, verification

    rule = snakemake.rule
    if rule == "verify_collisions":
        p = snakemake.params
        pd.concat([verification.collision_study(i, s, p.speeds) for i in p.integrators for s in p.safeties]
                  ).to_csv(snakemake.output[0], index=False)
    elif rule == "verify_discharge_run":
        w = snakemake.wildcards
        scene = verification.merged_scene(dict(snakemake.params.scene))
        res = verification.discharge_run(w.integrator, float(w.safety), int(w.seed), scene)
        with open(snakemake.output[0], "w") as fh:
            json.dump(res, fh)
    elif rule == "verify_discharge":
        runs = pd.DataFrame([json.load(open(f)) for f in snakemake.input])
        runs.to_csv(snakemake.output.runs, index=False)
        verification.discharge_errors(runs, ("verlet", snakemake.params.reference)).to_csv(
            snakemake.output.errors, index=False)
    elif rule == "verify_stability_case":
        res = stability.run_case(stability.SLUGS[snakemake.wildcards.case])
        with open(snakemake.output[0], "w") as fh:
            json.dump(res, fh, default=float)
    elif rule == "verify_stability":
        pd.DataFrame([json.load(open(f)) for f in snakemake.input]).to_csv(snakemake.output[0], index=False)
    elif rule == "verify_report":
        from hopper_sim.figures import work_precision
        from hopper_sim.report import write_verification

        col = pd.read_csv(snakemake.input.collisions)
        dis = pd.read_csv(snakemake.input.discharge)
        work_precision(col, dis, [snakemake.output.png, snakemake.output.pdf])
        write_verification(col, dis, pd.read_csv(snakemake.input.stability), snakemake.output.report)
