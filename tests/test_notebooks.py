"""Notebooks: every *.ipynb in the repository runs in a fresh kernel (nbclient) without a cell error
and shows what it should (a still, plots, videos, one progress bar in its final state); each
assignment notebook's starter cell is its .py / .toml starter, its checker cell says NOT DONE YET
as stored and PASSED with the reference solution swapped in. Then, without a kernel: the display
formatters' PNG and mp4 bytes decode, show() and plot() return what displays, bad input fails."""
import base64
import os
import re
import sys
import types
from pathlib import Path

import imageio.v3 as iio
import nbformat
import numpy as np
import pytest

ROOT = Path(__file__).parent.parent
SOLUTIONS = Path(__file__).parent / "assignment_solutions"
CELL_TIMEOUT = 240  # [s] per cell, on a busy 2-core machine
SKIP = {"node_modules", "site", "build", "dist", "out"}


def notebooks() -> list[Path]:
    """Every notebook under the repository, outside hidden, build and output folders."""
    found = []
    for folder, subfolders, files in os.walk(ROOT):
        subfolders[:] = sorted(d for d in subfolders if not d.startswith(".") and d not in SKIP
                               and not d.endswith(".egg-info"))
        found += [Path(folder) / f for f in sorted(files) if f.endswith(".ipynb")]
    return found


NOTEBOOKS = notebooks()
ASSIGNMENTS = {  # notebook: (its starter file, the reference solution in tests/assignment_solutions)
    "force": ("my_force.py", "stiffening_chain.py"),
    "planet": ("my_gravity.py", "planet_gravity.py"),
    "integrator": ("my_integrator.py", "leapfrog.py"),
    "cloth": ("my_cloth.toml", "my_cloth.toml"),
}


def run(nb, folder: Path, monkeypatch, then=()):
    """Execute the notebook in place in `folder` with this checkout's package first on the path; then,
    in the same kernel, the cells `then` (appended to it), as a student re-running edited cells."""
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    monkeypatch.setenv("PATH", os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))  # the
    # python3 kernel runs `python`: this interpreter
    client = NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(folder)}})
    client.reset_execution_trackers()
    try:
        with client.setup_kernel():
            client.wait_for_reply(client.kc.kernel_info())
            stored = len(nb.cells)
            nb.cells += list(then)
            for index, cell in enumerate(nb.cells):
                client.execute_cell(cell, index)
    except CellExecutionError as err:
        pytest.fail(f"a cell failed:\n{str(err)[-3000:]}")
    return nb.cells[:stored], nb.cells[stored:]


def tagged(nb, tag: str) -> list:
    return [c for c in nb.cells if tag in c.get("metadata", {}).get("tags", [])]


def stdout(cell) -> str:
    return "".join(o.get("text", "") for o in cell.outputs if o.output_type == "stream" and o.name == "stdout")


def data_of(cell, mime: str) -> list:
    return [o.data[mime] for o in cell.outputs if o.output_type in ("display_data", "execute_result")
            and mime in o.get("data", {})]


def decode_png(text: str) -> np.ndarray:
    return iio.imread(base64.b64decode(text), extension=".png")


def mp4_frames(html: str) -> np.ndarray:
    """The frames (F, H, W, 3) of the base64 mp4 inside an HTML <video>."""
    found = re.search(r'<video[^>]*>\s*<source src="data:video/mp4;base64,([A-Za-z0-9+/=]+)"', html)
    assert found, html[:300]
    return np.stack(list(iio.imiter(base64.b64decode(found.group(1)), extension=".mp4")))


def starter_text(nb) -> str:
    (cell,) = tagged(nb, "starter")
    return cell.source


# -- every notebook runs --------------------------------------------------------------------------
def test_the_notebooks_are_found_and_stored_without_outputs():
    names = {p.relative_to(ROOT).as_posix() for p in NOTEBOOKS}
    assert {"docs/notebooks/first_30_minutes.ipynb", *(f"docs/assignments/{a}/{a}.ipynb" for a in ASSIGNMENTS)} <= names
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert code and all(not c.outputs and c.execution_count is None for c in code), path


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_notebook_runs(path, monkeypatch):
    """As stored; an assignment's then gets its reference solution in a new starter cell and its checker
    cell again, in the same kernel: NOT DONE YET as stored, then PASSED (the checker really checks)."""
    nb = nbformat.read(path, as_version=4)
    name = path.stem
    then = solution_cells(nb, name) if name in ASSIGNMENTS else []
    cells, after = run(nb, path.parent, monkeypatch, then)
    for cell in cells + after:
        for out in cell.get("outputs", []):
            assert out.output_type != "error", (cell.source, out)
            if out.output_type == "stream" and out.name == "stderr":  # no traceback, no rich warning, no Taichi log
                assert not re.search(r"Traceback|ipywidgets|Error|\[I ", out.text), out.text
    if name == "first_30_minutes":
        nb.cells = cells
        check_tutorial(nb)
    elif name in ASSIGNMENTS:
        (checker,) = [c for c in cells if "checker" in c.metadata.get("tags", [])]
        text = stdout(checker)
        assert "NOT DONE YET" in text and "FAIL" in text and "PASSED" not in text, text
        text = stdout(after[-1])
        assert "PASSED: every check passes" in text and "FAIL " not in text and "NOT DONE" not in text, text


def solution_cells(nb, name: str) -> list:
    """A starter cell holding the reference solution, then the checker cell again."""
    solution = (SOLUTIONS / ASSIGNMENTS[name][1]).read_text()
    (checker,) = tagged(nb, "checker")
    source = f'scene_toml = """\\\n{solution}"""' if name == "cloth" else solution
    return [nbformat.v4.new_code_cell(source), nbformat.v4.new_code_cell(checker.source)]


def check_tutorial(nb):
    (still,) = tagged(nb, "still")
    (image,) = data_of(still, "image/png")
    picture = decode_png(image)
    assert picture.shape == (288, 512, 3)
    ball = (picture[..., 0] > 120) & (picture[..., 2] < 90)  # the orange ball, lit: red high, blue low
    assert ball.sum() > 50, ball.sum()
    plots = tagged(nb, "plot")
    assert len(plots) == 2
    for cell in plots:
        (figure,) = data_of(cell, "image/png")
        assert decode_png(figure).shape[0] > 300 and len(np.unique(decode_png(figure))) > 10
    videos = tagged(nb, "video")
    assert len(videos) == 3
    for cell in videos:
        (html,) = data_of(cell, "text/html")
        frames = mp4_frames(html)
        assert frames.shape[1:] == (288, 512, 3) and 20 <= len(frames) <= 90, frames.shape
        assert frames[0].std() > 1 and not np.array_equal(frames[0], frames[-1])  # something is drawn, and moves
        (text,) = data_of(cell, "text/plain")
        assert text.startswith("Trajectory: ") and len(text) < 200, text  # one line, not the arrays
    (film,) = tagged(nb, "film")
    bars = [t for t in data_of(film, "text/plain") if "steps" in t]
    assert len(bars) == 1, bars  # one output, updated in place: its final state
    done = re.search(r"(\d+)/(\d+) steps", bars[0])
    assert done and done.group(1) == done.group(2) == "500", bars[0]
    (video,) = [h for h in data_of(film, "text/html") if "<video" in h]
    assert len(mp4_frames(video)) == 16  # 0.5 s at 30 fps, and the first frame
    assert "wrote 16 frames" in stdout(film)


# -- assignments: the starters are the files, the checkers check ----------------------------------
@pytest.mark.parametrize("name", ASSIGNMENTS)
def test_assignment_starter_cell_is_the_starter_file(name):
    nb = nbformat.read(ROOT / "docs" / "assignments" / name / f"{name}.ipynb", as_version=4)
    text = (ROOT / "docs" / "assignments" / name / ASSIGNMENTS[name][0]).read_text()
    cell = starter_text(nb)
    if name == "cloth":
        assert cell == f'scene_toml = """\\\n{text}"""'
    else:
        assert cell == text.rstrip("\n")
    assert "TODO" in cell or name == "cloth"
    assert len(tagged(nb, "checker")) == 1


# -- without a kernel: formatters, show(), plot() --------------------------------------------------
@pytest.fixture(scope="module")
def ball():
    """A small run: a red ball bouncing on a floor, and a grey one (sim, trajectory)."""
    import taichi_particles as tp

    tp.init("cpu")
    scene = tp.Scene.create(dt=2e-3, duration=1.0)
    scene.add_particles(position=[[0, 1, 0], [0.5, 0.6, 0]], radius=0.1, color=[0.9, 0.1, 0.1])
    scene.add_force("gravity", g=[0, -9.81, 0])
    scene.add_collider("plane", point=[0, 0, 0], normal=[0, 1, 0], restitution=0.8)
    sim = tp.Simulation(scene)
    return sim, sim.run(every=10)


@pytest.fixture(scope="module")
def formatter(ball):
    """IPython's DisplayFormatter with our types registered (no shell, no kernel)."""
    from IPython.core.formatters import DisplayFormatter

    from taichi_particles.app.notebook import register

    display = DisplayFormatter()
    assert register(types.SimpleNamespace(display_formatter=display))
    return display


def red_pixels(picture: np.ndarray) -> int:
    return int(((picture[..., 0] > 120) & (picture[..., 1] < 60) & (picture[..., 2] < 60)).sum())


def test_a_simulation_displays_as_a_still(ball, formatter):
    sim, _ = ball
    data, _ = formatter.format(sim)
    picture = iio.imread(data["image/png"], extension=".png")
    assert picture.shape == (288, 512, 3)
    assert red_pixels(picture) > 200  # the balls, drawn (the background and the floor are not red)


def test_a_closed_simulation_displays_as_text_only(formatter):
    import taichi_particles as tp

    scene = tp.Scene.create(dt=1e-3, steps=1)
    scene.add_particles(position=[[0, 0, 0]])
    sim = tp.Simulation(scene)
    sim.close()
    data, _ = formatter.format(sim)
    assert "image/png" not in data and "Simulation" in data["text/plain"]


def test_a_trajectory_displays_as_an_inline_video(ball, formatter):
    from taichi_particles.app.notebook import video_plan

    _, traj = ball
    data, _ = formatter.format(traj)
    frames = mp4_frames(data["text/html"])
    times, speed = video_plan(traj.t, 30.0)
    assert speed == 1.0 and len(frames) == times.sum() == 31  # 1 s at 30 fps, real time, and the first frame
    assert frames.shape[1:] == (288, 512, 3)
    assert red_pixels(frames[0]) > 50 and red_pixels(frames[-1]) > 50
    assert data["text/plain"] == f"Trajectory: {len(traj)} frames of 2 particles, t = 0 to 1 s (x, v: (F, N, 3) arrays)"


def test_a_long_trajectory_plays_faster_in_at_most_max_frames():
    from taichi_particles.app.notebook import MAX_FRAMES, video_plan

    times, speed = video_plan(np.linspace(0, 10, 1001), 30.0)  # 10 s at 30 fps: 301 frames at real time
    assert speed == pytest.approx(10 * 30 / (MAX_FRAMES - 1)) and times.sum() == MAX_FRAMES


def test_show_gives_display_objects(ball, tmp_path):
    import taichi_particles as tp
    from IPython.display import HTML, Image

    sim, traj = ball
    still = tp.show(sim, width=256, height=144)  # one size: one renderer compiled for the three
    assert isinstance(still, Image) and iio.imread(still.data, extension=".png").shape == (144, 256, 3)
    last = tp.show(traj, last_frame=True, width=256, height=144)
    assert isinstance(last, Image) and red_pixels(iio.imread(last.data, extension=".png")) > 50
    video = tp.show(traj, width=256, height=144, max_frames=10)
    assert isinstance(video, HTML) and mp4_frames(video.data).shape == (10, 144, 256, 3)
    saved = traj.save(tmp_path / "ball.npz")
    assert len(mp4_frames(tp.show(saved).data)) == 31  # a trajectory file plays as the trajectory
    mp4 = tmp_path / "ball.mp4"
    from taichi_particles.app.notebook import trajectory_mp4

    mp4.write_bytes(trajectory_mp4(traj, max_frames=5))
    player = tp.show(str(mp4))  # what film() wrote: a player
    assert isinstance(player, HTML) and len(mp4_frames(player.data)) == 5
    fig = tp.plot(traj, "speed")
    assert tp.show(fig) is fig


def test_show_refuses_what_it_cannot_show(tmp_path):
    import taichi_particles as tp

    with pytest.raises(TypeError, match="accepted: a Simulation, a Trajectory"):
        tp.show(42)
    with pytest.raises(FileNotFoundError, match="no such file"):
        tp.show(tmp_path / "missing.mp4")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(TypeError, match="cannot show"):
        tp.show(tmp_path / "notes.txt")


def test_plot_returns_a_figure_of_the_commands_numbers(ball, formatter, tmp_path):
    import taichi_particles as tp
    from matplotlib.figure import Figure

    _, traj = ball
    fig = tp.plot(traj, "energy")
    assert isinstance(fig, Figure)
    names, rows = fig.data
    assert names[:3] == ["t", "kinetic", "potential_gravity"] and rows.shape == (len(traj), len(names))
    kinetic = 0.5 * (traj.v.astype(np.float64) ** 2).sum(axis=2)  # per unit mass, (F, N)
    assert rows[0, 1] == pytest.approx(0.0) and rows[-1, 1] > 0 and np.all(np.isfinite(rows))
    assert np.corrcoef(rows[:, 1], kinetic.sum(axis=1))[0, 1] > 0.99  # K follows ½|v|² (equal masses)
    picture = iio.imread(formatter.format(fig)[0]["image/png"], extension=".png")
    assert picture.shape[0] > 300 and len(np.unique(picture.reshape(-1, 3), axis=0)) > 10
    position = tp.plot(traj, "position", particles=[1])
    assert position.data[0] == ["t", "p1_x", "p1_y", "p1_z"]
    np.testing.assert_allclose(position.data[1][:, 2], traj.x[:, 1, 1])
    path = traj.save(tmp_path / "ball.h5")
    np.testing.assert_allclose(tp.plot(path, "energy").data[1], rows, rtol=1e-6, atol=1e-9)  # a file: the same


def test_plot_refuses_bad_input(ball):
    import taichi_particles as tp
    from taichi_particles import InputError

    _, traj = ball
    with pytest.raises(InputError, match="unknown plot 'energie'"):
        tp.plot(traj, "energie")
    with pytest.raises(TypeError, match="expected a Trajectory"):
        tp.plot([1, 2, 3], "energy")
    with pytest.raises(InputError, match="no particle 5: the trajectory has 2"):
        tp.plot(traj, "position", particles=[5])
    with pytest.raises(TypeError, match="particles is an index"):
        tp.plot(traj, "speed", particles=[0.5])


def test_register_without_ipython_shell_does_nothing():
    from taichi_particles.app.notebook import register
    from taichi_particles.app.progress import in_notebook

    assert register() is False and not in_notebook()  # pytest runs no IPython


def test_check_cell_refuses_what_it_cannot_check():
    from taichi_particles.tools.grader import check_classes, check_toml

    with pytest.raises(TypeError, match="accepted: a force class"):
        check_classes(int)
    with pytest.raises(TypeError, match="give the classes"):
        check_classes()
    with pytest.raises(TypeError, match="TOML text"):
        check_toml(b"[simulation]")
