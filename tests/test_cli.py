"""`taichi-particles run` end to end: trajectory file, --set, --steps, JSON scenes, watchdog."""
import json

import numpy as np
import pytest

from taichi_particles.cli import main

SCENE = """
[simulation]
dt = 1e-3
steps = 100
precision = "f64"
integrator = "rk4"

[[particles]]
position = [[0, 1, 0], [0, 2, 0]]
velocity = [1, 0, 0]

[[particles]]
count = 3
box = [[-1, 0, -1], [1, 1, 1]]
color = [1, 0, 0]

[[forces]]
type = "gravity"

[[forces]]
type = "drag"
kd = 0.0

[output]
every = 10
"""


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    return path


def test_run_writes_trajectory(scene_file, tmp_path):
    out = tmp_path / "traj.npz"
    assert main(["run", str(scene_file), "--dump", str(out), "--quiet"]) == 0
    data = np.load(out)
    assert data["x"].shape == (11, 5, 3) and data["v"].shape == (11, 5, 3) and data["alive"].shape == (11, 5)
    np.testing.assert_allclose(data["t"], np.arange(11) * 10 * 1e-3)
    np.testing.assert_allclose(data["x"][0, :2], [[0, 1, 0], [0, 2, 0]])  # frame 0 is the initial state
    t = data["t"][-1]
    np.testing.assert_allclose(data["x"][-1, 0], [t, 1 - 0.5 * 9.81 * t**2, 0], atol=1e-12)
    np.testing.assert_allclose(data["color"][2:], np.ones((3, 1)) * [1, 0, 0])


def test_set_overrides_keys_and_list_items(scene_file, tmp_path):
    out = tmp_path / "traj.npz"
    args = ["run", str(scene_file), "--dump", str(out), "--quiet",
            "--set", "simulation.dt=5e-4", "--set", "forces.1.kd=0.3", "--set", "output.every=200"]
    assert main(args) == 0
    data = np.load(out)
    np.testing.assert_allclose(data["t"], [0, 0.05])
    # unit mass, drag 0.3: v_x = e^{−0.3 t}
    assert data["v"][-1, 0, 0] == pytest.approx(np.exp(-0.3 * 0.05), rel=1e-9)


def test_steps_option_and_json_scene(tmp_path):
    import sys
    if sys.version_info >= (3, 11):
        import tomllib
    else:
        import tomli as tomllib
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(tomllib.loads(SCENE)))
    out = tmp_path / "traj.npz"
    assert main(["run", str(path), "--steps", "30", "--dump", str(out), "--quiet"]) == 0
    np.testing.assert_allclose(np.load(out)["t"], [0, 0.01, 0.02, 0.03])


def test_random_box_is_reproducible_from_the_seed(scene_file, tmp_path):
    outs = [tmp_path / f"{k}.npz" for k in range(3)]
    for out, seed in zip(outs, [1, 1, 2]):
        main(["run", str(scene_file), "--dump", str(out), "--quiet", "--steps", "0", "--set", f"simulation.seed={seed}"])
    first, same, other = (np.load(o)["x"][0, 2:] for o in outs)
    assert np.array_equal(first, same) and not np.array_equal(first, other)
    assert np.all((first >= [-1, 0, -1]) & (first <= [1, 1, 1]))


def test_demo_renders_a_video(tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "demo.mp4"
    args = ["demo", "bouncing_balls", "--out", str(out), "--quiet", "--renderer", "software",
            "--set", "simulation.duration=0.2", "--set", "render.width=160", "--set", "render.height=90"]
    assert main(args) == 0
    # 200 steps of 1 ms; frame k at t = k / 30 s, the nearest step round(k · 33.3): 0, 33, 67, ..., 200 (k = 0 … 6)
    assert iio.imread(out).shape == (7, 90, 160, 3)
