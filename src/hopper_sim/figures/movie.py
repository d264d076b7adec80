"""A movie of a run from its file alone: the walls it stores, the particles of each frame
coloured by speed (or size), and a time stamp; H.264 MP4 through the ffmpeg that the pinned
imageio-ffmpeg package bundles (no system ffmpeg), written atomically (temporary file, rename).

``hopper-sim movie RUN.nc --out run.mp4``; the workflow makes the snapshot case's movie.
``--photoelastic``: each disk's isochromatic intensity instead (``figures.photoelastic``), the
experiment's view between crossed polarisers.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402

from ..io.netcdf import positions, publish, scene_of, velocities, wall_lines  # noqa: E402
from ..io.run_reader import read_checked  # noqa: E402
from ..outputs import check_out  # noqa: E402

COLOURS = ("speed", "size")
MAX_FPS = 60.0
MACRO_BLOCK = 16  # H.264 frames are multiples of 16 pixels; sizes are rounded to it
MAX_SIDE = 8192  # pixels on either side of a frame at most (8K; one frame of 20000 px wide takes GB)


def frame_rate(ds) -> float:
    """Frames per simulated second of a run (its output.frames_per_second)."""
    rate = scene_of(ds).get("output", {}).get("frames_per_second")
    if rate:
        return float(rate)
    t = np.asarray(ds.time.values, float)
    if t.size < 2:
        return 1.0
    return float(1.0 / np.median(np.diff(t)))


def movie_fps(ds, fps=None, duration=None, every=1) -> float:
    """The movie's frame rate: ``fps``, or the rate that makes it last ``duration`` seconds, or
    real time (the run's frame rate over ``every``), at most 60."""
    if fps is None:
        frames = len(range(0, ds.sizes["frame"], every))
        fps = frames / duration if duration is not None else frame_rate(ds) / every
    return float(min(fps, MAX_FPS))


def _even(px):
    return max(MACRO_BLOCK, int(round(px / MACRO_BLOCK)) * MACRO_BLOCK)


def frame_size(width, aspect) -> tuple[int, int]:
    """(width, height) in pixels of a movie ``width`` wide of a view ``aspect`` (height over
    width): the axes take 76 % of the width and 86 % of the height, the rest the colour bar."""
    w_px = _even(width)
    return w_px, _even(0.76 * w_px * min(max(aspect, 0.3), 4.0) / 0.86)


def _view(ds, radius) -> tuple[float, float, float, float]:
    """(left, right, bottom, top) of the picture: the container cell of the first frame, padded
    by one largest diameter so that particles at the walls show whole."""
    origin, lengths = ds.cell_origin.values[0], ds.cell_lengths.values[0]
    x0, y0 = float(origin[0]), float(origin[1])
    x1, y1 = x0 + float(lengths[0]), y0 + float(lengths[1])
    pad = 2 * float(radius.max())
    return x0 - pad, x1 + pad, y0 - pad, y1 + pad


def _checked_frame_size(width, view) -> tuple[int, int]:
    """``frame_size`` of the view, refused (ValueError naming --width) past MAX_SIDE."""
    aspect = (view[3] - view[2]) / (view[1] - view[0])
    w_px, h_px = frame_size(width, aspect)
    if max(w_px, h_px) > MAX_SIDE:
        widest = max(w for w in range(MACRO_BLOCK, MAX_SIDE + 1, MACRO_BLOCK)
                     if max(frame_size(w, aspect)) <= MAX_SIDE)
        raise ValueError(f"--width = {width} gives frames of {w_px} x {h_px} pixels for this run; "
                         f"allowed: at most {MAX_SIDE} pixels a side, a width of at most {widest} here")
    return w_px, h_px


def _colour_scale(ds, colour, radius, speed_max):
    """(norm, colour map, label) of the particles: one speed scale for the whole movie (up to
    ``speed_max`` or the 99th percentile of the speeds of the particles present), or diameter."""
    if colour == "speed":
        here = ds.present.values.astype(bool)
        speeds = np.hypot(ds.velocities.values[..., 0], ds.velocities.values[..., 1])[here]
        vmax = speed_max if speed_max is not None else \
            (float(np.percentile(speeds, 99)) if speeds.size else 1.0)
        return plt.Normalize(0.0, max(vmax, 1e-6)), "viridis", "speed (m/s)"
    d = 200 * radius
    return plt.Normalize(d.min(), max(d.max(), d.min() + 1e-9)), "coolwarm", "diameter (cm)"


def _figure(w_px, h_px, view):
    """A figure of exactly w_px x h_px pixels: the view's axes and the colour bar's."""
    dpi = 100
    fig = plt.figure(figsize=(w_px / dpi, h_px / dpi), dpi=dpi)
    ax = fig.add_axes((0.04, 0.02, 0.76, 0.86))
    cax = fig.add_axes((0.83, 0.2, 0.04, 0.6))
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal")
    ax.set_axis_off()
    return fig, ax, cax


class _Photoelastic:
    """The disks' photoelastic intensity as an image over the view, white walls on black (the
    dark field of crossed polarisers); ``paint`` renders one frame's positions."""

    def __init__(self, fig, ax, cax, ds, ks, radius, walls, view, w_px, fringe_value):
        from . import photoelastic as pe

        self.pe, self.radius, self.view = pe, radius, view
        self.px_per_m = 0.76 * w_px / (view[1] - view[0])
        self.material = pe.scene_material(scene_of(ds))
        self.segments = walls.reshape(-1, 4)
        if fringe_value is None:
            fringe_value = pe.movie_fringe_value(ds, ks, radius, self.segments, self.material)
        self.fringe_value = fringe_value
        cmap = plt.get_cmap("gray").with_extremes(bad="black")
        self.picture = ax.imshow(np.zeros((2, 2)), extent=view, cmap=cmap, vmin=0.0, vmax=1.0,
                                 interpolation="nearest", origin="upper")
        bar = fig.colorbar(self.picture, cax=cax, label=f"intensity, f_σ = {fringe_value:.3g} N/m")
        fig.patch.set_facecolor("black")
        bar.ax.yaxis.label.set_color("w")
        bar.ax.tick_params(colors="w")
        bar.set_ticks([0.0, 0.5, 1.0])
        ax.add_collection(LineCollection(walls, colors="w", linewidths=1.0))

    def paint(self, pos):
        pe, r = self.pe, self.radius
        c = pe.hertz_forces(pos, r, self.segments, *self.material)
        loads = pe.loads_per_disk(r.size, c["i"], c["j"], c["fn"], c["x"], c["y"])
        self.picture.set_data(pe.render(pos, r, loads, self.material[5], self.fringe_value, self.view,
                                        self.px_per_m)[0])


def _encode(path, size, rate, frames):
    """H.264 MP4 of ``frames`` (RGB arrays of ``size`` pixels) at ``rate`` frames per second."""
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(path, size, fps=rate, codec="libx264",
                                         pix_fmt_in="rgb24", pix_fmt_out="yuv420p", quality=6,
                                         macro_block_size=MACRO_BLOCK, ffmpeg_log_level="error",
                                         output_params=["-movflags", "+faststart"])
    writer.send(None)
    try:
        for rgb in frames:
            writer.send(rgb)
    finally:
        writer.close()


def _write_atomic(out, write):
    """``write(tmp)`` into a temporary file beside ``out``, then moved onto it: the movie
    appears complete or not at all."""
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=".mp4", dir=out.parent)
    os.close(fd)
    try:
        write(tmp)
        publish(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _particles(fig, ax, cax, radius, walls, scale, photoelastic):
    """The walls and the particles (coloured by ``scale``: norm, colour map, label, with its
    colour bar), hidden under a photoelastic picture, which has its own walls and bar."""
    norm, cmap, label = scale
    ax.add_collection(LineCollection(walls, colors="k", linewidths=1.5, alpha=0.0 if photoelastic else 1.0))
    col = EllipseCollection(2 * radius, 2 * radius, np.zeros(radius.size), units="xy",
                            offsets=np.zeros((radius.size, 2)), offset_transform=ax.transData,
                            cmap=cmap, norm=norm, edgecolors="none")
    ax.add_collection(col)
    if photoelastic:
        col.set_visible(False)
    else:
        fig.colorbar(col, cax=cax, label=label)
    return col


def _caption(ds) -> str:
    cfg = scene_of(ds)
    return (f"{cfg['material']['model']}, θ = {cfg['hopper']['angle']:g}°, "
            f"D = {100 * cfg['hopper']['opening']:g} cm, seed {cfg['seed']}")


def _rendered(fig, ax, ds, ks, col, paint, dark):
    """Each frame ``ks`` of the run drawn (``paint(k, pos, here)`` colours it) as an RGB array."""
    title = ax.set_title("", fontsize=9, color="w" if dark else "k")
    where = _caption(ds)
    for k in ks:
        pos = positions(ds, k)
        here = np.isfinite(pos[:, 0])
        col.set_offsets(np.where(here[:, None], pos, -1e3))  # gone: far outside the view
        paint(k, pos, here)
        t = float(ds.time.values[k])
        title.set_text(f"{where}\nt = {t:6.2f} s, {int(here.sum())} particles in the hopper")
        fig.canvas.draw()
        yield np.ascontiguousarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])


def _painter(ds, colour, radius, col, pictures):
    """How each frame colours the particles: the photoelastic picture, each particle's speed,
    or its diameter."""
    if pictures is not None:
        return lambda k, pos, here: pictures.paint(pos)
    if colour == "speed":
        def speed(k, pos, here):
            v = velocities(ds, k)
            col.set_array(np.where(here, np.hypot(v[:, 0], v[:, 1]), 0.0))
        return speed
    return lambda k, pos, here: col.set_array(200 * radius)


def make_movie(run_path, out, fps=None, duration=None, colour="speed", width=480, every=1,
               speed_max=None, photoelastic=False, fringe_value=None) -> dict:
    """Write the movie of the run file ``run_path`` to ``out`` (MP4); returns what was written:
    frames, fps, seconds, width and height in pixels, bytes.

    ``every``: use every n-th frame of the run; ``fps`` or ``duration`` as in movie_fps;
    ``colour``: "speed" (|v|, one scale for the whole movie, up to ``speed_max`` m/s or the 99th
    percentile of the run's speeds) or "size" (diameter); ``photoelastic``: the disks' synthetic
    photoelastic intensity instead, from each frame's overlaps, ``fringe_value`` N/m (default:
    ``photoelastic.movie_fringe_value``)."""
    if colour not in COLOURS:
        raise ValueError(f"colour = {colour!r} is not one of {', '.join(COLOURS)}")
    check_out(out, inputs=[run_path])
    ds = read_checked(run_path)
    if "coordinates" not in ds or ds.sizes.get("frame", 0) == 0:
        raise ValueError(f"{run_path}: the run has no frames (output.frames_per_second = 0); "
                         f"nothing to make a movie of")
    every = max(1, int(every))
    ks = list(range(0, ds.sizes["frame"], every))
    rate = movie_fps(ds, fps, duration, every)
    radius = np.asarray(ds.radius.values, float)
    walls = wall_lines(ds)
    scale = _colour_scale(ds, colour, radius, speed_max)
    view = _view(ds, radius)
    w_px, h_px = _checked_frame_size(width, view)
    fig, ax, cax = _figure(w_px, h_px, view)
    try:
        pictures = _Photoelastic(fig, ax, cax, ds, ks, radius, walls, view, w_px, fringe_value) \
            if photoelastic else None
        col = _particles(fig, ax, cax, radius, walls, scale, photoelastic)
        frames = _rendered(fig, ax, ds, ks, col, _painter(ds, colour, radius, col, pictures),
                           dark=photoelastic)
        out = Path(out)
        _write_atomic(out, lambda tmp: _encode(tmp, (w_px, h_px), rate, frames))
    finally:
        plt.close(fig)
    done = {"out": str(out), "frames": len(ks), "fps": rate, "seconds": len(ks) / rate,
            "width": w_px, "height": h_px, "bytes": out.stat().st_size}
    if photoelastic:
        done["fringe_value"] = pictures.fringe_value
    return done


def probe(path) -> dict:
    """Frames, seconds, fps and size of a movie, read back by the bundled ffmpeg."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    frames = sum(1 for _ in reader)
    return {"frames": frames, "fps": float(meta["fps"]), "width": int(meta["size"][0]),
            "height": int(meta["size"][1]), "codec": meta.get("codec"), "seconds": float(meta["duration"])}
