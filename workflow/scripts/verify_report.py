"""verify_report: the work-precision figure and verification.md."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd

    from hopper_sim.figures import work_precision
    from hopper_sim.report import write_verification

    col = pd.read_csv(snakemake.input.collisions)
    dis = pd.read_csv(snakemake.input.discharge)
    work_precision(col, dis, [snakemake.output.png, snakemake.output.pdf])
    write_verification(col, dis, pd.read_csv(snakemake.input.stability), snakemake.output.report,
                       plates=pd.read_csv(snakemake.input.plates))
