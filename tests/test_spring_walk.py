"""Springs walked once each from their first end, gathered per particle: forces and Jacobians
against dense numpy on a random network, in both step paths; parameters in spring order;
the serial/parallel choice by estimated cost."""
import numpy as np
import pytest
import taichi as ti
from helpers import PARALLEL_COUNT

from taichi_particles import Scene, Simulation
from taichi_particles.engine import system
from taichi_particles.scene.builders import add_cloth


def network(seed: int = 5, n: int = 40):
    """n particles, springs in random orientation (first end above or below the second), random
    per-spring ks, kd, rest, and a dead slot with springs to it."""
    rng = np.random.default_rng(seed)
    pairs = {tuple(rng.choice(n, 2, replace=False)) for _ in range(6 * n)}
    pairs = np.array(sorted(pairs, key=lambda p: rng.random()))  # shuffled, both orientations
    keep = np.unique(np.sort(pairs, axis=1), axis=0, return_index=True)[1]  # one spring per pair
    pairs = pairs[np.sort(keep)]
    s = len(pairs)
    return dict(x=rng.uniform(-1, 1, (n, 3)), v=rng.uniform(-1, 1, (n, 3)), m=rng.uniform(0.5, 2, n), pairs=pairs,
                ks=rng.uniform(10, 100, s), kd=rng.uniform(0, 2, s), rest=rng.uniform(0.2, 1.0, s), dead=7)


def numpy_forces(net, alive):
    """Σ over springs of f_a = −[k_s(|l| − r) + k_d (Δv·l)/|l|] l/|l|, f_b = −f_a (springs to a dead slot off)."""
    f = np.zeros_like(net["x"])
    for (a, b), ks, kd, r in zip(net["pairs"], net["ks"], net["kd"], net["rest"]):
        if alive[a] and alive[b]:
            l, dv = net["x"][a] - net["x"][b], net["v"][a] - net["v"][b]
            length = np.linalg.norm(l)
            fa = -(ks * (length - r) + kd * dv.dot(l) / length) * l / length
            f[a] += fa
            f[b] -= fa
    return f


def network_scene(net, integrator="explicit_euler", dt=1e-7):
    n = len(net["x"])
    alive = np.ones(n, bool)
    alive[net["dead"]] = False
    scene = Scene.create(dt=dt, steps=1, integrator=integrator, precision="f64")
    scene.add_particles(position=net["x"][:net["dead"]].tolist(), velocity=net["v"][:net["dead"]].tolist(),
                        mass=net["m"][:net["dead"]].tolist())
    scene.add_particles(position=[net["x"][net["dead"]].tolist()], velocity=[net["v"][net["dead"]].tolist()],
                        mass=float(net["m"][net["dead"]]), alive=False)
    scene.add_particles(position=net["x"][net["dead"] + 1:].tolist(), velocity=net["v"][net["dead"] + 1:].tolist(),
                        mass=net["m"][net["dead"] + 1:].tolist())
    scene.add_springs(pairs=net["pairs"].tolist(), ks=net["ks"].tolist(), kd=net["kd"].tolist(),
                      rest_length=net["rest"].tolist())
    return scene, alive


@pytest.mark.parametrize("path", ["serial", "parallel"])
def test_forces_on_a_random_network_match_numpy_in_both_paths(monkeypatch, path):
    monkeypatch.setitem(system.SERIAL_BELOW, "cpu", float("inf") if path == "serial" else -float("inf"))
    net = network()
    scene, alive = network_scene(net)
    sim = Simulation(scene)
    assert sim.system.serial == (path == "serial")
    sim.step(1)
    dt = scene.simulation.dt
    force = (sim.velocities() - net["v"]) / dt * net["m"][:, None]  # explicit Euler: v1 = v0 + dt f/m
    expect = numpy_forces(net, alive)
    np.testing.assert_allclose(force[alive], expect[alive], rtol=1e-7, atol=1e-7 * np.abs(expect).max())
    assert np.array_equal(sim.velocities()[net["dead"]], net["v"][net["dead"]])  # the dead slot is untouched


def test_the_serial_sweep_equals_the_parallel_passes(monkeypatch, integrator="symplectic_euler"):
    # the serial path computes the springs in its particle loop, in four lanes (system.sweeps);
    # the parallel one in a walk and a gather: the same springs summed in another order (f64)
    net = network(seed=3)
    runs = {}
    for path in ("serial", "parallel"):
        monkeypatch.setitem(system.SERIAL_BELOW, "cpu", float("inf") if path == "serial" else -float("inf"))
        scene, alive = network_scene(net, integrator=integrator, dt=2e-3)
        scene.simulation.substeps = 4
        scene.add_force("gravity", g=[0, -9.81, 0])
        scene.add_collider("plane", point=[0, -0.8, 0], restitution=0.5, friction=0.2)
        sim = Simulation(scene)
        assert bool(sim.system.swept) == (path == "serial")
        frames = sim.run(steps=30, every=10).x  # the state is written on each step's last substep
        sim.reset()  # Python-side state change between launches: the sweep's copies follow
        sim.step(30)
        runs[path] = frames, sim.positions(), sim.velocities()
    (frames_s, x_s, v_s), (frames_p, x_p, v_p) = runs["serial"], runs["parallel"]
    assert np.abs(x_p - net["x"]).max() > 1e-2  # it moved; the plane cuts the network: contacts
    np.testing.assert_allclose(frames_s, frames_p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(x_s, frames_s[-1], rtol=0, atol=1e-12)  # reset, then the same 30 steps
    np.testing.assert_allclose(x_s, x_p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v_s, v_p, rtol=0, atol=1e-9 * np.abs(v_p).max())
    assert np.array_equal(x_s[net["dead"]], net["x"][net["dead"]])  # the dead slot is untouched


def dense_jacobians(net, alive):
    """∂f/∂x and ∂f/∂v (3n × 3n) from Baraff & Witkin's per-spring blocks (damping's x-dependence left
    out; the transverse factor 1 − r/L clamped at 0 for compressed springs, as springs.py does)."""
    n = len(net["x"])
    jx, jv = np.zeros((3 * n, 3 * n)), np.zeros((3 * n, 3 * n))
    eye = np.eye(3)
    for (a, b), ks, kd, r in zip(net["pairs"], net["ks"], net["kd"], net["rest"]):
        if not (alive[a] and alive[b]):
            continue
        l = net["x"][a] - net["x"][b]
        length = np.linalg.norm(l)
        d = np.outer(l, l) / length**2
        kx = -ks * (d + max(1 - r / length, 0.0) * (eye - d))
        kv = -kd * d
        for p, q, sign in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
            jx[3 * p:3 * p + 3, 3 * q:3 * q + 3] += sign * kx
            jv[3 * p:3 * p + 3, 3 * q:3 * q + 3] += sign * kv
    return jx, jv


def test_jacobian_products_and_diagonal_match_dense_numpy():
    net = network(seed=8)
    scene, alive = network_scene(net)
    sim = Simulation(scene)
    springs, state = sim.springs, sim.state
    n = len(net["x"])
    u = np.random.default_rng(2).standard_normal((n, 3))
    u_field, out = ti.Vector.field(3, ti.f64, n), ti.Vector.field(3, ti.f64, n)
    u_field.from_numpy(u)

    @ti.kernel
    def product(a: ti.f64, b: ti.f64):
        springs.apply_jacobian(state, u_field, out, a, b)

    @ti.kernel
    def diagonal(a: ti.f64, b: ti.f64):
        springs.jacobian_diagonal(state, out, a, b)

    jx, jv = dense_jacobians(net, alive)
    a, b = -0.3, 1.7
    out.fill(0)
    product(a, b)
    expect = ((a * jx + b * jv) @ u.ravel()).reshape(n, 3)
    expect[~alive] = 0
    np.testing.assert_allclose(out.to_numpy(), expect, rtol=1e-12, atol=1e-12 * np.abs(expect).max())
    out.fill(0)
    diagonal(a, b)
    expect = np.diag(a * jx + b * jv).reshape(n, 3).copy()
    expect[~alive] = 0
    np.testing.assert_allclose(out.to_numpy(), expect, rtol=1e-12, atol=1e-12 * np.abs(expect).max())


def test_parameters_are_read_and_written_in_spring_order():
    net = network(seed=11)
    scene, alive = network_scene(net)
    sim = Simulation(scene)
    a = sim.springs.arrays()
    for name in ("ks", "kd", "rest"):
        np.testing.assert_array_equal(a[name], net[name])  # f64 scene: exact
        np.testing.assert_array_equal(getattr(sim.springs, name).to_numpy(), net[name])
    new_ks = net["ks"][::-1].copy()
    sim.springs.ks.from_numpy(new_ks)  # the original order, whatever the slots keep
    sim.springs.kd.fill(0.25)
    sim.step(1)
    force = (sim.velocities() - net["v"]) / scene.simulation.dt * net["m"][:, None]
    expect = numpy_forces({**net, "ks": new_ks, "kd": np.full(len(new_ks), 0.25)}, alive)
    np.testing.assert_allclose(force[alive], expect[alive], rtol=1e-7, atol=1e-7 * np.abs(expect).max())
    with pytest.raises(ValueError, match="shape"):
        sim.springs.rest.from_numpy(net["rest"][:-1])


def test_a_frozen_cloth_compiles_its_uniform_parameters_in():
    scene = Scene.create(dt=1e-3, steps=1)
    add_cloth(scene, nx=6, ny=5, spacing=0.1, ks=300.0, kd=0.5, mass=0.01)
    scene.add_force("gravity")
    frozen = Simulation(scene, tunable=False)
    assert set(frozen.springs.constants) == {"ks", "kd"}  # rest lengths differ by family: a field
    with pytest.raises(ValueError, match="compiled in"):
        frozen.springs.set_springs(ks=10.0)
    tunable = Simulation(scene)
    assert tunable.springs.constants == {}
    frozen.step(50)
    tunable.step(50)
    moved = np.abs(tunable.positions() - np.asarray(scene.particles[0].position)).max()
    assert moved > 1e-3 and np.abs(frozen.positions() - tunable.positions()).max() < 1e-4 * moved


def gravity(n: int) -> Scene:
    scene = Scene.create(dt=1e-3, steps=1)
    scene.add_particles(count=n, box=[[0, 0, 0], [1, 1, 1]])
    scene.add_force("gravity")
    return scene


def cloth(dim: int) -> Scene:
    """The bench cloth as a [[cloth]] entry (no per-spring list through the schema: fast at any dim)."""
    scene = Scene.create(dt=1 / 60, steps=1, substeps=16)
    family = {"ks": 1000.0, "kd": 10.0}
    scene.add_cloth(resolution=[dim, dim], spacing=0.1, mass=0.1, stretch=family, shear=family, bend=family,
                    pinned="top_corners")
    scene.add_force("gravity")
    return scene


def test_the_path_is_chosen_by_estimated_cost_not_particle_count():
    # a gravity-only step of 5,000 particles costs ~12 µs serially against ~29 µs launched
    # in parallel (measured), and cloths run serially up to dim 256 (65,536 particles, ~12 MB
    # of coupled data); the 512 × 512 cloth's (~47 MB) outgrow COUPLED_SERIAL_BYTES
    assert Simulation(gravity(5_000)).system.serial
    assert not Simulation(gravity(PARALLEL_COUNT)).system.serial
    assert Simulation(cloth(64)).system.serial
    assert Simulation(cloth(256)).system.serial
    assert not Simulation(cloth(512)).system.serial


@pytest.mark.parametrize("precision", ["f32", "f64"])
def test_a_spring_between_coincident_particles_exerts_no_force(precision):
    scene = Scene.create(dt=1e-3, steps=1, integrator="explicit_euler", precision=precision)
    scene.add_particles(position=[[0.5, 1, 0], [0.5, 1, 0], [1.5, 1, 0]], velocity=[[0, 0, 0], [1, 0, 0], [0, 0, 0]])
    scene.add_springs(pairs=[[0, 1], [1, 2]], ks=100.0, kd=2.0, rest_length=0.5)
    sim = Simulation(scene)
    sim.step(1)
    v = sim.velocities()
    assert np.isfinite(v).all() and np.array_equal(v[0], [0, 0, 0])  # only the coincident spring acts on 0
    # particle 2: f = −[k_s (L − r) + k_d (Δv·d)] d with d = x̂ (from 1 to 2), L = 1, r = 0.5, Δv = v_2 − v_1 = −x̂
    f2 = -(100.0 * (1.0 - 0.5) + 2.0 * -1.0) * np.array([1.0, 0, 0])
    np.testing.assert_allclose(v[2], 1e-3 * f2, rtol=1e-6)
