"""Implicit Euler (Baraff & Witkin 1998): exact on linear springs, stable where explicit methods explode."""
import math

import numpy as np
import pytest

from taichi_particles import Scene, Simulation, SimulationBlowUp
from taichi_particles.engine.stability import amplification, check, stable_dt_for
from taichi_particles.scene.builders import add_cloth


def test_one_newton_step_is_exact_backward_euler_on_a_linear_spring():
    # a zero-rest-length spring to a pinned anchor is linear (∂f/∂x = −k I): one Newton step
    # solves backward Euler exactly, so the run equals the one-step map (I − hA)⁻¹ of stability.py
    k, h, steps = 4.0, 0.05, 100
    scene = Scene.create(dt=h, steps=steps, integrator="implicit_euler", precision="f64", cg_tolerance=1e-12)
    scene.add_particles(position=[[0, 0, 0], [1, 0, 0]], velocity=[[0, 0, 0], [0, 0.5, 0]], pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=k, rest_length=0.0)
    sim = Simulation(scene)
    traj = sim.run(every=1)
    M = amplification("implicit_euler", [h], omega=math.sqrt(k))[0]
    y = np.array([[1.0, 0.0], [0.0, 0.5]])  # rows: (x, v) of the x and y components
    exact = [y]
    for _ in range(steps):
        exact.append(exact[-1] @ M.T)
    exact = np.array(exact)
    assert np.abs(traj.x[:, 1, :2] - exact[:, :, 0]).max() < 1e-12
    assert np.abs(traj.v[:, 1, :2] - exact[:, :, 1]).max() < 1e-12
    assert np.all(traj.x[:, 0] == 0)  # the anchor is a constraint


def cloth_scene(integrator: str, ks: float, dt: float, steps: int, n: int = 12) -> Scene:
    """An n × n cloth hung by one corner (particle 0), so it swings down a long way."""
    scene = Scene.create(dt=dt, steps=steps, integrator=integrator, precision="f64")
    add_cloth(scene, nx=n, ny=n, spacing=0.05, ks=ks, kd=0.5, mass=0.01, pinned=[0])
    scene.add_force("gravity")
    return scene


def energy(sim, x, v) -> float:
    """Kinetic + spring + gravitational energy [J] of a cloth state."""
    a = sim.springs.arrays()
    p, m = a["pairs"], sim.arrays["mass"]
    stretch = np.linalg.norm(x[p[:, 0]] - x[p[:, 1]], axis=1) - a["rest"]
    return float(0.5 * (m * (v**2).sum(1)).sum() + 0.5 * (a["ks"] * stretch**2).sum() + 9.81 * (m * x[:, 1]).sum())


def test_stiff_cloth_is_stable_with_implicit_euler_where_explicit_methods_explode():
    ks, dt, steps = 1e4, 1 / 60, 120  # ω_max·dt ≈ 3.2·√(ks/m)·dt ≈ 53: far past every explicit limit
    for explicit in ("symplectic_euler", "verlet", "rk4"):
        with pytest.raises(SimulationBlowUp):
            Simulation(cloth_scene(explicit, ks, dt, steps)).run(every=10)
    sim = Simulation(cloth_scene("implicit_euler", ks, dt, steps))
    assert stable_dt_for(sim) == math.inf and check(sim)["verdict"] == "no_limit"
    traj = sim.run(every=10)
    x, v = traj.x, traj.v
    assert np.isfinite(x).all() and np.isfinite(v).all()
    assert np.all(x[:, 0] == x[0, 0])  # the pinned corner never moves
    assert x[:, 11, 1].min() < x[0, 11, 1] - 0.2  # the free top corner swings down under gravity
    reach = np.linalg.norm(x - x[0, 0], axis=2).max(axis=1)  # farthest particle from the pin
    assert reach.max() < 1.02 * reach[0]  # and the stiff cloth barely stretches while it does
    energies = [energy(sim, x[k], v[k]) for k in range(len(traj))]
    assert max(energies[1:]) <= energies[0] + 1e-9  # backward Euler only dissipates
    solver = sim.integrator
    assert solver.solves == steps and 1 <= solver.most_iterations < 200  # every step converged within the cap
