"""The mean flow field of a run: coarse-grained velocity on a grid over the steady discharge,
and the vertical-velocity profile across the outlet.

Coarse-graining: the Gaussian kernel of Goldhirsch (2010, Granular Matter 12, 239) as used near
walls by Weinhart et al. (2012, Granular Matter 14, 289). Each particle sample spreads its mass
and momentum over the grid with phi(r) = exp(-|r|^2 / 2w^2) / (2 pi w^2); the mean velocity is
the time-averaged momentum density over the time-averaged mass density,

    v(r) = sum_f sum_i m_i v_i phi(r - r_i(f)) / sum_f sum_i m_i phi(r - r_i(f)),

the mass-weighted (barycentric) velocity, the one mass conservation uses. The kernel was chosen
over a bin average because its fields are smooth and do not depend on where bin edges fall or
on the grid spacing (the grid only samples a field whose resolution is w); because the
mixture's two sizes are weighted by their mass; and because the run files hold few frames
(2 a second in the quick preset), which leaves bins of one diameter with a handful of samples
each. w defaults to half the mean diameter (a kernel about one diameter across: Weinhart et al.
find the mean fields independent of w from about a radius to a diameter). The Gaussian is
separable, so a frame's fields are two small matrix products.

A node is masked (NaN) where fewer than ``min_samples`` particle samples lie near it: the sum
over the window of exp(-|r - r_i|^2 / 2w^2), about the count of samples within w of the node.

The window is the steady flow of ``analysis.flux``: from the exit at 20 % of the discharged
mass to the one at 80 %, without the time the hopper stood jammed (a jam to the restart after
it). A run whose frames miss that window (too few frames, too few exits) falls back to every
flowing frame between its first and last exit, and says so (attribute ``window``). A window of
more than ``MAX_FRAMES`` frames is sampled evenly (a full-size run at 30 frames a second has
thousands; the mean does not need them, and the cost grows with each).

Run files are read through ``positions_velocities`` only.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .flux import WINDOW, downtime_intervals, steady_window

KERNEL_WIDTH_OVER_D = 0.5  # kernel standard deviation w over the mean diameter
MAX_FRAMES = 400  # enough for a mean; a full-size run's window has thousands
MIN_SAMPLES = 3.0  # about two frames of a dense bed at w = d/2 (1.6 samples a frame)
FRAME_BLOCK = 64


def positions_velocities(ds, frames=None):
    """(time (F,), positions (F, N, 2), velocities (F, N, 2), present (F, N)) of a run's frames.

    Only the first two spatial components are taken (a 3-component AMBER layout has z = 0);
    a particle counts where its position and velocity are finite and, if the file has them,
    its ``present`` flag is set and its ``left`` flag is not.
    """
    fdim = ds["coordinates"].dims[0]  # "frame" today; whatever the frames' dimension is called
    sel = {} if frames is None else {fdim: frames}
    t = np.asarray(ds["time"].isel(sel).values, float)
    pos = np.asarray(ds["coordinates"].isel(sel).values[..., :2], float)
    vel = np.asarray(ds["velocities"].isel(sel).values[..., :2], float)
    ok = np.isfinite(pos).all(-1) & np.isfinite(vel).all(-1)
    if "present" in ds:
        ok &= np.asarray(ds["present"].isel(sel).values, bool).reshape(ok.shape)
    if "left" in ds:
        ok &= ~np.asarray(ds["left"].isel(sel).values, bool).reshape(ok.shape)
    return t, pos, vel, ok


def steady_frames(ds, window=WINDOW, max_frames=None):
    """Indices of the frames inside the steady window, and how the window was chosen; at most
    ``max_frames`` of them, evenly spaced, if given."""
    k, how = _steady_frames(ds, window)
    if max_frames and k.size > max_frames:
        k = k[np.unique(np.linspace(0, k.size - 1, max_frames).round().astype(int))]
        how += f", {k.size} frames evenly spaced"
    return k, how


def _steady_frames(ds, window):
    t = np.asarray(ds["time"].values, float)
    exits = np.asarray(ds["exit_time"].values, float)
    down = downtime_intervals(ds["jam_time"].values, ds["restart_time"].values)

    def flowing(a, b):
        keep = (t >= a) & (t <= b)
        for lo, hi in down:
            keep &= ~((t > lo) & (t < hi))
        return np.flatnonzero(keep)

    if exits.size >= 2:
        (a, b), _ = steady_window(exits, ds["exit_mass"].values, window)
        k = flowing(a, b)
        if k.size:
            return k, f"steady: {100 * window[0]:g}-{100 * window[1]:g} % of the discharged mass, t = {a:.3g}-{b:.3g} s"
        k = flowing(exits.min(), exits.max())
        if k.size:
            return k, f"discharge (no frame in the steady window), t = {exits.min():.3g}-{exits.max():.3g} s"
    return np.arange(t.size), "every frame (no discharge)"


def _gauss(x, nodes, w):
    """exp(-(x - node)^2 / 2w^2) for each sample (rows) and node (columns)."""
    return np.exp(-0.5 * ((x[:, None] - nodes[None, :]) / w) ** 2)


def mean_diameter(ds):
    return float(2 * np.mean(ds["radius"].values))


def grid_for(ds, spacing, pad, frames):
    """Node coordinates over where the window's particles went (padded by ``pad``)."""
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    for _, pos, _, ok in _blocks(ds, frames):
        if ok.any():
            lo, hi = np.minimum(lo, pos[ok].min(0)), np.maximum(hi, pos[ok].max(0))
    if not np.isfinite(lo).all():
        raise ValueError("no particle in the frames of this window")
    lo, hi = lo - pad, hi + pad
    return tuple(np.arange(lo[k], hi[k] + 0.5 * spacing, spacing) for k in range(2))


def _sums(pos, vel, ok, mass, x, y, w):
    """Sums over the frames of m phi, m vx phi, m vy phi (times 2 pi w^2) and of the sample
    weights, on the grid: an array (4, ny, nx)."""
    out = np.zeros((4, y.size, x.size))
    for f in range(pos.shape[0]):
        k = ok[f]
        if not k.any():
            continue
        gx, gy = _gauss(pos[f, k, 0], x, w), _gauss(pos[f, k, 1], y, w)  # (n, nx), (n, ny)
        mgx = mass[k][:, None] * gx
        out[0] += gy.T @ mgx
        out[1] += gy.T @ (vel[f, k, 0:1] * mgx)
        out[2] += gy.T @ (vel[f, k, 1:2] * mgx)
        out[3] += gy.T @ gx
    return out


def _fields(sums, x, y, w, frames, min_samples):
    rho, px, py, n = sums
    mask = n < min_samples
    with np.errstate(invalid="ignore", divide="ignore"):
        vx = np.where(mask, np.nan, px / rho)
        vy = np.where(mask, np.nan, py / rho)
    dims = ("y", "x")
    return xr.Dataset(
        {"vx": (dims, vx, {"units": "m s-1", "long_name": "mean velocity, x"}),
         "vy": (dims, vy, {"units": "m s-1", "long_name": "mean velocity, y"}),
         "speed": (dims, np.hypot(vx, vy), {"units": "m s-1", "long_name": "mean speed"}),
         "density": (dims, rho / (2 * np.pi * w * w * max(frames, 1)),
                     {"units": "kg m-2", "long_name": "mean mass density"}),
         "samples": (dims, n, {"units": "1", "long_name": "particle samples within about w"}),
         "masked": (dims, mask, {"long_name": f"fewer than {min_samples:g} samples"})},
        coords={"x": ("x", x, {"units": "m"}), "y": ("y", y, {"units": "m"})},
        attrs={"kernel": "gaussian", "kernel_width": float(w), "frames": int(frames),
               "min_samples": float(min_samples)})


def coarse_grain(pos, vel, ok, mass, x, y, w, min_samples=MIN_SAMPLES):
    """Time-averaged Gaussian coarse-grained fields on the grid x (nx,) by y (ny,).

    pos, vel: (F, N, 2); ok: (F, N); mass: (N,); w: the kernel's standard deviation. Returns a
    Dataset (y, x) with the mean velocity (vx, vy, speed; NaN where masked), the time-averaged
    mass density (kg/m^2), the sample count near each node and the mask.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    sums = _sums(np.asarray(pos, float), np.asarray(vel, float), np.asarray(ok, bool),
                 np.asarray(mass, float), x, y, w)
    return _fields(sums, x, y, w, np.shape(pos)[0], min_samples)


def _kernel(ds, width):
    return KERNEL_WIDTH_OVER_D * mean_diameter(ds) if width is None else float(width)


def _blocks(ds, frames):
    for s in range(0, frames.size, FRAME_BLOCK):  # a long run's window need not fit in memory
        yield positions_velocities(ds, frames[s:s + FRAME_BLOCK])


def flow_field(ds, window=WINDOW, width=None, spacing=None, min_samples=MIN_SAMPLES, max_frames=MAX_FRAMES):
    """A run's mean velocity field over its steady flow (see the module text).

    width: the kernel's standard deviation w (default half the mean diameter); spacing: the
    grid's (default w). The attributes say which frames and times were used.
    """
    w = _kernel(ds, width)
    h = w if spacing is None else float(spacing)
    frames, how = steady_frames(ds, window, max_frames)
    x, y = grid_for(ds, h, 2 * w, frames)
    mass = np.asarray(ds["mass"].values, float)
    sums = sum(_sums(pos, vel, ok, mass, x, y, w) for _, pos, vel, ok in _blocks(ds, frames))
    out = _fields(sums, x, y, w, frames.size, min_samples)
    t = np.asarray(ds["time"].values, float)[frames]
    out.attrs.update(window=how, t_start=float(t.min()), t_end=float(t.max()),
                     mean_diameter=mean_diameter(ds))
    return out


def _opening(ds):
    if "opening_m" in ds.attrs:
        return float(ds.attrs["opening_m"])
    import yaml

    return float(yaml.safe_load(ds.attrs["scene"])["hopper"]["opening"])


def _profile_sums(pos, vel, ok, mass, x, y0, w):
    """Per frame, m phi and m vy phi summed along the line y = y0 at the nodes x (F, nx); and
    the sample weights summed over the frames (nx,)."""
    nf = pos.shape[0]
    rho, p, n = np.zeros((nf, x.size)), np.zeros((nf, x.size)), np.zeros(x.size)
    for f in range(nf):
        k = ok[f]
        g = _gauss(pos[f, k, 0], x, w) * np.exp(-0.5 * ((pos[f, k, 1] - y0) / w) ** 2)[:, None]
        rho[f] = mass[k] @ g
        p[f] = (mass[k] * vel[f, k, 1]) @ g
        n += g.sum(0)
    return rho, p, n


def profile(pos, vel, ok, mass, x, y0, w, min_samples=MIN_SAMPLES):
    """The coarse-grained vertical velocity along the line y = y0, at the nodes x.

    Returns (mean, spread, samples): the mean is the time-averaged momentum over the
    time-averaged mass (as in the field), the spread the mass-weighted standard deviation of
    each frame's coarse-grained vy about it (how much the profile varies over the window);
    both NaN where fewer than ``min_samples`` samples lie near the node.
    """
    sums = _profile_sums(np.asarray(pos, float), np.asarray(vel, float), np.asarray(ok, bool),
                         np.asarray(mass, float), np.asarray(x, float), y0, w)
    return _profile_stats(*sums, min_samples)


def _profile_stats(rho, p, n, min_samples):
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = p.sum(0) / rho.sum(0)
        v = np.where(rho > 0, p / np.where(rho > 0, rho, 1.0), 0.0)
        spread = np.sqrt((rho * (v - mean) ** 2).sum(0) / rho.sum(0))
    bad = n < min_samples
    return np.where(bad, np.nan, mean), np.where(bad, np.nan, spread), n


def outlet_profile(ds, window=WINDOW, width=None, y=0.0, nodes=None, min_samples=MIN_SAMPLES,
                   max_frames=MAX_FRAMES):
    """Vertical velocity across the outlet (y = 0, x from -D/2 to D/2) over the steady window:
    a Dataset along x with the mean vy, its spread over the window and the sample count."""
    w = _kernel(ds, width)
    d_out = _opening(ds)
    n_nodes = nodes or max(9, int(np.ceil(d_out / (0.5 * w))) + 1)
    x = np.linspace(-d_out / 2, d_out / 2, n_nodes)
    frames, how = steady_frames(ds, window, max_frames)
    mass = np.asarray(ds["mass"].values, float)
    parts = [_profile_sums(pos, vel, ok, mass, x, y, w) for _, pos, vel, ok in _blocks(ds, frames)]
    mean, spread, n = _profile_stats(np.concatenate([q[0] for q in parts]),
                                     np.concatenate([q[1] for q in parts]), sum(q[2] for q in parts),
                                     min_samples)
    t = np.asarray(ds["time"].values, float)[frames]
    return xr.Dataset(
        {"vy": ("x", mean, {"units": "m s-1", "long_name": "mean vertical velocity at the outlet"}),
         "vy_spread": ("x", spread, {"units": "m s-1",
                                     "long_name": "mass-weighted standard deviation over the window"}),
         "samples": ("x", n, {"units": "1"})},
        coords={"x": ("x", x, {"units": "m"})},
        attrs={"y": float(y), "opening": d_out, "kernel_width": float(w), "frames": int(frames.size),
               "window": how, "t_start": float(t.min()), "t_end": float(t.max())})
