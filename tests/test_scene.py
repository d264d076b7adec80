"""The hopper scene on tiny configurations (150-300 particles, seconds each)."""

import math

import numpy as np
import pytest

from hopper_sim.analysis.flux import steady_area_rate
from hopper_sim.cli import main
from hopper_sim.engine.simulation import ContactModel, Engine, ParameterError, Walls
from hopper_sim.fingerprint import result_scene, scene_hash
from hopper_sim.io.netcdf import read_run, to_dataset, write_atomic
from hopper_sim.scene import config
from hopper_sim.scene.discharge import run_discharge
from hopper_sim.scene.flow_rules import CONTINUE, END, KICK, FlowMonitor, flow_exits

TINY = {"container": {"width": 0.10, "height": 0.20}, "hopper": {"angle": 60.0, "opening": 0.04},
        "particles": {"count": 150}, "time": {"max_time": 10.0},
        "output": {"frames_per_second": 20, "force_times": [0.1]}}


def tiny(**sets):
    return config.resolve(TINY, [f"{k}={v}" for k, v in sets.items()])


@pytest.fixture(scope="module")
def steep_run():
    return run_discharge(tiny(), progress=False)


def test_steep_wide_hopper_empties_without_jams(steep_run):
    assert steep_run.status == "emptied"
    assert steep_run.jam_time == [] and steep_run.kick_time == []
    assert 0 < steep_run.empty_time <= max(steep_run.exit_time)
    assert steep_run.residual == 0


def test_particles_are_conserved_in_every_frame(steep_run):
    exits = np.asarray(steep_run.exit_time)
    for t, pos in zip(steep_run.frame_time, steep_run.frames_pos):
        in_hopper = np.count_nonzero(~np.isnan(pos[:, 0]))
        assert in_hopper + np.count_nonzero(exits <= t) == 150
    assert sorted(steep_run.exit_particle) == list(range(150))


def test_outlet_narrower_than_small_particles_jams_and_never_empties():
    rec = run_discharge(tiny(**{"hopper.opening": 0.005, "jam.window": 0.1, "jam.max_failed_kicks": 2}),
                        progress=False)
    assert rec.status == "jammed" and not rec.emptied and math.isnan(rec.empty_time)
    assert rec.exit_time == [] and rec.residual == 150
    assert len(rec.jam_time) == 1 and len(rec.kick_time) == 2


def test_flat_bottom_ends_by_the_quiet_stretch_rule_and_reports_residual():
    rec = run_discharge(tiny(**{"hopper.angle": 0.0, "container.width": 0.16, "container.height": 0.3,
                                "particles.count": 400, "hopper.opening": 0.03, "jam.window": 0.15,
                                "jam.radius": 0.04, "output.frames_per_second": 0}), progress=False)
    cfg = rec.cfg["empty"]
    assert rec.status == "emptied"
    assert 0 < rec.residual <= cfg["flat_residual_fraction"] * 400  # the dead zones stay
    assert rec.residual == 400 - len(rec.exit_time)
    # The empty time is the last exit before a quiet stretch of flat_window seconds...
    exits = np.asarray(rec.exit_time)
    assert rec.empty_time in exits
    assert rec.end_time - rec.empty_time == pytest.approx(cfg["flat_window"], abs=0.01)
    # ... in which at most flat_trickle particles rolled out, not counting those a kick shook loose.
    flow = flow_exits(exits, rec.kick_time, cfg["release_wake"])
    assert rec.empty_time in flow
    assert np.count_nonzero(flow > rec.empty_time) <= cfg["flat_trickle"]
    assert all(j < rec.empty_time for j in rec.jam_time)  # the end of flow is not a jam
    assert all(r <= rec.empty_time for r in rec.restart_time)


def test_flux_rises_with_the_opening():
    rates = []
    for d in (0.025, 0.035, 0.045):
        cfg = tiny(**{"hopper.opening": d, "particles.count": 300, "container.width": 0.12,
                      "container.height": 0.3, "output.frames_per_second": 0})
        ds = to_dataset(run_discharge(cfg, progress=False))
        rates.append(steady_area_rate(ds))
    assert rates[0] < rates[1] < rates[2]


def test_same_config_and_seed_give_identical_runs(steep_run):
    again = run_discharge(tiny(), progress=False)
    assert again.exit_time == steep_run.exit_time
    np.testing.assert_array_equal(again.frames_pos[-1], steep_run.frames_pos[-1])
    other = run_discharge(tiny(seed=1), progress=False)
    assert other.exit_time != steep_run.exit_time


def test_netcdf_round_trip(steep_run, tmp_path):
    ds = to_dataset(steep_run)
    path = tmp_path / "run.nc"
    write_atomic(ds, path)
    back = read_run(path)
    np.testing.assert_array_equal(back.exit_time.values, ds.exit_time.values)
    np.testing.assert_array_equal(back.coordinates.values, ds.coordinates.values)
    assert float(back.empty_time) == steep_run.empty_time
    assert back.attrs["status"] == "emptied" and back.attrs["seed"] == 0
    # The stored scene is the one that decides the result; threads and checkpoint interval are
    # attributes of their own.
    assert config.load_yaml(back.attrs["scene"]) == result_scene(steep_run.cfg)
    assert back.attrs["scene_hash"] == scene_hash(steep_run.cfg)
    assert back.attrs["threads"] == steep_run.cfg["threads"]
    for name, var in back.variables.items():
        assert "units" in var.attrs and "long_name" in var.attrs, name
    assert back.coordinates.encoding.get("zlib") or back.coordinates.encoding.get("compression")
    assert (back.snapshot_kind.values == 0).all() and back.contact_fn.size > 0


def test_a_failed_write_leaves_no_file(steep_run, tmp_path, monkeypatch):
    ds = to_dataset(steep_run)

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(type(ds), "to_netcdf", boom)
    with pytest.raises(KeyboardInterrupt):
        write_atomic(ds, tmp_path / "run.nc")
    assert list(tmp_path.iterdir()) == []


def test_jam_detector_on_a_constructed_arch():
    # Two particles over a gap of 1.6 diameters: each rests on a lip and against the other, an
    # arch the flow cannot pass. The detector must call it a jam, kick, and give up.
    r = 0.003
    gap = 1.6 * 2 * r
    walls = Walls()
    walls.add("left", (-0.05, 0.0), (-gap / 2, 0.0), False, True)
    walls.add("right", (gap / 2, 0.0), (0.05, 0.0), True, False)
    x = gap / 2 - 0.4 * r
    y = math.sqrt(r**2 - (gap / 2 - x) ** 2) if gap / 2 - x < r else r
    eng = Engine([[-r, y + 0.2 * r], [r, y + 0.2 * r]], [r, r],
                 ContactModel(model="elastic", damping=500.0, friction=0.5), walls=walls, threads=1)
    mon = FlowMonitor(window=0.1, speed=0.01, max_failed_kicks=3)
    actions = []
    steps = int(0.005 / eng.dt)
    while len(actions) < 50:
        eng.run(steps)
        assert eng.pos[:, 1].min() > -r, "the arch fell through"
        a = mon.check(eng.t, float(np.sqrt(np.mean(np.sum(eng.vel**2, axis=1)))))
        if a == CONTINUE:
            continue
        actions.append(a)
        if a == END:
            break
        eng.vel[:] += 0.02 * np.array([[0.6, 0.8], [-0.8, 0.6]])
        eng.invalidate()
        mon.kicked(eng.t)
    assert actions == [KICK, KICK, KICK, END]
    assert len(mon.jam_time) == 1 and mon.jam_time[0] == 0.0
    assert 0.1 <= mon.jam_detected[0] < 0.3


def test_flow_monitor_intervals_and_restarts():
    mon = FlowMonitor(window=0.3, speed=0.01, max_failed_kicks=2)
    for t in (0.1, 0.2, 0.5):
        mon.exits(t)
    assert mon.check(0.7, 0.0) == CONTINUE  # inside the window
    assert mon.check(0.81, 0.5) == CONTINUE  # still moving
    assert mon.check(0.81, 0.001) == KICK
    mon.kicked(0.81)
    assert mon.check(1.2, 0.0) == KICK  # the kick released nothing
    mon.kicked(1.2)
    mon.exits(1.3)  # ... this one did
    assert mon.jam_time == [0.5] and mon.restart_time == [0.0, 1.2]
    assert mon.kick_released == [False, True]
    mon.end_of_flow(0.5)  # had the flat bottom's flow ended with the stop at 0.5 s
    assert mon.jam_time == [] and mon.restart_time == [0.0]


@pytest.mark.parametrize("sets,key", [
    ({"hopper.opening": 0.2}, "hopper.opening"),
    ({"hopper.opening": -1}, "hopper.opening"),
    ({"hopper.angle": 85}, "hopper.angle"),
    ({"particles.count": 5000}, "particles.count"),
    ({"material.model": "'viscous'"}, "material.model"),
    ({"friction.particle": -0.5}, "friction.particle"),
    ({"jam.windw": 0.2}, "windw"),
    ({"particles.fractions": "[1.0]"}, "particles.fractions"),
    ({"time.dt": "'fast'"}, "time.dt"),
])
def test_bad_configs_name_the_key(sets, key):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        tiny(**sets)


def test_cli_validate_and_run(tmp_path, capsys):
    scene = tmp_path / "scene.yaml"
    scene.write_text("container: {width: 0.1, height: 0.2}\nhopper: {angle: 60, opening: 0.04}\n"
                     "particles: {count: 100}\noutput: {frames_per_second: 0}\n")
    assert main(["validate", str(scene)]) == 0
    out = tmp_path / "run.nc"
    assert main(["run", str(scene), "--out", str(out), "--seed", "3"]) == 0
    assert out.exists() and read_run(out).attrs["seed"] == 3
    assert "coordinates" not in read_run(out)  # frames are written only when asked for
    assert main(["validate", str(scene), "--set", "hopper.opening=0.5"]) == 2
    assert "hopper.opening" in capsys.readouterr().err


# --- the time step: one function from the scene, resolved once a run ------------------------

def test_a_run_resolves_its_time_step_once(monkeypatch):
    """``build.time_step_report`` is the one function from a scene to its step: the config's
    check computes it once (a user's dt is checked against that report), a run once in
    ``build``, whose report the engine takes instead of computing its own."""
    from hopper_sim.engine import simulation
    from hopper_sim.scene import build

    calls, real = [], build.auto_time_step

    def counted(who):
        return lambda *a, **k: calls.append(who) or real(*a, **k)
    monkeypatch.setattr(build, "auto_time_step", counted("scene"))
    monkeypatch.setattr(simulation, "auto_time_step", counted("engine"))
    cfg = tiny(**{"time.dt": 4e-5, "time.max_time": 0.05, "output.frames_per_second": 0})
    assert calls == ["scene"]
    calls.clear()
    rec = run_discharge(cfg, progress=False)
    assert calls == ["scene"] and rec.dt == 4e-5


@pytest.mark.parametrize("shape", ["sphere", "disk"])
def test_the_thesis_scenes_time_step_is_the_engines_own_bit_for_bit(shape):
    """The report the scene hands the engine is the one the engine computes for itself from the
    same particles; the thesis' spheres keep their 5.02e-5 s to the last bit."""
    from importlib import resources

    import yaml

    from hopper_sim.scene.build import build

    raw = yaml.safe_load(resources.files("hopper_sim").joinpath("..", "..", "config", "thesis.yaml")
                         .read_text())["scene"]
    sets = [] if shape == "sphere" else ["particles.shape=disk", "material.model=elastic"]
    scene = build(config.resolve(raw, sets))
    eng, t = scene.engine, scene.cfg["time"]
    own = Engine(eng.pos, eng.radius, scene.contact, walls=eng.walls, shape=eng.shape,
                 thickness=eng.thickness, safety=t["safety"], impact_speed=t["impact_speed"], threads=1)
    assert eng.dt_report == own.dt_report and eng.dt == own.dt
    if shape == "sphere":
        assert float(eng.dt).hex() == "0x1.a5207a015e6dcp-15"  # 5.020223398850634e-05 s
