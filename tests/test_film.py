"""film(): a scene object to a video from Python, with a hook that tunes between frames."""
import imageio.v3 as iio
import numpy as np

from taichi_particles import Scene, film, load_trajectory


def falling_ball(fps=10.0, duration=0.5):
    scene = Scene.create(dt=0.01, duration=duration)
    scene.add_particles(position=[[0.0, 1.0, 0.0]], radius=0.05)
    scene.add_force("gravity")
    scene.render.width, scene.render.height, scene.render.fps = 64, 48, fps
    scene.render.renderer = "software"
    return scene


def test_film_writes_one_frame_per_frame_interval_and_the_hook_tunes_the_next_frame(tmp_path):
    calls = []

    def weightless_after_first_frame(sim):
        calls.append(sim.step_count)
        sim.set_param("forces.0.g", [0.0, 0.0, 0.0])

    out, dump = tmp_path / "ball.mp4", tmp_path / "ball.npz"
    scene = falling_ball()
    scene.output.every = 10
    status = film(scene, out, dump=dump, each_frame=weightless_after_first_frame, quiet=True)
    assert status == 0
    assert calls == [0, 10, 20, 30, 40, 50]  # after every movie frame, the first included
    assert len(iio.imread(out)) == 6  # 0.5 s at 10 fps, plus the first frame
    y = load_trajectory(dump)["x"][:, 0, 1]
    assert np.all(y == 1.0)  # the hook switched gravity off before the first step


def test_film_without_hook_matches_the_frozen_command_run(tmp_path):
    scene = falling_ball()
    scene.output.every = 50
    assert film(scene, dump=tmp_path / "a.npz", quiet=True) == 0
    y = load_trajectory(tmp_path / "a.npz")["x"][-1, 0, 1]
    n, h = 50, 0.01  # symplectic Euler from rest: y = y0 − g h² n(n+1)/2
    assert abs(y - (1.0 - 9.81 * h * h * n * (n + 1) / 2)) < 1e-5


def test_film_bad_output_is_one_line_and_status_2(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    status = film(falling_ball(), tmp_path / "file" / "v.mp4", quiet=True, where="demo.py")
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("error: demo.py")
