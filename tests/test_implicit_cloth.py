"""Implicit Euler on cloths, against independent numpy references.

- a stiff cloth at the frame step: implicit Euler settles on the static equilibrium that
  Newton's method finds in numpy (bench/equilibrium.py), symplectic Euler at that step is
  stopped by the watchdog (exit status 3);
- each CG solve reaches its tolerance in the linear system assembled densely in numpy (in the
  Jacobi and in the symmetric Gauss–Seidel preconditioner's norm), and Gauss–Seidel takes
  fewer iterations than Jacobi on the bench's stiff cloth;
- springs conserve momentum under implicit Euler (up to the CG residual); velocity Verlet
  keeps an undamped cloth's energy bounded over 10⁴ steps.
"""
import json

import numpy as np
import pytest

from taichi_particles import Scene, Simulation
from taichi_particles.cli import main
from taichi_particles.engine.stability import check, stable_dt_for
from taichi_particles.scene.builders import add_cloth, cloth_grid
from taichi_particles.tools.bench.equilibrium import static_equilibrium

G = np.array([0.0, -9.81, 0.0])


def stiff_cloth(integrator: str, steps: int) -> tuple[Scene, dict]:
    """8 × 8 cloth hanging in the x–y plane from its top corners, k_s = 1e5 N/m, m = 0.01 kg,
    spring damping 0.1 N·s/m, dt = 1/60 s, no substeps, from rest at rest length."""
    scene = Scene.create(dt=1 / 60, steps=steps, integrator=integrator, precision="f64")
    cloth = add_cloth(scene, nx=8, ny=8, spacing=0.1, ks=1e5, kd=0.1, mass=0.01, pinned="top_corners")
    scene.add_force("gravity", g=G.tolist())
    return scene, cloth


def sag(x: np.ndarray, x0: np.ndarray) -> float:
    """Drop of the lowest point [m]: the lowest height at the start minus the lowest height now."""
    return float(x0[:, 1].min() - x[:, 1].min())


def test_stiff_cloth_settles_on_the_static_sag_where_symplectic_euler_is_stopped(tmp_path, capsys):
    scene, cloth = stiff_cloth("implicit_euler", steps=60)
    sim = Simulation(scene)
    assert check(sim)["verdict"] == "no_limit"
    traj = sim.run(every=6)
    assert np.isfinite(traj.x).all() and np.isfinite(traj.v).all()
    pins = cloth["pinned"]
    assert np.all(traj.x[:, pins] == traj.x[0, pins]) and np.all(traj.v[:, pins] == 0.0)  # pinned stay put

    # the reference: the equilibrium of the same springs and weights, by Newton in numpy (in the plane z = 0)
    ref = static_equilibrium(cloth["positions"][:, :2], cloth["mass"], pins, cloth["pairs"], cloth["ks"],
                             cloth["rest"], G[:2])
    assert ref["residual"] < 1e-9 * 0.01 * 9.81
    x0 = traj.x[0]
    sag_ref = sag(np.c_[ref["x"], np.zeros(len(x0))], x0)
    assert 1e-5 < sag_ref < 1e-4  # about 22 µm: ks = 1e5 N/m barely stretches
    assert abs(sag(traj.x[-1], x0) - sag_ref) <= 0.05 * sag_ref  # the bound
    # at rest after 1 s: the whole shape is the equilibrium, to well under a micrometre
    assert np.abs(traj.x[-1, :, :2] - ref["x"]).max() < 1e-9 and np.abs(traj.x[-1, :, 2]).max() == 0.0
    solver = sim.integrator
    assert solver.solves == 60 and solver.most_iterations < scene.simulation.cg_max_iterations

    # the same scene with symplectic Euler through the command line: the watchdog stops it
    explicit, _ = stiff_cloth("symplectic_euler", steps=60)
    assert stable_dt_for(Simulation(explicit)) < 1 / 60 / 50  # ω_max·dt ≈ 160: dt is about 80× its limit
    path = tmp_path / "stiff_cloth.json"
    path.write_text(json.dumps(explicit.model_dump(exclude_none=True)))
    assert main(["run", str(path), "--quiet"]) == 3
    assert "numerical blow-up at step" in capsys.readouterr().err


# -- the linear system, assembled densely in numpy ----------------------------------------
def spring_force(x, v, pairs, ks, kd, rest):
    """f_a = −[k_s (L − r) + k_d (Δv·d)] d on every particle, (n, 3) [N]."""
    l = x[pairs[:, 0]] - x[pairs[:, 1]]
    length = np.linalg.norm(l, axis=1)
    d = l / length[:, None]
    dv = v[pairs[:, 0]] - v[pairs[:, 1]]
    per = -(ks * (length - rest) + kd * (dv * d).sum(1))[:, None] * d
    f = np.zeros_like(x)
    np.add.at(f, pairs[:, 0], per)
    np.subtract.at(f, pairs[:, 1], per)
    return f


def dense_jacobians(x, pairs, ks, kd, rest, clamp=True):
    """∂f/∂x (of the elastic term; the damping term's x-dependence left out, as in
    Baraff & Witkin) and ∂f/∂v, each (3n, 3n), block by block from the spring formula;
    with `clamp`, the transverse factor 1 − r/L of compressed springs taken as 0 (what the
    engine solves with); without, the exact derivative."""
    n = len(x)
    Jx, Jv = np.zeros((3 * n, 3 * n)), np.zeros((3 * n, 3 * n))
    for (a, b), k, c, r in zip(pairs, ks, kd, rest):
        l = x[a] - x[b]
        length = np.linalg.norm(l)
        dd = np.outer(l, l) / length**2
        transverse = max(1 - r / length, 0.0) if clamp else 1 - r / length
        bx = -k * (dd + transverse * (np.eye(3) - dd))  # ∂f_a/∂x_a
        bv = -c * dd  # ∂f_a/∂v_a
        for p, q, sign in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
            Jx[3 * p:3 * p + 3, 3 * q:3 * q + 3] += sign * bx
            Jv[3 * p:3 * p + 3, 3 * q:3 * q + 3] += sign * bv
    return Jx, Jv


def test_dense_jacobian_is_the_derivative_of_the_spring_force():
    # the test's own ∂f/∂x against central differences of its force formula (elastic part)
    rng = np.random.default_rng(0)
    c = cloth_grid(3, 3, 0.1, ks=50.0)
    x = c["positions"] * 1.05 + rng.normal(scale=0.01, size=c["positions"].shape)
    zero = np.zeros_like(x)
    Jx, _ = dense_jacobians(x, c["pairs"], c["ks"], c["kd"], c["rest"], clamp=False)
    eps, fd = 1e-6, np.zeros_like(Jx)
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = eps
        plus = spring_force(x + e.reshape(x.shape), zero, c["pairs"], c["ks"], c["kd"], c["rest"])
        minus = spring_force(x - e.reshape(x.shape), zero, c["pairs"], c["ks"], c["kd"], c["rest"])
        fd[:, j] = (plus - minus).ravel() / (2 * eps)
    assert np.abs(fd - Jx).max() < 1e-7 * np.abs(Jx).max()


def dense_cloth_step(x, v, cloth: dict, mass: float, h: float, free: np.ndarray):
    """(A, b) of (M − h ∂f/∂v − h² ∂f/∂x) Δv = h (f + h ∂f/∂x v) for springs and gravity at
    (x, v), built densely here, restricted to the `free` coordinates (3n,) bool."""
    Jx, Jv = dense_jacobians(x, cloth["pairs"], cloth["ks"], cloth["kd"], cloth["rest"])
    f = spring_force(x, v, cloth["pairs"], cloth["ks"], cloth["kd"], cloth["rest"]) + mass * G
    A = (mass * np.eye(len(free)) - h * Jv - h * h * Jx)[np.ix_(free, free)]
    b = (h * (f.ravel() + h * Jx @ v.ravel()))[free]
    return A, b


def gauss_seidel_matrix(A: np.ndarray) -> np.ndarray:
    """M = (D + L) D⁻¹ (D + U) of A by 3×3 blocks in slot order (D: the diagonal blocks, L: the
    blocks below them): the symmetric Gauss–Seidel preconditioner."""
    D = np.zeros_like(A)
    for k in range(0, len(A), 3):
        D[k:k + 3, k:k + 3] = A[k:k + 3, k:k + 3]
    lower = np.tril(A - D) + D
    return lower @ np.linalg.solve(D, lower.T)


@pytest.mark.parametrize("preconditioner,tol", [("jacobi", 1e-6), ("gauss_seidel", 1e-6), ("gauss_seidel", 1e-2)])
def test_each_cg_solve_reaches_its_tolerance_in_the_dense_system(preconditioner, tol):
    # a 6 × 6 cloth stretched 5 % and held by its pinned border (so every spring stays in tension
    # and the system positive definite), jittered, its 16 inner particles moving; five steps, each
    # checked against (M − h ∂f/∂v − h² ∂f/∂x) Δv = h (f + h ∂f/∂x v) built and solved densely
    # here, the pinned particles' rows and columns removed (Δv = 0 there)
    rng = np.random.default_rng(7)
    h, ks, kd, mass = 1 / 60, 1e4, 0.5, 0.01
    border = [k for k in range(36) if k % 6 in (0, 5) or k // 6 in (0, 5)]
    c = cloth_grid(6, 6, 0.1, ks=ks, kd=kd, mass=mass, pinned=border)
    x0 = c["positions"] * 1.05 + rng.normal(scale=2e-4, size=c["positions"].shape)
    v0 = rng.normal(scale=0.02, size=x0.shape)
    v0[c["pinned"]] = 0.0
    scene = Scene.create(dt=h, steps=5, integrator="implicit_euler", precision="f64", cg_tolerance=tol,
                         cg_preconditioner=preconditioner)
    scene.add_particles(position=x0.tolist(), velocity=v0.tolist(), mass=mass, pinned=c["pinned"])
    scene.add_springs(pairs=c["pairs"].tolist(), ks=ks, kd=kd, rest_length=c["rest"].tolist())
    scene.add_force("gravity", g=G.tolist())
    sim = Simulation(scene)
    assert sim.integrator.preconditioner == preconditioner
    traj = sim.run(every=1)

    n = len(x0)
    free = np.repeat(~np.isin(np.arange(n), c["pinned"]), 3)
    sizes, relative = [], []
    for k in range(5):
        x, v = traj.x[k], traj.v[k]
        A, b = dense_cloth_step(x, v, c, mass, h, free)
        exact = np.linalg.solve(A, b)
        engine = (traj.v[k + 1] - v).ravel()[free]
        assert np.all((traj.v[k + 1] - v).ravel()[~free] == 0.0)
        # the stopping rule, in the dense system: ‖b − A Δv‖ ≤ tol ‖b‖ in the preconditioner's norm
        # ‖r‖² = r·P⁻¹r: Jacobi's P = diag(A); Gauss–Seidel's P = (D + L) D⁻¹ (D + U)
        P = np.diag(np.diag(A)) if preconditioner == "jacobi" else gauss_seidel_matrix(A)
        assert np.diag(P).min() > 0
        norm = lambda r: np.sqrt(r @ np.linalg.solve(P, r))  # noqa: E731
        relative.append(norm(b - A @ engine) / norm(b))
        assert relative[-1] <= tol * (1 + 1e-6)
        # what that implies for Δv: relative error in the P-norm ≤ κ(P^-1/2 A P^-1/2) · tol
        root = np.linalg.cholesky(P)
        eig = np.linalg.eigvalsh(np.linalg.solve(root, np.linalg.solve(root, A).T))
        assert eig.min() > 0
        p_norm = lambda u: np.sqrt(u @ (P @ u))  # noqa: E731
        assert p_norm(engine - exact) <= eig.max() / eig.min() * tol * p_norm(exact)
        sizes.append(np.abs(exact).max())
    assert sizes[0] > 1e-2 and min(sizes) > 1e-6  # real solves: the first recoil, then gravity and damping
    assert max(relative) > tol / 100  # CG stopped at the tolerance, not far below it
    assert sim.integrator.solves == 5 and sim.integrator.most_iterations < scene.simulation.cg_max_iterations


def test_gauss_seidel_takes_fewer_cg_iterations_than_jacobi_on_the_stiff_cloth():
    # the bench's cloth (bench/implicit.py) at 16 × 16, m = 0.1 kg, k_s = 1e5 N/m, in float64, ten steps
    # at the default tolerance 1e-6: measured 52–57 Jacobi iterations a step, 35–37 Gauss–Seidel
    # (0.67× in all); the same solution to the tolerance
    from taichi_particles.tools.bench.implicit import cloth_scene

    counts, x = {}, {}
    for preconditioner in ("jacobi", "gauss_seidel"):
        scene, _ = cloth_scene(16, 0.1, "implicit_euler")
        scene.simulation.precision, scene.simulation.cg_preconditioner = "f64", preconditioner
        sim = Simulation(scene)
        assert sim.integrator.preconditioner == preconditioner
        steps = []
        for _ in range(10):
            before = sim.integrator.iterations
            sim.step(1)
            steps.append(sim.integrator.iterations - before)
        counts[preconditioner], x[preconditioner] = np.array(steps), sim.positions()
        assert x[preconditioner].dtype == np.float64
    assert counts["jacobi"].min() > 40
    assert np.all(counts["gauss_seidel"] < counts["jacobi"])
    assert counts["gauss_seidel"].sum() <= 0.75 * counts["jacobi"].sum()
    assert np.abs(x["gauss_seidel"] - x["jacobi"]).max() < 1e-10


def free_cloth(stretch: float, jitter: float, spread: float) -> tuple[Scene, dict]:
    """A 6 × 6 cloth, no pins, no gravity, masses 5–20 g, k_s = 1e4 N/m, k_d = 0.3 N·s/m, dt = 1/60 s,
    CG to 1e-12: positions stretched by `stretch` and jittered by `jitter` [m]; velocities a drift,
    a spin of 1 rad/s about z and noise of `spread` [m/s]."""
    rng = np.random.default_rng(11)
    c = cloth_grid(6, 6, 0.1, ks=1e4, kd=0.3, mass=rng.uniform(0.005, 0.02, 36), pinned="none")
    x0 = c["positions"] * stretch + rng.normal(scale=jitter, size=c["positions"].shape)
    r = x0 - x0.mean(axis=0)
    v0 = [1.0, 0.5, -0.2] + np.c_[-r[:, 1], r[:, 0], 0 * r[:, 0]] + rng.normal(scale=spread, size=x0.shape)
    scene = Scene.create(dt=1 / 60, steps=120, integrator="implicit_euler", precision="f64", cg_tolerance=1e-12,
                         cg_max_iterations=1000)
    scene.add_particles(position=x0.tolist(), velocity=v0.tolist(), mass=c["mass"].tolist())
    scene.add_springs(pairs=c["pairs"].tolist(), ks=1e4, kd=0.3, rest_length=c["rest"].tolist())
    return scene, c


def assert_momentum_kept(scene, c):
    # Σ_i (∂f/∂x u)_i = 0 for springs, so Σ m Δv = −Σ r (the CG residual): kept to the solve's tolerance
    traj = Simulation(scene).run(every=10)
    m = c["mass"][None, :, None]
    momentum = (m * traj.v).sum(axis=1)
    scale = (m * np.abs(traj.v)).sum(axis=1).max()
    np.testing.assert_allclose(momentum, np.broadcast_to(momentum[0], momentum.shape), rtol=0, atol=1e-10 * scale)
    centre = (m * traj.x).sum(axis=1) / c["mass"].sum()
    drift = centre[0] + np.asarray(traj.t)[:, None] * momentum[0] / c["mass"].sum()
    np.testing.assert_allclose(centre, drift, rtol=0, atol=1e-10)
    return traj


def test_springs_conserve_momentum_under_implicit_euler_on_a_free_cloth():
    # stretched 5 %, spinning: every spring stays in tension (the linear system stays positive definite)
    scene, c = free_cloth(stretch=1.05, jitter=2e-4, spread=0.02)
    traj = assert_momentum_kept(scene, c)
    assert np.abs(traj.x[-1] - traj.x[0]).max() > 1.0  # it moved


def test_springs_conserve_momentum_under_implicit_euler_on_a_crumpled_cloth():
    # jittered by 1 cm on a 10 cm grid: some springs compressed to 70 % of their rest length
    scene, c = free_cloth(stretch=1.0, jitter=0.01, spread=0.5)
    assert_momentum_kept(scene, c)


def test_verlet_keeps_an_undamped_cloths_energy_bounded():
    # 6 × 6 cloth hung by its top corners, undamped, k_s = 100 N/m, m = 0.01 kg, from rest at
    # rest length: gravity swings it. dt = a tenth of the stable step (h·ω_max ≈ 0.2), 10⁴ steps.
    scene = Scene.create(dt=1e-3, steps=10_000, integrator="verlet", precision="f64")
    cloth = add_cloth(scene, nx=6, ny=6, spacing=0.1, ks=100.0, kd=0.0, mass=0.01, pinned="top_corners")
    scene.add_force("gravity", g=G.tolist())
    sim = Simulation(scene)
    h = 0.1 * stable_dt_for(sim)
    sim.set_dt(h)
    traj = sim.run(every=10)
    x, v = traj.x, traj.v
    m, p, ks, rest = cloth["mass"], cloth["pairs"], cloth["ks"], cloth["rest"]
    stretch = np.linalg.norm(x[:, p[:, 0]] - x[:, p[:, 1]], axis=2) - rest
    kinetic = 0.5 * (m * (v**2).sum(2)).sum(1)
    energy = kinetic + 0.5 * (ks * stretch**2).sum(1) - (m * (x @ G)).sum(1)
    scale = kinetic.max()  # the energy that moves between kinetic and potential
    assert scale > 0.01  # about 0.05 J: a real swing
    error = np.abs(energy - energy[0]) / scale
    assert error.max() < 1e-3
    half = len(error) // 2
    assert error[half:].max() < 2 * error[:half].max() + 1e-6  # bounded: no secular growth
