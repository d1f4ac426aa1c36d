"""Wind fields (turbulence, vortex), drag in a wind, buoyancy: the device forces against
their formulas and numpy references, read off explicit Euler steps (Δv = h f / m)."""
import math

import numpy as np
import pytest
import taichi as ti

from taichi_particles import ParameterError, Part, Scene, SceneError, Simulation
from taichi_particles.engine.forces.flows import turbulence_velocity, vortex_velocity

TURBULENCE = dict(amplitude=0.8, scale=0.5, speed=2.0, k=0.3, seed=5)
VORTEX = dict(center=[0.3, -0.2, 0.1], axis=[1.0, 2.0, 2.0], strength=1.7, falloff=0.4, k=0.6)
EPS = 1e-4
"""central-difference step, in units of the field's length scale"""


def stencil(centres: np.ndarray, eps: float) -> np.ndarray:
    """Each centre followed by its six ±eps neighbours along x, y, z: (7 N, 3)."""
    offsets = np.vstack([np.zeros(3), eps * np.eye(3), -eps * np.eye(3)])
    return (centres[:, None, :] + offsets[None]).reshape(-1, 3)


def jacobians(u: np.ndarray, eps: float) -> np.ndarray:
    """∂u_a/∂x_b by central differences from values on `stencil` points: (N, 3, 3)."""
    u = u.reshape(-1, 7, 3)
    return np.stack([(u[:, 1 + b] - u[:, 4 + b]) / (2 * eps) for b in range(3)], axis=2)


def divergence_ratio(u: np.ndarray, eps: float) -> float:
    """max |∇·u| / ‖∇u‖_F over the stencils' centres."""
    grad = jacobians(u, eps)
    return float(np.max(np.abs(np.trace(grad, axis1=1, axis2=2)) / np.linalg.norm(grad, axis=(1, 2))))


def field_scene(points: np.ndarray, dt: float, force: str, precision: str = "f64", **params) -> Simulation:
    """Particles of 1 kg at rest at `points` under one force, explicit Euler: v1 = dt·f(x0, 0)."""
    scene = Scene.create(dt=dt, steps=1, integrator="explicit_euler", precision=precision)
    scene.add_particles(position=points.tolist(), mass=1.0)
    scene.add_force(force, **params)
    return Simulation(scene)


def force_over_next_step(sim: Simulation, dt: float):
    """(x_n, f(x_n, t_n)) read from one explicit Euler step: f = m (v_{n+1} − v_n)/h, m = 1 kg."""
    x, v = sim.positions(), sim.velocities()
    sim.step(1)
    return x, (sim.velocities() - v) / dt


# -- turbulence -------------------------------------------------------------------
def test_turbulence_is_divergence_free_in_numpy():
    rng = np.random.default_rng(0)
    centres = rng.uniform(-3, 3, (500, 3))
    eps = EPS * TURBULENCE["scale"]
    for t in (0.0, 1.3):
        u = turbulence_velocity(TURBULENCE, stencil(centres, eps), t)
        assert divergence_ratio(u, eps) < 1e-4  # central differences: (π ε / s)²/6 ≈ 2e-8 expected


def test_turbulence_rms_speed_is_the_amplitude():
    # over space and time the cross terms of Σ c_j cos θ_j average out: ⟨|u|²⟩ = A² · ½ Σ|c_j|² = A²
    rng = np.random.default_rng(1)
    for seed in (0, 1, 2):
        params = {**TURBULENCE, "seed": seed}
        x = rng.uniform(-50, 50, (100_000, 3)) * params["scale"]  # 100 eddies across
        times = rng.uniform(0, 500 / params["speed"], 10)  # one random time per tenth of the points
        u = np.vstack([turbulence_velocity(params, part, t) for part, t in zip(np.array_split(x, 10), times)])
        rms = math.sqrt(np.mean(np.sum(u * u, axis=1)))
        assert rms == pytest.approx(params["amplitude"], rel=0.02)  # stated tolerance 2% (seen: within 0.3%)


def test_turbulence_changes_with_time_only_at_nonzero_speed_and_seeds_differ():
    x = np.random.default_rng(2).uniform(-1, 1, (400, 3))
    a = TURBULENCE["amplitude"]
    u0 = turbulence_velocity(TURBULENCE, x, 0.0)
    moved = np.sqrt(np.mean(np.sum((turbulence_velocity(TURBULENCE, x, 0.5) - u0) ** 2, axis=1)))
    assert moved > 0.3 * a  # w_j·speed·t ≥ 0.5 rad per wave
    still = {**TURBULENCE, "speed": 0.0}
    assert np.array_equal(turbulence_velocity(still, x, 0.0), turbulence_velocity(still, x, 7.0))
    other = turbulence_velocity({**TURBULENCE, "seed": 6}, x, 0.0)
    assert np.sqrt(np.mean(np.sum((other - u0) ** 2, axis=1))) > 0.5 * a


def test_turbulence_on_the_device_equals_the_reference_and_is_divergence_free():
    dt, k, a = 0.05, TURBULENCE["k"], TURBULENCE["amplitude"]
    eps = EPS * TURBULENCE["scale"]
    points = stencil(np.random.default_rng(3).uniform(-1.5, 1.5, (60, 3)), eps)
    sim = field_scene(points, dt, "turbulence", **TURBULENCE)
    x, f = force_over_next_step(sim, dt)  # t = 0
    assert np.abs(f - k * turbulence_velocity(TURBULENCE, x, 0.0)).max() < 1e-9 * k * a
    assert divergence_ratio(f, eps) < 1e-4
    sim.step(39)
    x, f = force_over_next_step(sim, dt)  # t = 40 dt = 2 s
    assert np.abs(f - k * turbulence_velocity(TURBULENCE, x, 2.0)).max() < 1e-9 * k * a
    sim.set_param("forces.0.speed", 0.0)  # frozen in time: the pattern of t = 0 (no recompile)
    x, f = force_over_next_step(sim, dt)
    assert np.abs(f - k * turbulence_velocity({**TURBULENCE, "speed": 0.0}, x, 7.0)).max() < 1e-9 * k * a
    sim.set_param("forces.0.seed", 6)  # other waves, uploaded
    x, f = force_over_next_step(sim, dt)
    assert np.abs(f - k * turbulence_velocity({**TURBULENCE, "speed": 0.0, "seed": 6}, x, 0.0)).max() < 1e-9 * k * a


def test_turbulence_in_f32_keeps_its_phase_at_late_times():
    # t = 1000 s: w·speed·t ≈ 2000 rad, reduced mod 2π in float64 before the float32 part
    dt, params = 1000.0, {**TURBULENCE, "k": 1e-3}
    points = np.random.default_rng(4).uniform(-1, 1, (50, 3))
    sim = field_scene(points, dt, "turbulence", precision="f32", **params)
    sim.step(1)  # x1 = x0 + h v0 = x0
    x, f = force_over_next_step(sim, dt)
    assert np.abs(f - params["k"] * turbulence_velocity(params, x, dt)).max() < 1e-5 * params["k"] * params["amplitude"]


# -- vortex -----------------------------------------------------------------------
def vortex_frame():
    """â and two unit vectors e1, e2 with (e1, e2, â) orthonormal."""
    a = np.asarray(VORTEX["axis"]) / np.linalg.norm(VORTEX["axis"])
    e1 = np.cross(a, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return a, e1, np.cross(a, e1)


def circle(radius: float, height: float, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (count, 3) on a circle about the axis and the tangents dl/dφ there."""
    a, e1, e2 = vortex_frame()
    phi = 2 * np.pi * np.arange(count) / count
    c = np.asarray(VORTEX["center"]) + height * a
    x = c + radius * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    return x, radius * (-np.sin(phi)[:, None] * e1 + np.cos(phi)[:, None] * e2)


def test_vortex_on_the_device_equals_the_lamb_oseen_formula():
    dt, k, gamma, rc = 1.0, VORTEX["k"], VORTEX["strength"], VORTEX["falloff"]
    a, e1, _ = vortex_frame()
    rng = np.random.default_rng(5)
    eps = EPS * rc
    generic = rng.uniform(-1.5, 1.5, (200, 3))
    centres = stencil(rng.uniform(-1, 1, (30, 3)), eps)
    on_axis = np.asarray(VORTEX["center"]) + np.outer([-1.0, 0.0, 2.5], a)
    near_axis = np.asarray(VORTEX["center"]) + np.outer([1e-9, 1e-5, 0.02], e1)  # the series branch, q < 1e-3
    radii = (0.5 * rc, rc, 3 * rc)
    rings = [circle(r, 0.7, 64) for r in radii]
    points = np.vstack([generic, centres, on_axis, near_axis] + [x for x, _ in rings])
    sim = field_scene(points, dt, "vortex", **VORTEX)
    sim.step(1)
    u = sim.velocities() / (k * dt)  # v1 = h k u / m
    # the formula as written: u = Γ/(2π r⊥) (1 − exp(−r⊥²/r_c²)) θ̂, θ̂ = â × r̂⊥
    r = points - np.asarray(VORTEX["center"])
    rp = r - (r @ a)[:, None] * a
    rn = np.linalg.norm(rp, axis=1)
    off = rn > 1e-3 * rc
    theta_hat = np.cross(a, rp[off] / rn[off, None])
    exact = (gamma / (2 * np.pi * rn[off]) * (1 - np.exp(-rn[off] ** 2 / rc**2)))[:, None] * theta_hat
    scale = gamma / (2 * np.pi * rc)
    assert np.abs(u[off] - exact).max() < 1e-9 * scale
    assert np.abs(u - vortex_velocity(VORTEX, points)).max() < 1e-12 * scale  # near the axis too
    n_on = len(generic) + len(centres)
    assert np.all(u[n_on + 1] == 0)  # the centre itself: r⊥ = 0 exactly, no 0/0
    assert np.all(np.isfinite(u)) and np.abs(u[n_on:n_on + 3]).max() < 1e-14 * scale  # u → 0 on the axis
    assert np.abs(u @ a).max() < 1e-14 * scale  # u·â = 0
    assert divergence_ratio(u[len(generic):n_on], eps) < 1e-4
    start = n_on + 6
    for radius, (x, dl) in zip(radii, rings):  # ∮ u·dl = Γ (1 − exp(−R²/r_c²))
        uu = u[start:start + len(x)]
        start += len(x)
        assert np.sum(uu * dl) * 2 * np.pi / len(x) == pytest.approx(gamma * (1 - np.exp(-radius**2 / rc**2)), abs=1e-6)


def test_vortex_reference_is_divergence_free_and_has_its_circulation():
    gamma, rc = VORTEX["strength"], VORTEX["falloff"]
    eps = EPS * rc
    centres = np.random.default_rng(6).uniform(-1, 1, (300, 3))
    assert divergence_ratio(vortex_velocity(VORTEX, stencil(centres, eps)), eps) < 1e-4
    for radius in (0.1 * rc, rc, 10 * rc):
        x, dl = circle(radius, -0.4, 2000)
        circulation = np.sum(vortex_velocity(VORTEX, x) * dl) * 2 * np.pi / len(x)
        assert circulation == pytest.approx(gamma * (1 - np.exp(-radius**2 / rc**2)), abs=1e-6)


# -- drag in a wind ---------------------------------------------------------------
@pytest.mark.parametrize("integrator", ["symplectic_euler", "implicit_euler"])
def test_drag_relaxes_to_the_air_velocity(integrator):
    h, steps, kd, m = 1e-3, 2000, 0.8, 2.0
    air, v0 = np.array([1.5, -0.5, 0.25]), np.array([[0.0, 0.0, 0.0], [-2.0, 1.0, 3.0]])
    scene = Scene.create(dt=h, steps=steps, integrator=integrator, precision="f64")
    scene.add_particles(position=[[0, 0, 0], [1, 0, 0]], velocity=v0.tolist(), mass=m)
    scene.add_force("drag", kd=kd, air_velocity=air.tolist())
    traj = Simulation(scene).run(every=100)
    n = np.rint(np.asarray(traj.t) / h)[:, None, None]
    # the discrete solution: v_n = u + (v0 − u)(1 − h kd/m)^n (explicit in v), (1 + h kd/m)^−n (implicit)
    factor = (1 - h * kd / m) ** n if integrator == "symplectic_euler" else (1 + h * kd / m) ** -n
    assert np.abs(traj.v - (air + (v0 - air) * factor)).max() < 1e-12
    # and the ODE's: v(t) = u + (v0 − u) exp(−kd t/m), to first order in h: |Δ| ≤ (h kd/m)/(2e)|v0 − u|
    exact = air + (v0 - air) * np.exp(-kd * np.asarray(traj.t)[:, None, None] / m)
    assert np.abs(traj.v - exact).max() < 1e-4 * np.abs(v0 - air).max()


# -- buoyancy ---------------------------------------------------------------------
class SetTemperature(Part):
    """A test pre-step pass: slot i has T = 250 + 20 i + 5·step [K] during step `step`."""

    writes = ("temperature",)

    @ti.func
    def pre_step(self, system, step, h):
        s = system.state
        for i in range(s.n):
            s.temperature[i] = ti.cast(250 + 20 * i + 5 * step, s.real)


def test_buoyancy_is_m_beta_excess_temperature_up():
    h, beta, ambient, masses = 0.1, 0.02, 290.0, [0.5, 1.0, 2.0, 4.0]
    up = np.array([1.0, 2.0, 2.0]) / 3.0
    scene = Scene.create(dt=h, steps=2, integrator="explicit_euler", precision="f64")
    scene.add_particles(position=np.zeros((4, 3)).tolist(), mass=masses)
    scene.add_force("buoyancy", beta=beta, ambient=ambient, up=[1.0, 2.0, 2.0])  # normalised on load
    sim = Simulation(scene, passes=[SetTemperature()])
    m = np.asarray(masses)[:, None]
    for step in (0, 1):
        v = sim.velocities()
        sim.step(1)
        f = m * (sim.velocities() - v) / h
        temperature = 250.0 + 20.0 * np.arange(4) + 5.0 * step  # 250, 270 (both below ambient: they sink), 290, 310
        exact = m * beta * (temperature - ambient)[:, None] * up
        assert np.abs(f - exact).max() < 1e-12 * np.abs(exact).max()
        assert np.array_equal(sim.snapshot()["temperature"], temperature)
    assert np.all(f[0] * up < 0) and np.all(f[3] * up > 0)


# -- bad input --------------------------------------------------------------------
@pytest.mark.parametrize("force, params, key, words", [
    ("vortex", dict(falloff=0.0), "falloff", "greater than 0"),
    ("vortex", dict(falloff=-0.1), "falloff", "greater than 0"),
    ("vortex", dict(axis=[0, 0, 0]), "axis", "zero vector"),
    ("turbulence", dict(scale=-1.0), "scale", "greater than 0"),
    ("turbulence", dict(amplitude=-1.0), "amplitude", "greater than or equal to 0"),
    ("turbulence", dict(seed=1.5), "seed", "integer"),
    ("buoyancy", dict(up=[0, 0, 0]), "up", "zero vector"),
    ("buoyancy", dict(beta=-0.1), "beta", "greater than or equal to 0"),
    ("drag", dict(air_velocity=[1, 0]), "air_velocity", "3-vector"),
])
def test_bad_parameters_name_the_key(force, params, key, words):
    scene = Scene.create(dt=1e-3, steps=1)
    with pytest.raises(SceneError) as err:
        scene.add_force(force, **params)
    assert err.value.path == ("forces", 0, key) and words in err.value.message
    assert "\n" not in str(err.value)


def test_set_param_refuses_a_bad_falloff():
    sim = field_scene(np.zeros((1, 3)), 1e-3, "vortex", **VORTEX)
    with pytest.raises(ParameterError, match="falloff"):
        sim.set_param("forces.0.falloff", 0.0)


def test_readme_example_is_a_valid_scene(tmp_path):
    from pathlib import Path

    from taichi_particles import load_scene

    readme = (Path(__file__).parent.parent / "docs" / "guide" / "scene-files.md").read_text()  # moved from the README
    section = readme.split("**Wind fields and thermal forces**", 1)[1]
    forces = section.split("```toml\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "fields.toml"
    path.write_text("[simulation]\ndt = 1e-3\n" + forces)
    assert [f.type for f in load_scene(path).forces] == ["turbulence", "vortex"]
