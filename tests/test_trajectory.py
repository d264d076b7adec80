"""A run file is an AMBER netCDF trajectory that OVITO and ASE read as it is (issue 12).

One tiny run (150 particles, 40 frames a second, well under a second of simulation), written
the way the workflow writes it (frames streamed from their spool), then opened raw, by the
project's readers, by ASE and by OVITO's Python module.
"""

import ctypes.util
import math

import netCDF4
import numpy as np
import pytest

from hopper_sim.io.netcdf import (positions, read_run, snapshot_positions, to_dataset, velocities,
                                  wall_lines, write_atomic, write_run)
from hopper_sim.io.run_checks import RunFileError, check_run
from hopper_sim.scene import config
from hopper_sim.scene.discharge import run_discharge
from hopper_sim.scene.geometry import hopper_walls

TINY = {"container": {"width": 0.10, "height": 0.20}, "hopper": {"angle": 60.0, "opening": 0.04},
        "particles": {"count": 150}, "time": {"max_time": 10.0},
        "output": {"frames_per_second": 40, "force_times": [0.1]}}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    cfg = config.resolve(TINY)
    path = tmp_path_factory.mktemp("traj") / "run.nc"
    rec = run_discharge(cfg, progress=False)
    write_run(rec, path)  # as the workflow writes it: frames streamed from the spool
    return path, rec


@pytest.fixture(scope="module")
def ds(run):
    return read_run(run[0])


def _exited_by(ds, t):
    """Particles that left at or before t."""
    return set(ds.exit_particle.values[ds.exit_time.values <= t].tolist())


def test_the_file_follows_the_amber_convention(run):
    path, rec = run
    with netCDF4.Dataset(path) as nc:
        assert nc.Conventions == "AMBER" and nc.ConventionVersion == "1.0"
        assert nc.program == "hopper_sim" and nc.programVersion
        assert nc.dimensions["spatial"].size == 3
        assert nc["spatial"].dimensions == ("spatial",) and nc["spatial"].dtype == "S1"
        assert b"".join(nc["spatial"][:].tolist()) == b"xyz"
        assert [b"".join(r).strip() for r in nc["cell_angular"][:].tolist()] == [b"alpha", b"beta", b"gamma"]
        frames = len(rec.frame_time)
        assert frames >= 10
        for name in ("coordinates", "velocities"):
            assert nc[name].dimensions == ("frame", "atom", "spatial")
            assert nc[name].shape == (frames, 150, 3)
            a = nc[name][:]
            assert np.all(np.isfinite(a)) and not np.ma.is_masked(a)  # never NaN, never a fill
            assert np.all(a[..., 2] == 0)  # z = 0
        assert nc["cell_lengths"].dimensions == ("frame", "cell_spatial")
        assert nc["cell_angles"].dimensions == ("frame", "cell_angular")
        np.testing.assert_allclose(nc["cell_angles"][:], 90.0)
        assert nc["radius"].dimensions == ("atom",) and nc["atom_types"].dimensions == ("atom",)
        assert nc["time"].dimensions == ("frame",) and "time" in nc["coordinates"].coordinates


def test_particles_that_left_are_parked_outside_the_cell_and_flagged(ds):
    origin, lengths = ds.cell_origin.values[0], ds.cell_lengths.values[0]
    park = np.asarray(ds.attrs["parked_position"])
    assert park[1] < origin[1]  # below the cell
    some_left = False
    for k, t in enumerate(ds.time.values):
        here = ds.present.values[k] == 1
        gone = set(np.flatnonzero(~here).tolist())
        assert gone == _exited_by(ds, t)  # absent exactly when it has left
        some_left |= bool(gone)
        xyz = ds.coordinates.values[k]
        np.testing.assert_array_equal(xyz[~here], np.broadcast_to(park.astype(np.float32), xyz[~here].shape))
        assert np.all(ds.velocities.values[k][~here] == 0)
        inside = xyz[here]
        assert np.all(inside[:, 0] >= origin[0]) and np.all(inside[:, 0] <= origin[0] + lengths[0])
        assert np.all(inside[:, 1] >= origin[1]) and np.all(inside[:, 1] <= origin[1] + lengths[1])
    assert some_left and ds.present.values[0].all()


def test_project_readers_see_the_frames_as_before(run, ds):
    """positions/velocities: the spool's x-y frames, NaN for the particles that have left."""
    path, rec = run
    for k in range(len(rec.frame_time)):
        np.testing.assert_array_equal(positions(ds, k), rec.frames_pos[k].astype(float))
        np.testing.assert_array_equal(velocities(ds, k), rec.frames_vel[k].astype(float))
    for k, snap in enumerate(rec.snapshots):
        np.testing.assert_array_equal(snapshot_positions(ds, k), snap[3].astype(float))


def test_time_is_the_frames_coordinate(run, ds):
    path, rec = run
    np.testing.assert_array_equal(ds.time.values, rec.frame_time)
    t = rec.frame_time[3]
    assert int(ds.sel(time=t + 1e-4, method="nearest").present.sum()) == 150 - len(_exited_by(ds, t))


def test_walls_and_size_classes_are_in_the_file(run, ds):
    path, rec = run
    cfg = rec.cfg
    names = list(ds.wall.values)
    assert set(names) == {"left_incline", "right_incline", "left_side", "right_side", "plate"}
    assert int(ds.wall_present.sel(wall="plate")) == 0  # removed at t = 0
    w, ids = hopper_walls(cfg["container"]["width"], ds.wall_segments.values[:, [1, 3]].max(),
                          cfg["hopper"]["angle"], cfg["hopper"]["opening"])
    for name, i in ids.items():
        np.testing.assert_allclose(ds.wall_segments.sel(wall=name).values, w.segments[i])
    assert wall_lines(ds).shape == (4, 2, 2)
    # Size class: 1 for the 7.7 mm beads, 2 for the 6.02 mm ones (particles.diameters order).
    d = 2 * ds.radius.values
    np.testing.assert_array_equal(ds.atom_types.values, np.where(np.isclose(d, 0.0077), 1, 2))


def test_in_memory_and_streamed_files_hold_the_same_frames(tmp_path):
    cfg = config.resolve(TINY, ["particles.count=60", "container.height=0.1"])
    rec = run_discharge(cfg, progress=False)
    write_atomic(to_dataset(rec), tmp_path / "a.nc")
    write_run(rec, tmp_path / "b.nc")
    a, b = read_run(tmp_path / "a.nc"), read_run(tmp_path / "b.nc")
    for name in ("coordinates", "velocities", "angular_velocity", "present", "cell_lengths", "time"):
        np.testing.assert_array_equal(a[name].values, b[name].values)


def test_nan_or_old_layout_frames_are_refused(ds):
    bad = ds.copy(deep=True)
    bad["coordinates"].values[2, 5, 0] = np.nan
    with pytest.raises(RunFileError, match="coordinates of frame 2 is not finite"):
        check_run(bad, "run.nc")
    old = ds.copy(deep=True)
    del old.attrs["Conventions"]
    with pytest.raises(RunFileError, match="Conventions"):
        check_run(old, "run.nc")
    back = ds.copy(deep=True)
    k = int(np.flatnonzero(ds.present.values[-1] == 0)[0])
    back["present"].values[-1, k] = 1
    back["present"].values[-2, k] = 0
    with pytest.raises(RunFileError, match="present again"):
        check_run(back, "run.nc")
    check_run(ds, "run.nc")


def test_ase_reads_positions_velocities_and_radius(run, ds):
    from ase.io import read
    from ase.io.netcdftrajectory import NetCDFTrajectory

    path, rec = run
    frames = read(str(path), index=":", format="netcdftrajectory")
    assert len(frames) == len(rec.frame_time)
    with NetCDFTrajectory(str(path), "r") as traj:
        assert len(traj) == len(frames)
    for k, atoms in enumerate(frames):
        here = ds.present.values[k] == 1
        np.testing.assert_allclose(atoms.get_positions()[here, :2], positions(ds, k)[here], rtol=1e-6)
        np.testing.assert_allclose(atoms.get_velocities()[here, :2], velocities(ds, k)[here],
                                   rtol=1e-5, atol=1e-9)
        np.testing.assert_array_equal(atoms.arrays["radius"], ds.radius.values)
        np.testing.assert_array_equal(atoms.arrays["present"], ds.present.values[k])
        assert atoms.info["time"] == pytest.approx(rec.frame_time[k])
        np.testing.assert_allclose(atoms.cell.lengths()[:2], ds.cell_lengths.values[k, :2])
    np.testing.assert_array_equal(frames[0].numbers, ds.atom_types.values)


def test_ovito_reads_positions_velocities_and_radius(run, ds):
    from ovito.io import import_file

    path, rec = run
    pipeline = import_file(str(path))  # the format is detected from the file alone
    assert pipeline.source.num_frames == len(rec.frame_time)
    for k in (0, len(rec.frame_time) // 2, len(rec.frame_time) - 1):
        data = pipeline.compute(k)
        p = data.particles
        assert p.count == 150
        here = ds.present.values[k] == 1
        np.testing.assert_allclose(np.asarray(p.positions)[here, :2], positions(ds, k)[here], rtol=1e-6)
        assert np.all(np.asarray(p.positions)[:, 2] == 0)
        np.testing.assert_allclose(np.asarray(p.velocities)[here, :2], velocities(ds, k)[here],
                                   rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(np.asarray(p["Radius"]), ds.radius.values)
        np.testing.assert_array_equal(np.asarray(p["present"]), ds.present.values[k])
        np.testing.assert_array_equal(np.asarray(p.particle_types), ds.atom_types.values)
        assert data.attributes["time"] == pytest.approx(rec.frame_time[k])
        np.testing.assert_allclose(np.asarray(data.cell)[:2, 3], ds.cell_origin.values[k, :2])
        np.testing.assert_allclose(np.diag(np.asarray(data.cell)[:2, :2]), ds.cell_lengths.values[k, :2])


@pytest.mark.skipif(ctypes.util.find_library("vulkan") is None,
                    reason="OVITO renders through Vulkan: needs libvulkan1 and a driver (mesa-vulkan-drivers)")
def test_ovito_renders_a_frame_without_the_parked_particles(run, tmp_path):
    from ovito.io import import_file
    from ovito.modifiers import DeleteSelectedModifier, ExpressionSelectionModifier
    from ovito.vis import TachyonRenderer, Viewport

    path, rec = run
    pipeline = import_file(str(path))
    pipeline.modifiers.append(ExpressionSelectionModifier(expression="present == 0"))
    pipeline.modifiers.append(DeleteSelectedModifier())
    k = len(rec.frame_time) // 2
    assert pipeline.compute(k).particles.count == int(np.asarray(pipeline.source.compute(k).particles["present"]).sum())
    pipeline.add_to_scene()
    try:
        vp = Viewport(type=Viewport.Type.Top)
        vp.zoom_all()
        out = tmp_path / "frame.png"
        vp.render_image(size=(120, 180), frame=k, filename=str(out), renderer=TachyonRenderer(),
                        background=(1, 1, 1))
    finally:
        pipeline.remove_from_scene()
    from PIL import Image

    img = np.asarray(Image.open(out).convert("RGB"), float)
    assert img.shape == (180, 120, 3)
    assert (img.sum(axis=2) < 600).mean() > 0.05 and math.isfinite(img.mean())  # particles drawn
