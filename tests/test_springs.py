"""Damped springs: the force formula against numpy, momentum conservation, pinned particles."""
import numpy as np
import pytest
from helpers import INTEGRATORS, run

from taichi_particles import Scene


def spring_force_numpy(xa, xb, va, vb, ks, kd, rest):
    """f_a = −[k_s(|l| − r) + k_d (Δv·l)/|l|] l/|l|, l = x_a − x_b, Δv = v_a − v_b."""
    l, dv = xa - xb, va - vb
    length = np.linalg.norm(l)
    return -(ks * (length - rest) + kd * dv.dot(l) / length) * l / length


def test_spring_force_matches_formula():
    xa, xb = np.array([0.1, 0.2, -0.3]), np.array([1.0, -0.4, 0.5])
    va, vb = np.array([0.3, -1.0, 0.2]), np.array([-0.5, 0.7, 0.1])
    ma, mb, ks, kd, rest, dt = 2.0, 3.0, 40.0, 1.5, 0.7, 1e-6
    scene = Scene.create(dt=dt, steps=1, integrator="explicit_euler", precision="f64")
    scene.add_particles(position=[list(xa), list(xb)], velocity=[list(va), list(vb)], mass=[ma, mb])
    scene.add_springs(pairs=[[0, 1]], ks=ks, kd=kd, rest_length=rest)
    t, x, v, _ = run(scene)
    f_a = spring_force_numpy(xa, xb, va, vb, ks, kd, rest)
    np.testing.assert_allclose((v[1, 0] - va) / dt * ma, f_a, rtol=1e-9)
    np.testing.assert_allclose((v[1, 1] - vb) / dt * mb, -f_a, rtol=1e-9)


def test_default_rest_length_is_initial_distance():
    scene = Scene.create(dt=1e-3, steps=200, precision="f64")
    scene.add_particles(position=[[0, 0, 0], [0.5, 0.2, 0]], velocity=[[0.1, 0.3, 0], [0.1, 0.3, 0]])
    scene.add_springs(pairs=[[0, 1]], ks=100.0)
    t, x, v, _ = run(scene)
    # moving together at rest length: no force, pure translation
    np.testing.assert_allclose(x[-1] - x[0], np.tile([0.1, 0.3, 0.0], (2, 1)) * t[-1], atol=1e-12)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_springs_conserve_momentum(integrator):
    rng = np.random.default_rng(3)
    n = 6
    masses = rng.uniform(0.5, 3.0, n)
    pairs = [[i, j] for i in range(n) for j in range(i + 1, n) if (i + j) % 2 == 1]
    scene = Scene.create(dt=1e-3, steps=2000, integrator=integrator, precision="f64")
    scene.add_particles(position=rng.normal(size=(n, 3)).tolist(), velocity=rng.normal(size=(n, 3)).tolist(),
                        mass=masses.tolist())
    scene.add_springs(pairs=pairs, ks=50.0, kd=0.8, rest_length=0.5)
    t, x, v, _ = run(scene, every=100)
    momentum = (masses[None, :, None] * v).sum(axis=1)
    np.testing.assert_allclose(momentum, np.broadcast_to(momentum[0], momentum.shape), atol=1e-12)
    centre = (masses[None, :, None] * x).sum(axis=1) / masses.sum()
    np.testing.assert_allclose(centre, centre[0] + t[:, None] * momentum[0] / masses.sum(), atol=1e-11)
    assert np.abs(x[-1] - x[0]).max() > 0.1  # the springs really moved things


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_pinned_particles_never_move(integrator):
    chain = [[0.2 * i, 1.0, 0.0] for i in range(5)]
    scene = Scene.create(dt=1e-3, steps=1500, integrator=integrator, precision="f64")
    scene.add_particles(position=chain, velocity=[1.0, 0.0, 0.0], pinned=[0, 4], mass=[0.0, 1, 1, 1, 0.0])
    scene.add_springs(pairs=[[i, i + 1] for i in range(4)], ks=200.0, kd=0.5)
    scene.add_force("gravity")
    scene.add_force("drag", kd=0.1)
    t, x, v, _ = run(scene, every=50)
    assert np.all(x[:, [0, 4]] == np.array(chain)[[0, 4]])
    assert np.all(v[:, [0, 4]] == 0.0)
    assert x[-1, 2, 1] < 0.9  # the middle sagged
