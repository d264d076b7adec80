"""hopper-sim movie: an MP4 of a tiny run, read back by the bundled ffmpeg (frames, size, rate)."""

import json

import numpy as np
import pytest

from hopper_sim.cli import main
from hopper_sim.figures.movie import make_movie, probe
from hopper_sim.io.netcdf import read_run, write_run
from hopper_sim.scene import config
from hopper_sim.scene.discharge import run_discharge

TINY = {"container": {"width": 0.10, "height": 0.12}, "hopper": {"angle": 60.0, "opening": 0.04},
        "particles": {"count": 80}, "time": {"max_time": 10.0},
        "output": {"frames_per_second": 20, "force_times": []}}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("movie") / "run.nc"
    write_run(run_discharge(config.resolve(TINY), progress=False), path)
    return path


def test_movie_has_a_frame_per_run_frame_at_real_time(run, tmp_path, capsys):
    frames = read_run(run).sizes["frame"]
    assert frames >= 5
    out = tmp_path / "sub" / "run.mp4"
    assert main(["movie", str(run), "--out", str(out), "--width", "200", "--json"]) == 0
    said = json.loads(capsys.readouterr().out)
    got = probe(out)
    assert got["frames"] == said["frames"] == frames
    assert got["fps"] == pytest.approx(20.0)  # real time: the run's 20 frames per second
    assert (got["width"], got["height"]) == (said["width"], said["height"])
    assert got["width"] == 192 and got["height"] % 16 == 0 and got["height"] > got["width"]
    assert got["codec"] == "h264" and said["bytes"] == out.stat().st_size
    assert [p.name for p in out.parent.iterdir()] == ["run.mp4"]  # no temporary file left


def test_every_and_duration_and_size_colours(run, tmp_path):
    frames = read_run(run).sizes["frame"]
    out = tmp_path / "by_size.mp4"
    said = make_movie(run, out, duration=2.0, every=2, colour="size", width=160)
    got = probe(out)
    assert got["frames"] == said["frames"] == len(range(0, frames, 2))
    assert got["fps"] == pytest.approx(said["frames"] / 2.0, rel=0.01)
    assert got["seconds"] == pytest.approx(2.0, abs=0.1)
    assert got["width"] == 160


def test_frames_show_the_particles_where_the_file_has_them(run, tmp_path):
    """The first frame has more coloured (non-white, non-black) pixels than the last, when most
    particles have left."""
    import imageio_ffmpeg

    out = tmp_path / "run.mp4"
    make_movie(run, out, width=160)
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    imgs = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3) for f in reader]

    def coloured(img):
        rgb = img.astype(int)
        return int(((rgb.max(axis=2) - rgb.min(axis=2)) > 60).sum())

    assert coloured(imgs[0]) > 3 * coloured(imgs[-1]) + 100


def test_a_run_without_frames_is_refused_and_nothing_written(tmp_path, capsys):
    path = tmp_path / "noframes.nc"
    cfg = config.resolve(TINY, ["output.frames_per_second=0", "particles.count=30"])
    write_run(run_discharge(cfg, progress=False), path)
    out = tmp_path / "x.mp4"
    assert main(["movie", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no frames" in err and "\n" not in err.strip()
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["noframes.nc"]


def test_a_photoelastic_movie_lights_the_loaded_disks(run, tmp_path, capsys):
    """--photoelastic: the bed at t = 0 bears its weight, so its disks show fringes (bright
    pixels on the black of crossed polarisers); the last frames, with the hopper empty, are dark."""
    import imageio_ffmpeg

    out = tmp_path / "pe.mp4"
    assert main(["movie", str(run), "--out", str(out), "--photoelastic", "--every", "4", "--width", "160",
                 "--json"]) == 0
    said = json.loads(capsys.readouterr().out)
    assert said["fringe_value"] > 0 and probe(out)["frames"] == said["frames"]
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    imgs = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3) for f in reader]

    def bright(img):  # grey-to-white pixels inside the axes (not the colour bar, not the title)
        h, w = img.shape[:2]
        return int((img[int(0.13 * h):int(0.97 * h), int(0.05 * w):int(0.79 * w)].min(axis=2) > 60).sum())

    assert bright(imgs[0]) > 2 * bright(imgs[-1]) + 200
