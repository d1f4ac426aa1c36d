"""Issue 25 §8, bad input round two (and §7's recording default): a closed Simulation refuses
every read, sizes are checked before anything is built, silent wrong results are right or
refused, and `[output] every` records one frame per video frame unless told otherwise."""
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import taichi_particles
from taichi_particles import Scene, SceneError, Simulation, load_scene
from taichi_particles.app import replay
from taichi_particles.app import run as jobs
from taichi_particles.cli import main
from taichi_particles.engine import memory
from taichi_particles.engine.build import build
from taichi_particles.errors import OptionError
from taichi_particles.io import open_writer, read_trajectory
from taichi_particles.scene.builders import cloth as cloth_mesh
from taichi_particles.scene.builders import obj
from taichi_particles.scene.builders import rope as rope_mesh
from taichi_particles.scene.builders import soft_body as soft_mesh
from taichi_particles.scene.builders.topology import boundary_faces, signed_volumes, tet_edges, unique_rows


def run_cli(args, capsys):
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err.strip().splitlines()


def one_line(code, lines, *fragments):
    assert code == 2, (code, lines)
    assert len(lines) == 1, lines
    assert lines[0].startswith("error: "), lines[0]
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


# -- 1. a closed Simulation ------------------------------------------------------------------
def test_reading_a_closed_simulation_raises_instead_of_crashing(tmp_path):
    # a fresh process: a regression is a segfault (exit 139), which must not take the test session down
    script = tmp_path / "closed.py"
    script.write_text(textwrap.dedent("""
        from taichi_particles import BatchedSimulation, Scene, Simulation
        scene = Scene.create(dt=1e-3, steps=2).add_particles(position=[[0, 0, 0], [1, 0, 0]])
        for sim in (Simulation(scene), BatchedSimulation(scene, 2)):
            sim.step(1)
            sim.close()
            for name in ("positions", "velocities", "snapshot", "emitter_report", "step"):
                try:
                    getattr(sim, name)()
                except RuntimeError as err:
                    print(name, err)
                else:
                    print(name, "did not raise")
    """))
    env = {**os.environ, "PYTHONPATH": str(Path(taichi_particles.__file__).parents[1])}  # this checkout's package
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, (result.returncode, result.stderr[-2000:])
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 10, lines
    assert all(line.endswith("this Simulation is closed; build a new one") for line in lines), lines


# -- 2. sizes checked before anything is built ----------------------------------------------------
@pytest.fixture
def small_memory(monkeypatch):
    """4 GiB available, and every mesh builder refusing to run: the check must come first."""
    monkeypatch.setattr(memory, "available_memory", lambda: 4 * 2**30)

    def built(*args, **kwargs):
        raise AssertionError("a mesh builder ran before the memory check")

    for module, name in ((rope_mesh, "rope_arrays"), (cloth_mesh, "cloth_arrays"), (soft_mesh, "lattice_body"),
                         (soft_mesh, "tet_body")):
        monkeypatch.setattr(module, name, built)


MESHES = """
[simulation]
dt = 1e-3
steps = 2

[[rope]]
start = [-1, 1, 0]
end = [1, 1, 0]
segments = 20
stretch = { ks = 1e4 }

[[cloth]]
resolution = [10, 10]
spacing = 0.1
stretch = { ks = 100.0 }

[[soft_body]]
shape = "box"
center = [0, 3, 0]
size = [0.4, 0.2, 0.3]
spacing = 0.1
stiffness = { ks = 200.0 }
"""


# each fits in 4 GiB by its particle slots alone (what the check counted before), not with its springs
@pytest.mark.parametrize("override,key", [
    ("rope.0.segments=10000000", "rope.0.segments"),               # 2.2 GiB of slots, 20 M springs
    ("cloth.0.resolution=[2000, 2000]", "cloth.0.resolution"),     # 0.9 GiB of slots, 40 M pairs
    ("soft_body.0.spacing=0.0025", "soft_body.0.spacing"),         # 0.3 GiB of slots, 20 M springs
])
def test_mesh_builders_check_the_memory_first(override, key, tmp_path, capsys, small_memory):
    path = tmp_path / "meshes.toml"
    path.write_text(MESHES)
    code, _, lines = run_cli(["run", path, "--set", override], capsys)
    one_line(code, lines, str(path), key, "mesh springs", "GiB", "4.0 GiB are available")


def test_build_itself_checks_the_memory_first(small_memory, tmp_path):
    path = tmp_path / "meshes.toml"
    path.write_text(MESHES)
    with pytest.raises(SceneError, match=r"rope\.0\.segments: .* GiB"):
        build(load_scene(path, ["rope.0.segments=10000000"]))


def test_the_memory_check_passes_what_fits(tmp_path):
    path = tmp_path / "meshes.toml"
    path.write_text(MESHES)
    assert Simulation(load_scene(path)).state.n == 21 + 100 + 5 * 3 * 4


def test_unique_rows_of_indices_too_large_for_one_key_match_numpy():
    # a body of more than 2**21 particles: its faces' (a, b, c) keys do not fit in one int64
    rng = np.random.default_rng(1)
    rows = np.sort(rng.integers(0, 3_000_000, (2000, 3)), axis=1)
    rows = np.concatenate([rows, rows[:500]])  # some twice
    _, *expected = np.unique(rows, axis=0, return_index=True, return_inverse=True, return_counts=True)
    got = unique_rows(rows, return_index=True, return_inverse=True, return_counts=True)
    for a, b in zip(expected, got):
        np.testing.assert_array_equal(a.reshape(-1), b)
    body = soft_mesh.lattice_body("box", (0, 0, 0), 0.1, size=(0.3, 0.2, 0.2))
    far = body["tets"] + 3_000_000  # as if the body were that large (this used to raise OverflowError)
    np.testing.assert_array_equal(boundary_faces(far), body["triangles"] + 3_000_000)
    np.testing.assert_array_equal(tet_edges(far), tet_edges(body["tets"]) + 3_000_000)


@pytest.mark.parametrize("speed,shown,count", [("1e-9", "1e-09", "9,000,000,001"),  # 0.3 s recorded, at 30 fps
                                               ("1e-300", "1e-300", "about 9e+300"),
                                               ("5e-308", "5e-308", "more than 1e308")])  # (an infinite count)
def test_render_refuses_a_speed_that_would_make_billions_of_frames(speed, shown, count, tmp_path, capsys):
    traj, video = tmp_path / "t.npz", tmp_path / "v.gif"
    Simulation(Scene.create(dt=0.01, steps=30).add_particles(position=[[0, 0, 0]])).record(traj, every=10)
    code, _, lines = run_cli(["render", traj, "--out", video, "--speed", speed], capsys)
    one_line(code, lines, str(traj), f"--speed: {shown} would make {count} video frames of the 0.3 s recorded",
             "(at most 1,000,000)", "give --speed 9e-06 or more")
    assert not video.exists()


def test_a_reasonable_slow_motion_is_still_fine():
    t = np.arange(31) * 0.01
    replay.check_speed(t, 30.0, 1e-3, "t.npz")  # 9,001 frames
    assert replay.playback(t, 30.0, 1e-3).sum() == 9001
    with pytest.raises(OptionError, match="--speed: 1e-06 would make 9,000,001 video frames"):
        replay.check_speed(t, 30.0, 1e-6, "t.npz")


# -- 3. silent wrong results ------------------------------------------------------------------------
def test_max_volume_bounds_every_tetrahedron():
    vertices, faces = obj.load_obj(obj.resolve_mesh_path("assets/icosphere.obj"))  # radius 1: 4.19 m³
    counts = {}
    for bound in (0.01, 0.002):
        points, tets = obj.tetrahedralize(vertices, faces, bound)
        volumes = np.abs(signed_volumes(points, tets))
        assert volumes.max() <= bound * (1 + 1e-9), (bound, volumes.max())
        counts[bound] = len(tets)
    unbounded = len(obj.tetrahedralize(vertices, faces)[1])
    assert unbounded < counts[0.01] < counts[0.002]
    assert counts[0.002] > 4.19 / 0.002  # at least volume / bound of them


def test_max_volume_takes_effect_in_a_scene():
    def body(**keys):
        scene = Scene.create(dt=1e-3, steps=1)
        scene.add_soft_body(mesh="assets/icosphere.obj", scale=0.5, stiffness={"ks": 10.0}, **keys)
        return scene.particle_count

    assert body() < body(max_volume=1e-3) < body(max_volume=2e-4)


def test_set_dt_keeps_the_time_so_far(tmp_path):
    scene = Scene.create(dt=1e-3, steps=1).add_particles(position=[[0, 0, 0]], velocity=[[1, 0, 0]])
    scene.add_emitter(capacity=100, rate=100, lifespan=10.0, speed=0.0)  # reads the device clock
    sim = Simulation(scene)
    sim.step(100)
    sim.set_dt(1e-2)
    assert sim.time == pytest.approx(0.1, abs=1e-12)
    traj = sim.run(steps=10, every=5)
    assert sim.time == pytest.approx(0.2, abs=1e-12)
    np.testing.assert_allclose(traj.t, [0.1, 0.15, 0.2], rtol=0, atol=1e-12)
    assert sim.emitters[0].counts()["born"] == 20  # rate × 0.2 s: the device clock agrees
    sim.set_dt(5e-3)
    sim.record(tmp_path / "t.npz", steps=4, every=2)
    with read_trajectory(tmp_path / "t.npz") as data:
        np.testing.assert_allclose(data.t, [0.2, 0.21, 0.22], rtol=0, atol=1e-12)
    sim.reset()
    assert sim.time == 0.0


@pytest.mark.parametrize("second_rate,born", [(1000, 50 + 100), (10, 50 + 1)])
def test_a_live_rate_change_counts_exactly(second_rate, born):
    scene = Scene.create(dt=0.01, steps=60, precision="f64")
    scene.add_emitter(capacity=500, rate=100, lifespan=5.0, speed=0.0)
    sim = Simulation(scene)
    sim.step(50)  # 0.5 s at 100/s
    sim.set_param("emitters.0.rate", second_rate)
    sim.step(10)  # 0.1 s more
    assert sim.emitters[0].counts()["born"] == born


COLLIDING = """
[simulation]
dt = 0.01
steps = 2

[[colliders]]
type = "plane"

[[colliders]]
type = "sphere"
center = [0, 2, 0]
radius = 0.5

[[emitters]]
capacity = 10
rate = 10
"""


@pytest.mark.parametrize("rules,fragment", [
    ("[{ collider = 1, kill_after = 1 }, { collider = 0 }, { collider = 1, kill_after = 3 }]",
     "rules 0 and 2 are both for collider 1"),
    ("[{ kill_after = 1 }, { life_loss = 0.5 }]", "rules 0 and 1 are both for every collider"),
])
def test_duplicate_collision_rules_are_refused(rules, fragment, tmp_path, capsys):
    path = tmp_path / "rules.toml"
    path.write_text(COLLIDING + f"on_collision = {rules}\n")
    code, _, lines = run_cli(["run", path], capsys)
    one_line(code, lines, str(path), "emitters.0.on_collision", fragment, "one rule per collider")


def test_one_rule_per_collider_and_one_for_the_rest_is_fine(tmp_path):
    path = tmp_path / "rules.toml"
    path.write_text(COLLIDING + "on_collision = [{ collider = 1, kill_after = 1 }, { kill_after = 2 }]\n")
    assert [r.collider for r in load_scene(path).emitters[0].on_collision] == [1, None]


def nonfinite_trajectory(path, bad_from: int):
    """5 frames of 3 particles; from frame `bad_from` on every position is NaN."""
    sim = Simulation(Scene.create(dt=0.01, steps=4).add_particles(position=[[0, 0, 0], [1, 0, 0], [0, 1, 0]]))
    with open_writer(path, sim.header_static()) as writer:
        for k in range(5):
            frame = dict(sim.snapshot())
            frame["x"] = frame["x"].copy()
            if k >= bad_from:
                frame["x"][:] = np.nan
            writer.add(k * 0.01, frame)


def test_an_all_nan_trajectory_is_refused_by_render_and_exported_with_a_warning(tmp_path, capsys):
    traj, video = tmp_path / "nan.h5", tmp_path / "v.gif"
    nonfinite_trajectory(traj, 0)
    code, _, lines = run_cli(["render", traj, "--out", video], capsys)
    one_line(code, lines, str(traj), "nothing to draw", "5 frames", "3 of 3 particles")
    assert not video.exists()
    code, out, lines = run_cli(["export", traj, "--format", "csv", "--out", tmp_path / "csv"], capsys)
    assert code == 0 and "exported 5 frames" in out
    assert lines == [f"warning: {traj}: 5 of 5 frames hold NaN or inf positions or velocities, for 3 of 3 "
                     "particles; they are exported as they are (NaN, inf)"]


def test_a_partly_nan_trajectory_renders_with_a_warning(tmp_path, capsys):
    traj, video = tmp_path / "half.h5", tmp_path / "v.gif"
    nonfinite_trajectory(traj, 2)
    code, out, lines = run_cli(["render", traj, "--out", video, "--width", "32", "--height", "18"], capsys)
    assert code == 0 and video.exists()
    assert lines == [f"warning: {traj}: 3 of 5 frames hold NaN or inf positions or velocities, for 3 of 3 "
                     "particles; those particles are not drawn in those frames"]


def test_a_finite_trajectory_renders_without_a_warning(tmp_path, capsys):
    traj, video = tmp_path / "fine.h5", tmp_path / "v.gif"
    nonfinite_trajectory(traj, 5)
    code, _, lines = run_cli(["render", traj, "--out", video, "--width", "32", "--height", "18"], capsys)
    assert code == 0 and lines == []


# -- 4. [output] every ----------------------------------------------------------------------------------
RECORDED = """
[simulation]
dt = 0.001
duration = 0.2

[[particles]]
position = [[0, 1, 0], [1, 1, 0]]

[[forces]]
type = "gravity"
"""


def test_recording_defaults_to_one_frame_per_video_frame(tmp_path, capsys):
    path, traj = tmp_path / "s.toml", tmp_path / "s.h5"
    path.write_text(RECORDED)
    code, out, lines = run_cli(["run", path, "--dump", traj], capsys)
    assert code == 0 and lines == []
    every = round(1 / (30 * 0.001))  # 33 steps per video frame at the default 30 fps
    frames = 200 // every + 2  # the multiples of 33, and the last step (200)
    with read_trajectory(traj) as data:
        assert len(data) == frames
        np.testing.assert_allclose(np.diff(data.t)[:-1], every * 0.001)
    size = frames * (Simulation(load_scene(path)).state.frame_bytes() + 8)
    assert (f"{path}: recording {frames} frames to {traj} (every {every} steps, one per video frame at [render] "
            f"fps = 30): about {jobs.size_words(size)}") in out.splitlines()
    assert load_scene(path, ["render.fps=100"]).record_every() == 10
    assert load_scene(path, ["render.steps_per_frame=7"]).record_every() == 7
    assert load_scene(path, ["output.every=1"]).record_every() == 1
    assert len(Simulation(load_scene(path)).run().t) == frames  # the API's default is the same


def test_every_step_when_asked_and_a_warning_when_large(tmp_path, capsys, monkeypatch):
    path, traj = tmp_path / "s.toml", tmp_path / "s.h5"
    path.write_text(RECORDED)
    monkeypatch.setattr(jobs, "LARGE_TRAJECTORY", 10_000)
    code, out, lines = run_cli(["run", path, "--dump", traj, "--set", "output.every=1", "--quiet"], capsys)
    assert code == 0 and out == ""
    with read_trajectory(traj) as data:
        assert len(data) == 201
    assert len(lines) == 1 and lines[0].startswith(f"warning: {path}: the trajectory {traj} will take about "), lines
    assert "(201 frames of 2 particles): record fewer frames with [output] every (--set output.every=K, K > 1)" \
        in lines[0]
