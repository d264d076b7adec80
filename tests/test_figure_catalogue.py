"""The figure catalogue is the one list: every entry has its drawing function (taking exactly
its inputs), its caption, and a rule of the workflow; every figure rule is in the catalogue."""

import inspect
import subprocess
import sys
from importlib import resources

from hopper_sim import figures
from hopper_sim.figures.catalogue import FIGURES, figures_of

REPO = resources.files("hopper_sim").joinpath("..", "..")


def test_every_figure_has_its_function_inputs_and_caption():
    assert len({f.name for f in FIGURES}) == len(FIGURES)
    for f in FIGURES:
        params = inspect.signature(getattr(figures, f.draw)).parameters
        names = list(params)
        assert names[0] == "outputs", f.name
        args = [a for a, _ in f.inputs]
        required = [n for n in names[1:] if params[n].default is inspect.Parameter.empty]
        assert set(required) <= set(args) <= set(names[1:]), f.name
        assert (REPO / "workflow" / "report" / f"{f.caption}.rst").is_file(), f.caption
        assert f.study in ("grid", "jamming", "release_study", "model_study", "calibration")


def test_a_preset_draws_the_figures_of_its_studies():
    grid = {f.name for f in figures_of(())}
    assert "beverloo" in grid and "jam_probability" not in grid
    assert "jam_probability" in {f.name for f in figures_of(("jamming",))}


def test_the_workflow_has_one_rule_per_catalogued_figure():
    res = subprocess.run([sys.executable, "-m", "snakemake", "--list-rules"], cwd=REPO,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    rules = {line.strip() for line in res.stdout.splitlines()}
    figure_rules = {r for r in rules if r.startswith("figure_")}
    assert figure_rules == {f"figure_{f.name}" for f in FIGURES}
