"""`taichi-particles run` end to end: trajectory file, --set, --steps, JSON scenes, watchdog."""
import argparse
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


def test_help_lists_every_command(capsys):
    from taichi_particles.cli import build_parser

    parser = build_parser()
    (commands,) = [a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert {"run", "render", "demo", "check", "export", "plot", "grade", "sweep", "bench"} <= set(commands)
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps the description: join its lines
    assert f"Command line: taichi-particles {' | '.join(commands)}." in text
    for name in commands:
        assert f" {name} " in text.split("positional arguments:")[1]  # and each has its help line


def test_dump_writes_only_what_was_asked(tmp_path, capsys):
    scene = tmp_path / "named.toml"
    video, traj = tmp_path / "named.gif", tmp_path / "named.npz"
    scene.write_text(SCENE + f'trajectory = "{traj}"\nvideo = "{video}"\n')  # into the [output] table
    video.write_bytes(b"an earlier video")
    dump = tmp_path / "asked.npz"
    assert main(["run", str(scene), "--dump", str(dump)]) == 0
    assert dump.is_file() and not traj.exists() and video.read_bytes() == b"an earlier video"  # left as it was
    out = capsys.readouterr().out
    assert (f"{scene}: writing only the outputs the command line names, not [output] trajectory = {traj} (--dump "
            f"{traj} writes it too), [output] video = {video} (--out {video} writes it too)") in out
    assert main(["run", str(scene), "--dump", str(dump), "--quiet"]) == 0 and capsys.readouterr().out == ""
