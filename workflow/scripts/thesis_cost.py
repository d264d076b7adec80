"""thesis_cost: config/thesis.yaml's runs and expected particle-steps, part by part."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd
    import yaml

    from hopper_sim import campaign

    with open(snakemake.input[0]) as fh:
        cfg = yaml.safe_load(fh)
    pd.DataFrame(campaign.study_cost(cfg)).to_csv(snakemake.output[0], index=False)
