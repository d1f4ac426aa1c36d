"""gravitation with method = "barnes_hut" (engine/barnes_hut.py) against every pair.

The bounds are about twice what was measured on the 3000-body Plummer sphere below (seed 1,
G = M = 1, ε = 0.01, float64; 2026-12-25):

    θ      RMS relative |Δf|/|f|   max        |Σf| / Σ|f|   |ΔU/U|
    0.01   1.8e-15                 9.2e-15    5.6e-17       3.1e-15   (every node opened)
    0.1    1.1e-6                  2.0e-5     2.0e-8        2.3e-9
    0.3    1.26e-4                 1.4e-3     3.6e-6        1.9e-6
    0.5    6.4e-4                  3.6e-3     2.6e-5        9.0e-6
    0.7    2.6e-3                  4.5e-2     1.6e-4        4.8e-5
    1.0    7.3e-3                  0.11       3.4e-4        2.9e-4
"""
import numpy as np
import pytest

from taichi_particles import Scene, Simulation
from taichi_particles.engine.energy import EnergyMeter
from taichi_particles.errors import SceneError
from taichi_particles.scene.clusters import plummer_sphere

DT = 1e-3
BOUNDS = {0.3: 2.5e-4, 0.5: 1.3e-3, 0.7: 5e-3, 1.0: 1.5e-2}
"""θ: the RMS relative force error allowed (about twice the measured)"""


def make(x, m, method, precision="f64", theta=0.7, box=None):
    scene = Scene.create(dt=DT, steps=1, integrator="symplectic_euler", precision=precision, **(box or {}))
    scene.add_particles(position=x.tolist(), mass=m.tolist())
    scene.add_force("gravitation", G=1.0, softening=0.01, method=method, theta=theta)
    return Simulation(scene)


def forces(sim, x, m):
    """The forces at x: one symplectic-Euler step from rest gives v = h f / m."""
    dtype = sim.state.x.to_numpy().dtype
    sim.state.x.from_numpy(x.astype(dtype))
    sim.state.v.from_numpy(np.zeros_like(x, dtype=dtype))
    sim.step(1)
    return sim.velocities().astype(np.float64) / DT * m[:, None]


def relative_errors(f, ref):
    return np.linalg.norm(f - ref, axis=1) / np.linalg.norm(ref, axis=1)


def rms(e):
    return float(np.sqrt((e**2).mean()))


@pytest.fixture(scope="module")
def cluster():
    x, _, m = plummer_sphere(3000, rng=np.random.default_rng(1))
    exact = make(x, m, "all_pairs")
    tree = make(x, m, "barnes_hut")
    meters = EnergyMeter(exact), EnergyMeter(tree)
    return x, m, exact, tree, meters


def potential(sim, meter, x):
    sim.state.x.from_numpy(x.astype(sim.state.x.to_numpy().dtype))
    meter.measure()
    return float(meter.totals.to_numpy()[1])


def test_the_force_error_falls_with_theta_and_stays_within_its_bounds(cluster):
    x, m, exact, tree, _ = cluster
    ref = forces(exact, x, m)
    errors = []
    for theta, bound in BOUNDS.items():
        tree.set_param("forces.0.theta", theta)
        e = rms(relative_errors(forces(tree, x, m), ref))
        assert e < bound, (theta, e)
        errors.append(e)
    assert errors == sorted(errors) and errors[-1] > 10 * errors[0]


def test_a_small_theta_gives_every_pair(cluster):
    x, m, exact, tree, _ = cluster
    ref = forces(exact, x, m)
    tree.set_param("forces.0.theta", 0.1)
    assert rms(relative_errors(forces(tree, x, m), ref)) < 3e-6
    tree.set_param("forces.0.theta", 0.01)  # every node is opened: the same pairs, summed in another order
    assert relative_errors(forces(tree, x, m), ref).max() < 1e-12


def test_momentum_and_energy_against_every_pair(cluster):
    """|Σ f| ≤ 5e-4 Σ|f| at θ = 0.7 (1e-3 at θ = 1; every pair: 2e-17); U within 2e-4 (1e-3 at θ = 1)."""
    x, m, exact, tree, (exact_meter, tree_meter) = cluster
    u_exact = potential(exact, exact_meter, x)
    for theta, momentum, energy in ((0.7, 5e-4, 2e-4), (1.0, 1e-3, 1e-3)):
        tree.set_param("forces.0.theta", theta)
        f = forces(tree, x, m)
        assert np.linalg.norm(f.sum(0)) < momentum * np.linalg.norm(f, axis=1).sum()
        assert potential(tree, tree_meter, x) == pytest.approx(u_exact, rel=energy)


def test_two_runs_give_the_same_bits(cluster):
    x, m, _, tree, _ = cluster
    tree.set_param("forces.0.theta", 0.7)
    first = forces(tree, x, m)
    again = make(x, m, "barnes_hut")
    assert np.array_equal(forces(tree, x, m), first)
    assert np.array_equal(forces(again, x, m), first)


def test_float32_trees_are_as_good(cluster):
    x, m, exact, _, _ = cluster
    ref = forces(exact, x, m)
    tree = make(x, m, "barnes_hut", precision="f32")
    assert rms(relative_errors(forces(tree, x, m), ref)) < BOUNDS[0.7]


def test_massless_bodies_add_nothing():
    """Pinned bodies of zero mass among a cluster (θ = 0.01: every node opened, so the same pairs
    whatever the tree): the cluster's forces are those without them."""
    x, _, m = plummer_sphere(500, rng=np.random.default_rng(2))
    probes = np.random.default_rng(3).normal(0, 0.5, (40, 3))
    xs, ms = np.concatenate([x, probes]), np.concatenate([m, np.zeros(40)])
    ref = forces(make(x, m, "barnes_hut", theta=0.01), x, m)
    scene = Scene.create(dt=DT, steps=1, integrator="symplectic_euler", precision="f64")
    scene.add_particles(position=xs.tolist(), mass=ms.tolist(), pinned=list(range(500, 540)))
    scene.add_force("gravitation", G=1.0, softening=0.01, method="barnes_hut", theta=0.01)
    f = forces(Simulation(scene), xs, ms)
    assert np.abs(f[:500] - ref).max() < 1e-12 * np.abs(ref).max()


def test_two_bodies_and_one():
    """The tree of one body (a root that is a leaf) and of two: exact."""
    x = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, -0.25]])
    m = np.array([2.0, 3.0])
    f = forces(make(x, m, "barnes_hut"), x, m)
    d = x[1] - x[0]
    expected = 2.0 * 3.0 * d / (d @ d + 0.01**2) ** 1.5
    assert np.allclose(f[0], expected, rtol=1e-14) and np.allclose(f[1], -expected, rtol=1e-14)
    assert np.array_equal(forces(make(x[:1], m[:1], "barnes_hut"), x[:1], m[:1]), np.zeros((1, 3)))


def test_a_periodic_box_is_refused():
    x, _, m = plummer_sphere(20, rng=np.random.default_rng(4))
    with pytest.raises(SceneError, match="every pair"):
        make(x, m, "barnes_hut", box={"box": dict(lo=[-20.0] * 3, hi=[20.0] * 3, periodic=[True] * 3)})


def test_theta_must_be_positive():
    scene = Scene.create(dt=DT, steps=1)
    with pytest.raises(SceneError):
        scene.add_force("gravitation", G=1.0, method="barnes_hut", theta=0.0)


def test_a_plummer_sphere_keeps_its_energy_under_the_tree():
    """1000 stars, θ = 0.7, velocity Verlet at dt = 0.01 for 2 crossing times (parameters
    compiled in: tunable=False): E within 1 % (measured 0.06 %), 2K/|W| within 10 % of 1 (3.0 %)."""
    x, v, m = plummer_sphere(1000, rng=np.random.default_rng(11))
    scene = Scene.create(dt=0.01, steps=1, integrator="verlet", precision="f64")
    scene.add_particles(position=x.tolist(), velocity=v.tolist(), mass=m.tolist())
    scene.add_force("gravitation", G=1.0, softening=0.01, method="barnes_hut", theta=0.7)
    sim = Simulation(scene, tunable=False)
    meter = EnergyMeter(sim)
    energies, ratios = [], []
    for _ in range(6):
        meter.measure()
        kinetic, pot = meter.totals.to_numpy()[:2]
        energies.append(kinetic + pot)
        ratios.append(2 * kinetic / abs(pot))
        sim.step(100)
    assert np.abs(np.array(energies) / energies[0] - 1).max() < 0.01
    assert np.abs(np.array(ratios) - 1).max() < 0.1
