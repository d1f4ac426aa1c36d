"""Bad input: one line naming the file, the key path and the problem; exit status 2."""
import json

import pytest

from taichi_particles.cli import main

BASE = """
[simulation]
dt = 1e-3
steps = 10

[[particles]]
position = [[0, 1, 0], [1, 1, 0]]

[[forces]]
type = "gravity"

[[springs]]
pairs = [[0, 1]]
ks = 10.0

[[colliders]]
type = "plane"
"""


def edit(old, new):
    assert old in BASE
    return BASE.replace(old, new, 1)


CASES = {
    "malformed_toml": (edit("dt = 1e-3", "dt = = 1e-3"), ["malformed TOML", "line 3"]),
    "unknown_section": (BASE + "\n[simulaton]\ndt = 1\n", ["simulaton", "unknown key", "simulation"]),
    "unknown_simulation_key": (edit("steps = 10", "steps = 10\nstpes = 3"), ["simulation.stpes", "unknown key", "steps"]),
    "unknown_force_key": (edit('type = "gravity"', 'type = "gravity"\ngg = [0, 1, 0]'), ["forces.0.gg", "valid keys: g"]),
    # (forces registered by other tests, e.g. the checker's checker_trap, may sit between the package's names)
    "unknown_force_type": (edit('type = "gravity"', 'type = "gravty"'), ["forces.0.type", "gravty", "choose from: aerodynamic, buoyancy, central_gravity, ", "drag, gravitation, gravity"]),
    "unknown_collider_type": (edit('type = "plane"', 'type = "cylinder"'), ["colliders.0.type", "cylinder", "box, plane, sphere"]),
    "unknown_preconditioner": (edit("steps = 10", 'steps = 10\ncg_preconditioner = "ssor"'),
                               ["simulation.cg_preconditioner", "'auto', 'jacobi', 'gauss_seidel' or 'multigrid'", "ssor"]),
    "unknown_integrator": (edit("steps = 10", 'steps = 10\nintegrator = "rk5"'), ["simulation.integrator", "rk5", "rk4", "verlet"]),
    "short_position": (edit("[1, 1, 0]]", "[1, 1]]"), ["particles.0.position.1", "3-vector", "2 components"]),
    "long_gravity": (edit('type = "gravity"', 'type = "gravity"\ng = [0, -9.8, 0, 1]'), ["forces.0.g", "4 components"]),
    "nan_stiffness": (edit("ks = 10.0", "ks = nan"), ["springs.0.ks", "finite"]),
    "inf_dt": (edit("dt = 1e-3", "dt = inf"), ["simulation.dt", "finite"]),
    "zero_dt": (edit("dt = 1e-3", "dt = 0"), ["simulation.dt", "greater than 0"]),
    "negative_dt": (edit("dt = 1e-3", "dt = -1e-3"), ["simulation.dt", "greater than 0"]),
    "zero_mass": (edit("[1, 1, 0]]", "[1, 1, 0]]\nmass = [1.0, 0.0]"), ["particles.0.mass", "particle 1", "mass > 0"]),
    "negative_mass": (edit("[1, 1, 0]]", "[1, 1, 0]]\nmass = -2"), ["particles.0.mass", "mass > 0"]),
    "spring_index": (edit("pairs = [[0, 1]]", "pairs = [[0, 5]]"), ["springs.0.pairs.0", "index 5", "2 particles"]),
    "zero_normal": (edit('type = "plane"', 'type = "plane"\nnormal = [0, 0, 0]'), ["colliders.0.normal", "zero vector"]),
    "string_for_number": (edit("dt = 1e-3", 'dt = "fast"'), ["simulation.dt", "valid number"]),
    "missing_dt": (edit("dt = 1e-3", ""), ["simulation.dt", "missing"]),
    "count_without_box": (edit("position = [[0, 1, 0], [1, 1, 0]]", "count = 5"), ["particles.0", "box"]),
    "pinned_out_of_range": (edit("[1, 1, 0]]", "[1, 1, 0]]\npinned = [7]"), ["particles.0.pinned", "index 7"]),
}


def run_cli(args, capsys):
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.err.strip().splitlines()


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_scene_gives_one_line_and_status_2(name, tmp_path, capsys):
    text, fragments = CASES[name]
    path = tmp_path / "scene.toml"
    path.write_text(text)
    code, lines = run_cli(["run", str(path)], capsys)
    assert code == 2
    assert len(lines) == 1, lines
    assert str(path) in lines[0]
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def test_the_base_scene_is_fine(tmp_path, capsys):
    path = tmp_path / "scene.toml"
    path.write_text(BASE)
    assert run_cli(["run", str(path), "--quiet"], capsys)[0] == 0


def test_missing_file(tmp_path, capsys):
    code, lines = run_cli(["run", str(tmp_path / "nope.toml")], capsys)
    assert code == 2 and len(lines) == 1 and "nope.toml" in lines[0] and "no such file" in lines[0]


def test_malformed_json_names_the_line(tmp_path, capsys):
    path = tmp_path / "scene.json"
    path.write_text('{\n  "simulation": {"dt": 0.001,}\n}')
    code, lines = run_cli(["run", str(path)], capsys)
    assert code == 2 and len(lines) == 1 and "malformed JSON at line 2" in lines[0]


@pytest.mark.parametrize("override,fragments", [
    ("forces.3.kd=1", ["forces.3", "no list item 3"]),
    ("simulation.dt=-1", ["simulation.dt", "greater than 0"]),
    ("simulation.dt", ["expected PATH=VALUE"]),
    ("forces.0.kd=1", ["forces.0.kd", "unknown key"]),
])
def test_bad_override(override, fragments, tmp_path, capsys):
    path = tmp_path / "scene.toml"
    path.write_text(BASE)
    code, lines = run_cli(["run", str(path), "--set", override], capsys)
    assert code == 2 and len(lines) == 1
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def test_api_validates_like_files():
    from taichi_particles import Scene, SceneError

    scene = Scene.create(dt=1e-3, steps=1)
    with pytest.raises(SceneError, match=r"particles\.0\.mass: particle 0 has mass 0"):
        scene.add_particles(position=[[0, 0, 0]], mass=0.0)
    with pytest.raises(SceneError, match=r"forces\.0\.type: unknown force type 'gravty'"):
        scene.add_force("gravty")
    with pytest.raises(SceneError, match=r"simulation\.dt"):
        Scene.create(dt=-1.0)
    assert json.loads(scene.model_dump_json())["particles"] == []  # failed calls left the scene unchanged


def test_a_warning_rebuilt_from_its_text_keeps_the_text():
    """pytest-xdist and pickling remake a warning from its message alone (it was read as a key path
    and printed letter by letter: "t.h.e. .p.o.o.l")."""
    import pickle

    from taichi_particles.errors import SceneError, SceneWarning

    warning = SceneWarning(("emitters", 0), "the pool is full")
    assert str(SceneWarning(str(warning))) == "emitters.0: the pool is full"
    assert str(pickle.loads(pickle.dumps(SceneError(("forces", 1, "kd"), "must be >= 0")))) == "forces.1.kd: must be >= 0"
