"""verify_collisions: the binary collision at every integrator, safety and speed."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd

    from hopper_sim import verification

    p = snakemake.params
    pd.concat([verification.collision_study(i, s, p.speeds) for i in p.integrators for s in p.safeties]
              ).to_csv(snakemake.output[0], index=False)
