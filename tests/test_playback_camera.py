"""Issue 10, points 1, 4, 5: the camera keeps the action in frame, videos play at the right
speed, and runs are quiet unless --verbose."""
import math
import os
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from taichi_particles import read_trajectory
from taichi_particles.app import replay
from taichi_particles.app import run as jobs
from taichi_particles.cli import main
from taichi_particles.engine.plan import RunPlan

SMALL = ["--set", "render.width=64", "--set", "render.height=36"]

# thrown at 10 m/s up and 10 m/s across: lands x = 2 vx vy / g = 20.4 m away after 2.04 s
PROJECTILE = """
[simulation]
dt = 0.008333333333333333
duration = 2.0

[[particles]]
position = [[0.0, 0.05, 0.0]]
velocity = [10.0, 10.0, 0.0]
radius = 0.1

[[forces]]
type = "gravity"

[[colliders]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
"""

LIFESPANS = """
[simulation]
dt = 0.01
duration = 0.2

[[particles]]
position = [[0, 1, 0], [1, 1, 0]]
velocity = [1, 0, 0]
lifespan = 0.15

[[forces]]
type = "gravity"
"""

EMITTER = """
[simulation]
dt = 0.01
duration = 0.1
seed = 1

[[emitters]]
capacity = 100
rate = 300.0
position = [0.0, 0.5, 0.0]
speed = [0.5, 1.0]
lifespan = [0.2, 0.4]
size = 0.02

[[forces]]
type = "gravity"
"""


@pytest.fixture(scope="module")
def thrown(tmp_path_factory):
    """The projectile run once with the default camera: (movie, trajectory path); the
    trajectory records every 4th step = every movie frame (1 / (30 fps · dt) = 4 steps)."""
    d = tmp_path_factory.mktemp("thrown")
    (d / "p.toml").write_text(PROJECTILE)
    movies = []
    real_open = jobs.open_movie

    def keep(*args, **kwargs):
        movies.append(real_open(*args, **kwargs))
        return movies[-1]

    jobs.open_movie = keep
    try:
        assert main(["run", str(d / "p.toml"), "--out", str(d / "p.mp4"), "--dump", str(d / "p.npz"),
                     "--set", "output.every=4", "--quiet", *SMALL]) == 0
    finally:
        jobs.open_movie = real_open
    return movies[0], d


def test_default_camera_follows_a_projectile_across_20_m(thrown):
    movie, d = thrown
    with read_trajectory(d / "p.npz") as data:
        xs = [f["x"][0] for f in data.frames()]
    assert xs[-1][0] > 19.0  # it did cross 20 m (the bounce is small)
    assert len(movie.cameras) == len(xs) == 61
    for cam, x in zip(movie.cameras, xs):
        # the pinhole by hand: pixel = centre + f (p·right, −p·up) / (p·forward), f = (H/2) / tan(fov/2)
        right, up, forward = cam.basis()
        p = x - np.asarray(cam.position)
        f = 18.0 / math.tan(math.radians(cam.fov) / 2)
        px, py = 32.0 + f * (p @ right) / (p @ forward), 18.0 - f * (p @ up) / (p @ forward)
        assert p @ forward > 0 and 0 <= px <= 64 and 0 <= py <= 36
    # it moved with the action: the look-at point travelled most of the 20 m
    assert movie.cameras[-1].lookat[0] - movie.cameras[0].lookat[0] > 10.0


def test_fixed_camera_that_loses_it_warns_once_with_the_frame(thrown, capsys):
    _, d = thrown
    cam = "{ position = [0, 1, 8], lookat = [0, 1, 0] }"
    assert main(["run", str(d / "p.toml"), "--camera", cam, "--out", str(d / "fixed.mp4"), "--quiet", *SMALL]) == 0
    err = capsys.readouterr().err
    # the first recorded frame outside the picture, by hand: the camera looks down −z from (0, 1, 8),
    # so pixel = (32 + f x / (8 − z), 18 − f (y − 1) / (8 − z)), f = (H/2) / tan(22.5°)
    f = 18.0 / math.tan(math.radians(22.5))
    with read_trajectory(d / "p.npz") as data:
        xs = np.array([fr["x"][0] for fr in data.frames()])
    px, py = 32 + f * xs[:, 0] / (8 - xs[:, 2]), 18 - f * (xs[:, 1] - 1) / (8 - xs[:, 2])
    first = int(np.flatnonzero((px < 0) | (px > 64) | (py < 0) | (py > 36))[0])
    assert 5 < first < 30
    assert err.count("left the camera's view") == 1
    assert f"at frame {first} " in err


def test_run_records_frames_at_fps_in_simulated_time():
    """dt = 7 ms does not divide 1/30 s: frame k is the step nearest t = k/30, no drift."""
    dt, fps = 0.007, 30.0
    plan = RunPlan(429, movie_period=1.0 / (fps * dt))
    steps = plan.movie_steps(0)
    assert len(steps) == 91  # t = 0 ... 3.0 s
    k = np.arange(91)
    assert np.abs(np.asarray(steps) * dt - k / fps).max() <= dt / 2 + 1e-12


def test_playback_picks_the_nearest_frames():
    t = np.arange(301) * 0.01  # 3 s recorded every 10 ms
    shown = replay.playback(t, 30.0, 1.0)
    assert shown.sum() == 91 and np.flatnonzero(shown).tolist() == [round(j * 100 / 30) for j in range(91)]
    assert replay.playback(t, 30.0, 0.5).sum() == 181
    sparse = replay.playback(np.arange(4) * 1.0, 2.0, 1.0)  # 1 frame per s shown at 2 fps: each repeats
    assert sparse.tolist() == [2, 2, 2, 1]  # t = 0.5, 1.5, 2.5 are ties: the earlier frame; 7 in all


@pytest.mark.parametrize("speed, seconds", [(1.0, 3.0), (0.5, 6.0)])
def test_render_plays_a_3_s_run_at_its_speed(tmp_path, capsys, speed, seconds):
    scene = tmp_path / "s.toml"
    scene.write_text(LIFESPANS.replace("duration = 0.2", "duration = 3.0").replace("lifespan = 0.15", ""))
    traj, filmed = tmp_path / "s.npz", tmp_path / "run.mp4"
    # dt = 10 ms does not divide 1/30 s: run --out takes the steps nearest t = k/30, k = 0 … 90
    video_of_run = ["--out", str(filmed), "--set", "render.width=32", "--set", "render.height=18"] if speed == 1 else []
    assert main(["run", str(scene), "--dump", str(traj), "--set", "output.every=5", "--quiet", *video_of_run]) == 0
    if video_of_run:
        assert sum(1 for _ in iio.imiter(filmed)) == 91 and iio.immeta(filmed)["fps"] == 30
    video = tmp_path / "s.mp4"
    assert main(["render", str(traj), "--out", str(video), "--speed", str(speed),
                 "--width", "32", "--height", "18"]) == 0
    out = capsys.readouterr().out
    frames = sum(1 for _ in iio.imiter(video))
    fps = iio.immeta(video)["fps"]
    assert abs(frames / fps - seconds) <= 1.0 / fps
    words = "real time (speed 1)" if speed == 1 else "slow motion (speed 0.5)"
    assert f"wrote {frames} frames to {video}: {frames / 30:.1f} s of video, {words}" in out


def cli(*args, cache=None):
    env = dict(os.environ)
    env.pop("ENABLE_TAICHI_HEADER_PRINT", None)
    if cache:
        env["TI_OFFLINE_CACHE_FILE_PATH"] = str(cache)  # a fresh cache: every kernel compiles (and would warn)
    done = subprocess.run([sys.executable, "-m", "taichi_particles", *args], capture_output=True, text=True,
                          env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout + done.stderr


@pytest.mark.parametrize("text", [LIFESPANS, EMITTER], ids=["lifespans", "emitter"])
def test_quiet_by_default(tmp_path, text):
    (tmp_path / "s.toml").write_text(text)
    out = cli("run", str(tmp_path / "s.toml"), cache=tmp_path / "cache")
    assert "[Taichi]" not in out and "[W " not in out and "warn" not in out.lower()
    assert out.count("\n") <= 3  # the summary (and the emitter's counts)


def test_verbose_shows_taichi_again(tmp_path):
    (tmp_path / "s.toml").write_text(LIFESPANS)
    out = cli("run", str(tmp_path / "s.toml"), "--verbose", cache=tmp_path / "cache")
    assert "[Taichi] version" in out and "[Taichi] Starting on arch=x64" in out
    # at log level WARN every kernel compiled afresh: the package's own kernels compile without a warning
    # (no "Casting range_for boundary values", no "i8 <- i32" precision loss: the casts are explicit)
    assert "[W " not in out, out


def test_bad_camera_option_names_the_key(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(LIFESPANS)
    assert main(["run", str(tmp_path / "s.toml"), "--camera", "{ position = [0, 1] }", "--quiet"]) == 2
    assert "--camera.position" in capsys.readouterr().err
