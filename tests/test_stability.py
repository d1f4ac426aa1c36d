"""Stability: linear theory of each integrator, measured limits, and the stable-step helper."""
import math

import numpy as np
import pytest

from taichi_particles import Scene, Simulation
from taichi_particles.engine import stability
from taichi_particles.engine.integrators import INTEGRATORS
from taichi_particles.engine.stability import (
    ONE_STEP,
    amplification,
    check_report,
    omega_max,
    stable_dt_for,
    stable_step,
    theory_limit,
)
from taichi_particles.tools.bench.stability import bisect, cloth_fails, cloth_scene, spring_limits

# Reference limits (h·ω). Verlet at ζ = 0.1: the engine evaluates a(t+h) with the predicted
# velocity v + h a(t), whose limit is 1.8435; 1.91 belongs to the v + h/2 a(t) predictor (below).
REFERENCE = {
    0.0: {"symplectic_euler": 2.0, "verlet": 2.0, "rk4": 2 * math.sqrt(2), "explicit_euler": 0.0, "midpoint": 0.0,
          "implicit_euler": math.inf},
    0.1: {"explicit_euler": 0.200, "symplectic_euler": 1.81, "verlet": 1.8435, "midpoint": 1.05, "rk4": 2.95,
          "implicit_euler": math.inf},
}


@pytest.mark.parametrize("zeta", [0.0, 0.1])
def test_theory_limits_match_reference_values(zeta):
    for name, expected in REFERENCE[zeta].items():
        got = theory_limit(name, zeta)
        if math.isinf(expected) or expected == 0.0:
            assert got == expected, name
        else:
            assert got == pytest.approx(expected, abs=5e-3), name


def test_verlet_with_half_step_velocity_predictor_would_give_1_91(monkeypatch):
    def half_step_verlet(A, y, h):
        x, v = y[:, 0], y[:, 1]
        a0 = A[1, 0] * x + A[1, 1] * v
        x1 = x + h * v + 0.5 * h * h * a0
        a1 = A[1, 0] * x1 + A[1, 1] * (v + 0.5 * h * a0)
        return np.stack([x1, v + 0.5 * h * (a0 + a1)], axis=1)

    monkeypatch.setitem(ONE_STEP, "verlet_half_predictor", half_step_verlet)
    assert theory_limit("verlet_half_predictor", 0.1) == pytest.approx(1.91, abs=5e-3)


@pytest.mark.parametrize("name", [n for n in INTEGRATORS if n in ONE_STEP])
def test_linear_model_is_the_engines_step(name):
    """One engine step from two initial states equals M(h) applied to them (damped, 1-D)."""
    h, k, kd = 0.3, 1.0, 0.2
    starts = np.array([[1.0, 0.0], [1.0, 0.7]])  # (x, v); x ≠ 0 keeps the spring direction defined
    scene = Scene.create(dt=h, steps=1, integrator=name, precision="f64")
    for row, (x0, v0) in enumerate(starts):
        scene.add_particles(position=[[0, 3 * row, 0], [x0, 3 * row, 0]], velocity=[[0, 0, 0], [v0, 0, 0]],
                            mass=[1.0, 1.0], pinned=[0])
        scene.add_springs(pairs=[[2 * row, 2 * row + 1]], ks=k, kd=kd, rest_length=0.0)
    sim = Simulation(scene)
    sim.step(1)
    engine = np.stack([sim.positions()[1::2, 0], sim.velocities()[1::2, 0]], axis=1)
    M = amplification(name, [h], omega=math.sqrt(k), c=kd)[0]
    np.testing.assert_allclose(engine, starts @ M.T, rtol=0, atol=1e-14)


@pytest.fixture(scope="module")
def measured():
    return spring_limits([0.0, 0.1, 1.0], [1000])


@pytest.mark.parametrize("name", ["symplectic_euler", "verlet", "rk4"])
@pytest.mark.parametrize("zeta", [0.0, 0.1, 1.0])
def test_measured_limits_within_3_percent_of_theory(measured, name, zeta):
    if (name, zeta) == ("rk4", 1.0):
        # Critically damped, RK4's one-step map is far from normal: at h·ω = 2.65…2.785 its
        # eigenvalues are inside the unit disc but the energy passes 100× its start on the way
        # (transient growth), so the energy criterion stops 5 % short of the eigenvalue limit.
        pytest.skip("transient growth, see comment")
    row = next(r for r in measured if r["integrator"] == name and r["zeta"] == zeta)
    assert row["measured_1000"] == pytest.approx(row["theory"], rel=0.03)


def test_methods_without_a_stable_range_depend_on_the_number_of_steps(measured):
    short = {r["integrator"]: r["measured_1000"] for r in measured if r["zeta"] == 0.0}
    longer = {r["integrator"]: r["measured_10000"] for r in spring_limits([0.0], [10000], names=["explicit_euler", "midpoint"])}
    for name in ("explicit_euler", "midpoint"):
        assert theory_limit(name, 0.0) == 0.0
        assert 0 < longer[name] < 0.7 * short[name]
    # explicit Euler: energy × (1 + h²ω²) per step, so 100× after N steps at h·ω = √(100^(1/N) − 1)
    assert short["explicit_euler"] == pytest.approx(math.sqrt(100 ** (1 / 1000) - 1), rel=2e-3)


def test_bisect_finds_a_threshold():
    assert bisect(lambda x: x > 1.2345, 1e-3, 4.0, rel=1e-6) == pytest.approx(1.2345, rel=1e-6)
    assert bisect(lambda x: True, 1e-3, 4.0) == 0.0
    assert bisect(lambda x: False, 1e-3, 4.0) == math.inf


def test_drag_only_limit_is_two_over_rate():
    scene = Scene.create(dt=1e-3, steps=1, integrator="explicit_euler")
    scene.add_particles(position=[[0, 0, 0]], mass=2.0)
    scene.add_force("drag", kd=4.0)
    assert stable_dt_for(Simulation(scene)) == pytest.approx(2 * 2.0 / 4.0, rel=1e-9)
    assert stable_step("rk4", 0.0, 1.0) == pytest.approx(2.785, abs=1e-3)


def oscillator(integrator, k=400.0, kd=0.0, dt=1e-3, substeps=1):
    """A unit mass on a spring at its rest length to a pinned anchor: ω = √k along the
    spring (the only stiff direction), damping rate k_d."""
    scene = Scene.create(dt=dt, steps=100, integrator=integrator, precision="f64", substeps=substeps)
    scene.add_particles(position=[[0, 0, 0], [1, 0, 0]], velocity=[[0, 0, 0], [0.5, 0, 0]], mass=[1.0, 1.0], pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=k, kd=kd)
    return scene


def test_helper_on_a_single_spring():
    sim = Simulation(oscillator("rk4"))
    assert omega_max(sim) == pytest.approx((20.0, 20.0), rel=1e-12)
    assert stable_dt_for(sim) == pytest.approx(2 * math.sqrt(2) / 20, rel=1e-9)
    assert stable_dt_for(Simulation(oscillator("explicit_euler"))) == 0.0
    # k_d = 4 N·s/m: ζ = 4 / (2·20) = 0.1, explicit Euler's limit h·ω = 2ζ
    assert stable_dt_for(Simulation(oscillator("explicit_euler", kd=4.0))) == pytest.approx(0.2 / 20, rel=1e-6)


def test_no_springs_no_limit_and_unknown_models(monkeypatch):
    scene = Scene.create(dt=1e-3, steps=1, integrator="verlet")
    scene.add_particles(position=[[0, 0, 0]])
    scene.add_force("gravity")
    sim = Simulation(scene)
    assert stable_dt_for(sim) == math.inf and "unbounded" in check_report(sim)
    monkeypatch.delitem(ONE_STEP, "verlet")
    assert math.isnan(stable_dt_for(sim)) and "not assessed" in check_report(sim)


def test_check_report_verdicts():
    fine = check_report(Simulation(oscillator("symplectic_euler", dt=0.05)))
    assert "ω_max ≈ 20 rad/s" in fine and "Verdict: OK" in fine and "0.1 s" in fine  # limit 2/20
    bad = check_report(Simulation(oscillator("symplectic_euler", dt=0.2)))
    assert "Verdict: UNSTABLE" in bad and "substeps ≥ 3" in bad
    never = check_report(Simulation(oscillator("explicit_euler")))
    assert "UNSTABLE AT ANY dt" in never


def test_auto_substeps_make_a_too_large_step_stable():
    dt = 0.25  # 2.5× symplectic Euler's limit 2/ω = 0.1 s
    with pytest.raises(Exception):
        Simulation(oscillator("symplectic_euler", dt=dt)).run(steps=400)
    sim = Simulation(oscillator("symplectic_euler", dt=dt, substeps="auto"))
    assert sim.system.substeps == math.ceil(dt / (0.9 * 0.1))
    x = sim.run(steps=400).x[:, 1, 0]
    # stable: bounded near the exact amplitude v0/ω = 0.025 m (symplectic Euler at h·ω = 1.67
    # stretches it by 1/√(1 − (hω/2)²) = 1.8 along x)
    assert np.abs(x - 1).max() < 0.05


@pytest.mark.parametrize("name", ["symplectic_euler", "verlet", "rk4"])
def test_stable_dt_holds_on_a_cloth(name):
    """Free cloth (corners pinned, undamped, linear regime): 10⁴ clean steps at 0.95× the
    predicted step, a detected blow-up at 1.05×."""
    sim = Simulation(cloth_scene(name, 12, hanging=False, kd=0.0))
    dt = stable_dt_for(sim)
    assert 0 < dt < math.inf
    assert cloth_fails(sim, 0.95 * dt, 10_000) is None
    assert np.abs(sim.positions()).max() < 1.0  # and nothing grew
    assert cloth_fails(sim, 1.05 * dt, 10_000) is not None


def test_gershgorin_step_is_safe_and_smaller():
    sim = Simulation(cloth_scene("verlet", 8, hanging=True))
    c = stability.check(sim)
    assert c["limit_safe"] <= c["limit"]
    assert cloth_fails(sim, c["limit_safe"], 2000) is None
