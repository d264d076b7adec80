"""The arch census (scene.arches, analysis.arches, hopper-sim arches): hand-built arches with
known members, span, angles and load; a simulated jam; the run file and the CLI."""

import json
import math

import numpy as np
import pytest

from hopper_sim import cli
from hopper_sim.analysis import arches as study
from hopper_sim.io.netcdf import read_run, to_dataset, write_atomic
from hopper_sim.io.run_checks import RunFileError, check_arches, check_run
from hopper_sim.scene import arches, config
from hopper_sim.scene.discharge import run_discharge

R = 1.0  # disk radius of the hand-built arches (lengths in radii)


def flat_outlet(opening, width=20.0):
    """A flat bottom (0°) with an outlet of ``opening`` centred at 0: (segments, present)."""
    seg = np.array([[-opening / 2, 0, -width / 2, 0], [opening / 2, 0, width / 2, 0],
                    [-width / 2, 0, -width / 2, 30], [width / 2, 0, width / 2, 30]], float)
    return seg, np.ones(4, bool)


def chain(start, inclinations):
    """Centres of touching disks from ``start``, each step 2R at the given angles (degrees)."""
    pts = [np.asarray(start, float)]
    for a in np.radians(inclinations):
        pts.append(pts[-1] + 2 * R * np.array([math.cos(a), math.sin(a)]))
    return np.array(pts)


def contacts_of(pos, pairs, feet, forces=None, walls=(0, 1)):
    """The contact dict of contact_forces: particle pairs and each foot on the floor below it."""
    ci, cj, fn, cx, cy = [], [], [], [], []
    for k, (i, j) in enumerate(pairs):
        ci.append(i), cj.append(j)
        fn.append(1.0 if forces is None else forces[k])
        mid = 0.5 * (pos[i] + pos[j])
        cx.append(mid[0]), cy.append(mid[1])
    for (i, f), w in zip(feet, walls):
        ci.append(i), cj.append(-1 - w), fn.append(f)
        cx.append(pos[i, 0]), cy.append(pos[i, 1] - R)
    return {k: np.asarray(v) for k, v in zip(("i", "j", "fn", "x", "y"), (ci, cj, fn, cx, cy))}


def lozano(inclinations):
    """The expected angles: the feet's wall contacts straight below them (an inclination of 90°
    in, -90° out), phi = (out - in - 180) mod 360 at each member."""
    inc = [90.0] + list(inclinations) + [-90.0]
    return [(inc[k + 1] - inc[k] - 180.0) % 360.0 for k in range(len(inc) - 1)]


def test_a_three_disk_arch_is_found_in_order_with_its_span_angles_and_load():
    h = math.sqrt(4 - 1.5 ** 2)
    tilt = math.degrees(math.atan2(h, 1.5))
    arch_pos = chain((-1.5, R), [tilt, -tilt])
    # Indices scrambled: members 4 (left foot), 2 (top), 0 (right foot); 1 rests on the top,
    # 3 sits on the floor left of the foot, 5 touches the top with no force (a rattler).
    pos = np.zeros((6, 2))
    pos[[4, 2, 0]] = arch_pos
    pos[1] = pos[2] + [0.3, 2 * R * math.cos(math.asin(0.15))]
    pos[3] = pos[4] + [-2 * R, 0]
    pos[5] = pos[2] + [-1.9, 0.6]
    c = contacts_of(pos, [(4, 2), (2, 0), (1, 2), (3, 4), (5, 2)], [(4, 0.7), (0, 0.9), (3, 0.2)],
                    forces=[1, 1, 1, 0.1, 0.0], walls=(0, 1, 0))
    seg, present = flat_outlet(opening=2.0)
    a = arches.arch_of_contacts(c, pos, np.full(6, R), seg, present, 2.0)
    assert a.members == (4, 2, 0) and a.size == 3
    assert a.span == pytest.approx(3.0)
    assert a.left_contact == pytest.approx((-1.5, 0.0)) and a.right_contact == pytest.approx((1.5, 0.0))
    np.testing.assert_allclose(a.bond_angles, lozano([tilt, -tilt]))
    assert a.bond_angles[1] == pytest.approx(2 * math.degrees(math.atan2(1.5, h)))  # the keystone
    assert a.max_bond_angle == pytest.approx(90 + tilt)
    assert a.load == pytest.approx(0.7 + 0.9)  # the feet's contacts are vertical


def test_a_five_disk_arch_with_a_defect_has_its_largest_angle_above_180():
    inc = [60.0, -20.0, 20.0, -60.0]
    pos = chain((-3.0, R), inc)
    sitter = 0.5 * (pos[1] + pos[3]) + [0.0, 1.2]  # a disk in the V above member 2
    pos = np.vstack([pos, sitter])
    c = contacts_of(pos, [(0, 1), (1, 2), (2, 3), (3, 4), (5, 1), (5, 3)], [(0, 1.0), (4, 1.0)])
    seg, present = flat_outlet(opening=2 * (pos[4, 0] - 1.2))
    a = arches.arch_of_contacts(c, pos, np.full(6, R), seg, present, 2 * (pos[4, 0] - 1.2))
    assert a.members == (0, 1, 2, 3, 4)
    np.testing.assert_allclose(a.bond_angles, lozano(inc))
    assert a.bond_angles[2] == pytest.approx(220.0) and a.max_bond_angle == pytest.approx(220.0)
    assert a.span == pytest.approx(pos[4, 0] - pos[0, 0])
    np.testing.assert_allclose(study.inclinations(pos[:5, 0], pos[:5, 1]), inc)


def test_no_arch_without_a_load_bearing_chain_to_the_other_side():
    pos = chain((-1.5, R), [30.0, -30.0])
    seg, present = flat_outlet(opening=2.0)
    one_foot = contacts_of(pos, [(0, 1), (1, 2)], [(0, 1.0)])
    assert arches.arch_of_contacts(one_foot, pos, np.full(3, R), seg, present, 2.0) is None
    slack = contacts_of(pos, [(0, 1), (1, 2)], [(0, 1.0), (2, 1.0)], forces=[1.0, 0.0])
    assert arches.arch_of_contacts(slack, pos, np.full(3, R), seg, present, 2.0) is None


def test_a_single_disk_wedged_in_the_lips_is_an_arch_of_one():
    # 60 deg inclines rising outward from the lips (+-0.8, 0); a disk of radius 1 rests on both.
    up = np.array([math.cos(math.pi / 3), math.sin(math.pi / 3)])
    seg = np.array([[-0.8, 0, -0.8 - 5 * up[0], 5 * up[1]], [0.8, 0, 0.8 + 5 * up[0], 5 * up[1]]])
    n = np.array([up[1], up[0]])  # the left incline's inward normal
    yc = (R - 0.8 * n[0]) / n[1]
    centre = np.array([[0.0, yc]])
    q = centre[0] - R * n
    c = {"i": np.array([0, 0]), "j": np.array([-1, -2]), "fn": np.array([1.0, 2.0]),
         "x": np.array([q[0], -q[0]]), "y": np.array([q[1], q[1]])}
    a = arches.arch_of_contacts(c, centre, np.array([R]), seg, np.ones(2, bool), 1.6)
    assert a.members == (0,)
    assert a.bond_angles[0] == pytest.approx(120.0)  # the two wall normals, 60 deg each from the vertical
    assert a.span == pytest.approx(-2 * q[0])
    assert a.load == pytest.approx((1.0 + 2.0) * n[1])


def test_release_broke_from_the_censuses_of_a_jam():
    # jam 0: release 0 freed nothing and the arch changed, release 1 freed nothing and it held,
    # release 2 freed it; jam 1: release 3 freed nothing, the run ended (a last census: held).
    kick = [0, 1, 2, 3, -1]
    jam = [0, 0, 0, 1, 1]
    members = [[1, 2, 3], [4, 5], [4, 5], [7], [7]]
    out = arches.release_broke(kick, jam, members, [False, False, True, False], 4)
    np.testing.assert_array_equal(out, [1, 0, 1, 0])
    assert arches.release_broke([0], [0], [[1]], [False], 1)[0] == -1  # nothing after it: unknown
    assert arches.release_broke([0], [0], [[]], [True], 1)[0] == -1     # no arch before it


def test_the_walk_needs_more_disks_and_luck_for_wider_outlets():
    p = study.walk_probability([1.0, 2.0, 3.0, 4.0, 5.0], walks=4000)
    assert p[0] == 1.0 and np.all(np.diff(p) < 0) and p[-1] < 0.05
    # Two disks close any D/d up to 3 when both steps are flat; with only flat steps all close.
    assert study.walk_probability([2.5], step_angles=[0.0], walks=100)[0] == 1.0
    j, m = study.predicted_jam_probability([2, 3], [0.9, 0.5], [0.5, 0.1])
    assert m > 0 and np.all((j > 0) & (j < 1))


# A simulated jam ------------------------------------------------------------------------------
BLOCKED = {"container": {"width": 0.10, "height": 0.20}, "hopper": {"angle": 60.0, "opening": 0.005},
           "particles": {"count": 150}, "time": {"max_time": 10.0},
           "jam": {"window": 0.1, "max_failed_kicks": 2, "release": "tap", "max_energy": 0.3},
           "output": {"frames_per_second": 0, "force_times": [], "forces_at_jams": 1}}


@pytest.fixture(scope="module")
def blocked_run(tmp_path_factory):
    """An outlet narrower than every particle: one disk sits on both lips, no tap frees it."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec = run_discharge(config.resolve(BLOCKED), progress=False)
    path = tmp_path_factory.mktemp("arches") / "run.nc"
    write_atomic(to_dataset(rec), path)
    return rec, path


def test_the_census_of_a_simulated_jam(blocked_run):
    rec, path = blocked_run
    assert rec.status == "jammed" and len(rec.jam_time) == 1 and len(rec.kick_time) == 2
    # One census before each tap and one at the jammed end, all of jam 0.
    assert rec.arch_jam == [0, 0, 0] and rec.arch_kick == [0, 1, -1]
    assert rec.arch_size[0] == 1  # the disk on both lips
    ds = read_run(path)
    check_run(ds, path)
    check_arches(ds, path)
    np.testing.assert_array_equal(ds.arch_broken.values, [0, 0, -1])  # the same disk held
    (jam,) = study.census(ds)
    m = jam["members"][0]
    assert jam["radius"] == [pytest.approx(rec.radius[m])]
    assert 2 * rec.radius[m] > 0.005 and jam["span"] > 0
    assert jam["load"] > 0 and [r["broke"] for r in jam["releases"]] == [False, False]


def test_the_cli_prints_the_census_as_json(blocked_run, capsys):
    _, path = blocked_run
    assert cli.main(["arches", str(path), "--json"]) == 0
    (jam,) = json.loads(capsys.readouterr().out)
    for key in ("jam", "time", "members", "x", "y", "radius", "span", "max_bond_angle"):
        assert key in jam
    assert len(jam["members"]) == len(jam["x"]) == len(jam["radius"]) == 1
    assert cli.main(["arches", str(path)]) == 0
    assert "1 members" in capsys.readouterr().out


def test_a_run_without_jams_has_an_empty_census(blocked_run, tmp_path, capsys):
    rec, _ = blocked_run
    ds = to_dataset(rec)
    free = ds.drop_dims(["arch", "arch_member"]).isel(jam=slice(0, 0))
    for name, var in to_dataset(rec).items():
        if "arch" in var.dims or "arch_member" in var.dims:
            free[name] = var.isel({d: slice(0, 0) for d in var.dims if d in ("arch", "arch_member")})
    assert study.census(free) == []
    path = tmp_path / "old.nc"
    write_atomic(ds.drop_vars([v for v in ds.variables if v.startswith("arch_")]), path)
    with pytest.raises(RunFileError, match="no arch census.*recompute it by rerunning the run: rm "):
        check_arches(read_run(path), path)
    assert cli.main(["arches", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "no arch census" in err and len(err.strip().splitlines()) == 1


def test_the_tables_figures_and_report_section_of_a_census(blocked_run, tmp_path):
    import pandas as pd

    from hopper_sim import figures
    from hopper_sim.figures.arches import arch_at
    from hopper_sim.report_arches import arch_section

    rec, path = blocked_run
    found, releases = study.arch_tables([path])
    assert list(found["size"]) == [1] and list(releases.broke) == [0.0, 0.0]
    assert found.first_broke.isna().all() or found.first_broke.iloc[0] == 0.0
    ds = read_run(path)
    assert arch_at(ds, float(ds.snapshot_time.values[0])) == [rec.arch_member[0]]
    jp = pd.DataFrame({"model": "plastic", "angle": 60.0, "D_over_d": [1.5, 2.5, 3.5], "J": [1.0, 0.6, 0.1]})
    walk = study.rrw_table(jp, found, walks=2000)
    assert list(walk.D_over_d) == [1.5, 2.5, 3.5] and np.all(np.diff(walk.J_uniform) < 0)
    tables = {}
    for name, table in (("arches", found), ("releases", releases), ("walk", walk),
                        ("none", found.iloc[:0]), ("no_releases", releases.iloc[:0])):
        tables[name] = tmp_path / f"{name}.csv"
        table.to_csv(tables[name], index=False)
    outs = {k: [tmp_path / f"{k}.png"] for k in ("grid", "jamming", "still", "empty", "chains")}
    figures.arches(outs["grid"], tables["arches"], tables["releases"])
    figures.jamming_arches(outs["jamming"], tables["arches"], tables["walk"], tables["releases"])
    figures.photoelastic_still(outs["still"], [str(path)])
    figures.arches(outs["empty"], tables["none"], tables["no_releases"])
    figures.force_chains(outs["chains"], [str(path)])
    assert all(p[0].stat().st_size > 1000 for p in outs.values())
    text = "\n".join(arch_section(tables["arches"], tables["releases"], tables["arches"], tables["walk"]))
    assert "1 with an arch found" in text and "restricted random walk" in text
    assert "0 with an arch found" in "\n".join(arch_section(tables["none"], tables["no_releases"]))
