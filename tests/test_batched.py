"""Batched worlds (batch.py): K worlds of one scene equal K separate Simulations bit for bit."""
import numpy as np
import pytest

from taichi_particles.batch import BatchedSimulation
from taichi_particles.bench import sweep
from taichi_particles.errors import ParameterError, SceneError
from taichi_particles.scene import Scene
from taichi_particles.simulation import Simulation

STEPS = 60


def cloth_scene() -> Scene:
    scene = Scene.create(dt=1e-3, steps=STEPS)
    scene.add_cloth(resolution=[5, 4], spacing=0.1, stretch={"ks": 500.0, "kd": 0.5}, shear={"ks": 200.0, "kd": 0.2},
                    bend={"ks": 50.0, "kd": 0.1}, pinned="top_corners")
    scene.add_force("gravity")
    scene.add_force("drag", kd=0.1)
    return scene


def free_scene() -> Scene:
    """Particles dropped onto a floor: gravity, drag, a plane with restitution and friction."""
    scene = Scene.create(dt=2e-3, steps=STEPS)
    scene.add_particles(count=12, box=[[-1, 0.05, -1], [1, 0.3, 1]], velocity=[0.5, -1.0, 0.2])
    scene.add_force("gravity")
    scene.add_force("drag", kd=0.2)
    scene.add_collider("plane", restitution=0.5, friction=0.1)
    return scene


def separate(scene: Scene, settings: list[dict], steps: int = STEPS):
    """Final (x, v) of one Simulation per world, reusing it (reset + set_param; each world's
    settings name every path any world changes)."""
    sim, out = Simulation(scene), []
    for values in settings:
        sim.reset()
        for path, value in values.items():
            sim.set_param(path, value)
        sim.step(steps)
        out.append((sim.positions(), sim.velocities()))
    return out


def test_cloth_worlds_equal_separate_runs_bit_for_bit():
    settings = [{"forces.1.kd": 0.0}, {"forces.1.kd": 0.3}, {"forces.1.kd": 0.7, "forces.0.g": [0.5, -9.81, 0.0]}]
    batch = BatchedSimulation(cloth_scene(), worlds=3)
    for w, values in enumerate(settings):
        for path, value in values.items():
            batch.set_param(path, value, world=w)
    batch.step(STEPS)
    for w, (x, v) in enumerate(separate(cloth_scene(), settings)):
        assert np.array_equal(batch.positions(w), x) and np.array_equal(batch.velocities(w), v), w
    assert batch.positions().shape == (3, 20, 3)
    # the worlds did differ: 0.3 N·s/m of drag moves the cloth
    assert np.abs(batch.positions(0) - batch.positions(1)).max() > 1e-4
    # springs per world: world 1 stiffer equals a separate run with the stiffer springs
    batch.reset()
    batch.set_springs(world=1, ks=900.0)
    batch.step(STEPS)
    sim = Simulation(cloth_scene())
    sim.set_param("forces.1.kd", 0.3)
    sim.springs.set_springs(ks=900.0)
    sim.step(STEPS)
    assert np.array_equal(batch.positions(1), sim.positions())
    assert np.array_equal(batch.positions(0), separate(cloth_scene(), settings[:1])[0][0])


def test_free_particles_with_drag_and_a_floor_equal_separate_runs():
    settings = [{"forces.1.kd": 0.05, "colliders.0.restitution": 0.9, "colliders.0.friction": 0.1},
                {"forces.1.kd": 0.2, "colliders.0.restitution": 0.5, "colliders.0.friction": 0.1},
                {"forces.1.kd": 0.6, "colliders.0.restitution": 0.1, "colliders.0.friction": 0.5}]
    batch = BatchedSimulation(free_scene(), worlds=3)
    for w, values in enumerate(settings):
        for path, value in values.items():
            batch.set_param(path, value, world=w)
    batch.step(STEPS)
    runs = separate(free_scene(), settings)
    for w, (x, v) in enumerate(runs):
        assert np.array_equal(batch.positions(w), x) and np.array_equal(batch.velocities(w), v), w
    assert (batch.positions()[:, :, 1] >= 0.02 - 1e-6).all()  # on or above the floor (radius 0.02 m)
    assert batch.tunables(2)[3:5] == [("forces.1.kd", 0.6), ("forces.1.air_velocity.0", 0.0)]


def test_set_param_with_world_changes_only_that_world():
    batch = BatchedSimulation(free_scene(), worlds=3)
    batch.set_param("forces.1.kd", 0.2, world=None)
    batch.set_param("forces.0.g.1", -1.6, world=1)  # one component, one world
    drag = batch.forces[1].kd.to_numpy()
    assert drag.tolist() == pytest.approx([0.2, 0.2, 0.2])
    assert batch.forces[0].g.to_numpy()[:, 1].tolist() == pytest.approx([-9.81, -1.6, -9.81])
    batch.step(20)
    free = separate(free_scene(), [{"forces.1.kd": 0.2, "forces.0.g.1": -9.81},
                                   {"forces.1.kd": 0.2, "forces.0.g.1": -1.6}], steps=20)
    assert np.array_equal(batch.positions(0), free[0][0]) and np.array_equal(batch.positions(2), free[0][0])
    assert np.array_equal(batch.positions(1), free[1][0])
    # off the floor, symplectic Euler falls Δg h² n(n+1)/2 less in world 1 (drag changes it by < 1%)
    y0, y1 = batch.positions(0)[:, 1], batch.positions(1)[:, 1]
    away = (y0 > 0.05) & (y1 > 0.05)
    assert away.sum() >= 8
    assert y1[away] - y0[away] == pytest.approx((9.81 - 1.6) * 2e-3**2 * 20 * 21 / 2, rel=0.02)
    with pytest.raises(ParameterError, match="world must be an integer in 0..2"):
        batch.set_param("forces.1.kd", 0.1, world=3)
    with pytest.raises(ParameterError, match="world= is for a BatchedSimulation"):
        Simulation(free_scene()).set_param("forces.1.kd", 0.1, world=0)


def test_refusals_name_the_key():
    scene = free_scene()
    scene.simulation.integrator = "implicit_euler"
    with pytest.raises(SceneError, match="implicit_euler") as err:
        BatchedSimulation(scene, worlds=2)
    assert err.value.path == ("simulation", "integrator")
    scene = free_scene().add_emitter(capacity=10, rate=10)
    with pytest.raises(SceneError, match="emitters"):
        BatchedSimulation(scene, worlds=2)


def test_bench_quick_mode_runs_and_its_worlds_agree():
    r = sweep.measure(variants=3, dim=4, steps=10, repeats=1, rebuild_runs=1)
    assert r["equal"] is True
    assert all(value > 0 for value in r["runs_per_min"].values())
    assert r["particles"] == 16 and r["springs"] == 2 * 12 + 2 * 9 + 2 * 8  # structural + shear + bend of 4×4
    text = sweep.table(r)
    assert "| one BatchedSimulation of 3 worlds |" in text and "bit for bit: True" in text
