"""verify_discharge_run: one small-hopper discharge at one integrator, safety and seed."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    from hopper_sim import verification

    w = snakemake.wildcards
    scene = verification.merged_scene(dict(snakemake.params.scene))
    res = verification.discharge_run(w.integrator, float(w.safety), int(w.seed), scene)
    with open(snakemake.output[0], "w") as fh:
        json.dump(res, fh)
