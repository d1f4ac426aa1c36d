"""Implicit Euler's precomputed spring blocks and fused CG passes ("blocks", the default) against
the previous formulation ("walk": the Jacobian products recomputed from x every iteration) and
against the backward Euler step assembled and solved densely in numpy, on a small random spring
network in float64: random pairs (either end first), parameters and rest
lengths (some springs compressed, so the clamp matters), masses, a pinned particle and drag; on
the serial and the parallel path, with either preconditioner (Jacobi; symmetric Gauss–Seidel
by Eisenstat's trick)."""
import math

import numpy as np
import pytest
from test_implicit_cloth import dense_jacobians, spring_force

from taichi_particles import Scene, Simulation
from taichi_particles.engine import system

H, DRAG, G = 1 / 60, 0.3, np.array([0.0, -9.81, 0.0])


def network(seed: int = 3, n: int = 14, springs: int = 40) -> dict:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-0.3, 0.3, (n, 3))
    every = np.array([(a, b) for a in range(n) for b in range(a + 1, n)])
    pairs = every[rng.choice(len(every), springs, replace=False)]
    flip = rng.random(springs) < 0.5
    pairs[flip] = pairs[flip][:, ::-1]  # either end first
    length = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    rest = length * rng.uniform(0.7, 1.3, springs)  # about half of them compressed
    v = rng.normal(scale=0.3, size=(n, 3))
    v[2] = 0.0  # pinned
    return dict(x=x, v=v, mass=rng.uniform(0.01, 0.05, n), pairs=pairs,
                ks=rng.uniform(1e2, 1e4, springs), kd=rng.uniform(0.0, 0.5, springs), rest=rest, pinned=[2])


def one_step(net: dict, formulation: str, parallel: bool, monkeypatch,
             preconditioner: str = "jacobi") -> tuple[np.ndarray, Simulation]:
    """Δv of one implicit Euler step (CG to 1e-13) with the given formulation, path and preconditioner."""
    if parallel:
        monkeypatch.setitem(system.SERIAL_BELOW, "cpu", -math.inf)
    scene = Scene.create(dt=H, steps=1, integrator="implicit_euler", precision="f64", cg_tolerance=1e-13,
                         cg_max_iterations=1000, cg_preconditioner=preconditioner)
    scene.add_particles(position=net["x"].tolist(), velocity=net["v"].tolist(), mass=net["mass"].tolist(),
                        pinned=net["pinned"])
    scene.add_springs(pairs=net["pairs"].tolist(), ks=net["ks"].tolist(), kd=net["kd"].tolist(),
                      rest_length=net["rest"].tolist())
    scene.add_force("gravity", g=G.tolist())
    scene.add_force("drag", kd=DRAG)
    sim = Simulation(scene)
    assert sim.system.serial == (not parallel)
    sim.integrator.formulation = formulation  # read when the kernels compile, at the first step
    v0 = sim.velocities().copy()
    sim.step(1)
    return sim.velocities() - v0, sim


def dense_step(net: dict) -> np.ndarray:
    """(M + h c − h ∂f/∂v − h² ∂f/∂x) Δv = h (f0 + h ∂f/∂x v0), the pinned rows and columns removed."""
    x, v, m, n = net["x"], net["v"], net["mass"], len(net["x"])
    p, ks, kd, rest = (net[name] for name in ("pairs", "ks", "kd", "rest"))
    Jx, Jv = dense_jacobians(x, p, ks, kd, rest)
    f = spring_force(x, v, p, ks, kd, rest) + m[:, None] * G - DRAG * v
    masses = np.repeat(m, 3)
    A = np.diag(masses + H * DRAG) - H * Jv - H * H * Jx
    b = H * (f.ravel() + H * Jx @ v.ravel())
    free = np.repeat(~np.isin(np.arange(n), net["pinned"]), 3)
    dv = np.zeros(3 * n)
    dv[free] = np.linalg.solve(A[np.ix_(free, free)], b[free])
    return dv.reshape(n, 3)


@pytest.mark.parametrize("preconditioner", ["jacobi", "gauss_seidel"])
@pytest.mark.parametrize("parallel", [False, True], ids=["serial", "parallel"])
def test_precomputed_blocks_give_the_dense_backward_euler_step_and_the_walks(parallel, preconditioner, monkeypatch):
    net = network()
    exact = dense_step(net)
    assert np.abs(exact).max() > 1e-2  # a real solve
    blocks, sim = one_step(net, "blocks", parallel, monkeypatch, preconditioner)
    assert sim.integrator.gauss_seidel == (preconditioner == "gauss_seidel")
    walk, _ = one_step(net, "walk", parallel, monkeypatch)
    scale = np.abs(exact).max()
    assert np.all(blocks[net["pinned"]] == 0.0) and np.all(walk[net["pinned"]] == 0.0)
    np.testing.assert_allclose(blocks, exact, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(blocks, walk, rtol=0, atol=1e-10 * scale)
    assert 1 < sim.integrator.iterations < 1000


def test_block_iterations_match_the_walks_on_a_cloth(monkeypatch):
    # the same CG in exact arithmetic: on a float64 cloth at the default tolerance the
    # iteration counts agree step by step (up to one iteration, from rounding)
    from taichi_particles.scene.builders import add_cloth

    counts = {}
    for formulation in ("walk", "blocks"):
        scene = Scene.create(dt=1 / 60, steps=1, integrator="implicit_euler", precision="f64",
                             cg_preconditioner="jacobi")  # the walks' preconditioner
        add_cloth(scene, nx=8, ny=8, spacing=0.1, ks=1e5, kd=0.1, mass=0.01, pinned="top_corners")
        scene.add_force("gravity", g=G.tolist())
        sim = Simulation(scene)
        sim.integrator.formulation = formulation
        steps = []
        for _ in range(10):
            before = sim.integrator.iterations
            sim.step(1)
            steps.append(sim.integrator.iterations - before)
        counts[formulation] = np.array(steps)
    assert counts["walk"].min() > 10
    assert np.abs(counts["walk"] - counts["blocks"]).max() <= 1


@pytest.mark.parametrize("parallel", [False, True], ids=["serial", "parallel"])
def test_auto_preconditioner_is_gauss_seidel_on_the_serial_path_and_jacobi_on_the_parallel_one(parallel, monkeypatch):
    if parallel:
        monkeypatch.setitem(system.SERIAL_BELOW, "cpu", -math.inf)
    scene = Scene.create(dt=H, steps=1, integrator="implicit_euler")
    assert scene.simulation.cg_preconditioner == "auto"
    scene.add_particles(position=[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]], pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=1e3)
    sim = Simulation(scene)
    assert sim.system.serial == (not parallel)
    assert sim.integrator.preconditioner == ("jacobi" if parallel else "gauss_seidel")
