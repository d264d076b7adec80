"""The sub-model study: its runs (variants over the study's scene), the table of fluxes and the
angle ratio against the experiment's, and a tiny study run through the workflow."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hopper_sim import campaign
from hopper_sim.analysis.calibration import beverloo_reference, experiment_flux
from hopper_sim.analysis.model_study import model_study_table

STUDY = {"preset": {"name": "t"}, "model_study": {
    "scene": {"container": {"width": 0.10, "height": 0.20}, "particles": {"count": 60}},
    "angles": [15, 60], "openings": [0.045], "seeds": 2,
    "variants": [{}, {"scene": {"rolling": {"model": "epsd2", "friction": 0.1}}},
                 {"name": "lossier", "scene": {"material": {"restitution": {"target": 0.5}}}}]}}


def test_the_variants_are_runs_of_their_own_scenes_named_by_their_keys():
    files = campaign.model_study_run_files(STUDY)
    assert len(files) == 2 * 1 * 2 * 3 and len({campaign.scene_hash(s) for s in files.values()}) == 12
    assert campaign.model_variant_names(STUDY) == ["reference", "rolling.friction=0.1, rolling.model=epsd2",
                                                   "lossier"]
    rolling = [s for s in files.values() if s["rolling"]["model"] == "epsd2"]
    assert len(rolling) == 4 and all(s["rolling"]["friction"] == 0.1 for s in rolling)
    assert all(s["container"]["width"] == 0.10 for s in files.values())
    listing = pd.DataFrame(campaign.model_study_listing(STUDY))
    assert list(listing.variant.unique()) == campaign.model_variant_names(STUDY)
    assert set(listing.path) == set(files)


def synthetic(fluxes):
    """A runs table and listing: {(variant, angle): [area rates per seed]}."""
    runs, listing = [], []
    for k, ((variant, angle), rates) in enumerate(fluxes.items()):
        for s, rate in enumerate(rates):
            h = f"h{k}_{s}"
            runs.append(dict(scene_hash=h, status="emptied", steady_area_rate=rate, angle=angle, opening=0.045, seed=s))
            listing.append(dict(variant=variant, order=0 if variant == "ref" else 1, angle=float(angle),
                                opening=0.045, seed=s, scene_hash=h, path=f"p{h}"))
    return pd.DataFrame(runs), pd.DataFrame(listing)


def test_the_table_gives_each_variants_fluxes_and_angle_ratio_beside_the_experiments():
    runs, listing = synthetic({("ref", 15): [1e-4, 1.2e-4], ("ref", 60): [1.5e-4, 1.7e-4],
                               ("other", 15): [0.9e-4, 0.9e-4], ("other", 60): [1.2e-4, 1.2e-4]})
    t = model_study_table(runs, listing)
    assert t.variant.tolist() == ["ref", "other"]
    ref, other = t.iloc[0], t.iloc[1]
    lo, hi = experiment_flux([1.1e-4])[0], experiment_flux([1.6e-4])[0]
    assert ref.flux_low == pytest.approx(lo) and ref.flux_high == pytest.approx(hi)
    assert ref.ratio == pytest.approx(1.6 / 1.1)
    # the standard error of a mean of two runs, and the ratio's in quadrature
    se_lo, se_hi = experiment_flux([0.1e-4])[0], experiment_flux([0.1e-4])[0]
    assert ref.flux_low_sem == pytest.approx(se_lo)
    assert ref.ratio_sem == pytest.approx(ref.ratio * np.hypot(se_lo / lo, se_hi / hi))
    slopes = beverloo_reference()["experiment"]["slope_by_angle"]
    slope = {float(k): v for k, v in slopes.items()}
    assert ref.experiment_ratio == pytest.approx((slope[60.0] / slope[15.0]) ** 1.5)
    assert other.ratio == pytest.approx(1.2 / 0.9) and other.ratio_change == pytest.approx(1.2 / 0.9 - 1.6 / 1.1)
    assert other.flux_low_change == pytest.approx(0.9 / 1.1 - 1)
    assert other.flux_low_sem == 0.0  # two identical runs
    with pytest.raises(ValueError, match="two angles"):
        model_study_table(*synthetic({("ref", 15): [1e-4]}))


def test_a_study_with_one_angle_or_one_variant_is_refused_naming_the_key(tmp_path):
    import yaml
    from snakemake.utils import validate

    root = Path(__file__).resolve().parents[1]
    schema = str(root / "workflow" / "schemas" / "config.schema.yaml")
    base = yaml.safe_load((root / "tests" / "data" / "micro.yaml").read_text())
    for bad in ({**STUDY["model_study"], "angles": [60]}, {**STUDY["model_study"], "variants": [{}]}):
        cfg = dict(base, model_study=bad)
        with pytest.raises(Exception, match="model_study"):
            validate(cfg, schema)


def test_the_report_section_tabulates_each_variant_and_names_the_closest(tmp_path):
    from hopper_sim.report_model_study import model_study_section

    runs, listing = synthetic({("ref", 15): [1e-4, 1.2e-4], ("ref", 60): [1.5e-4, 1.7e-4],
                               ("other", 15): [1.0e-4, 1.0e-4], ("other", 60): [1.3e-4, 1.3e-4]})
    path = tmp_path / "model_study.csv"
    model_study_table(runs, listing).to_csv(path, index=False)
    text = "".join(model_study_section(path, {"model_study": {"variants": [{}, {}]}}))
    assert "| ref " in text and "| other " in text and "60° / 15°" in text
    assert "Closest to the experiment's ratio: other" in text  # 1.30 against 1.325; ref 1.45
    assert "figures/model_study.png" in text
