"""Accuracy contract: convergence orders, regression bounds and energy behaviour against closed forms.

Errors are the maximum over every step of the trajectory of ‖(Δx, Δv/ω)‖₂ (float64)."""
import math

import numpy as np
import pytest

from taichi_particles import Simulation
from taichi_particles.engine.integrators import INTEGRATORS
from taichi_particles.tools.bench.accuracy import bench_accuracy, integrator_names
from taichi_particles.tools.bench.problems import (
    PROBLEMS,
    convergence_order,
    eccentric_anomaly,
    phase_errors,
    scale,
    solve,
)

# Steps dt = T·2^-k in the asymptotic range of each method (same range rule as the benchmark).
# Kepler over one period: over ten, symplectic Euler's secular O(h²) phase error still
# outweighs its bounded O(h) error at these steps, and its slope reads ≈ 1.9.
RANGES = {
    "oscillator": (1.0, {"rk4": range(5, 10), "explicit_euler": range(10, 14), "implicit_euler": range(10, 14)},
                   range(7, 12)),
    "damped": (1.0, {"rk4": range(5, 10), "implicit_euler": range(9, 13)}, range(7, 12)),
    "projectile": (1.0, {"rk4": range(3, 8)}, range(5, 10)),
    "kepler": (0.1, {"rk4": range(7, 12), "explicit_euler": range(12, 16)}, range(9, 14)),
}


def max_errors(problem, integrator, ks, fraction=1.0):
    sim = Simulation(problem.scene(integrator, "f64", problem.period * 2.0 ** -ks[0]))
    dts, errors = [], []
    for k in ks:
        dt = problem.period * 2.0**-k
        t, x, v, blew = solve(sim, problem, dt, duration=fraction * problem.duration)
        assert not blew
        dts.append(dt)
        errors.append(phase_errors(problem, t, x, v).max())
    return dts, errors


@pytest.mark.parametrize("name", list(RANGES))
@pytest.mark.parametrize("integrator", integrator_names())
def test_convergence_order(name, integrator):
    fraction, special, default = RANGES[name]
    problem = PROBLEMS[name]
    dts, errors = max_errors(problem, integrator, list(special.get(integrator, default)), fraction)
    order, used = convergence_order(dts, errors, "f64", scale(problem))
    assert len(used) >= 3, errors
    assert abs(order - INTEGRATORS[integrator].order) <= 0.2, (order, errors)


@pytest.mark.parametrize("integrator,bound", [("verlet", 3.2e-4), ("symplectic_euler", 6.3e-3), ("rk4", 6.3e-9)])
def test_oscillator_regression_bounds(integrator, bound):
    """ω = 1, 10 periods, dt = 1e-2, float64 (measured: 2.94e-4, 5.77e-3, 5.85e-9)."""
    problem = PROBLEMS["oscillator"]
    sim = Simulation(problem.scene(integrator, "f64", 1e-2))
    t, x, v, _ = solve(sim, problem, 1e-2)
    assert t[-1] == pytest.approx(20 * math.pi, abs=1e-2)
    assert phase_errors(problem, t, x, v).max() <= bound


def energy_errors(integrator, dt=1e-2):
    """Max relative energy error of the oscillator over 10 and over 100 periods."""
    problem = PROBLEMS["oscillator"]
    sim = Simulation(problem.scene(integrator, "f64", dt))
    t, x, v, _ = solve(sim, problem, dt, duration=10 * problem.duration)
    energy = problem.energy(x[:, 1], v[:, 1])
    rel = np.abs(energy - energy[0]) / energy[0]
    return rel[: problem.steps(dt) + 1].max(), rel.max()


@pytest.mark.parametrize("integrator", ["symplectic_euler", "verlet"])
def test_symplectic_energy_error_stays_bounded(integrator):
    over_10, over_100 = energy_errors(integrator)
    assert 0 < over_100 <= 1.1 * over_10


def test_rk4_energy_drifts_slowly():
    over_10, over_100 = energy_errors("rk4")
    assert over_100 > 5 * over_10  # it grows with time (≈ linearly) ...
    assert over_100 < 1e-8  # ... but slowly


def test_float32_stops_improving():
    """RK4 in float32 reaches its best error at a coarse step, then rounding takes over."""
    problem = PROBLEMS["oscillator"]
    sim = Simulation(problem.scene("rk4", "f32", problem.period / 16))
    errors = {}
    for k in range(5, 11):
        t, x, v, _ = solve(sim, problem, problem.period * 2.0**-k)
        errors[k] = phase_errors(problem, t, x, v).max()
    best = min(errors, key=errors.get)
    assert best < 10 and errors[10] > 3 * errors[best]
    assert 1e-8 < errors[best] < 1e-5


def test_closed_forms_are_consistent():
    # Kepler: Newton solves Kepler's equation; the orbit conserves energy and closes after T
    M = np.linspace(0, 20 * np.pi, 1001)
    E = eccentric_anomaly(M, 0.5)
    np.testing.assert_allclose(E - 0.5 * np.sin(E), M, atol=1e-13)
    kepler = PROBLEMS["kepler"]
    t = np.linspace(0, kepler.duration, 2001)
    x, v = kepler.exact(t)
    energy = kepler.energy(x, v)
    np.testing.assert_allclose(energy, -0.5, atol=1e-13)  # −GM/2a
    np.testing.assert_allclose(kepler.exact(np.array([kepler.period]))[0], x[:1], atol=1e-12)
    # bouncing ball of radius r: the apex after bounce k is r + e^{2k} (h0 − r)
    ball = PROBLEMS["ball"]
    t = np.linspace(0, ball.duration, 200001)
    y = ball.exact(t)[0][:, 1]
    apex = y[1:-1][(y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])]
    r = Simulation(ball.scene("rk4", "f64", 0.1)).arrays["radius"][0]
    np.testing.assert_allclose(apex[:2], r + (1.0 - r) * np.array([0.8**2, 0.8**4]), rtol=1e-6)
    first_impact = math.sqrt(2 * (1.0 - r) / 9.81)
    assert ball.exact(np.array([first_impact]))[0][0, 1] == pytest.approx(r, abs=1e-12)  # centre meets the floor at r
    # projectile and damped oscillator: the closed forms start at the scene's initial state
    for name in ("projectile", "damped", "oscillator"):
        problem = PROBLEMS[name]
        sim = Simulation(problem.scene("rk4", "f64", 0.1))
        x0, v0 = problem.exact(np.zeros(1))
        np.testing.assert_allclose(sim.positions()[problem.particle], x0[0], atol=1e-15)
        np.testing.assert_allclose(sim.velocities()[problem.particle], v0[0], atol=1e-15)


def test_order_rule():
    dts = [2.0**-k for k in range(4, 10)]
    errors = [10.0] + [0.5 * d**2 for d in dts[1:]]  # one lost point at the coarsest step
    order, used = convergence_order(dts, errors, scale=1.0)
    assert order == pytest.approx(2.0) and len(used) == 5
    assert math.isnan(convergence_order(dts[:2], errors[:2])[0])


def test_quick_bench_writes_its_files(tmp_path):
    # two integrators keep it short (each compiles its kernels); test_convergence_order covers them all
    result = bench_accuracy(tmp_path, quick=True, problems=["oscillator"], integrators=["symplectic_euler", "rk4"])
    names = {p.name for p in result["files"]}
    assert {"accuracy.csv", "energy.csv", "accuracy.md", "work_precision_oscillator.png"} <= names
    assert all((tmp_path / n).stat().st_size > 0 for n in names)
    rk4 = next(s for s in result["summary"] if s["integrator"] == "rk4")
    assert rk4["order_max"] == pytest.approx(4.0, abs=0.2)
    assert "| rk4 | 4 |" in (tmp_path / "accuracy.md").read_text()
