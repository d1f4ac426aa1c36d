"""Hostile input: every kind of bad scene gets one line naming the file, the key
path and what is wrong, and exit status 2 — never a traceback."""
import ast
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from test_bad_input import BASE, edit, run_cli

import taichi_particles
from taichi_particles import ParamsModel, Scene, SceneError, SceneWarning, Simulation, load_scene, types
from taichi_particles.cli import main

BOX = "count = 4\nbox = [[0, 0, 0], [1, 1, 1]]"
POSITIONS = "position = [[0, 1, 0], [1, 1, 0]]"

CASES = {
    # integers that reach kernels are bounded
    "substeps_beyond_a_million": (edit("steps = 10", "steps = 10\nsubsteps = 2147483648"),
                                  ["simulation.substeps", "at most 1000000", "32-bit"]),
    "steps_beyond_2_40": (edit("steps = 10", "steps = 1099511627777"), ["simulation.steps", "2**40"]),
    "duration_beyond_2_40_steps": (edit("steps = 10", "duration = 1e10"), ["simulation.duration", "2**40"]),
    "count_beyond_i32": (edit(POSITIONS, "count = 2147483648\nbox = [[0, 0, 0], [1, 1, 1]]"),
                         ["particles.0.count", "2**31 - 1", "32-bit"]),
    "total_count_beyond_i32": (edit(POSITIONS, POSITIONS + "\n\n[[particles]]\ncount = 2147483646\nbox = [[0, 0, 0], [1, 1, 1]]"),
                               ["particles.1.count", "2147483648 particles in all", "2**31 - 1"]),
    # one-line errors instead of tracebacks
    "empty_group": (edit(POSITIONS, "position = []"), ["particles.0.position", "at least one particle"]),
    "camera_eye_on_lookat": (BASE + "\n[render.camera]\nposition = [1, 2, 3]\nlookat = [1, 2, 3]\n",
                             ["render.camera.lookat", "must differ from position"]),
    "camera_up_along_view": (BASE + "\n[render.camera]\nposition = [0, 5, 0]\n", ["render.camera.up", "parallel"]),
    "camera_up_zero": (BASE + "\n[render.camera]\nposition = [0, 0, 5]\nup = [0, 0, 0]\n", ["render.camera.up", "zero"]),
    # validation does not build per-particle lists
    "a_billion_massless": (edit(POSITIONS, "count = 1000000000\nbox = [[0, 0, 0], [1, 1, 1]]\nmass = 0.0"),
                           ["particles.0.mass", "particle 0 has mass 0.0"]),
    # nonsense that used to pass
    "negative_ks": (edit("ks = 10.0", "ks = -10.0"), ["springs.0.ks", "greater than or equal to 0"]),
    "negative_kd_in_list": (edit("ks = 10.0", "ks = 10.0\nkd = [-0.5]"), ["springs.0.kd.0", "greater than or equal to 0"]),
    "negative_rest_length": (edit("ks = 10.0", "ks = 10.0\nrest_length = -1"), ["springs.0.rest_length", "greater than"]),
    "negative_drag": (BASE + '\n[[forces]]\ntype = "drag"\nkd = -0.1\n', ["forces.1.kd", "greater than or equal to 0"]),
    "negative_wind": (BASE + '\n[[forces]]\ntype = "wind"\nk = -1\n', ["forces.1.k", "greater than or equal to 0"]),
    "color_above_one": (edit(POSITIONS, POSITIONS + "\ncolor = [1.5, 0, 0]"), ["particles.0.color", "[0, 1]", "1.5"]),
    "background_below_zero": (BASE + "\n[render]\nbackground = [0, 0, -0.1]\n", ["render.background", "[0, 1]"]),
    "dt_as_string": (edit("dt = 1e-3", 'dt = "0.001"'), ["simulation.dt", "valid number", "string '0.001'"]),
    "mass_as_boolean": (edit(POSITIONS, POSITIONS + "\nmass = true"), ["particles.0.mass", "boolean"]),
    "mass_list_with_string": (edit(POSITIONS, POSITIONS + '\nmass = [1, "2"]'), ["particles.0.mass.1", "string '2'"]),
    "vector_component_as_string": (edit(POSITIONS, POSITIONS + '\nvelocity = [1, "2", 3]'),
                                   ["particles.0.velocity", "component 1", "string '2'"]),
    "position_component_as_boolean": (edit("[1, 1, 0]]", "[1, 1, true]]"), ["particles.0.position.1", "component 2", "boolean"]),
    "gravity_component_as_string": (edit('type = "gravity"', 'type = "gravity"\ng = [0, "-9.81", 0]'),
                                    ["forces.0.g", "component 1", "string"]),
    "restitution_as_string": (edit('type = "plane"', 'type = "plane"\nrestitution = "0.5"'), ["colliders.0.restitution", "string"]),
    "friction_as_boolean": (edit('type = "plane"', 'type = "plane"\nfriction = true'), ["colliders.0.friction", "boolean"]),
    "spring_index_as_boolean": (edit("pairs = [[0, 1]]", "pairs = [[0, true]]"), ["springs.0.pairs.0", "boolean"]),
    "substeps_as_word": (edit("steps = 10", 'steps = 10\nsubsteps = "many"'), ["simulation.substeps", '"auto"']),
    "position_beyond_limit": (edit("[1, 1, 0]]", "[1, 2e5, 0]]"),
                              ["particles.0.position.1", "y = 200000 m", "position_limit = 100000"]),
    "box_corner_beyond_limit": (edit(POSITIONS, "count = 2\nbox = [[-1e6, 0, 0], [1, 1, 1]]"),
                                ["particles.0.box.0", "x = -1e+06 m", "position_limit"]),
    "position_beyond_float32": (edit("steps = 10", "steps = 10\nposition_limit = 1e38").replace("[1, 1, 0]]", "[1, 1, 1e39]]"),
                                ["particles.0.position.1", "float32 range"]),
    "position_limit_beyond_float32": (edit("steps = 10", "steps = 10\nposition_limit = 1e300"),
                                      ["simulation.position_limit", "float32", "3.4e+38"]),
}


def scene_file(tmp_path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def assert_one_line(code, lines, path, fragments):
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"error: {path}: "), lines[0]
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


@pytest.fixture
def no_simulation(monkeypatch):
    """Bad scenes must stop at validation (some ask for a billion particles)."""
    def refuse(self, scene):
        raise AssertionError("the scene was accepted and about to be simulated")
    monkeypatch.setattr(Simulation, "__init__", refuse)


@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_scene_gives_one_line_and_status_2(name, tmp_path, capsys, no_simulation):
    text, fragments = CASES[name]
    path = scene_file(tmp_path, text)
    assert_one_line(*run_cli(["run", str(path)], capsys), path, fragments)


@pytest.mark.parametrize("override,fragments", [
    ("simulation.dt=1e-39", ["simulation.dt", "1e-39 s", "smallest normal float32 (1.18e-38)"]),
    ("simulation.seed=-1", ["simulation.seed", "greater than or equal to 0"]),
    ("simulation.seed=9223372036854775808", ["simulation.seed", "9223372036854775807"]),
    ("=3", ["--set '=3': empty key path"]),
    ("a..b=3", ["--set 'a..b=3': empty key", "'a..b'"]),
    ("simulation..dt=1", ["empty key", "'simulation..dt'"]),
    ("simulation.dt=" + "[" * 5000, ["--set value", "nested too deeply"]),
])
def test_hostile_override(override, fragments, tmp_path, capsys):
    path = scene_file(tmp_path, BASE)
    assert_one_line(*run_cli(["run", str(path), "--set", override], capsys), path, fragments)


@pytest.mark.parametrize("precision,fragment", [("f32", "float32 (1.18e-38)"), ("f64", "float64 (2.23e-308)")])
def test_subnormal_dt_in_a_fresh_process(precision, fragment, tmp_path):
    # A fresh process, as a user runs it: once Taichi runs, this process flushes subnormals to 0.
    path = scene_file(tmp_path, BASE)
    result = subprocess.run([sys.executable, "-m", "taichi_particles", "run", str(path), "--set", "simulation.dt=1e-320",
                             "--set", f'simulation.precision="{precision}"'], capture_output=True, text=True)
    lines = [line for line in result.stderr.splitlines() if not line.startswith("[Taichi]")]
    assert_one_line(result.returncode, lines, path, ["simulation.dt: 1e-320 s", "smallest normal " + fragment])


def test_float64_scenes_take_float64_bounds(tmp_path):
    path = scene_file(tmp_path, edit("steps = 10", 'steps = 10\nprecision = "f64"'))
    assert load_scene(path, ["simulation.dt=1e-300"]).simulation.dt == 1e-300
    assert load_scene(path, ["simulation.position_limit=1e300"]).simulation.position_limit == 1e300


def test_file_that_is_not_utf8(tmp_path, capsys):
    path = tmp_path / "scene.toml"
    path.write_bytes(b"# caf\xe9 au lait\n" + BASE.encode())
    assert_one_line(*run_cli(["run", str(path)], capsys), path, ["not UTF-8 text (byte 0xe9 at offset 5, line 1)"])


def test_utf8_byte_order_mark_is_fine(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_bytes(b"\xef\xbb\xbf# caf\xc3\xa9\n" + BASE.encode())
    assert load_scene(path).particle_count == 2


@pytest.mark.parametrize("name,text", [
    ("deep.json", "[" * 100_000 + "]" * 100_000),
    ("deep.toml", "a = " + "[" * 100_000 + "]" * 100_000),
])
def test_deeply_nested_file(name, text, tmp_path, capsys):
    path = scene_file(tmp_path, text, name)
    assert_one_line(*run_cli(["run", str(path)], capsys), path, ["nested too deeply"])


def test_integer_too_long_to_read(tmp_path, capsys):
    path = scene_file(tmp_path, '{"simulation": {"dt": 1, "steps": ' + "9" * 5000 + "}}", "scene.json")
    assert_one_line(*run_cli(["run", str(path)], capsys), path, ["unreadable value", "4300 digits"])


def test_a_scene_without_particles_is_valid(tmp_path):
    # emitters will create particles later: zero particles is fine for the schema
    path = scene_file(tmp_path, BASE)
    assert load_scene(path, ["particles=[]", "springs=[]"]).particle_count == 0


def test_a_billion_particles_validate_without_building_lists(tmp_path):
    path = scene_file(tmp_path, edit(POSITIONS, "count = 1000000000\nbox = [[0, 0, 0], [1, 1, 1]]\npinned = [0, 1]"))
    assert load_scene(path).particle_count == 1_000_000_000


def test_ints_are_still_fine_where_floats_are_expected(tmp_path):
    text = edit("dt = 1e-3", "dt = 1").replace("ks = 10.0", "ks = 10\nkd = [0]\nrest_length = 1")
    scene = load_scene(scene_file(tmp_path, text + '\n[render]\nbackground = [0, 0, 1]\nfps = 25\n'))
    assert scene.simulation.dt == 1.0 and scene.springs[0].ks == 10.0 and scene.render.background == (0.0, 0.0, 1.0)


def test_hand_written_params_refuse_strings_and_booleans():
    class P(ParamsModel):
        k: float = 1.0
        n: int = 1

    assert P(k=2, n=3).k == 2.0
    for bad in ({"k": "2"}, {"k": True}, {"n": "3"}, {"n": False}):
        with pytest.raises(ValueError, match=rf"{next(iter(bad))}: expected a valid number"):
            P(**bad)


@pytest.mark.parametrize("second,where,first", [
    ("[[springs]]\npairs = [[1, 0]]\nks = 5.0", "springs.1.pairs.0", "springs.0.pairs.0"),
    ("", "springs.0.pairs.1", "springs.0.pairs.0"),
])
def test_duplicate_springs_warn(second, where, first, tmp_path):
    text = BASE + "\n" + second + "\n" if second else BASE.replace("pairs = [[0, 1]]", "pairs = [[0, 1], [1, 0]]")
    with pytest.warns(SceneWarning, match=rf"{where}: spring \[0, 1\] repeats {first}"):
        load_scene(scene_file(tmp_path, text))


def test_duplicate_springs_warn_in_one_line_and_the_run_goes_on(tmp_path, capsys):
    path = scene_file(tmp_path, BASE + "\n[[springs]]\npairs = [[1, 0]]\nks = 5.0\n")
    code, lines = run_cli(["run", str(path), "--quiet"], capsys)
    assert code == 0
    assert lines == [f"warning: {path}: springs.1.pairs.0: spring [0, 1] repeats springs.0.pairs.0; "
                     "both act, adding their forces"]


def test_distinct_springs_do_not_warn():
    scene = Scene.create(dt=1e-3, steps=1).add_particles(position=[[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene.add_springs(pairs=[[0, 1], [1, 2]], ks=1.0)


@pytest.mark.parametrize("argv,fragments", [
    (["run", "SCENE", "--steps", "-5"], ["argument --steps", "must be at least 0, got -5"]),
    (["run", "SCENE", "--steps", "ten"], ["argument --steps", "expected a whole number, got 'ten'"]),
    (["render", "t.npz", "--width", "4"], ["argument --width", "at least 16"]),
    (["render", "t.npz", "--fps", "nan"], ["argument --fps", "finite number > 0"]),
    (["bench", "core", "--particles", "0"], ["argument --particles", "at least 1"]),
    (["bench", "render", "--sizes", "100,-1"], ["argument --sizes", "at least 1, got -1"]),
])
def test_bad_command_line_arguments(argv, fragments, tmp_path, capsys):
    path = scene_file(tmp_path, BASE)
    with pytest.raises(SystemExit) as exit_:
        main([str(path) if a == "SCENE" else a for a in argv])
    assert exit_.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    for fragment in fragments:
        assert fragment in last, (fragment, last)


@pytest.mark.parametrize("make_out", ["missing_parent_file", "existing_file"])
def test_bench_refuses_an_unwritable_out_before_it_measures(make_out, tmp_path, capsys, monkeypatch):
    from taichi_particles.tools.bench import core

    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    out = blocker / "bench" if make_out == "missing_parent_file" else blocker
    monkeypatch.setattr(core, "main", lambda args: pytest.fail("the benchmark ran"))
    code, lines = run_cli(["bench", "core", "--out", str(out)], capsys)
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith("error: --out: cannot write the benchmark folder") and str(out) in lines[0]


def test_bench_whose_write_fails_says_so_in_one_line_and_keeps_its_printed_results(tmp_path, capsys, monkeypatch):
    import errno

    from taichi_particles.tools.bench import core

    def full_disk(args):
        print("| the table |")  # what write_result prints before it writes
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "core.md"))

    monkeypatch.setattr(core, "main", full_disk)
    code = main(["bench", "core", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert code == 4
    assert "| the table |" in captured.out
    assert captured.err.strip().splitlines() == [f"error: cannot write {tmp_path / 'core.md'}: No space left on device "
                                                 "(no file was written)"]


def test_api_refuses_like_files():
    scene = Scene.create(dt=1e-3, steps=1)
    with pytest.raises(SceneError, match=r"particles\.0\.position: a group needs at least one particle"):
        scene.add_particles(position=[])
    with pytest.raises(SceneError, match=r"springs\.0\.ks: Input should be greater than or equal to 0"):
        scene.add_particles(position=[[0, 0, 0], [1, 0, 0]]).add_springs(pairs=[[0, 1]], ks=-1.0)
    with pytest.raises(SceneError, match=r"forces\.0\.kd: .*greater than or equal to 0"):
        scene.add_force("drag", kd=-0.5)
    with pytest.raises(SceneError, match=r"simulation\.seed"):
        Scene.create(dt=1e-3, seed=-1)


def imports_of(module) -> set[str]:
    tree = ast.parse(Path(module.__file__).read_text())
    return {("." * node.level) + (node.module or "") for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}


def test_shared_number_types_sit_below_schema_and_forces():
    from taichi_particles.engine import params
    from taichi_particles.engine.collisions import plane
    from taichi_particles.engine.forces import unary
    from taichi_particles.scene import schema

    assert not any(name.startswith(".") or name.startswith("taichi_particles") for name in imports_of(types))
    for module in (unary, plane, params):
        assert not any("scene" in name for name in imports_of(module)), module.__name__
    assert schema.Vec3 is types.Vec3 and unary.Vec3 is types.Vec3 and plane.Vec3 is types.Vec3
    assert taichi_particles.Scene is schema.Scene
