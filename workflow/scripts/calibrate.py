import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd

    from hopper_sim import campaign
    from hopper_sim.analysis.calibration import run_calibration

    config, out = dict(snakemake.params.config), snakemake.output
    run_calibration(pd.read_csv(snakemake.input.runs), pd.DataFrame(campaign.calibration_listing(config)),
                    config, parameters=out.parameters, points=out.points, fidelity=out.fidelity,
                    preset=out.preset)
