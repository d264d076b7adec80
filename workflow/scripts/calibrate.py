import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd

    from hopper_sim import campaign
    from hopper_sim.analysis.calibration import run_calibration
    from hopper_sim.calibration_rounds import run_sequential_calibration

    config, out = dict(snakemake.params.config), snakemake.output
    if campaign.is_sequential(config):
        run_sequential_calibration(config, list(snakemake.input.rounds), parameters=out.parameters,
                                   points=out.points, fidelity=out.fidelity, preset=out.preset,
                                   observations_out=out.observations,
                                   code={"analysis": snakemake.params.code, "physics": snakemake.params.physics},
                                   command=snakemake.params.command)
    else:
        run_calibration(pd.read_csv(snakemake.input.runs), pd.DataFrame(campaign.calibration_listing(config)),
                        config, parameters=out.parameters, points=out.points, fidelity=out.fidelity,
                        preset=out.preset, observations_out=out.observations)
