"""verify_plate_run: one discharge of the plates case at one time-step factor and seed."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    from hopper_sim import verification

    w = snakemake.wildcards
    scene = verification.merged_scene(dict(snakemake.params.scene), verification.PLATE_SCENE)
    res = verification.plate_run(float(w.dt_factor), int(w.seed), scene)
    with open(snakemake.output[0], "w") as fh:
        json.dump(res, fh)
