"""Faults end to end: .h5 and .npz agree bit for bit, signals leave whole files, bad outputs fail
before simulating, write failures exit 4, the watchdog keeps good frames in an .h5, `render`
refuses bad trajectories with one line, and the Python API refuses misuse with clear errors."""
import errno
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import PARALLEL_COUNT
from test_watchdog import UNSTABLE  # explicit Euler on a stiff spring: blows up

import taichi_particles
from taichi_particles import ParameterError, Scene, Simulation, load_scene, read_trajectory
from taichi_particles.cli import main
from taichi_particles.io import OutputError

ROOT = Path(taichi_particles.__file__).resolve().parent.parent


def scene_text(count: int, steps: int, every: int, dt: float = 1e-3) -> str:
    return textwrap.dedent(f"""
        [simulation]
        dt = {dt}
        steps = {steps}

        [[particles]]
        count = {count}
        box = [[-1, 0, -1], [1, 1, 1]]
        velocity = [0.5, 2.0, 0.0]

        [[forces]]
        type = "gravity"

        [[forces]]
        type = "drag"
        kd = 0.1

        [[colliders]]
        type = "plane"

        [output]
        every = {every}

        [render]
        width = 64
        height = 48
        renderer = "software"
        """)


def write_scene(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def leftovers(folder: Path) -> list[str]:
    """Temporary files a writer may leave behind (hidden partials, write probes)."""
    return sorted(p.name for p in folder.rglob(".*") if "partial" in p.name or "write-test" in p.name)


def error_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.strip()]


def subprocess_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


# -- 1. .h5 and .npz hold the same frames ---------------------------------------------------


@pytest.mark.parametrize("count", [10, PARALLEL_COUNT])  # serial, parallel
def test_h5_and_npz_dumps_are_bit_identical(tmp_path, count):
    steps, every, dt = 101, 7, 1e-3  # 101 is no multiple of 7: the last frame (step 101) is extra
    scene = write_scene(tmp_path, scene_text(count, steps, every, dt))
    probe = Simulation(load_scene(scene))
    assert probe.system.serial == (count == 10)  # both paths of system.py are covered
    probe.close()
    h5, npz = tmp_path / "a.h5", tmp_path / "a.npz"
    assert main(["run", str(scene), "--dump", str(h5), "--quiet"]) == 0
    assert main(["run", str(scene), "--dump", str(npz), "--quiet"]) == 0
    expect_steps = [*range(0, steps + 1, every), steps]
    with read_trajectory(h5) as a, read_trajectory(npz) as b:
        assert a.n == b.n == count
        assert len(a) == len(b) == len(expect_steps)
        assert a.frame_keys == b.frame_keys and a.frame_keys[:3] == ("x", "v", "alive")
        assert np.array_equal(a.t, b.t)
        assert np.array_equal(a.t, np.array(expect_steps) * dt)
        for key in ("x", "v", "alive", *a.frame_keys):
            xa, xb = a.stacked(key), b.stacked(key)
            assert xa.dtype == xb.dtype and xa.shape == xb.shape
            assert np.array_equal(xa, xb, equal_nan=xa.dtype.kind == "f"), key
        assert sorted(a.static) == sorted(b.static)
        for key in a.static:
            assert np.array_equal(a.static[key], b.static[key]), key
        x = a.stacked("x")
        assert not np.array_equal(x[0], x[-1])  # the particles did move
    assert leftovers(tmp_path) == []


# -- 2. interruption: SIGINT / SIGTERM leave whole files -------------------------------------

LONG_EVERY, LONG_DT = 50, 1e-4


def start_long_run(tmp_path: Path, video: bool, count: int):
    scene = write_scene(tmp_path, scene_text(count, 10_000_000, LONG_EVERY, LONG_DT))
    args = [sys.executable, "-m", "taichi_particles", "run", str(scene), "--dump", str(tmp_path / "out.h5"),
            "--quiet"]
    if video:
        args += ["--out", str(tmp_path / "video.mp4")]
    child = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=subprocess_env())
    return child


def wait_until_simulating(child, tmp_path: Path, video: bool, limit: float = 60.0) -> None:
    """Until the streamed .h5 (and the video) have a temporary file that grows."""
    deadline = time.monotonic() + limit
    pattern = ".out.partial-*.h5"
    sizes = []
    while time.monotonic() < deadline:
        if child.poll() is not None:
            out, err = child.communicate()
            pytest.fail(f"the run ended early with status {child.returncode}: {err[-2000:]}")
        partials = list(tmp_path.glob(pattern))
        ready = bool(partials) and (not video or list(tmp_path.glob(".video.partial-*.mp4")))
        if ready:
            try:
                sizes.append(partials[0].stat().st_size)
            except FileNotFoundError:
                pass
            if len(sizes) >= 2 and sizes[-1] > sizes[0]:  # frames are being written: simulating
                time.sleep(0.5)
                return
        time.sleep(0.2)
    child.kill()
    child.communicate()
    pytest.fail("the run never started writing frames")


@pytest.mark.parametrize("sig, video, count", [
    (signal.SIGINT, False, PARALLEL_COUNT), (signal.SIGTERM, False, PARALLEL_COUNT), (signal.SIGINT, True, PARALLEL_COUNT),
    (signal.SIGTERM, True, PARALLEL_COUNT), (signal.SIGINT, False, 1000), (signal.SIGTERM, True, 1000),
], ids=["SIGINT-parallel", "SIGTERM-parallel", "SIGINT-parallel-video", "SIGTERM-parallel-video",
        "SIGINT-serial", "SIGTERM-serial-video"])
def test_interrupted_run_exits_128_plus_signal_and_leaves_whole_files(tmp_path, sig, video, count):
    child = start_long_run(tmp_path, video, count)
    try:
        wait_until_simulating(child, tmp_path, video)
        child.send_signal(sig)
        out, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == 128 + sig, err[-2000:]
    assert "Traceback" not in err and "Traceback" not in out
    name = signal.Signals(sig).name
    lines = [line for line in error_lines(err) if "interrupted by" in line]  # (the tmp path says "interrupted" too)
    assert len(lines) == 1 and name in lines[0], err
    stopped_at = int(lines[0].split("at step ")[1].split()[0]) if "at step " in lines[0] else None
    with read_trajectory(tmp_path / "out.h5") as data:
        assert len(data) >= 1 and data.n == count
        assert np.array_equal(data.t, np.arange(len(data)) * LONG_EVERY * LONG_DT)
        if stopped_at is not None:
            assert (len(data) - 1) * LONG_EVERY <= stopped_at
        last = data.frame(-1)
        assert np.isfinite(last["x"]).all()
    if video:
        mp4 = tmp_path / "video.mp4"
        assert mp4.is_file() and mp4.stat().st_size > 0
        import imageio.v3 as iio

        images = iio.imread(mp4)
        assert images.ndim == 4 and images.shape[0] >= 1 and images.shape[1:] == (48, 64, 3)
    assert leftovers(tmp_path) == []


# -- 3. bad outputs fail before simulating ---------------------------------------------------


@pytest.fixture
def no_simulating(monkeypatch):
    def refuse(self, *args, **kwargs):
        raise AssertionError("Simulation was built: the output should have been refused first")

    monkeypatch.setattr(Simulation, "__init__", refuse)


def bad_output_cases(tmp_path: Path):
    (tmp_path / "file.txt").write_text("not a folder")
    (tmp_path / "plain").write_text("a file where the frames folder goes")
    return {
        "dump under a file": (["--dump", str(tmp_path / "file.txt" / "x.npz")], ["file.txt"]),
        "dump suffix": (["--dump", str(tmp_path / "o" / "traj.txt")], ["traj.txt", ".npz", ".h5"]),
        "frames is a file": (["--frames", str(tmp_path / "plain")], ["plain"]),
        "video suffix": (["--out", str(tmp_path / "v.avi")], ["v.avi", ".mp4", ".gif"]),
    }


@pytest.mark.parametrize("case", ["dump under a file", "dump suffix", "frames is a file", "video suffix"])
def test_bad_output_fails_before_simulating(tmp_path, capsys, no_simulating, case):
    scene = write_scene(tmp_path, scene_text(10, 20, 5))
    args, words = bad_output_cases(tmp_path)[case]
    assert main(["run", str(scene), *args, "--quiet"]) == 2
    captured = capsys.readouterr()
    lines = error_lines(captured.err)
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("error:") and "Traceback" not in captured.err
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert not (tmp_path / "o").exists()  # a refused path creates no folder
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("first", ["--dump", "--out"])
def test_two_outputs_on_one_path_fail_before_simulating(tmp_path, capsys, no_simulating, first):
    scene = write_scene(tmp_path, scene_text(10, 20, 5))
    target = tmp_path / ("same.npz" if first == "--dump" else "same.mp4")
    assert main(["run", str(scene), first, str(target), "--frames", str(target), "--quiet"]) == 2
    lines = error_lines(capsys.readouterr().err)
    assert len(lines) == 1 and str(target) in lines[0]
    assert not target.exists()


# -- 4. write failures: exit 4 ----------------------------------------------------------------


def disk_full(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def video_fails(self, *args, **kwargs):
    raise OutputError(self.path, "No space left on device", "no file was written")


def break_video(monkeypatch, where: str) -> None:
    """FrameWriter.write raises OutputError; or its close finds the MP4 unfinished (as when ffmpeg fails),
    raising OutputError after removing its temporary file."""
    from taichi_particles.render import frame_writer as video_module

    if where == "write":
        monkeypatch.setattr(video_module.FrameWriter, "write", video_fails)
    else:
        monkeypatch.setattr(video_module, "mp4_problem", lambda path: "no moov atom (test)")


def cannot_write_lines(text: str) -> list[str]:
    return [line for line in error_lines(text) if line.startswith("error: cannot write")]


def test_trajectory_write_failure_exits_4_and_keeps_the_earlier_file(tmp_path, capsys, monkeypatch):
    scene = write_scene(tmp_path, scene_text(10, 30, 5))
    out = tmp_path / "t.npz"
    out.write_bytes(b"an earlier file \x00\x01\x02" * 100)
    before = out.read_bytes()
    monkeypatch.setattr(np, "savez_compressed", disk_full)
    assert main(["run", str(scene), "--dump", str(out)]) == 4
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    lines = cannot_write_lines(captured.out + captured.err)  # (which stream: see the stderr test below)
    assert len(lines) == 1, (captured.out, captured.err)
    assert str(out) in lines[0] and "No space left on device" in lines[0] and "earlier file" in lines[0]
    assert "wrote" not in captured.out  # no summary claims the file was written
    assert out.read_bytes() == before
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("where", ["close", "write"])
def test_failing_video_still_writes_the_trajectory_and_exits_4(tmp_path, capsys, monkeypatch, where):
    steps, every = 40, 5
    scene = write_scene(tmp_path, scene_text(10, steps, every, dt=0.01))
    out, video = tmp_path / "t.npz", tmp_path / "v.mp4"
    break_video(monkeypatch, where)
    assert main(["run", str(scene), "--dump", str(out), "--out", str(video)]) == 4
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    lines = cannot_write_lines(captured.out + captured.err)
    assert len(lines) == 1 and str(video) in lines[0], (captured.out, captured.err)
    with read_trajectory(out) as data:
        if where == "close":  # the run went to the end: every frame
            assert np.array_equal(data.t, np.arange(0, steps + 1, every) * 0.01)
        else:  # a failing frame stops the run: the frames so far
            assert len(data) >= 1
            assert np.array_equal(data.t, np.arange(len(data)) * every * 0.01)
    assert not video.exists()
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("quiet", [True, False], ids=["quiet", "verbose"])
@pytest.mark.parametrize("case", ["run trajectory", "run video", "render video"])
def test_an_output_failing_at_close_is_one_error_line_on_stderr(tmp_path, capsys, monkeypatch, case, quiet):
    scene = write_scene(tmp_path, scene_text(10, 30, 5, dt=0.01))
    out, video = tmp_path / "t.npz", tmp_path / "v.mp4"
    if case == "render video":
        assert main(["run", str(scene), "--dump", str(out), "--quiet"]) == 0
        args = ["render", str(out), "--out", str(video)]
    else:
        args = ["run", str(scene), "--dump", str(out)] + (["--out", str(video)] if case == "run video" else [])
    capsys.readouterr()
    if case == "run trajectory":
        monkeypatch.setattr(np, "savez_compressed", disk_full)
    else:
        break_video(monkeypatch, "close")
    assert main(args + (["--quiet"] if quiet else [])) == 4
    captured = capsys.readouterr()
    lines = cannot_write_lines(captured.err)
    assert len(lines) == 1, (captured.out, captured.err)
    assert str(video if "video" in case else out) in lines[0]
    assert "error" not in captured.out


# -- 5. watchdog stop with an .h5 -------------------------------------------------------------

def test_watchdog_stop_writes_the_good_frames_to_h5(tmp_path, capsys):
    scene, out = write_scene(tmp_path, UNSTABLE), tmp_path / "x.h5"
    assert main(["run", str(scene), "--dump", str(out), "--quiet"]) == 3
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    message = [line for line in error_lines(captured.err) if "numerical blow-up at step" in line]
    assert len(message) == 1, captured.err
    step = int(message[0].split("at step ")[1].split(":")[0])
    assert 0 < step < 2000
    with read_trajectory(out) as data:
        assert len(data) == step // 10 + 1
        assert np.array_equal(data.t, np.arange(len(data)) * 10 * 0.05)
        x = data.stacked("x")
        assert np.isfinite(x).all() and np.abs(x).max() <= 1e5
    assert leftovers(tmp_path) == []


# -- 6. render robustness -----------------------------------------------------------------------

TWO = """
[simulation]
dt = 0.01
steps = 20

[[particles]]
position = [[0, 1, 0], [1, 1, 0]]

[[forces]]
type = "gravity"

[output]
every = 5

[render]
width = 64
height = 48
renderer = "software"
"""


@pytest.fixture
def good_npz(tmp_path):
    scene, out = write_scene(tmp_path, TWO, "two.toml"), tmp_path / "good.npz"
    assert main(["run", str(scene), "--dump", str(out), "--quiet"]) == 0
    return out


def rewritten(good: Path, target: Path, **changes) -> Path:
    with np.load(good) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(changes)
    np.savez(target, **arrays)
    return target


@pytest.mark.parametrize("case", ["truncated", "npy", "text", "color (5, 3)", "spring past the end"])
def test_render_refuses_a_bad_trajectory_with_one_line(tmp_path, capsys, good_npz, case):
    bad = tmp_path / "bad.npz"
    if case == "truncated":
        data = good_npz.read_bytes()
        bad.write_bytes(data[: len(data) // 2])
    elif case == "npy":
        bad = tmp_path / "bad.npy"
        np.save(bad, np.zeros((3, 2, 3)))
    elif case == "text":
        bad.write_text("t,x,y,z\n0,1,2,3\n")
    elif case == "color (5, 3)":
        rewritten(good_npz, bad, color=np.ones((5, 3), np.float32))
    else:
        rewritten(good_npz, bad, springs=np.array([[0, 2]]))
    capsys.readouterr()
    video = tmp_path / "v.mp4"
    assert main(["render", str(bad), "--out", str(video), "--quiet"]) == 2
    captured = capsys.readouterr()
    lines = error_lines(captured.err)
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert lines[0].startswith("error:") and str(bad) in lines[0]
    if case == "color (5, 3)":
        assert "color" in lines[0]
    if case == "spring past the end":
        assert "springs" in lines[0] and "2" in lines[0]
    assert not video.exists() and leftovers(tmp_path) == []


@pytest.mark.parametrize("option, value", [("--width", "4"), ("--height", "0"), ("--fps", "-1"),
                                           ("--width", "wide")])
def test_render_option_errors_name_the_option(tmp_path, capsys, good_npz, option, value):
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:
        main(["render", str(good_npz), "--out", str(tmp_path / "v.mp4"), option, value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in error_lines(err) if "error" in line]
    assert len(lines) == 1 and option.lstrip("-") in lines[0] and value in lines[0], err
    assert not (tmp_path / "v.mp4").exists()


def test_render_of_an_h5_makes_one_video_frame_per_trajectory_frame(tmp_path, capsys):
    import imageio.v3 as iio

    scene, dump, video = write_scene(tmp_path, TWO, "two.toml"), tmp_path / "t.h5", tmp_path / "t.mp4"
    assert main(["run", str(scene), "--dump", str(dump), "--quiet"]) == 0
    # recorded every 5 steps of 10 ms: at 20 fps real time (render's default speed) each shows once
    assert main(["render", str(dump), "--out", str(video), "--quiet", "--width", "32", "--height", "24",
                 "--fps", "20"]) == 0
    with read_trajectory(dump) as data:
        frames = len(data)
    assert frames == 5
    images = iio.imread(video)
    assert images.shape == (frames, 24, 32, 3)
    assert leftovers(tmp_path) == []


def test_render_of_a_trajectory_without_frames_does_not_claim_a_video(tmp_path, capsys, good_npz):
    empty = tmp_path / "empty.npz"
    with np.load(good_npz) as z:
        arrays = {k: z[k] for k in z.files}
    for k in ("t", "x", "v", "alive"):
        arrays[k] = arrays[k][:0]
    np.savez(empty, **arrays)
    with read_trajectory(empty) as data:
        assert len(data) == 0  # a valid file: the writers write it when a run is closed before any frame
    video = tmp_path / "v.mp4"
    capsys.readouterr()
    status = main(["render", str(empty), "--out", str(video)])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    claims = [line for line in captured.out.splitlines() if line.startswith("wrote") and str(video) in line]
    assert not (claims and not video.exists()), (status, captured.out, captured.err)
    if status == 0:
        assert video.is_file()
    else:
        assert status == 2 and len(error_lines(captured.err)) == 1


FAR = """
[simulation]
dt = 0.01
steps = 5
position_limit = 1e30

[[particles]]
position = [[1e17, 1e17, 1e17], [1e17, 1e17, 1e17]]

[output]
every = 5

[render]
width = 32
height = 24
renderer = "software"
"""


@pytest.mark.parametrize("command", ["run", "render"])
def test_particles_far_from_the_origin_render_or_fail_with_one_line(tmp_path, capsys, command):
    scene, dump, video = write_scene(tmp_path, FAR, "far.toml"), tmp_path / "far.npz", tmp_path / "far.mp4"
    if command == "render":
        assert main(["run", str(scene), "--dump", str(dump), "--quiet"]) == 0  # a valid scene and trajectory
        args = ["render", str(dump), "--out", str(video), "--quiet"]
    else:
        args = ["run", str(scene), "--out", str(video), "--quiet"]
    capsys.readouterr()
    status = main(args)
    err = capsys.readouterr().err
    assert status == 0 and video.is_file() or status == 2 and len(error_lines(err)) == 1, err


# -- 7. Python API misuse -----------------------------------------------------------------------


def small_scene(steps: int = 10, precision: str = "f32") -> Scene:
    scene = Scene.create(dt=1e-3, steps=steps, precision=precision)
    scene = scene.add_particles(position=[[0, 1, 0], [1, 1, 0]])
    scene = scene.add_force("drag", kd=0.2)
    return scene.add_collider("plane")


@pytest.fixture(scope="module")
def sim():
    return Simulation(small_scene())


@pytest.mark.parametrize("every", [-1, 0, 1.5, True])
def test_run_with_a_bad_every_raises_value_error_at_once(sim, every):
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="every"):
        sim.run(steps=5, every=every)
    assert time.perf_counter() - t0 < 5
    assert sim.step_count == 0


@pytest.mark.parametrize("count", [-3, 2.0, "4"])
def test_step_with_a_bad_count_raises_value_error(sim, count):
    with pytest.raises(ValueError, match="count"):
        sim.step(count)
    assert sim.step_count == 0


@pytest.mark.parametrize("path, value", [
    ("forces.9.kd", 1), ("forces.0.nope", 1), ("forces.0.kd", "abc"), ("colliders.0.normal", [0, 0, 0]),
    ("nothing", 1), ("forces.0.kd", float("nan")), ("forces.0.kd", -1.0), ("forces.0.kd.0", 1.0),
])
def test_set_param_misuse_raises_parameter_error_naming_the_path(sim, path, value):
    with pytest.raises(ParameterError) as info:
        sim.set_param(path, value)
    assert path.split(".")[0] in str(info.value)
    if len(path.split(".")) >= 3:
        assert ".".join(path.split(".")[:3]) in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("path, value", [("forces.0.kd", "abc"), ("forces.0.kd", -1.0),
                                         ("colliders.0.normal", [0, 0, 0]), ("colliders.0.restitution", 2.0)])
def test_set_param_says_what_is_wrong_with_the_value(sim, path, value):
    with pytest.raises(ParameterError) as info:
        sim.set_param(path, value)
    assert "validation error" not in str(info.value)
    assert str(value) in str(info.value) or "must" in str(info.value) or "should" in str(info.value)


@pytest.mark.parametrize("path", [None, 3])
def test_set_param_with_a_path_that_is_not_text_is_a_parameter_error(sim, path):
    with pytest.raises(ParameterError):
        sim.set_param(path, 1.0)


def test_set_param_still_works_after_refusals(sim):
    sim.set_param("forces.0.kd", 0.5)
    assert sim.forces[0].params.kd == 0.5


def test_tiny_dt_warns_and_bad_dt_refuses():
    sim64 = Simulation(small_scene(precision="f64"))
    try:
        with pytest.warns(UserWarning, match="dt = 1e-50"):
            sim64.set_dt(1e-50)
        assert sim64.dt == sim64.system.dt == 1e-50
        sim64.set_dt(1e-3)
        for bad in (0.0, -1e-3, float("inf"), float("nan"), "1e-3", True, None):
            with pytest.raises(ParameterError, match="dt"):
                sim64.set_dt(bad)
        assert sim64.dt == sim64.system.dt == 1e-3
    finally:
        sim64.close()


def test_dt_below_the_f32_range_is_a_parameter_error_and_changes_nothing(sim):
    with pytest.raises(ParameterError, match="simulation.dt"):
        sim.set_dt(1e-50)
    assert sim.dt == sim.system.dt == 1e-3


def test_untunable_simulation_refuses_set_param_and_set_dt():
    frozen = Simulation(small_scene(), tunable=False)
    try:
        with pytest.raises(ParameterError, match="tunable"):
            frozen.set_param("forces.0.kd", 0.5)
        with pytest.raises(ParameterError, match="tunable"):
            frozen.set_dt(1e-4)
        frozen.step(3)
        assert frozen.step_count == 3
    finally:
        frozen.close()


CLOSED_CHILD = """
import sys
from taichi_particles.scene import Scene, load_scene
from taichi_particles.engine.simulation import Simulation

scene = Scene.create(dt=1e-3, steps=10).add_particles(position=[[0, 1, 0], [1, 1, 0]])
sim = Simulation(scene)
sim.step(2)
sim.close()
for call in (lambda: sim.step(), lambda: sim.run(steps=3), lambda: sim.snapshot(), lambda: sim.reset(),
             lambda: sim.set_param("forces.0.g", [0, 0, 0]), lambda: sim.set_dt(1e-4)):
    try:
        call()
    except RuntimeError as err:
        print("refused:", err)
    else:
        print("accepted")
        sys.exit(1)
other = Simulation(scene)  # a new one still works in the same process
other.step(3)
print("new simulation at step", other.step_count)
"""


def test_closed_simulation_refuses_calls_without_crashing(tmp_path):
    done = subprocess.run([sys.executable, "-c", CLOSED_CHILD], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120, env=subprocess_env())
    assert done.returncode == 0, (done.returncode, done.stdout, done.stderr[-2000:])
    assert done.stdout.count("refused: this Simulation is closed") == 6
    assert "new simulation at step 3" in done.stdout


# -- 8. arch = "gpu" without a GPU ------------------------------------------------------------


def test_gpu_arch_without_a_gpu_falls_back_or_refuses_with_one_line(tmp_path):
    scene = write_scene(tmp_path, scene_text(10, 20, 5).replace("steps = 20", 'steps = 20\narch = "gpu"'))
    out = tmp_path / "t.npz"
    done = subprocess.run([sys.executable, "-m", "taichi_particles", "run", str(scene), "--dump", str(out), "--quiet"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120, env=subprocess_env())
    assert done.returncode >= 0, f"killed by signal {-done.returncode}: {done.stderr[-2000:]}"
    assert "Traceback" not in done.stderr
    lines = error_lines(done.stderr)
    if done.returncode == 0:
        assert len([line for line in lines if "gpu" in line.lower() and "cpu" in line.lower()]) == 1, done.stderr
        with read_trajectory(out) as data:
            assert np.array_equal(data.t, np.arange(0, 21, 5) * 1e-3)
    else:
        assert done.returncode == 2 and len(lines) == 1 and "gpu" in lines[0], done.stderr
