"""The build stage: a scene becomes a Model once (validated once, meshes expanded once, plain
data), several Simulations start from one Model, and whatever reads a recording (render,
plot energy) needs only its header and frames: not the scene's classes, nor a Simulation."""
import numpy as np
import pytest

from taichi_particles import Model, Scene, Simulation, build, load_scene, read_trajectory
from taichi_particles.cli import main
from taichi_particles.engine.emitters.emitter import Emitter
from taichi_particles.engine.forces.springs import Springs
from taichi_particles.engine.passes.aging import Aging
from taichi_particles.engine.passes.strain_limit import StrainLimit
from taichi_particles.registry import COLLIDERS
from taichi_particles.scene import schema

SCENE = """
[simulation]
dt = 0.005
steps = 40

[[particles]]
position = [[0.0, 2.0, 0.0], [0.3, 2.0, 0.0]]
mass = [1.0, 2.0]
lifespan = 5.0

[[cloth]]
resolution = [4, 3]
spacing = 0.1
origin = [-0.2, 1.5, 0.0]
stretch = { ks = 200.0, kd = 0.2 }
max_stretch = 1.1
pinned = "top_corners"

[[forces]]
type = "gravity"

[[forces]]
type = "drag"
kd = 0.05

[[colliders]]
type = "plane"

[[colliders]]
type = "sphere"
center = [0.0, 0.5, 0.0]
radius = 0.3

[[emitters]]
capacity = 20
rate = 100.0
position = [0.5, 1.0, 0.0]
lifespan = 0.5
"""


@pytest.fixture()
def scene(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    return load_scene(path)


def test_a_model_is_plain_data_with_every_part_in_step_order(scene):
    model = build(scene)
    assert isinstance(model, Model) and model.n == 2 + 12 + 20
    assert all(not values.flags.writeable for values in model.initial.values())
    assert model.emitter_offsets == [14] and len(model.meshes) == 1 and model.meshes[0].offset == 2
    kinds = [(spec.cls.__name__, spec.where) for spec in model.parts]
    assert kinds == [("Gravity", ("forces", 0)), ("Drag", ("forces", 1)), ("Plane", ("colliders", 0)),
                     ("Sphere", ("colliders", 1)), ("Springs", ("springs",)), ("StrainLimit", ("cloth",)),
                     ("Aging", ("particles",)), ("Emitter", ("emitters", 0))]
    assert [spec.cls for spec in model.parts[4:]] == [Springs, StrainLimit, Aging, Emitter]
    springs = model.parts[4].data
    assert springs["pairs"] is model.springs["pairs"] and len(springs["pairs"]) == 17  # 4×3 grid: 9 + 8
    header = model.header
    assert header.n == model.n and header.ground == [0.0] and len(header.collider_shapes) == 2
    assert [entry["type"] for entry in header.forces] == ["gravity", "drag"]
    assert header.mass is None and len(header.emitters) == 1  # masses drawn at birth are not recorded
    assert header.triangles.shape == (2 * 3 * 2, 3) and header.mesh_members[2:14].all()


def test_the_scene_is_validated_once(scene, monkeypatch):
    calls = []
    real = schema.entry_params
    monkeypatch.setattr(schema, "entry_params", lambda *a: calls.append(a[2]) or real(*a))
    Simulation(scene)  # the loaded scene's entries were validated when it was loaded
    assert calls == []
    scene.add_force("wind")  # a change: the scene is validated again, each entry once
    assert sorted(calls) == [("colliders", 0), ("colliders", 1), ("forces", 0), ("forces", 1), ("forces", 2)]
    Simulation(build(scene))
    assert len(calls) == 5


def test_one_model_starts_several_simulations_and_changing_the_scene_changes_neither():
    scene = Scene.create(dt=0.005, steps=30)
    scene.add_particles(position=[[0, 1, 0], [0.5, 1, 0]], velocity=[[0, 0, 1], [0, 1, 0]], mass=[1.0, 3.0])
    scene.add_springs(pairs=[[0, 1]], ks=40.0, kd=0.1)
    scene.add_force("gravity")
    model = build(scene)
    scene.simulation.dt = 0.001  # after building: not the model's
    a, b = Simulation(model), Simulation(model)
    assert a.dt == b.dt == model.scene.simulation.dt == 0.005
    a.set_dt(0.0025)
    assert b.dt == 0.005 and model.scene.simulation.dt == 0.005
    a.set_dt(0.005)
    np.testing.assert_array_equal(a.run(steps=30).x[-1], b.run(steps=30).x[-1])


def test_a_recording_is_read_from_its_header_alone(tmp_path, monkeypatch, capsys):
    scene = Scene.create(dt=0.01, steps=10)
    scene.add_particles(position=[[0, 1, 0], [0.4, 1.2, 0]])
    scene.add_force("gravity")
    scene.add_collider("plane")
    scene.add_collider("plane", point=[0, 0, -1], normal=[0, 1, 1])
    scene.add_collider("sphere", center=[0, 0.5, 0], radius=0.3)
    scene.add_collider("box", center=[1, 0.2, 0], half_extents=[0.2, 0.2, 0.2])
    path = tmp_path / "t.npz"
    Simulation(scene).record(path, steps=10, every=5)
    with read_trajectory(path) as data:
        header = data.header()
    assert header.collider_shapes == build(scene).header.collider_shapes
    # no collider class is asked what to draw, and no Simulation is built: the header says it all
    for cls in COLLIDERS.values():
        for name in ("surface", "extent", "floor_height"):
            monkeypatch.setattr(cls, name, classmethod(lambda *a: pytest.fail("a collider class was asked")))
    monkeypatch.setattr(Simulation, "__init__", lambda *a, **k: pytest.fail("a Simulation was built"))
    assert main(["render", str(path), "--frames", str(tmp_path / "f"), "--width", "64", "--height", "48",
                 "--renderer", "software", "--quiet"]) == 0
    assert len(list((tmp_path / "f").glob("*.png"))) >= 1


def test_plot_energy_builds_no_simulation(tmp_path, monkeypatch):
    scene = Scene.create(dt=0.01, steps=20, precision="f64")
    scene.add_particles(position=[[0, 3, 0], [1, 1, 0]], velocity=[[1, 2, 0], [0, 0, 0]], mass=[0.5, 2.0])
    scene.add_springs(pairs=[[0, 1]], ks=30.0, rest_length=1.5)
    scene.add_force("gravity")
    path = Simulation(scene).run(every=5).save(tmp_path / "t.h5")
    monkeypatch.setattr(Simulation, "__init__", lambda *a, **k: pytest.fail("a Simulation was built"))
    assert main(["plot", str(path), "energy", "--out", str(tmp_path / "e.png"), "--quiet"]) == 0
    rows = np.genfromtxt(tmp_path / "e.csv", delimiter=",", names=True)
    x0 = np.array([[0, 3, 0], [1, 1, 0]], float)
    spring = 0.5 * 30.0 * (np.linalg.norm(x0[0] - x0[1]) - 1.5) ** 2
    assert rows["potential_gravity"][0] == pytest.approx(9.81 * (0.5 * 3 + 2.0 * 1), rel=1e-12)
    assert rows["potential_springs"][0] == pytest.approx(spring, rel=1e-12)
    assert rows["kinetic"][0] == pytest.approx(0.5 * 0.5 * 5.0, rel=1e-12)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A saved trajectory with springs, a cloth, gravity, a floor and a sphere: the header's every entry."""
    path = tmp_path_factory.mktemp("rec") / "t.npz"
    scene = Scene.create(dt=0.01, steps=4, precision="f64")
    scene.add_particles(position=[[0, 2, 0], [0.5, 2, 0]], mass=[1.0, 2.0])
    scene.add_springs(pairs=[[0, 1]], ks=10.0)
    scene.add_cloth(resolution=[3, 3], spacing=0.1, origin=[0, 1, 0], stretch={"ks": 50.0})
    scene.add_force("gravity")
    scene.add_collider("plane")
    scene.add_collider("sphere", center=[0, 0.5, 0], radius=0.2)
    Simulation(scene).run(every=2).save(path)
    with np.load(path) as z:
        return path, {k: z[k] for k in z.files}


def tampered(recording, tmp_path, **entries):
    path, arrays = recording
    out = tmp_path / "tampered.npz"
    np.savez(out, **{**arrays, **{k: np.asarray(v) for k, v in entries.items()}})
    return out


@pytest.mark.parametrize("entries, command, key", [
    ({"collider_shapes": '[{"floor": 0.0}, {"vertices": [[0, 0, 0]], "triangles": [[0, 0, 9]]}]'}, "render",
     "collider_shapes.1.triangles"),
    ({"collider_shapes": '[{"floor": "0.5"}, {}]'}, "render", "collider_shapes.0.floor"),
    ({"collider_shapes": '[{"extent": [[1, 0, 0], [0, 1, 1]]}, {}]'}, "render", "collider_shapes.0.extent"),
    ({"collider_shapes": '[{"floor": 0.0}]'}, "render", "collider_shapes"),
    ({"render": "[1, 2]"}, "render", "render is not a JSON table"),
    ({"ground": np.array(["a"])}, "render", "ground has dtype"),
    ({"forces": '[{"type": ["gravity"]}]'}, "plot", "forces.0.type"),
    ({"forces": '[{"type": "drag", "kd": -1}]'}, "plot", "forces.0.kd"),
    ({"mass": np.full(11, np.nan)}, "plot", "mass: must hold finite numbers"),
    ({"spring_ks": np.array(["x"] * 13)}, "plot", "spring_ks has dtype"),
])
def test_a_tampered_header_is_one_line_and_status_2(recording, tmp_path, capsys, entries, command, key):
    path = tampered(recording, tmp_path, **entries)
    argv = (["render", str(path), "--frames", str(tmp_path / "f"), "--quiet"] if command == "render" else
            ["plot", str(path), "energy", "--out", str(tmp_path / "e.png"), "--quiet"])
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and key in err and str(path) in err


def test_plot_energy_from_a_fresh_process(recording, tmp_path):
    """The command starts Taichi itself (no Simulation does it for it)."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "taichi_particles", "plot", str(recording[0]), "energy", "--out",
                           str(tmp_path / "e.png"), "--quiet"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "e.csv").read_text().startswith("t,kinetic,potential_gravity,potential_springs,")


def test_the_api_refuses_what_is_not_a_scene_or_a_force(scene):
    for bad in ({}, None, "scene.toml", 3):
        with pytest.raises(TypeError, match="takes a Scene"):
            build(bad)
        with pytest.raises(TypeError, match="takes a Scene or a Model"):
            Simulation(bad)
    with pytest.raises(TypeError, match="load_scene"):
        Simulation("scene.toml")
    with pytest.raises(TypeError, match="a Model already"):
        build(build(scene))
    from taichi_particles import register_collider, register_force, register_integrator

    for register in (register_force, register_collider, register_integrator):
        with pytest.raises(TypeError, match="derive it from"):
            register("test_not_a_part")(type("NotAPart", (), {}))
