"""The command line: collide and bench print what they promise, bad input fails cleanly."""

import json
import math

import numpy as np
import pytest

from hopper_sim import materials as mat
from hopper_sim.cli import main


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_collide_json_fields_and_hertz_numbers(capsys):
    out = run_json(capsys, "collide", "--model", "elastic", "--damping", "0", "--speed", "1.0", "--json")
    for key in ("restitution", "contact_time", "max_overlap", "max_force", "dt", "damping", "yield_force"):
        assert key in out
    m = 4 / 3 * math.pi * 0.00301**3 * 1035
    e_star = mat.effective_modulus(4.8e6, 0.5, 4.8e6, 0.5)
    assert out["contact_time"] == pytest.approx(mat.hertz_contact_time(m / 2, 0.001505, e_star, 1.0), rel=0.01)
    assert out["restitution"] == pytest.approx(1.0, abs=0.01)  # the default dt's accuracy (docs/model.md#time-step)


def test_collide_target_restitution_and_oblique_wall(capsys):
    out = run_json(capsys, "collide", "--model", "plastic", "--target-restitution", "0.6",
                   "--at-speed", "0.8", "--speed", "0.8", "--json")
    assert out["restitution"] == pytest.approx(0.6, abs=0.01)
    assert out["yield_force"] > 0
    out = run_json(capsys, "collide", "--wall", "--speed", "0.5", "--angle", "40", "--friction", "0.5", "--json")
    assert out["tangential_restitution"] is not None and out["angular_velocity"] != 0


@pytest.mark.parametrize("argv,word", [
    (["collide", "--youngs", "-1"], "youngs"),
    (["collide", "--poisson", "0.7"], "poisson"),
    (["collide", "--friction", "-0.2"], "friction"),
    (["collide", "--model", "elastic", "--damping", "-3"], "damping"),
    (["collide", "--model", "plastic", "--yield-force", "0"], "yield_force"),
    (["collide", "--angle", "95"], "angle"),
    (["collide", "--target-restitution", "0.7"], "at-speed"),
])
def test_collide_bad_parameters_name_the_option(argv, word, capsys):
    assert main(argv) == 2
    assert word in capsys.readouterr().err


def test_collide_rejects_nonpositive_sizes():
    with pytest.raises(SystemExit):
        main(["collide", "--diameter", "0"])
    with pytest.raises(SystemExit):
        main(["collide", "--dt", "-1e-6"])


def test_bench_prints_throughput(capsys):
    out = run_json(capsys, "bench", "--particles", "200", "--steps", "50", "--threads", "1", "--json")
    assert out["particles"] == 200 and out["steps"] == 50 and out["threads"] == 1
    assert out["dt"] == 2e-5 and out["particle_steps_per_s"] > 0


def test_flux_ratio_compares_one_models_runs_in_two_containers(tmp_path, capsys):
    """Two tiny real runs of one case, a wide and a narrow container: the ratio is the wide run's
    whole-discharge flux over the narrow one's steady rate; another case is refused by name."""
    from hopper_sim.analysis.flux import steady_area_rate, whole_discharge_area_flux
    from hopper_sim.io.netcdf import read_run, write_run
    from hopper_sim.scene import config
    from hopper_sim.scene.discharge import run_discharge

    def tiny(path, width, count, angle=60.0):
        scene = {"container": {"width": width, "height": 0.14}, "hopper": {"angle": angle, "opening": 0.04},
                 "particles": {"count": count}, "time": {"max_time": 10.0},
                 "output": {"frames_per_second": 0, "force_times": [], "forces_at_jams": 0}}
        write_run(run_discharge(config.resolve(scene), progress=False), path)
        return str(path)

    wide, narrow, other = tiny(tmp_path / "w.nc", 0.12, 90), tiny(tmp_path / "n.nc", 0.09, 60), \
        tiny(tmp_path / "o.nc", 0.09, 60, angle=45.0)
    out = run_json(capsys, "flux-ratio", "--full", wide, "--small", narrow, "--json")
    expect = whole_discharge_area_flux(read_run(wide)) / steady_area_rate(read_run(narrow))
    assert out["ratio"] == pytest.approx(expect) and out["angle"] == 60.0 and out["opening"] == 0.04
    assert out["full_runs"] == out["small_runs"] == 1
    # the runs table carries the experiment's definition too (calibration.observable: empty_time)
    from hopper_sim.analysis.tables import run_row
    ds = read_run(wide)
    total = float((np.pi * ds.exit_radius.values ** 2).sum())
    assert run_row(ds)["whole_area_rate"] == pytest.approx(total / float(ds.empty_time))
    assert run_row(ds)["flowing_area_rate"] == pytest.approx(whole_discharge_area_flux(ds))  # calibration's flowing_time
    assert main(["flux-ratio", "--full", wide, "--small", other]) == 2
    err = capsys.readouterr().err
    assert "o.nc: not the same model and case" in err and "(differs in hopper)" in err
    # flux-parts on the same run: the parts' seconds add up to the empty time and their mass to
    # what left; fractions that do not cut the discharge are refused by the option's name
    parts = run_json(capsys, "flux-parts", wide, "--at", "0.25", "0.75", "--json")
    seconds = [parts[f"seconds_{a}_{b}"] for a, b in ((0, 25), (25, 75), (75, 100))]
    rates = [parts[f"g_per_s_{a}_{b}"] for a, b in ((0, 25), (25, 75), (75, 100))]
    assert parts["emptied"] and sum(seconds) == pytest.approx(float(ds.empty_time))
    assert sum(r * s for r, s in zip(rates, seconds)) == pytest.approx(float(ds.exit_mass.sum()) * 1e3)
    assert main(["flux-parts", wide, "--at", "0.75", "0.25"]) == 2
    assert "--at: fractions = [0.75, 0.25]" in capsys.readouterr().err
    # a bad file among good ones: one error line and nothing printed for the others
    assert main(["flux-parts", wide, str(tmp_path / "missing.nc")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "missing.nc: not a readable run file" in err


def test_beverloo_fits_one_models_runs_and_refuses_another(tmp_path, capsys):
    """Three tiny real runs at three openings: the fit is fit_beverloo of their empty-time fluxes
    as the experiment's mass flux; a run of another container is refused by name."""
    from hopper_sim.analysis.beverloo import fit_beverloo
    from hopper_sim.analysis.calibration import experiment_flux
    from hopper_sim.analysis.tables import run_row
    from hopper_sim.io.netcdf import read_run, write_run
    from hopper_sim.scene import config
    from hopper_sim.scene.discharge import run_discharge

    def tiny(name, opening, width=0.12):
        scene = {"container": {"width": width, "height": 0.14}, "hopper": {"angle": 60.0, "opening": opening},
                 "particles": {"count": 90}, "time": {"max_time": 10.0},
                 "output": {"frames_per_second": 0, "force_times": [], "forces_at_jams": 0}}
        write_run(run_discharge(config.resolve(scene), progress=False), tmp_path / name)
        return str(tmp_path / name)

    runs = [tiny(f"d{d}.nc", d / 1000) for d in (40, 50, 60)]
    out = run_json(capsys, "beverloo", *runs, "--json")
    rows = [run_row(read_run(p)) for p in runs]
    flux = experiment_flux([r["whole_area_rate"] for r in rows])
    expect = fit_beverloo([60.0] * 3, [4.0, 5.0, 6.0], flux)
    assert out["runs"] == 3 and out["dof"] == 1 and out["observable"] == "empty_time"
    assert out["kd_cm"] == pytest.approx(expect.kd) and out["slope_60"] == pytest.approx(expect.slopes[60.0])
    assert out["kd_lo"] < out["kd_cm"] < out["kd_hi"] and out["experiment_slope_60"] == 4.4918
    assert out["flux_60deg_4cm_seed0"] == pytest.approx(flux[0])
    assert main(["beverloo", *runs[:2], tiny("narrow.nc", 0.05, width=0.1)]) == 2
    err = capsys.readouterr().err
    assert "narrow.nc: not the same model and container" in err and "(differs in container)" in err
