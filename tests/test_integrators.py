"""Integrators against closed forms: free fall, projectile with drag and wind, oscillator orders."""
import numpy as np
import pytest
from helpers import INTEGRATORS, PARALLEL_COUNT, convergence_order, oscillator, oscillator_error, run

from taichi_particles import Scene, Simulation

G = np.array([0.0, -9.81, 0.0])


def free_fall(integrator, dt=0.01, steps=100):
    scene = Scene.create(dt=dt, steps=steps, integrator=integrator, precision="f64")
    scene.add_particles(position=[[0, 10, 0]], velocity=[2, 3, 0])
    scene.add_force("gravity", g=list(G))
    return run(scene)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_free_fall_matches_closed_form(integrator):
    t, x, v, _ = free_fall(integrator)
    x0, v0 = np.array([0, 10, 0]), np.array([2, 3, 0])
    exact = x0 + v0 * t[:, None] + 0.5 * G * t[:, None] ** 2
    # Second-order methods are exact for constant acceleration; the Euler
    # methods are off by exactly ∓ ½ g t dt (explicit lags, symplectic leads).
    offset = {"explicit_euler": -0.5, "symplectic_euler": 0.5}.get(integrator, 0.0)
    exact = exact + offset * G * t[:, None] * 0.01
    np.testing.assert_allclose(x[:, 0], exact, atol=1e-11)
    np.testing.assert_allclose(v[:, 0], v0 + G * t[:, None], atol=1e-11)


def test_projectile_with_linear_drag_and_wind():
    m, kd, k, wind = 2.0, 0.5, 0.3, np.array([4.0, 0.0, -1.0])
    x0, v0 = np.array([0.0, 1.0, 0.0]), np.array([3.0, 8.0, 0.0])
    scene = Scene.create(dt=1e-2, steps=300, integrator="rk4", precision="f64")
    scene.add_particles(position=[list(x0)], velocity=list(v0), mass=m)
    scene.add_force("gravity", g=list(G))
    scene.add_force("drag", kd=kd)
    scene.add_force("wind", k=k, velocity=list(wind))
    t, x, v, _ = run(scene)
    # m v' = m g − kd v + k w  ⇒  v = v∞ + (v0 − v∞) e^{−t/τ},  τ = m/kd,  v∞ = (m g + k w)/kd
    tau, v_inf = m / kd, (m * G + k * wind) / kd
    decay = np.exp(-t / tau)[:, None]
    v_exact = v_inf + (v0 - v_inf) * decay
    x_exact = x0 + v_inf * t[:, None] + tau * (v0 - v_inf) * (1 - decay)
    np.testing.assert_allclose(v[:, 0], v_exact, atol=1e-8)
    np.testing.assert_allclose(x[:, 0], x_exact, atol=1e-8)


EXPECTED_ORDER = {"explicit_euler": 1, "symplectic_euler": 1, "midpoint": 2, "rk4": 4, "verlet": 2}


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_oscillator_convergence_order(integrator):
    """Max phase-space error over one whole period, float64, dt = T/2^k."""
    period = 2 * np.pi / 2.0
    dts = [period / 2**k for k in range(7, 11)]
    sim = Simulation(oscillator(integrator, dts[0]))
    errors = []
    for dt in dts:  # one compiled simulation, dt is a kernel argument
        sim.reset()
        sim.set_dt(dt)
        traj = sim.run(steps=int(round(period / dt)))
        errors.append(oscillator_error(np.asarray(traj.t), traj.x, traj.v))
    order = convergence_order(dts, errors)
    assert abs(order - EXPECTED_ORDER[integrator]) <= 0.2, (order, errors)


def test_rk4_oscillator_is_accurate_in_absolute_terms():
    t, x, v, _ = run(oscillator("rk4", 1e-2, periods=10, k=1.0))
    assert oscillator_error(t, x, v, k=1.0) < 6.3e-9


@pytest.mark.parametrize("precision,dtype", [("f32", np.float32), ("f64", np.float64)])
def test_precision_selects_field_type(precision, dtype):
    scene = oscillator("symplectic_euler", 1e-2, precision=precision)
    sim = Simulation(scene)
    assert sim.positions().dtype == dtype


@pytest.mark.parametrize("count", [1, PARALLEL_COUNT])  # serial and parallel step kernels
def test_substeps_divide_the_step(count):
    scene = Scene.create(dt=1e-2, steps=100, integrator="explicit_euler", precision="f64", substeps=4)
    scene.add_particles(position=[[0, 0, 0]] * count)
    scene.add_force("gravity", g=list(G))
    t, x, v, _ = run(scene, every=25)
    # explicit Euler with h = dt/4 lags the closed form by exactly ½ g t h
    exact = 0.5 * G[1] * t**2 - 0.5 * G[1] * t * 2.5e-3
    np.testing.assert_allclose(x[:, 0, 1], exact, atol=1e-12)
    assert len(t) == 5
