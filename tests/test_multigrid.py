"""Implicit Euler's multigrid preconditioner (integrators/multigrid.py), against independent
references: the backward-Euler step solved densely in numpy, Gauss–Seidel's iteration counts,
and the hierarchy's own algebra (P's aggregates, the Galerkin coarse matrix, symmetry)."""
import numpy as np
import pytest
import scipy.sparse as sp
from test_implicit_cloth import dense_cloth_step

from taichi_particles import Scene, Simulation
from taichi_particles.engine.integrators.multigrid import COARSEST, aggregate, block_matrix, symbolic
from taichi_particles.scene.builders import cloth_grid

G = np.array([0.0, -9.81, 0.0])


def test_aggregates_cover_every_free_particle_once_and_follow_the_shortest_springs():
    c = cloth_grid(20, 20, 0.1, ks=1.0, mass=1.0, pinned="top_corners")
    free = np.ones(400, bool)
    free[c["pinned"]] = False
    levels = symbolic(400, c["pairs"], c["rest"], free)
    agg = levels[0]["agg"]
    assert np.all(agg[~free] == -1) and np.all(agg[free] >= 0)
    count = agg.max() + 1
    assert set(agg[free]) == set(range(count)) and 400 / 9 < count < 400 / 2  # groups of 2–9
    # members of an aggregate are neighbours: each lies within two grid steps of its aggregate's others
    rows, cols = np.divmod(np.arange(400), 20)
    for k in range(count):
        members = np.flatnonzero(agg == k)
        assert np.ptp(rows[members]) <= 2 and np.ptp(cols[members]) <= 2
    assert levels[-1]["a"].shape[0] <= COARSEST


def test_greedy_aggregation_on_a_path():
    # 0 – 1 – … – 6: node 0 takes its neighbour 1; 2 has a taken neighbour; 3 takes 2 and 4; 5 has
    # a taken neighbour; 6 takes 5
    n = 7
    edges = np.array([[i, i + 1] for i in range(n - 1)])
    graph = sp.csr_matrix((np.ones(2 * len(edges)), (np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]])),
                          shape=(n, n))
    assert aggregate(graph, np.ones(n, bool)).tolist() == [0, 0, 1, 1, 1, 2, 2]
    active = np.ones(n, bool)
    active[3] = False  # in no aggregate, and no link: 2 and 6 find no free neighbourhood, so they join
    assert aggregate(graph, active).tolist() == [0, 0, 0, -1, 1, 1, 1]


def stretched_cloth(dim: int, ks: float, kd: float, mass: float, h: float, tol: float, preconditioner: str,
                    seed: int = 5):
    """A dim × dim cloth stretched 5 % and held by its pinned border (every spring in tension), jittered."""
    rng = np.random.default_rng(seed)
    border = [k for k in range(dim * dim) if k % dim in (0, dim - 1) or k // dim in (0, dim - 1)]
    c = cloth_grid(dim, dim, 0.1, ks=ks, kd=kd, mass=mass, pinned=border)
    x0 = c["positions"] * 1.05 + rng.normal(scale=2e-3, size=c["positions"].shape)
    v0 = rng.normal(scale=0.05, size=x0.shape)
    v0[c["pinned"]] = 0.0
    scene = Scene.create(dt=h, steps=3, integrator="implicit_euler", precision="f64", cg_tolerance=tol,
                         cg_max_iterations=500, cg_preconditioner=preconditioner)
    scene.add_particles(position=x0.tolist(), velocity=v0.tolist(), mass=mass, pinned=c["pinned"])
    scene.add_springs(pairs=c["pairs"].tolist(), ks=ks, kd=kd, rest_length=c["rest"].tolist())
    scene.add_force("gravity", g=G.tolist())
    return scene, c


def test_multigrid_cg_gives_the_dense_backward_euler_step():
    # 24 × 24: 484 free particles, so the hierarchy has two coarse levels (a swept one and the
    # dense one); three steps, each Δv against the system assembled and solved densely here
    h, ks, kd, mass, dim = 1 / 30, 1e4, 0.5, 0.01, 24
    scene, c = stretched_cloth(dim, ks, kd, mass, h, 1e-10, "multigrid")
    sim = Simulation(scene)
    assert sim.integrator.preconditioner == "multigrid" and sim.integrator.mg.depth == 2
    traj = sim.run(every=1)
    n = dim * dim
    free = np.repeat(~np.isin(np.arange(n), c["pinned"]), 3)
    for k in range(3):
        x, v = traj.x[k], traj.v[k]
        A, b = dense_cloth_step(x, v, c, mass, h, free)
        exact = np.linalg.solve(A, b)
        dv = (traj.v[k + 1] - v).ravel()
        assert np.all(dv[~free] == 0.0)  # pinned particles stay put
        assert np.abs(exact).max() > 1e-3
        np.testing.assert_allclose(dv[free], exact, rtol=0, atol=1e-8 * np.abs(exact).max())
    # a V-cycle a step is enough that CG needs few iterations even to 1e-10 (Gauss–Seidel: ~60)
    assert sim.integrator.most_iterations <= 12
    check_hierarchy(sim, c, dim)


def read_back(offsets, cols, blocks, shape) -> np.ndarray:
    """A block-CSR matrix of the hierarchy's fields (row offsets, columns, 3×3 blocks; the last two
    padded) as a dense 3N × 3M array."""
    offsets, cols, blocks = offsets.to_numpy(), cols.to_numpy(), blocks.to_numpy()
    rows = np.repeat(np.arange(shape[0]), np.diff(offsets))
    return block_matrix(rows, cols[:len(rows)], blocks[:len(rows)], shape).toarray()


def check_hierarchy(sim, c, dim):
    """The engine's hierarchy, read back: A1 = Pᵀ A0 P for the first step's A0 (rebuilt here
    from the engine's own blocks of the initial state), P's rows for a free particle sum to
    nearly I (a uniform motion is copied, but for the smoothing's correction), pinned rows
    are 0, A1 symmetric positive definite."""
    from taichi_particles.engine.integrators.multigrid import fine_matrix

    mg, n = sim.integrator.mg, dim * dim
    P = read_back(mg.p_offsets[0], mg.p_cols[0], mg.p_blocks[0], (n, mg.sizes[1]))
    pinned = np.isin(np.arange(n), c["pinned"])
    assert np.all(P.reshape(n, 3, -1)[pinned] == 0)
    sums = P.reshape(n, 3, mg.sizes[1], 3).sum(axis=2)  # Σ_J P_iJ, (n, 3, 3)
    assert np.abs(sums[~pinned] - np.eye(3)).max() < 0.5
    A1 = read_back(mg.a_offsets[1], mg.a_cols[1], mg.a_blocks[1], (mg.sizes[1], mg.sizes[1]))
    np.testing.assert_allclose(A1, A1.T, rtol=0, atol=1e-9 * np.abs(A1).max())
    assert np.linalg.eigvalsh(A1).min() > 0
    sim.reset()
    sim.integrator.blocks_kernel(sim.system, sim.system.dt)
    A0 = fine_matrix(n, sim.integrator.dblock.to_numpy(), sim.integrator.linear).toarray()
    np.testing.assert_allclose(P.T @ A0 @ P, A1, rtol=0, atol=1e-8 * np.abs(A1).max())


def test_multigrid_takes_far_fewer_iterations_than_gauss_seidel_on_the_bench_cloth():
    # the bench's stiff cloth (bench/implicit.py), 32 × 32, m = 0.1 kg, k_s = 1e5 N/m, h = 1/15 s,
    # cg_tolerance 1e-2, in float64, ten steps from rest: measured 2.9 multigrid iterations a
    # step against 22.5 Gauss–Seidel ones; both land on the same cloth to the tolerance's level
    from taichi_particles.tools.bench.implicit import cloth_scene

    counts, x = {}, {}
    for preconditioner in ("gauss_seidel", "multigrid"):
        scene, cloth = cloth_scene(32, 0.1, "implicit_euler", tolerance=1e-2, frames_per_step=4,
                                   preconditioner=preconditioner)
        scene.simulation.precision = "f64"
        sim = Simulation(scene)
        sim.step(10)
        counts[preconditioner] = sim.integrator.iterations / sim.integrator.solves
        x[preconditioner] = sim.positions()
        if preconditioner == "multigrid":
            first = sim.positions().copy()
            sim.reset()  # keeps the hierarchy, and the initial state gives it again: the same bits
            sim.step(10)
            assert np.array_equal(sim.positions(), first)
    assert counts["multigrid"] <= 5 and counts["gauss_seidel"] >= 4 * counts["multigrid"]
    drop = cloth["positions"][:, 1].min() - x["gauss_seidel"][:, 1].min()
    assert drop > 1e-3  # it sagged (from rest at rest length, hanging by two corners)
    assert np.abs(x["multigrid"] - x["gauss_seidel"]).max() < 0.02 * drop


@pytest.mark.parametrize("dim", [5])
def test_a_cloth_below_the_coarsest_size_is_plain_gauss_seidel_cycles(dim):
    # 25 particles: no coarse level, the cycle is a forward and a backward sweep, and CG still
    # converges to the dense solution
    h, ks, kd, mass = 1 / 60, 1e4, 0.5, 0.01
    scene, c = stretched_cloth(dim, ks, kd, mass, h, 1e-12, "multigrid")
    sim = Simulation(scene)
    assert sim.integrator.mg.depth == 0
    traj = sim.run(every=1)
    n = dim * dim
    free = np.repeat(~np.isin(np.arange(n), c["pinned"]), 3)
    x, v = traj.x[0], traj.v[0]
    A, b = dense_cloth_step(x, v, c, mass, h, free)
    np.testing.assert_allclose((traj.v[1] - v).ravel()[free], np.linalg.solve(A, b), rtol=0,
                               atol=1e-9 * np.abs(b).max() / mass)
    # a new step length rebuilds the hierarchy (its matrix is M + h c + h² K): built for h, then h/2
    assert sim.integrator.mg.h == h
    sim.set_dt(h / 2)
    sim.step(1)
    assert sim.integrator.mg.h == h / 2


def test_without_springs_multigrid_falls_back_to_gauss_seidel():
    scene = Scene.create(dt=0.01, steps=5, integrator="implicit_euler", cg_preconditioner="multigrid")
    scene.add_particles(position=[[0.0, 1.0, 0.0]])
    scene.add_force("gravity", g=G.tolist())
    sim = Simulation(scene)
    assert sim.integrator.preconditioner == "gauss_seidel" and sim.integrator.mg is None
    sim.step(5)
    # the free fall of backward Euler with gravity only: v_n = n h g, exactly as the explicit form
    np.testing.assert_allclose(sim.velocities()[0], 5 * 0.01 * G, rtol=1e-6)


def test_the_parallel_path_gives_the_serial_paths_bits(monkeypatch):
    # large scenes launch one kernel per CG iteration (each V-cycle in one serial loop): on a
    # 12 × 12 cloth (a coarse level, inverted densely) the same iterations and the same bits
    import math

    from taichi_particles.engine import system

    out = {}
    for parallel in (False, True):
        if parallel:
            monkeypatch.setitem(system.SERIAL_BELOW, "cpu", -math.inf)
        scene, _ = stretched_cloth(12, 1e4, 0.5, 0.01, 1 / 30, 1e-10, "multigrid")
        sim = Simulation(scene)
        assert sim.system.serial == (not parallel) and sim.integrator.mg.depth == 1
        sim.step(3)
        out[parallel] = sim.velocities(), sim.integrator.iterations
    assert np.array_equal(out[True][0], out[False][0]) and out[True][1] == out[False][1] > 3
