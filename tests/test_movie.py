"""Videos from `run --out` and `render TRAJ`: frame counts, sizes, and a pixel where a particle is."""
import imageio.v3 as iio
import numpy as np
import pytest

from taichi_particles.cli import main

SCENE = """
[simulation]
dt = 0.01
steps = 40

[[particles]]
position = [[0.0, 1.0, 0.0]]
color = [1.0, 0.1, 0.1]
radius = 0.2

[[forces]]
type = "gravity"

[[colliders]]
type = "plane"

[render]
width = 96
height = 64
fps = 25
renderer = "software"
background = [0.0, 0.0, 0.0]
ground = false
camera = { position = [0.0, 0.5, 4.0], lookat = [0.0, 0.5, 0.0] }

[output]
every = 5
"""


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    return path


def test_run_writes_video_and_frames(scene_file, tmp_path):
    video, frames = tmp_path / "v.mp4", tmp_path / "frames"
    assert main(["run", str(scene_file), "--out", str(video), "--frames", str(frames), "--quiet"]) == 0
    # steps_per_frame = round(1 / (25 fps · 0.01 s)) = 4: frames at steps 0, 4, ..., 40
    images = iio.imread(video)
    assert images.shape == (11, 64, 96, 3)
    pngs = sorted(frames.glob("frame_*.png"))
    assert len(pngs) == 11
    first = iio.imread(pngs[0])
    red = (first[..., 0] > 120) & (first[..., 1] < 80)
    rows = np.nonzero(red.any(axis=1))[0]
    assert red.sum() > 20 and rows.mean() < 32  # the ball starts above the centre line (y = 1 > 0.5)
    last = iio.imread(pngs[-1])
    last_rows = np.nonzero(((last[..., 0] > 120) & (last[..., 1] < 80)).any(axis=1))[0]
    assert last_rows.mean() > rows.mean()  # and falls: down in the picture


def test_render_a_dump_without_simulating(scene_file, tmp_path):
    dump, gif = tmp_path / "t.npz", tmp_path / "t.gif"
    assert main(["run", str(scene_file), "--dump", str(dump), "--quiet"]) == 0
    assert main(["render", str(dump), "--out", str(gif), "--quiet", "--width", "48", "--height", "32"]) == 0
    images = iio.imread(gif)
    assert images.shape[0] == len(np.load(dump)["t"]) == 9 and images.shape[1:3] == (32, 48)


def test_bad_output_path_fails_before_simulating(scene_file, tmp_path, capsys):
    assert main(["run", str(scene_file), "--out", str(tmp_path / "v.avi")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "v.avi" in lines[0] and ".mp4" in lines[0]


def test_render_needs_a_trajectory(tmp_path, capsys):
    bogus = tmp_path / "t.npz"
    np.savez(bogus, x=np.zeros((1, 1, 3)))
    assert main(["render", str(bogus), "--out", str(tmp_path / "v.mp4")]) == 2
    err = capsys.readouterr().err
    assert "missing" in err and "alive" in err
    assert main(["render", str(tmp_path / "nope.npz"), "--out", str(tmp_path / "v.mp4")]) == 2
