"""The coarse-grained flow field and outlet profile, on particles moving with a known field."""

import importlib

import numpy as np
import pytest
import xarray as xr

from hopper_sim.analysis import flow_field as ff

W = 0.003  # kernel width used throughout (m)


def sample(rng, frames, n, lo, hi, velocity):
    """Uniformly scattered particles, fresh positions every frame, moving with velocity(x, y, f)."""
    pos = rng.uniform(lo, hi, size=(frames, n, 2))
    vel = np.stack(velocity(pos[..., 0], pos[..., 1], np.arange(frames)[:, None]), axis=-1)
    return pos, vel, np.ones((frames, n), bool)


def interior(field, lo, hi, margin):
    x, y = np.meshgrid(field.x.values, field.y.values)
    return (x > lo[0] + margin) & (x < hi[0] - margin) & (y > lo[1] + margin) & (y < hi[1] - margin)


def test_uniform_plug_flow_is_reproduced_and_outside_is_masked(rng=np.random.default_rng(0)):
    lo, hi = np.array([0.0, 0.0]), np.array([0.05, 0.08])
    pos, vel, ok = sample(rng, 20, 300, lo, hi, lambda x, y, f: (0 * x + 0.01, 0 * x - 0.2))
    x, y = np.arange(-0.03, 0.08, W), np.arange(-0.03, 0.11, W)
    f = ff.coarse_grain(pos, vel, ok, np.full(300, 1e-3), x, y, W)
    inside = interior(f, lo, hi, 0)
    assert not f.masked.values[inside].any()
    np.testing.assert_allclose(f.vx.values[inside], 0.01, rtol=1e-9)
    np.testing.assert_allclose(f.vy.values[inside], -0.2, rtol=1e-9)
    far = ~interior(f, lo - 6 * W, hi + 6 * W, 0)  # no sample within 6 w: masked, not a velocity
    assert f.masked.values[far].all() and np.isnan(f.speed.values[far]).all()
    # The density is the particles' mass per area where the kernel sees the whole box.
    deep = interior(f, lo, hi, 3 * W)
    expected = 300 * 1e-3 / np.prod(hi - lo)
    assert np.nanmean(f.density.values[deep]) == pytest.approx(expected, rel=0.03)


def test_a_varying_field_comes_back_gaussian_smoothed_at_the_kernel_width(rng=np.random.default_rng(1)):
    """v = (U sin ky, -V (1 + cos kx / 2)) with a 2 cm wavelength: the kernel of width w smooths each
    harmonic by exp(-(k w)^2 / 2) = 0.64, exactly, where the samples are uniform."""
    k, u, v = 2 * np.pi / 0.02, 0.05, 0.3
    lo, hi = np.array([0.0, 0.0]), np.array([0.06, 0.06])
    pos, vel, ok = sample(rng, 50, 2000, lo, hi,
                          lambda x, y, f: (u * np.sin(k * y), -v * (1 + 0.5 * np.cos(k * x))))
    x = y = np.arange(0.0, 0.06, W / 2)
    f = ff.coarse_grain(pos, vel, ok, np.full(2000, 1e-3), x, y, W)
    xx, yy = np.meshgrid(x, y)
    damp = np.exp(-0.5 * (k * W) ** 2)
    inside = interior(f, lo, hi, 4 * W)
    err_y = f.vy.values - (-v * (1 + 0.5 * damp * np.cos(k * xx)))
    err_x = f.vx.values - u * damp * np.sin(k * yy)
    assert np.abs(err_y[inside]).max() < 0.03 * v  # a kernel 20 % wider is off by 0.05 v
    assert np.abs(err_x[inside]).max() < 0.08 * u
    # The unsmoothed field is measurably different: the test sees the kernel's width.
    raw = -v * (1 + 0.5 * np.cos(k * xx))
    assert np.abs((f.vy.values - raw)[inside]).max() > 0.1 * v


def test_the_mean_is_mass_weighted(rng=np.random.default_rng(2)):
    """Equal numbers of light particles moving at 1 m/s and heavy (3x) ones at rest: 0.25 m/s."""
    lo, hi = np.array([0.0, 0.0]), np.array([0.05, 0.05])
    pos, vel, ok = sample(rng, 40, 1000, lo, hi, lambda x, y, f: (0 * x, 0 * x))
    vel[:, ::2, 1] = 1.0
    mass = np.where(np.arange(1000) % 2 == 0, 1.0, 3.0)
    f = ff.coarse_grain(pos, vel, ok, mass, np.arange(0, 0.05, W), np.arange(0, 0.05, W), W)
    inside = interior(f, lo, hi, 3 * W)
    assert np.nanmean(f.vy.values[inside]) == pytest.approx(0.25, abs=0.01)


def test_outlet_profile_is_the_parabola_smoothed_with_its_spread_over_the_window(rng=np.random.default_rng(3)):
    """vy = -v0 (1 + e_f) (1 - (2x/D)^2), e_f = +-10 % from frame to frame: the Gaussian-smoothed
    parabola is -v0 (1 - 4 (x^2 + w^2) / D^2), and the spread is 10 % of it."""
    d, v0, frames = 0.04, 0.8, 60
    eps = np.where(np.arange(frames) % 2 == 0, 0.1, -0.1)
    lo, hi = np.array([-d / 2 - 5 * W, -5 * W]), np.array([d / 2 + 5 * W, 5 * W])
    pos, vel, ok = sample(rng, frames, 3000, lo, hi,
                          lambda x, y, f: (0 * x, -v0 * (1 + eps[f]) * (1 - (2 * x / d) ** 2)))
    x = np.linspace(-d / 2, d / 2, 21)
    mean, spread, n = ff.profile(pos, vel, ok, np.full(3000, 1e-3), x, 0.0, W)
    expected = -v0 * (1 - 4 * (x ** 2 + W ** 2) / d ** 2)
    np.testing.assert_allclose(mean, expected, atol=0.02 * v0)
    np.testing.assert_allclose(spread, 0.1 * np.abs(expected), atol=0.02 * v0)
    assert (n > ff.MIN_SAMPLES).all()
    # A plug (flat) profile is not mistaken for it.
    vel[..., 1] = -v0
    flat, _, _ = ff.profile(pos, vel, ok, np.full(3000, 1e-3), x, 0.0, W)
    np.testing.assert_allclose(flat, -v0, rtol=1e-9)
    assert np.abs(flat - expected).max() > 0.5 * v0


def run_like(rng, layout="today"):
    """A synthetic run file: plug flow down at 0.1 m/s, 40 frames, 400 exits, one jam stopping
    the flow from t = 1.0 to 1.5 s (the particles then rest), a particle that has left."""
    frames, n = 40, 400
    t = np.linspace(0.0, 1.95, frames)
    pos = rng.uniform([-0.03, 0.0], [0.03, 0.1], size=(frames, n, 2))
    vel = np.zeros((frames, n, 2))
    jammed = (t > 1.0) & (t < 1.5)
    vel[~jammed, :, 1] = -0.1
    pos[:, 0] = np.nan
    vel[:, 0] = np.nan
    exit_time = np.sort(np.concatenate([rng.uniform(0.0, 1.0, 200), rng.uniform(1.5, 2.0, 200)]))
    data = {"radius": ("atom", np.full(n, 0.003)), "mass": ("atom", np.full(n, 1e-3)),
            "exit_time": ("exit", exit_time), "exit_mass": ("exit", np.full(400, 1e-3)),
            "jam_time": ("jam", [1.0]), "restart_time": ("restart", [0.0, 1.5])}
    if layout == "today":
        data.update(time=("frame", t), coordinates=(("frame", "atom", "spatial"), pos),
                    velocities=(("frame", "atom", "spatial"), vel))
    else:  # AMBER-like: 3 spatial components (z = 0), time the coordinate, left ones parked and flagged
        park = np.nan_to_num(pos, nan=-9.0)
        z = np.zeros((frames, n, 1))
        present = np.ones((frames, n), np.int8)
        present[:, 0] = 0
        data.update(coordinates=(("time", "atom", "spatial"), np.concatenate([park, z], -1)),
                    velocities=(("time", "atom", "spatial"), np.concatenate([np.nan_to_num(vel), z], -1)),
                    present=(("time", "atom"), present),
                    # the walls, as run files store them: side walls and the bottom beside the outlet
                    wall_segments=(("wall", "endpoints"), [[-0.03, 0.0, -0.03, 0.1], [0.03, 0.0, 0.03, 0.1],
                                                          [-0.03, 0.0, -0.02, 0.0], [0.02, 0.0, 0.03, 0.0]]),
                    wall_present=("wall", np.ones(4, np.int8)))
        return xr.Dataset(data, coords={"time": ("time", t)}, attrs={"opening_m": 0.04})
    return xr.Dataset(data, attrs={"opening_m": 0.04})


@pytest.mark.parametrize("layout", ["today", "amber"])
def test_run_field_uses_the_steady_window_without_the_jam(layout):
    ds = run_like(np.random.default_rng(4), layout)
    frames, how = ff.steady_frames(ds)
    t = ds["time"].values[frames]
    # 20 % and 80 % of 400 equal exits: the 80th and 320th; no frame inside the jam.
    ex = ds.exit_time.values
    assert t.min() >= ex[80] and t.max() <= ex[320] and "steady" in how
    assert not ((t > 1.0) & (t < 1.5)).any() and frames.size > 10
    f = ff.flow_field(ds, width=W)
    used = ~f.masked.values
    assert used.sum() > 100
    np.testing.assert_allclose(f.vy.values[used], -0.1, rtol=1e-9)  # resting jam frames left out
    assert f.x.min() > -0.04 and f.y.min() > -0.02  # the parked particle is not in the grid
    prof = ff.outlet_profile(ds, width=W)
    assert prof.attrs["opening"] == 0.04 and np.isfinite(prof.vy).all()
    np.testing.assert_allclose(prof.vy, -0.1, rtol=1e-9)
    np.testing.assert_allclose(prof.vy_spread, 0.0, atol=1e-9)


def test_long_windows_are_sampled_evenly_and_frameless_windows_fall_back():
    ds = run_like(np.random.default_rng(5))
    all_frames, _ = ff.steady_frames(ds)
    few, how = ff.steady_frames(ds, max_frames=5)
    assert few.size == 5 and few[0] == all_frames[0] and few[-1] == all_frames[-1] and "5 frames" in how
    # Frames at 0, 0.25 and 1.95 s; 20-80 % of the exits between 0.10 and 0.12 s: no frame in the
    # window, so the whole discharge (0.10-0.30 s) is used, and the field says so.
    sparse = ds.isel(frame=[0, 5, 39])
    sparse["exit_time"] = ("exit", np.concatenate([np.linspace(0.10, 0.12, 390), np.linspace(0.26, 0.30, 10)]))
    frames, how = ff.steady_frames(sparse)
    assert frames.tolist() == [1] and "no frame in the steady window" in how
    assert "no frame in the steady window" in ff.flow_field(sparse, width=W).attrs["window"]


def test_figure_draws_field_classes_and_profile(tmp_path, monkeypatch):
    fig = importlib.import_module("hopper_sim.figures.flow_field")  # the module; the package's name is the function

    ds = run_like(np.random.default_rng(6), "amber")
    ds.attrs["scene"] = ("container: {width: 0.06, height: 0.1}\nhopper: {angle: 0.0, opening: 0.04}\n"
                         "material: {model: plastic}\nseed: 0\n")
    monkeypatch.setattr(fig, "_read_run", lambda path: ds)
    out = [tmp_path / "flow.png", tmp_path / "flow.pdf"]
    fig.flow_field(out, run="run.nc")
    assert out[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out[1].read_bytes()[:5] == b"%PDF-"
