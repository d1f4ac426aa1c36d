"""The Python API: custom forces from outside, tunables without recompiling, skipped features."""
import numpy as np
import pytest
import taichi as ti
from helpers import PARALLEL_COUNT, run

from taichi_particles import ParamsModel, Scene, Simulation, UnaryForce, load_scene, register_force
from taichi_particles.types import Vec3


@register_force("spring_to_origin")
class SpringToOrigin(UnaryForce):
    """A force written outside the package: f = −k x (an anchor at the origin)."""

    class Params(ParamsModel):
        k: float = 1.0

    @ti.func
    def force(self, i, x, v, m):
        return -self.k[None] * x


def test_custom_force_registered_from_outside():
    k, m = 9.0, 1.0
    scene = Scene.create(dt=1e-3, steps=2000, integrator="rk4", precision="f64")
    scene.add_particles(position=[[0.5, 0, 0]], mass=m)
    scene.add_force("spring_to_origin", k=k)
    t, x, v, _ = run(scene)
    np.testing.assert_allclose(x[:, 0, 0], 0.5 * np.cos(np.sqrt(k / m) * t), atol=1e-10)


def compiled_kernels(sim) -> int:
    kernels = [type(sim.system).steps_serial, *sim.system.step_kernels.values()]
    return sum(len(kernel._primal.compiled_kernels) for kernel in kernels)


@pytest.mark.parametrize("count", [1, PARALLEL_COUNT])  # serial and parallel step kernels
def test_changing_parameters_and_dt_does_not_recompile(count):
    scene = Scene.create(dt=1e-3, steps=100, precision="f64")
    scene.add_particles(position=[[0, 0, 0]] * count)
    scene.add_force("gravity", g=[0, -10.0, 0])
    scene.add_force("drag", kd=0.0)
    sim = Simulation(scene)
    sim.step(10)
    before = compiled_kernels(sim)
    sim.set_param("forces.0.g", [0, 0, 4.0])
    sim.set_param("forces.1.kd", 0.0)
    sim.set_dt(2e-3)
    v_before = sim.velocities()[0].copy()
    sim.step(10)
    assert compiled_kernels(sim) == before
    np.testing.assert_allclose(sim.velocities()[0] - v_before, [0, 0, 4.0 * 10 * 2e-3], atol=1e-12)
    assert ("forces.1.kd", 0.0) in sim.tunables()


def test_parameter_changes_are_validated():
    scene = Scene.create(dt=1e-3, steps=1)
    scene.add_particles(position=[[0, 0, 0]])
    scene.add_collider("plane", normal=[0, 1, 0])
    sim = Simulation(scene)
    with pytest.raises(ValueError, match="restitution"):
        sim.set_param("colliders.0.restitution", 3.0)
    sim.set_param("colliders.0.normal", [0, 0, 2.0])
    np.testing.assert_allclose(sim.colliders[0].normal[None].to_numpy(), [0, 0, 1.0])


def test_unused_features_leave_their_state_untouched():
    # no springs: the n-ary accumulator is never written; no lifespans: nobody ages
    scene = Scene.create(dt=1e-3, steps=50)
    scene.add_particles(position=[[0, 1, 0], [1, 1, 0]])
    scene.add_force("gravity")
    sim = Simulation(scene)
    traj = sim.run()
    # Unused record attributes are compile-time constants, not fields: no pass can read
    # or write them, and one mass for all means no per-particle mass array.
    for name in ("f", "age", "mass", "inv_mass", "lifespan", "alive"):
        assert not sim.state.is_field(name) and not hasattr(sim.state, name)
    assert sim.state.constants["f"] == (0.0, 0.0, 0.0) and sim.state.constants["mass"] == 1.0
    assert set(traj.frames[-1]) == {"x", "v", "alive"}  # nothing unused is recorded either
    assert traj.x[-1, 0, 1] < 1.0  # while gravity did act


def test_lifespan_ages_and_kills_particles():
    scene = Scene.create(dt=0.01, steps=100, precision="f64")
    scene.add_particles(position=[[0, 0, 0]], velocity=[1, 0, 0], lifespan=0.255)
    scene.add_particles(position=[[0, 0, 0]], velocity=[1, 0, 0])
    scene.add_force("gravity", g=[0, 0, 0])
    traj = Simulation(scene).run(every=1)  # every step (the default is one frame per video frame)
    alive = traj.stacked("alive")
    assert alive[25, 0] and not alive[26, 0] and alive[:, 1].all()
    assert traj.x[-1, 0, 0] == pytest.approx(0.26)  # frozen once dead
    assert traj.x[-1, 1, 0] == pytest.approx(1.0)


def test_a_float32_particle_dies_on_the_step_its_lifespan_says_after_thousands_of_steps():
    """Death is a float64 time (birth + lifespan) compared with the clock (aging.py), so in a
    float32 scene a particle with lifespan 4.99995 s dies on step 5000 (t = 5 s), and an age
    is t to float32 rounding: an age summed in float32 step by step lagged 1.8e-4 s behind by
    then, and the particle lived one step more."""
    scene = Scene.create(dt=1e-3, steps=5000, precision="f32")
    scene.add_particles(position=[[0, 0, 0]], lifespan=4.99995)
    scene.add_particles(position=[[0, 0, 0]])  # never dies
    traj = Simulation(scene).run(every=1)
    alive, age = traj.stacked("alive"), traj.stacked("age")
    assert alive[4999, 0] and not alive[5000, 0] and alive[:, 1].all()
    assert np.array_equal(age[:, 1], np.asarray(traj.t).astype(np.float32))


def test_file_and_api_build_the_same_scene(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("""
[simulation]
dt = 0.002
steps = 50
integrator = "verlet"

[[particles]]
position = [[0, 1, 0]]
velocity = [0.5, 0, 0]

[[forces]]
type = "gravity"
""")
    from_file = load_scene(path)
    in_code = Scene.create(dt=0.002, steps=50, integrator="verlet")
    in_code.add_particles(position=[[0, 1, 0]], velocity=[0.5, 0, 0])
    in_code.add_force("gravity")
    assert from_file == in_code
    assert np.array_equal(Simulation(from_file).run().x, Simulation(in_code).run().x)


def test_vec3_type_is_reusable_in_parameter_models():
    class P(ParamsModel):
        w: Vec3 = (0.0, 0.0, 0.0)

    with pytest.raises(ValueError, match="3-vector"):
        P(w=[1, 2])
