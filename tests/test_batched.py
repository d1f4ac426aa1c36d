"""Batched worlds (batch.py): K worlds of one scene equal K separate Simulations bit for bit."""
import numpy as np
import pytest
import taichi as ti

from taichi_particles import BatchedSimulation, ParameterError, Scene, SceneError, Simulation, SimulationBlowUp
from taichi_particles.tools.bench import sweep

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


def test_frames_across_launches_and_midpoint_equal_separate_runs():
    """One world at a time (system.steps_by_world): frames at multiples of `every` from a step
    count that is not one (history slot (first+k+1)//every − first//every − 1), over several
    launches (history_frames = 2: a launch per 2 frames), equal a separate run's frames."""
    scene = cloth_scene()
    scene.simulation.integrator = "midpoint"  # two stages: two walks of world w's springs per step
    kds = [0.0, 0.4, 0.9]
    batch = BatchedSimulation(scene, worlds=3)
    assert batch.system.by_world and batch.system.serial
    batch.system.history_frames = 2
    for w, kd in enumerate(kds):
        batch.set_param("forces.1.kd", kd, world=w)
    batch.step(7)
    frames = batch.step(STEPS - 7, every=10)
    assert [k for k, _ in frames] == [10, 20, 30, 40, 50, 60]
    config = ti.lang.impl.current_cfg()  # the world loop's compile settings (runtime.TASK_LOOP_CONFIG) were put back
    assert (config.make_cpu_multithreading_loop, config.cpu_block_dim_adaptive,
            config.default_cpu_block_dim) == (True, True, 32)
    sim = Simulation(scene)
    for w, kd in enumerate(kds):
        sim.reset()
        sim.set_param("forces.1.kd", kd)
        sim.step(7)
        alone = sim.step(STEPS - 7, every=10)
        for (k, frame), (j, own) in zip(frames, alone):
            mine = batch.split(frame)[w]
            assert k == j and np.array_equal(mine["x"], own["x"]) and np.array_equal(mine["v"], own["v"]), (w, k)
        assert np.array_equal(batch.positions(w), sim.positions()), w


def test_watchdog_names_the_first_bad_step_and_slot_and_the_other_worlds_run_on():
    """World 1 under g_x = 10⁹ m/s² leaves |x| ≤ 10⁵ m after ~7 steps (x ≈ g h² k²/2): the batch
    reports the step a separate run does and slot n + i for its particle i; worlds 0 and 2
    still equal separate runs of all 20 steps."""
    batch = BatchedSimulation(free_scene(), worlds=3)
    batch.set_param("forces.0.g.0", 1e9, world=1)
    with pytest.raises(SimulationBlowUp) as err:
        batch.step(20)
    sim = Simulation(free_scene())
    sim.set_param("forces.0.g.0", 1e9)
    with pytest.raises(SimulationBlowUp) as own:
        sim.step(20)
    assert 5 <= own.value.step <= 9
    assert err.value.step == own.value.step
    assert batch.world_of(err.value.particle) == (1, own.value.particle)
    sim.reset()
    sim.set_param("forces.0.g.0", 0.0)
    sim.step(20)
    assert np.array_equal(batch.positions(0), sim.positions()) and np.array_equal(batch.positions(2), sim.positions())


def test_a_clock_reading_force_falls_back_to_every_world_per_pass():
    """Turbulence reads the device clock (one for the whole system): the batch runs each pass
    over all worlds (no steps_by_world) and still equals separate runs."""
    scene = free_scene().add_force("turbulence", amplitude=2.0, scale=0.5, speed=1.0, k=0.1)
    batch = BatchedSimulation(scene, worlds=2)
    assert not batch.system.by_world
    batch.set_param("forces.1.kd", 0.5, world=1)
    batch.step(30)
    for w, (x, v) in enumerate(separate(scene, [{"forces.1.kd": 0.2}, {"forces.1.kd": 0.5}], steps=30)):
        assert np.array_equal(batch.positions(w), x) and np.array_equal(batch.velocities(w), v), w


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
    assert r["by_world"] is True and "parallel over the worlds: True" in text
