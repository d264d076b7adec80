# One rule per figure of hopper_sim.figures.catalogue (the list the tests check too): its inputs
# by name, its PNG as a report item with its caption, and a PDF beside it.
# The drawing code is part of a figure's identity: a change in hopper_sim.figures redraws.
FIGURE_CODE = campaign.code_fingerprint(*campaign.ANALYSIS, "figures")


def figure_inputs(fig):
    """{argument: path} of a catalogue figure."""
    special = {"snapshot_run": snapshot_run(), "run_files": RUN_FILES}
    return {arg: special.get(src, f"{ROOT}/tables/{src}.csv") for arg, src in fig.inputs}


for fig in figure_catalogue.FIGURES:

    rule:
        name:
            f"figure_{fig.name}"
        input:
            **figure_inputs(fig),
        output:
            png=report(f"{ROOT}/figures/{fig.name}.png", caption=f"../report/{fig.caption}.rst",
                       category=fig.category),
            pdf=f"{ROOT}/figures/{fig.name}.pdf",
        log:
            f"{LOGS}/figures/{fig.name}.log",
        params:
            figure=fig.draw,
            code=FIGURE_CODE,
        script:
            "../scripts/figure.py"


rule movie_snapshot:
    input:
        snapshot_run(),
    output:
        report(f"{ROOT}/figures/snapshot.mp4", caption="../report/movie.rst", category="Configuration snapshot"),
    log:
        f"{LOGS}/figures/snapshot_movie.log",
    params:
        width=480,
        code=campaign.code_fingerprint(*campaign.ANALYSIS, "figures/movie.py"),
    script:
        "../scripts/movie.py"
