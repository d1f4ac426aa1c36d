"""The README's quick start and the guide's examples say what they should (the sections moved
from the README into docs/guide/). tests/test_docs.py runs every Python block of the README and
of every page, and checks what the README's and docs/guide/python.md's examples made."""
import re
from pathlib import Path

from taichi_particles import load_scene

ROOT = Path(__file__).parent.parent
README = (ROOT / "README.md").read_text()


def page(name: str) -> str:
    return (ROOT / "docs" / "guide" / name).read_text()


def block(text: str, heading: str, language: str) -> str:
    section = text.split(heading, 1)[1]
    return re.search(rf"```{language}\n(.*?)```", section, re.S).group(1)


def test_the_readme_fits_on_two_screens_and_keeps_the_two_commands():
    assert len(README.splitlines()) <= 250
    assert "pip install -e . && taichi-particles demo" in README
    assert "pip install -e '.[test]' && python -m pytest" in README


def test_readme_quick_start_scene_is_what_it_says(tmp_path):
    path = tmp_path / "drop.toml"
    path.write_text(block(README, "## Quick start on the command line", "toml"))
    scene = load_scene(path)
    assert scene.particle_count == 100 and scene.simulation.step_count() == 2000
    assert [f.type for f in scene.forces] == ["gravity"] and [c.type for c in scene.colliders] == ["plane"]


def test_scene_format_example_is_a_valid_scene(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(block(page("scene-files.md"), "# Scene files", "toml"))
    scene = load_scene(path)
    assert [f.type for f in scene.forces] == ["gravity", "drag", "wind"]
    assert scene.particle_count == 2 and scene.simulation.step_count() == 2000


def test_emitter_example_is_a_valid_scene_that_emits_what_it_says(tmp_path):
    from taichi_particles import Simulation

    path = tmp_path / "fountain.toml"
    path.write_text("[simulation]\ndt = 0.01\nprecision = \"f64\"\n\n"
                    + block(page("emitters.md"), "# Emitters: fountains, sparks, fire and smoke", "toml"))
    sim = Simulation(load_scene(path))
    sim.step(80)  # t = 0.8 s: the rate's ⌊1500 · 0.8⌋ and the bursts at 0.5 and 0.7 s
    assert sim.emitters[0].counts() == {"born": 1200 + 2 * 300, "dropped": 0, "first_full": -1}


def test_flock_example_is_a_valid_scene(tmp_path):
    path = tmp_path / "flock.toml"
    flock_block = block(page("flocks.md"), "# Flocks and crowds", "toml")
    path.write_text("[simulation]\ndt = 0.0333\nsteps = 1\n\n" + flock_block)
    scene = load_scene(path)
    (flock,) = scene.flock
    assert scene.particle_count == flock.count == 10000
    assert flock.separation.radius == 0.5 and flock.view_angle == 270 and flock.goal.point == (1e4, 5, 0)


def test_fluid_example_is_a_valid_scene(tmp_path):
    from taichi_particles.engine.build import build

    path = tmp_path / "water.toml"
    path.write_text("[simulation]\ndt = 0.004\nsteps = 1\n\n" + block(page("fluids.md"), "# Fluids: water", "toml"))
    scene = load_scene(path)
    (fluid,) = scene.fluid
    assert fluid.particle_count == 16 * 24 * 24 and fluid.mass == 1000 * 0.025**3
    (tap,) = scene.emitters
    assert tap.fluid == 0 and scene.particle_count == 16 * 24 * 24 + 2600
    model = build(scene)
    assert model.header.fluids[0].pools == [(16 * 24 * 24, 2600)]
