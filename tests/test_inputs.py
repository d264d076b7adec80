"""Hardened inputs (issue 8, point 7): every bad input is refused with one line naming the key
and the value, before anything is computed, alike in ``validate``, ``run`` and the workflow's
up-front check; odd but legal inputs are warned about. Nothing here runs a simulation."""

import math
import warnings

import numba
import numpy as np
import pytest

from hopper_sim import __version__, bench, campaign, cli
from hopper_sim.cli import main
from hopper_sim.errors import ParameterError, check_range
from hopper_sim.scene import config

SCENE = ("container: {width: 0.1, height: 0.2}\nhopper: {angle: 60, opening: 0.04}\n"
         "particles: {count: 100}\noutput: {frames_per_second: 0}\n")
BASE = config.load_yaml(SCENE)


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE)
    return path


@pytest.fixture
def no_simulation(monkeypatch):
    """A run that got past its checks stops here instead of simulating (as if by Ctrl-C)."""
    seen = {}

    def stop(cfg, *a, **k):
        seen["cfg"] = cfg
        raise KeyboardInterrupt
    # run_file first: importing it while run_discharge is patched would bind the stub for good.
    monkeypatch.setattr("hopper_sim.run_file.simulate_to_file", stop)  # run's way to a file
    monkeypatch.setattr("hopper_sim.scene.discharge.run_discharge", stop)
    return seen


def cli_error(capsys, argv):
    """Exit code and the stderr of a CLI call that fails (argparse's SystemExit included)."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert err.endswith("\n") and err.count("\n") == 1, f"not one line: {err!r}"
    return code, err.strip()


def message(err):
    """The message after 'hopper-sim CMD: error: '."""
    return err.split(": error: ", 1)[1]


# --- the scene config: validate, run and the workflow refuse alike -------------------------

SCENE_CASES = [
    ("hopper.opening=.nan", "hopper.opening", "nan"),
    ("material.youngs=.inf", "material.youngs", "inf"),
    ("friction.particle=.nan", "friction.particle", "nan"),
    ("friction.wall=-.inf", "friction.wall", "-inf"),
    ("walls.youngs=.inf", "walls.youngs", "inf"),
    ("particles.diameters=[0.006, .nan]", "particles.diameters[1]", "nan"),
    ("output.force_times=[0.1, .inf]", "output.force_times[1]", "inf"),
    ("time.max_time=1e400", "time.max_time", "inf"),
    ("particles.count=100.5", "particles.count", "100.5"),
    ("jam.max_failed_kicks=2.5", "jam.max_failed_kicks", "2.5"),
    ("output.forces_at_jams=0.5", "output.forces_at_jams", "0.5"),
    ("time.dt=0.001", "time.dt", "0.001"),
    ("time.safety=1.0", "time.safety", "1.0"),
    ("time.safety=0.5", "time.safety", "0.5"),
    ("particles.fractions=[0.5, 0.7]", "particles.fractions", "1.2"),
    ("particles.fractions=[0.3, 0.3]", "particles.fractions", "0.6"),
    ("seed=-1", "seed", "-1"),
    ("threads=0", "threads", "0"),
    (f"threads={numba.config.NUMBA_NUM_THREADS + 1}", "threads", str(numba.config.NUMBA_NUM_THREADS + 1)),
    ("hopper.angle=[1,", "hopper.angle", "[1,"),
]


@pytest.mark.parametrize("override,key,value", SCENE_CASES)
def test_bad_scene_values_are_refused_alike_by_validate_and_run(override, key, value, scene, tmp_path,
                                                                capsys, no_simulation):
    code, err_v = cli_error(capsys, ["validate", str(scene), "--set", override])
    assert code == 2 and err_v.startswith("hopper-sim validate: error: ")
    assert key in err_v and value in err_v
    out = tmp_path / "out" / "run.nc"
    code, err_r = cli_error(capsys, ["run", str(scene), "--out", str(out), "--set", override])
    assert code == 2 and message(err_r) == message(err_v)
    assert "cfg" not in no_simulation and not out.exists()


@pytest.mark.parametrize("override,key,value", [c for c in SCENE_CASES if not c[0].startswith("threads=")])
def test_the_workflow_check_refuses_with_the_same_message(override, key, value):
    k, v = override.split("=", 1)
    with pytest.raises(ParameterError) as direct:
        config.resolve(BASE, [override])
    assert key in str(direct.value) and value in str(direct.value)
    base = config.load_yaml(SCENE)
    try:
        config.set_value(base, k, v)
    except ParameterError as exc:  # a --set value that is not YAML: no workflow equivalent
        assert str(exc) == str(direct.value)
        return
    wf = {"scene": base, "grid": {"angles": [60], "openings": [0.04], "models": ["plastic"], "seeds": [0]},
          "survival": [], "snapshot": {"angle": 60, "opening": 0.04, "model": "plastic", "seed": 0}}
    if k in ("hopper.opening", "seed"):  # grid values: the workflow sets them per run
        wf["grid"]["openings" if k == "hopper.opening" else "seeds"] = [config.load_yaml(v)]
        wf["snapshot"] = {"angle": 60, "opening": wf["grid"]["openings"][0], "model": "plastic",
                          "seed": wf["grid"]["seeds"][0]}
    with pytest.raises(ParameterError) as workflow:
        campaign.check_all(wf)
    assert str(workflow.value).endswith(str(direct.value))


def test_a_nan_opening_from_the_workflow_grid_is_refused():
    with pytest.raises(ParameterError, match=r"hopper\.opening = nan"):
        campaign.scene_for({"scene": BASE}, 60, math.nan, "plastic", 0)


def test_the_dt_check_gives_the_engines_message():
    """check_scene runs the engine's own dt rule on the sizes the scene will draw."""
    from hopper_sim.engine.simulation import ContactModel, Engine
    from hopper_sim.scene.build import density_of, place, population
    from hopper_sim.scene.geometry import hopper_walls

    for sets in ([], ["particles.spread=0.2", "seed=3"], ["particles.density=null", "particles.total_mass=0.1"],
                 ["walls.youngs=1e7", "particles.shape=disk", "material.model=elastic"]):
        cfg = config.resolve(BASE, sets + ["time.check_interval=0.1"])
        cfg["time"]["dt"] = 0.01
        with pytest.raises(ParameterError) as mine:
            config.check_scene(cfg)
        rng = np.random.default_rng(cfg["seed"])
        radii = population(cfg, rng)
        pos, _ = place(cfg, radii, rng)
        walls, _ = hopper_walls(0.1, 0.3, 60.0, 0.04)
        p, w = cfg["particles"], cfg["walls"]
        contact = ContactModel(model=cfg["material"]["model"], density=density_of(cfg, radii), yield_force=1.0,
                               wall_youngs=math.inf if w["youngs"] is None else w["youngs"])
        with pytest.raises(ParameterError) as engine:
            Engine(pos, radii, contact, walls=walls, shape=p["shape"], thickness=p["thickness"], dt=0.01,
                   safety=cfg["time"]["safety"], threads=1)
        assert str(mine.value) == "time." + str(engine.value)


def test_a_dt_near_the_limit_is_warned_about_once(scene, capsys, tmp_path, no_simulation):
    # thesis material: automatic dt 5.02e-5 s, limit 1.26e-4 s
    assert main(["validate", str(scene), "--set", "time.dt=1.2e-4"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hopper-sim: warning: dt = 0.00012 s is more than twice")
    assert main(["run", str(scene), "--out", str(tmp_path / "r.nc"), "--set", "time.dt=1.2e-4"]) == 130
    assert capsys.readouterr().err.strip().splitlines()[0] == err[0]


# --- integer keys take integral floats -----------------------------------------------------

def _integer_keys(schema, path=()):
    for k, sub in schema.get("properties", {}).items():
        if "integer" in sub.get("type", ()):
            yield ".".join(path + (k,))
        yield from _integer_keys(sub, path + (k,))


def test_integral_floats_become_ints_at_every_integer_key():
    keys = list(_integer_keys(config.SCHEMA))
    assert {"particles.count", "seed", "threads", "chunks", "jam.max_failed_kicks", "empty.flat_trickle",
            "output.forces_at_jams"} <= set(keys)
    cfg = config.resolve(BASE, [f"{k}={2 if k != 'particles.count' else 100}.0" for k in keys])
    for k in keys:
        node = cfg
        for part in k.split("."):
            node = node[part]
        assert type(node) is int, k
    assert config.resolve(BASE, ["particles.count=1e2"]) == config.resolve(BASE)


def test_run_gets_an_int_count_from_a_float(scene, tmp_path, capsys, no_simulation):
    assert main(["run", str(scene), "--out", str(tmp_path / "r.nc"), "--set", "particles.count=1e2"]) == 130
    assert type(no_simulation["cfg"]["particles"]["count"]) is int


# --- odd but legal: warnings ---------------------------------------------------------------

@pytest.mark.parametrize("opening,words", [
    (0.005, "below the smallest particle diameter 0.00602"),
    (0.007, "below the largest particle diameter 0.0077"),
])
def test_an_opening_below_a_diameter_is_a_warning(opening, words, scene, capsys):
    assert main(["validate", str(scene), "--set", f"hopper.opening={opening}"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"hopper-sim: warning: hopper.opening = {opening} m is ")
    assert words in err
    with pytest.warns(UserWarning, match=words):
        config.resolve(BASE, [f"hopper.opening={opening}"])


def test_ordinary_scenes_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        config.resolve(BASE)
        config.resolve({})


def test_fractions_summing_to_one_within_the_tolerance_are_kept():
    cfg = config.resolve(BASE, ["particles.diameters=[0.006, 0.007, 0.0077]",
                                "particles.fractions=[0.3333333, 0.3333333, 0.3333334]"])
    assert cfg["particles"]["fractions"] == [0.3333333, 0.3333333, 0.3333334]


# --- the scene file itself -----------------------------------------------------------------

@pytest.mark.parametrize("kind,words", [
    ("directory", "is a directory"),
    ("binary", "is not a text file"),
    ("list", "must be a mapping"),
    ("number", "must be a mapping"),
    ("broken", "is not valid YAML (line 2"),
    ("missing", "does not exist"),
])
def test_a_bad_scene_file_is_one_line(kind, words, tmp_path, capsys, no_simulation):
    path = tmp_path / "scene.yaml"
    if kind == "directory":
        path.mkdir()
    elif kind == "binary":
        path.write_bytes(bytes(range(256)) * 4)
    elif kind != "missing":
        path.write_text({"list": "- 1\n- 2\n", "number": "3\n", "broken": "hopper: {angle: 3\n"}[kind])
    code, err_v = cli_error(capsys, ["validate", str(path)])
    assert code == 2 and str(path) in err_v and words in err_v
    code, err_r = cli_error(capsys, ["run", str(path), "--out", str(tmp_path / "r.nc")])
    assert code == 2 and message(err_r) == message(err_v)


def test_an_empty_scene_file_is_the_thesis_scene(tmp_path, capsys):
    path = tmp_path / "empty.yaml"
    path.write_text("")
    assert main(["validate", str(path)]) == 0
    assert "8750 particles" in capsys.readouterr().out


# --- --out is checked before the simulation ------------------------------------------------

def test_out_that_cannot_be_written_fails_before_the_run(scene, tmp_path, capsys, no_simulation):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for out, words in [(blocker / "sub" / "run.nc", "is not a directory"), (tmp_path, "is a directory")]:
        code, err = cli_error(capsys, ["run", str(scene), "--out", str(out)])
        assert code == 2 and f"--out = '{out}'" in err and words in err
    assert "cfg" not in no_simulation


def test_out_in_a_folder_still_to_be_made_is_accepted(scene, tmp_path, capsys, no_simulation):
    out = tmp_path / "new" / "deeper" / "run.nc"
    assert main(["run", str(scene), "--out", str(out)]) == 130  # got to the simulation
    assert "cfg" in no_simulation and not (tmp_path / "new").exists()


# --- command-line numbers ------------------------------------------------------------------

TOO_MANY = str(numba.config.NUMBA_NUM_THREADS + 1)


@pytest.mark.parametrize("argv,option,value", [
    (["bench", "--particles", "0"], "--particles", "0"),
    (["bench", "--particles", "5"], "--particles", "5"),
    (["bench", "--particles", "12.5"], "--particles", "12.5"),
    (["bench", "--steps", "0"], "--steps", "0"),
    (["bench", "--steps", "-1"], "--steps", "-1"),
    (["bench", "--threads", "0"], "--threads", "0"),
    (["bench", "--threads", TOO_MANY], "--threads", TOO_MANY),
    (["bench", "--dt", "nan"], "--dt", "nan"),
    (["bench", "--friction", "inf"], "--friction", "inf"),
    (["collide", "--youngs", "nan"], "--youngs", "nan"),
    (["collide", "--wall-youngs", "inf"], "--wall-youngs", "inf"),
    (["collide", "--friction", "nan"], "--friction", "nan"),
    (["collide", "--speed", "inf"], "--speed", "inf"),
    (["collide", "--angle", "nan"], "--angle", "nan"),
    (["collide", "--target-restitution", "nan"], "--target-restitution", "nan"),
    (["run", "s.yaml", "--out", "r.nc", "--seed", "-1"], "--seed", "-1"),
    (["run", "s.yaml", "--out", "r.nc", "--seed", "1.5"], "--seed", "1.5"),
    (["run", "s.yaml", "--out", "r.nc", "--threads", "0"], "--threads", "0"),
    (["run", "s.yaml", "--out", "r.nc", "--threads", TOO_MANY], "--threads", TOO_MANY),
])
def test_bad_numbers_on_the_command_line(argv, option, value, capsys):
    code, err = cli_error(capsys, argv)
    assert code == 2 and err.startswith(f"hopper-sim {argv[0]}: error: {option} = {value} ")
    if option == "--threads":
        assert f"allowed 1 to {numba.config.NUMBA_NUM_THREADS}" in err


def test_bench_checks_its_arguments_itself():
    assert bench.MIN_PARTICLES == cli.BENCH_MIN_PARTICLES
    assert bench.BED_DT == cli.BENCH_DT
    for kw, key in [(dict(particles=0), "particles"), (dict(steps=-1), "steps"), (dict(threads=0), "threads"),
                    (dict(threads=numba.config.NUMBA_NUM_THREADS + 1), "threads")]:
        args = dict(particles=100, steps=10, threads=None) | kw
        with pytest.raises(ParameterError, match=f"^{key} = "):
            bench.run_bench(**args)


def test_check_range_refuses_infinity_unless_allowed():
    with pytest.raises(ParameterError, match="inf"):
        check_range("youngs", math.inf, 0.0, None)
    with pytest.raises(ParameterError, match="nan"):
        check_range("youngs", math.nan, 0.0, None, allow_inf=True)
    with pytest.raises(ParameterError):
        check_range("poisson", math.inf, -1.0, 0.5, allow_inf=True)
    assert check_range("wall_youngs", math.inf, 0.0, None, allow_inf=True) == math.inf


# --- version, help, Ctrl-C -----------------------------------------------------------------

def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"hopper-sim {__version__}"


def test_every_option_has_help_with_its_default():
    parser = cli.build_parser()
    subs = next(a for a in parser._actions if a.dest == "command").choices
    assert set(subs) == {"run", "validate", "collide", "bench", "movie", "flux-ratio", "flux-parts", "beverloo", "arches"}
    for name, sub in subs.items():
        fmt = sub._get_formatter()
        for action in sub._actions:
            if action.dest == "help":
                continue
            assert action.help, (name, action.dest)
            if action.option_strings and not action.required:
                assert "default" in fmt._get_help_string(action), (name, action.dest)
    run = subs["run"]
    resume = next(a for a in run._actions if a.dest == "resume")
    assert resume.default is False and "--resume" in resume.option_strings
    assert run.parse_args(["s.yaml", "--out", "r.nc", "--resume"]).resume is True


@pytest.mark.parametrize("command", ["run", "validate", "bench", "collide"])
def test_ctrl_c_ends_with_one_line(command, scene, tmp_path, capsys, monkeypatch, no_simulation):
    def interrupted(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr("hopper_sim.scene.config.load", interrupted)
    monkeypatch.setattr("hopper_sim.bench.run_bench", interrupted)
    monkeypatch.setattr("hopper_sim.collide.collide", interrupted)
    monkeypatch.setattr("hopper_sim.collide.calibrated", interrupted)
    argv = {"run": ["run", str(scene), "--out", str(tmp_path / "r.nc")], "validate": ["validate", str(scene)],
            "bench": ["bench"], "collide": ["collide"]}[command]
    assert main(argv) == 130
    assert capsys.readouterr().err == f"hopper-sim {command}: interrupted\n"


def test_a_warning_repeated_by_the_engine_is_shown_once(capsys):
    show = cli._show_warnings()
    for _ in range(2):
        show(UserWarning("dt = 1 s is\nmore than twice"), UserWarning, "x.py", 1)
    assert capsys.readouterr().err == "hopper-sim: warning: dt = 1 s is more than twice\n"
