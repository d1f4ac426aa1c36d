"""taichi_particles.io: trajectory files (.npz, streamed .h5), atomic outputs, checks, signals."""
import errno
import os
import signal
import time
import tracemalloc

import h5py
import numpy as np
import pytest

from taichi_particles import read_trajectory
from taichi_particles.errors import OutputPathError, TrajectoryError
from taichi_particles.io import (
    H5Writer,
    Interrupted,
    OutputError,
    atomic_output,
    check_output,
    interruptible,
    open_writer,
    shielded,
)
from taichi_particles.render import FrameWriter

N = 6
SUFFIXES = ["npz", "h5"]


def static(n=N):
    return {"color": np.linspace(0, 1, 3 * n, dtype=np.float32).reshape(n, 3),
            "radius": np.full(n, 0.05, np.float32), "springs": np.array([[0, 1], [1, 2]], np.int64),
            "ground": np.array([0.0]), "render": '{"fps": 30, "width": 64}'}


def frame(k, n=N, seed=0):
    rng = np.random.default_rng(1000 * seed + k)
    return {"x": rng.standard_normal((n, 3)).astype(np.float32), "v": rng.standard_normal((n, 3)).astype(np.float32),
            "alive": rng.random(n) > 0.3, "age": np.full(n, 0.1 * k, np.float32)}


def write(path, count, seed=0, **kw):
    with open_writer(path, static(), **kw) as w:
        for k in range(count):
            w.add(0.01 * k, frame(k, seed=seed))
    return path


def leftovers(folder, keep):
    """Files in the folder other than `keep` (temporary files a write left behind)."""
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


def one_line(err) -> str:
    text = str(err.value)
    assert "\n" not in text and text
    return text


# --- writers and reader ----------------------------------------------------------------------------

def test_npz_and_h5_writers_give_bit_identical_arrays(tmp_path):
    a = read_trajectory(write(tmp_path / "a.npz", 7))
    with read_trajectory(write(tmp_path / "b.h5", 7)) as b:
        assert len(a) == len(b) == 7 and a.frame_keys == b.frame_keys == ("x", "v", "alive", "age")
        da, db = a.as_dict(), b.as_dict()
        assert sorted(da) == sorted(db) == sorted(["t", "x", "v", "alive", "age", *static()])
        for key in da:
            assert da[key].dtype == db[key].dtype and da[key].shape == db[key].shape, key
            assert da[key].tobytes() == db[key].tobytes(), key
        assert str(db["render"]) == static()["render"]
        expect = frame(4)
        for got in (a.frame(4), b.frame(4), list(b.frames())[4], b.frame(-3)):
            assert all(np.array_equal(got[k], expect[k]) for k in expect)
        assert np.array_equal(b.stacked("x")[2], frame(2)["x"]) and b.t[3] == 0.03


def test_per_frame_color_and_an_empty_trajectory_round_trip(tmp_path):
    s = {k: v for k, v in static().items() if k != "color"}
    for suffix in SUFFIXES:
        with open_writer(tmp_path / f"c.{suffix}", s) as w:
            for k in range(3):
                w.add(0.1 * k, {**frame(k), "color": np.full((N, 3), k / 3, np.float32)})
        with read_trajectory(tmp_path / f"c.{suffix}") as data:
            assert "color" in data.frame_keys and "color" not in data.static
            assert data.as_dict()["color"].shape == (3, N, 3) and data.frame(2)["color"][0, 0] == np.float32(2 / 3)
        assert open_writer(tmp_path / f"e.{suffix}", static()).close() == tmp_path / f"e.{suffix}"
        with read_trajectory(tmp_path / f"e.{suffix}") as empty:
            assert len(empty) == 0 and empty.n == N and list(empty.frames()) == []


def test_old_npz_from_trajectory_save_still_reads(tmp_path):
    """The layout trajectory.Trajectory.save wrote (no frame_keys; x, v, alive per frame)."""
    path = tmp_path / "old.npz"
    frames = [frame(k) for k in range(4)]
    s = static()
    np.savez_compressed(path, t=np.asarray([0.0, 0.1, 0.2, 0.3]), x=np.stack([f["x"] for f in frames]),
                        v=np.stack([f["v"] for f in frames]), alive=np.stack([f["alive"] for f in frames]),
                        color=s["color"], radius=s["radius"], springs=s["springs"], ground=s["ground"],
                        render=np.asarray(s["render"]))
    data = read_trajectory(path)
    assert data.frame_keys == ("x", "v", "alive") and len(data) == 4 and data.n == N
    d = data.as_dict()
    with np.load(path) as z:  # what trajectory.load_trajectory returned
        assert sorted(d) == sorted(z.files)
        assert all(np.array_equal(d[k], z[k]) for k in z.files)
    assert np.array_equal(data.frame(2)["x"], frames[2]["x"])


@pytest.mark.parametrize("suffix", SUFFIXES)
@pytest.mark.parametrize("stop", [KeyboardInterrupt, lambda: Interrupted(signal.SIGTERM)])
def test_interrupted_writer_keeps_frames_so_far(tmp_path, suffix, stop):
    path = tmp_path / f"traj.{suffix}"
    with pytest.raises(BaseException) as err:
        with open_writer(path, static()) as w:
            for k in range(10):
                if k == 5:
                    raise stop()
                w.add(0.01 * k, frame(k))
    assert isinstance(err.value, (KeyboardInterrupt, Interrupted))
    with read_trajectory(path) as data:
        assert len(data) == 5 and np.allclose(data.t, 0.01 * np.arange(5))
        assert np.array_equal(data.frame(4)["x"], frame(4)["x"])
    assert leftovers(tmp_path, {path.name}) == []


def test_h5_add_interrupted_half_way_is_trimmed_at_close(tmp_path, monkeypatch):
    """A signal between writing x and v of frame 5: close() keeps frames 0-4, all arrays agreeing."""
    path = tmp_path / "traj.h5"
    real, calls = h5py.Dataset.__setitem__, []

    def flaky(ds, index, value):
        calls.append(ds.name)
        if ds.name == "/v" and index == 5:
            raise KeyboardInterrupt
        real(ds, index, value)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", flaky)
    with pytest.raises(KeyboardInterrupt):
        write(path, 10)
    monkeypatch.undo()
    assert "/x" in calls
    with read_trajectory(path) as data:
        assert len(data) == 5 and data.stacked("x").shape == (5, N, 3) and data.stacked("age").shape == (5, N)


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_disk_full_raises_output_error_and_keeps_earlier_file(tmp_path, monkeypatch, suffix):
    path = write(tmp_path / f"traj.{suffix}", 3, seed=1)
    before = path.read_bytes()
    if suffix == "npz":
        def full(fh, **arrays):
            fh.write(b"PK\x03\x04 half a zip")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        monkeypatch.setattr(np, "savez_compressed", full)
    else:
        real = h5py.Dataset.__setitem__

        def full(ds, index, value):
            if ds.name == "/x" and index == 3:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            real(ds, index, value)
        monkeypatch.setattr(h5py.Dataset, "__setitem__", full)
    with pytest.raises(OutputError) as err:
        write(path, 8, seed=2)
    text = one_line(err)
    assert text == f"cannot write {path}: No space left on device (nothing replaced the earlier file)"
    assert path.read_bytes() == before
    assert leftovers(tmp_path, {path.name}) == []


class SmallDisk:
    """A file on a disk with `room` bytes: a write past that raises ENOSPC, as the OS does."""

    def __init__(self, path, room):
        self.raw, self.room = open(path, "x+b"), room

    def write(self, data):
        if self.raw.tell() + memoryview(data).nbytes > self.room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self.raw.write(data)

    def __getattr__(self, name):
        return getattr(self.raw, name)


def test_h5_disk_full_under_hdf5_is_a_clean_output_error(tmp_path, monkeypatch):
    """The disk fills while HDF5 itself writes (chunks, metadata): HDF5 must not see it
    (HDF5 2.0 can crash the process after a failed write); the run gets an OutputError."""
    from taichi_particles.io import hdf5

    path = write(tmp_path / "traj.h5", 2, seed=1)
    before = path.read_bytes()
    monkeypatch.setattr(hdf5, "_open_bytes", lambda p: SmallDisk(p, room=len(before) + 4000))
    with pytest.raises(OutputError) as err:
        with open_writer(path, static()) as w:
            for k in range(1000):
                w.add(0.01 * k, frame(k % 5))
    assert 2 < w.frames < 1000
    assert one_line(err) == f"cannot write {path}: No space left on device (nothing replaced the earlier file)"
    assert path.read_bytes() == before and leftovers(tmp_path, {path.name}) == []


@pytest.mark.parametrize("sig,expect", [(signal.SIGTERM, Interrupted), (signal.SIGINT, KeyboardInterrupt)])
def test_signal_during_an_hdf5_write_waits_for_the_frame(tmp_path, monkeypatch, sig, expect):
    """A signal while HDF5 is inside the file driver's callback (SIGTERM under interruptible(),
    a plain Ctrl-C without): handled after add() returns, so frame 3 is whole and the file
    closes with frames 0-3. (Raised inside the callback, HDF5 would fail, and can crash.)"""
    from contextlib import nullcontext

    from taichi_particles.io import hdf5

    armed = []

    class Signalling(SmallDisk):
        def write(self, data):
            if armed and not armed[0]:
                armed[0] = True
                os.kill(os.getpid(), sig)
                _wait_for_signal(0.02)
            return super().write(data)

    monkeypatch.setattr(hdf5, "_open_bytes", lambda p: Signalling(p, room=1 << 30))
    path = tmp_path / "traj.h5"
    with pytest.raises(expect):
        with interruptible() if sig == signal.SIGTERM else nullcontext(), open_writer(path, static()) as w:
            for k in range(10):
                if k == 3:
                    armed.append(False)
                w.add(0.01 * k, frame(k))
    assert armed == [True]
    with read_trajectory(path) as data:
        assert len(data) == 4 and np.array_equal(data.frame(3)["x"], frame(3)["x"])


def test_delayed_write_error_at_fsync_is_an_output_error(tmp_path, monkeypatch):
    target = tmp_path / "new.npz"

    def eio(fd):
        raise OSError(errno.EIO, os.strerror(errno.EIO))
    monkeypatch.setattr(os, "fsync", eio)
    with pytest.raises(OutputError, match=r"new\.npz: Input/output error \(no file was written\)"):
        with atomic_output(target) as tmp:
            tmp.write_bytes(b"data")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_two_writers_to_one_target_both_finish(tmp_path, suffix):
    path = tmp_path / f"traj.{suffix}"
    first, second = open_writer(path, static()), open_writer(path, static())
    for k in range(6):
        first.add(0.01 * k, frame(k, seed=1))
        second.add(0.01 * k, frame(k, seed=2))
    assert first.close() == path and second.close() == path
    assert first.close() == path  # idempotent
    with read_trajectory(path) as data:  # complete, and the last one closed wins
        assert len(data) == 6 and np.array_equal(data.stacked("x")[5], frame(5, seed=2)["x"])
    assert leftovers(tmp_path, {path.name}) == []


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_abort_leaves_nothing(tmp_path, suffix):
    w = open_writer(tmp_path / f"traj.{suffix}", static())
    w.add(0.0, frame(0))
    w.abort()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(RuntimeError, match="aborted"):
        w.add(0.1, frame(1))


def test_writer_refuses_frames_that_do_not_fit(tmp_path):
    w = open_writer(tmp_path / "t.npz", static())
    bad = frame(0)
    bad["x"] = bad["x"][:4]
    with pytest.raises(ValueError, match="v has shape"):
        w.add(0.0, bad)
    w.add(0.0, frame(0))
    with pytest.raises(ValueError, match="arrays"):
        w.add(0.1, {k: v for k, v in frame(1).items() if k != "age"})
    with pytest.raises(ValueError, match="suffix '.txt'"):
        open_writer(tmp_path / "t.txt", static())


# --- read_trajectory refusals ----------------------------------------------------------------------

def _truncated(p):
    good = write(p.with_name("good.npz"), 3).read_bytes()
    p.write_bytes(good[: len(good) // 2])


def _npz_with(p, **changes):
    d = read_trajectory(write(p.with_name("good.npz"), 3)).as_dict()
    np.savez(p, **{**d, **changes})


def _h5_missing(p):
    with h5py.File(p, "w") as f:
        f["t"] = np.zeros(2)
        f["color"] = np.zeros((2, 3))


REFUSALS = {
    "missing.npz": (None, "no such file"),
    "cut.npz": (_truncated, "not a readable trajectory (damaged or truncated .npz"),
    "one.npy": (lambda p: np.save(p, np.zeros(3)), "a single .npy array"),
    "notes.txt": (lambda p: p.write_text("x y z\n1 2 3\n"), "neither an .npz nor an HDF5 file"),
    "objects.npz": (lambda p: _npz_with(p, render=np.array([{"a": 1}], dtype=object)), "Python objects"),
    "color.npz": (lambda p: _npz_with(p, color=np.zeros((5, 3), np.float32)),
                  f"color has shape (5, 3) for {N} particles, expected ({N}, 3)"),
    "radius.npz": (lambda p: _npz_with(p, radius=np.zeros(2, np.float32)), "radius has shape (2,)"),
    "spring.npz": (lambda p: _npz_with(p, springs=np.array([[0, N]])), f"springs refer to particle {N}"),
    "negative.npz": (lambda p: _npz_with(p, springs=np.array([[-1, 0]])), "springs refer to particle -1"),
    "springs3.npz": (lambda p: _npz_with(p, springs=np.zeros((2, 3), int)), "expected (count, 2) integers"),
    "times.npz": (lambda p: _npz_with(p, t=np.zeros(2)), "t has shape (2,) for 3 frames"),
    "flat.npz": (lambda p: _npz_with(p, x=np.zeros((3, N))), "x has shape (3, 6)"),
    "alive.npz": (lambda p: _npz_with(p, alive=np.ones((3, N + 1), bool)), "alive has shape (3, 7)"),
    "nox.npz": (lambda p: np.savez(p, t=np.zeros(1), color=np.zeros((1, 3))), "missing x, v, alive, radius, springs"),
    "empty.h5": (_h5_missing, "not a readable trajectory (missing x, v, alive, radius, springs)"),
}


@pytest.mark.parametrize("name", sorted(REFUSALS))
def test_read_trajectory_refuses_with_one_line(tmp_path, name):
    make, expect = REFUSALS[name]
    path = tmp_path / name
    if make:
        make(path)
    with pytest.raises(TrajectoryError) as err:
        read_trajectory(path)
    text = one_line(err)
    assert err.value.file == str(path) and err.value.path == ()
    assert expect in text and "pickle" not in text


# --- check_output ----------------------------------------------------------------------------------

def test_check_output_accepts_and_creates_parents(tmp_path):
    assert check_output(tmp_path / "a" / "b" / "t.h5", "trajectory") == tmp_path / "a" / "b" / "t.h5"
    assert (tmp_path / "a" / "b").is_dir() and list((tmp_path / "a" / "b").iterdir()) == []
    assert check_output(tmp_path / "v.GIF", "video") and check_output(tmp_path / "frames", "frames")


def _file(d, name="taken.txt"):
    (d / name).write_text("x")
    return d / name


def _dir(d):
    (d / "t.npz").mkdir()
    return d / "t.npz"


CHECKS = {
    "suffix": (lambda d: (d / "o" / "traj.txt", "trajectory"), "suffix '.txt' is not one of .npz, .h5, .hdf5"),
    "video suffix": (lambda d: (d / "movie", "video"), "no suffix is not one of .mp4, .gif"),
    "folder as target": (lambda d: (_dir(d), "trajectory"), "an existing folder"),
    "file as frames": (lambda d: (_file(d), "frames"), "an existing file, not a folder"),
    "under a file": (lambda d: (_file(d) / "sub" / "out.npz", "trajectory"), "taken.txt is a file, not a folder"),
    "read-only /sys": (lambda d: ("/sys/out.npz", "trajectory"), "Permission denied"),
    "under /proc": (lambda d: ("/proc/taichi-particles-test/out.mp4", "video"), "No such file or directory"),
}


@pytest.mark.parametrize("case", sorted(CHECKS))
def test_check_output_refuses_with_one_line(tmp_path, case):
    make, expect = CHECKS[case]
    path, kind = make(tmp_path)
    with pytest.raises(OutputPathError) as err:
        check_output(path, kind, where="scene.toml", key=("output", kind))
    text = one_line(err)
    assert expect in text and str(path) in text
    assert err.value.file == "scene.toml" and err.value.path == ("output", kind)


def test_check_output_tries_a_write_even_as_root(tmp_path, monkeypatch):
    import tempfile

    def denied(**kw):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))
    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(OutputPathError, match=f"cannot write trajectory {tmp_path}/t.npz: Permission denied"):
        check_output(tmp_path / "t.npz", "trajectory")


# --- FrameWriter -----------------------------------------------------------------------------------

def picture(i):
    f = np.full((32, 48, 3), 20, np.uint8)
    f[5:15, 2 + 4 * i: 10 + 4 * i] = 250
    return f


class FailingWriter:
    """Stands in for imageio's writer: writes bytes to the temporary file, then fails."""

    def __init__(self, uri, fail_at=None, close_error=None, **kw):
        self.uri, self.fail_at, self.close_error, self.n = uri, fail_at, close_error, 0

    def append_data(self, im):
        if self.n == self.fail_at:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        with open(self.uri, "ab") as fh:
            fh.write(b"\0\0\0\x10mdatxxxxxxxx")
        self.n += 1

    def close(self):
        if self.close_error:
            raise self.close_error


@pytest.mark.parametrize("how", ["append", "close", "no index"])
def test_frame_writer_failure_is_output_error_and_leaves_no_file(tmp_path, monkeypatch, how):
    import imageio.v2 as iio

    options = {"append": {"fail_at": 2}, "close": {"close_error": OSError(errno.EIO, "Input/output error")},
               "no index": {}}[how]
    monkeypatch.setattr(iio, "get_writer", lambda uri, **kw: FailingWriter(uri, **options))
    with pytest.raises(OutputError) as err:
        with FrameWriter(tmp_path / "out.mp4") as w:
            for i in range(4):
                w.write(picture(i))
    text = one_line(err)
    assert text.startswith(f"cannot write {tmp_path / 'out.mp4'}: ") and "(no file was written)" in text
    assert {"append": "No space left", "close": "Input/output", "no index": "no moov index box"}[how] in text
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", ["mp4", "gif"])
def test_interrupted_video_is_finished_and_replaces_the_earlier_file(tmp_path, suffix):
    import imageio.v2 as iio

    path = tmp_path / f"out.{suffix}"
    path.write_bytes(b"an earlier video")
    with pytest.raises(KeyboardInterrupt):
        with FrameWriter(path, fps=10) as w:
            for i in range(8):
                if i == 5:
                    raise KeyboardInterrupt
                w.write(picture(i))
    assert len(iio.mimread(path)) == 5
    assert leftovers(tmp_path, {path.name}) == []


def test_png_frames_are_written_whole(tmp_path, monkeypatch):
    import pathlib

    import imageio.v2 as iio

    real = pathlib.Path.write_bytes
    with FrameWriter(tmp_path / "frames") as w:
        w.write(picture(0))

        def full(path, data):
            real(path, data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        monkeypatch.setattr(pathlib.Path, "write_bytes", full)
        with pytest.raises(OutputError, match="frame_00001.png: No space left on device"):
            w.write(picture(1))
    monkeypatch.undo()
    assert sorted(p.name for p in (tmp_path / "frames").iterdir()) == ["frame_00000.png"]
    assert np.array_equal(iio.imread(tmp_path / "frames" / "frame_00000.png"), picture(0))


# --- signals ---------------------------------------------------------------------------------------

def _wait_for_signal(seconds=2.0):
    """Sleep in small steps: the signal handler runs between them."""
    for _ in range(int(seconds / 0.01)):
        time.sleep(0.01)


@pytest.mark.parametrize("sig,status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_inside_interruptible_is_interrupted(sig, status):
    before = signal.getsignal(sig)
    with pytest.raises(Interrupted) as err:
        with interruptible():
            os.kill(os.getpid(), sig)
            _wait_for_signal()
    assert err.value.status == status and err.value.signal_name == signal.Signals(sig).name
    assert signal.getsignal(sig) is before


def test_shielded_holds_the_signal_until_the_block_ends():
    done = []
    with pytest.raises(Interrupted) as err:
        with interruptible():
            with shielded():
                os.kill(os.getpid(), signal.SIGTERM)
                _wait_for_signal(0.05)
                done.append("frame finished")
    assert done == ["frame finished"] and err.value.status == 143
    with pytest.raises(KeyboardInterrupt):  # without interruptible(): Ctrl-C as Python handles it
        with shielded(strict=True):
            os.kill(os.getpid(), signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)
            _wait_for_signal(0.05)
            done.append("strict: both held")
    assert done[-1] == "strict: both held"


def test_a_second_signal_breaks_through_a_shield():
    with pytest.raises(Interrupted):
        with interruptible(), shielded():
            os.kill(os.getpid(), signal.SIGTERM)
            _wait_for_signal(0.05)
            os.kill(os.getpid(), signal.SIGINT)
            _wait_for_signal(2.0)
            pytest.fail("the second signal should have stopped the block")


CHILD = """
import itertools, sys, time
import numpy as np
from taichi_particles.io import Interrupted, interruptible, open_writer
from taichi_particles.render import FrameWriter
sys.path.insert(0, sys.argv[2])
from test_io import frame, picture, static
try:
    with interruptible(), open_writer(sys.argv[1] + "/traj.h5", static()) as traj, \\
            FrameWriter(sys.argv[1] + "/movie.mp4", fps=10) as movie:
        for k in itertools.count():
            traj.add(0.01 * k, frame(k % 5))
            movie.write(picture(k % 8))
            if k == 4:
                print("ready", flush=True)
            time.sleep(0.005)
except Interrupted as stop:
    print(traj.frames, movie.frame_count, flush=True)
    sys.exit(stop.status)
"""


def test_sigterm_to_a_writing_process_leaves_whole_files(tmp_path):
    """A real SIGTERM to a process writing an .h5 and an .mp4: exit status 143, both files whole."""
    import subprocess
    import sys

    import imageio.v2 as iio

    child = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path), os.path.dirname(__file__)],
                             stdout=subprocess.PIPE, text=True)
    for line in child.stdout:  # Taichi prints a banner first
        if line.strip() == "ready":
            break
    time.sleep(0.1)
    child.send_signal(signal.SIGTERM)
    out, _ = child.communicate(timeout=60)
    assert child.returncode == 143
    frames, pictures = map(int, out.split())
    assert frames >= 5 and pictures in (frames, frames - 1)
    with read_trajectory(tmp_path / "traj.h5") as data:
        assert len(data) == frames
    reader = iio.get_reader(tmp_path / "movie.mp4")
    try:
        assert reader.count_frames() == pictures
    finally:
        reader.close()
    assert leftovers(tmp_path, {"traj.h5", "movie.mp4"}) == []


# --- memory ----------------------------------------------------------------------------------------

def test_h5_writer_memory_stays_flat(tmp_path):
    """200 frames of 100k particles (~500 MB of data): Python-side memory stays about one frame."""
    n, count = 100_000, 200
    rng = np.random.default_rng(0)
    f = {"x": rng.random((n, 3), np.float32), "v": rng.random((n, 3), np.float32), "alive": np.ones(n, bool)}
    one = sum(a.nbytes for a in f.values())
    s = {"color": np.ones((n, 3), np.float32), "radius": np.full(n, 0.01, np.float32),
         "springs": np.zeros((0, 2), np.int64), "render": "{}"}
    tracemalloc.start()
    try:
        probe = np.zeros(one // 8)  # tracemalloc sees numpy's buffers, so the check below can fail
        assert tracemalloc.get_traced_memory()[0] >= probe.nbytes
        del probe
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        with H5Writer(tmp_path / "big.h5", s) as w:
            for k in range(count):
                f["x"][0, 0] = k
                w.add(k * 0.01, f)
        write_peak = tracemalloc.get_traced_memory()[1] - base
        tracemalloc.reset_peak()
        with read_trajectory(tmp_path / "big.h5") as data:
            assert len(data) == count
            last = [fr["x"][0, 0] for fr in data.frames()]
        read_peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert last == list(range(count))
    assert write_peak < one + 20e6, write_peak
    assert read_peak < 2 * one + 20e6, read_peak  # the static arrays (color, radius) are loaded: ~1.6 MB
