"""Air pressure on cloth triangles against a numpy evaluation of f_t = ½ ρ C A (u·n̂)|u·n̂| n̂."""
import numpy as np
import pytest

from taichi_particles import Scene, SceneError, Simulation


def pressure_forces(x, v, triangles, wind, rho, cd):
    """Per-particle forces [N], (n, 3), written from the formula independently of the engine."""
    f = np.zeros_like(x)
    for a, b, c in triangles:
        area_normal = 0.5 * np.cross(x[b] - x[a], x[c] - x[a])
        area = np.linalg.norm(area_normal)
        n = area_normal / area
        un = (np.asarray(wind) - (v[a] + v[b] + v[c]) / 3) @ n
        for k in (a, b, c):
            f[k] += 0.5 * rho * cd * area * un * abs(un) * n / 3
    return f


def sheet(wind, velocity=(0.0, 0.0, 0.0), tilt=0.0):
    scene = Scene.create(dt=1e-4, steps=1, precision="f64")
    scene.add_cloth(resolution=[3, 4], spacing=0.2, plane="xy", mass=0.01, velocity=list(velocity))
    scene.add_force("aerodynamic", velocity=list(wind), density=1.2, drag=1.3)
    sim = Simulation(scene)
    if tilt:  # bend the sheet so the triangles face different ways
        x = sim.arrays["x"].copy()
        x[:, 2] = tilt * np.sin(3 * x[:, 0]) * x[:, 1]
        sim.arrays["x"] = x
        sim.reset()
    return sim


@pytest.mark.parametrize("tilt", [0.0, 0.7])
def test_one_step_from_the_pressure_force_matches_the_formula(tilt):
    wind = (1.0, -2.0, -6.0)
    sim = sheet(wind, velocity=(0.3, 0.0, 0.5), tilt=tilt)
    x0, v0 = sim.positions().astype(np.float64), sim.velocities().astype(np.float64)
    triangles = sim.model.header.triangles
    sim.step(1)
    dv = (sim.velocities() - v0) / sim.dt * 0.01  # m Δv / h: the force (symplectic Euler, no other force)
    expected = pressure_forces(x0, v0, triangles, wind, 1.2, 1.3)
    assert np.abs(expected).max() > 1e-3  # the check is not vacuous
    np.testing.assert_allclose(dv, expected, rtol=1e-9, atol=1e-12)


def test_flat_sheet_square_to_the_wind_feels_half_rho_c_area_u_squared():
    sim = sheet((0.0, 0.0, -5.0))
    v0 = sim.velocities().copy()
    sim.step(1)
    total = ((sim.velocities() - v0) / sim.dt * 0.01).sum(axis=0)
    area = 0.4 * 0.6  # (3 − 1)·0.2 by (4 − 1)·0.2
    np.testing.assert_allclose(total, [0.0, 0.0, -0.5 * 1.2 * 1.3 * area * 25.0], rtol=1e-12, atol=1e-14)


def test_edge_on_wind_pushes_nothing():
    sim = sheet((4.0, 1.0, 0.0))
    v0 = sim.velocities().copy()
    sim.step(1)
    assert np.abs(sim.velocities() - v0).max() < 1e-12


def test_without_triangles_it_is_a_one_line_scene_error():
    scene = Scene.create(dt=1e-3, steps=1)
    scene.add_particles(position=[[0.0, 0.0, 0.0]])
    scene.add_force("gravity")
    scene.add_force("aerodynamic")
    with pytest.raises(SceneError, match=r"forces\.1.*triangles of a \[\[cloth\]\]"):
        Simulation(scene)
    fine = Scene.create(dt=1e-3, steps=1)  # and the half-built simulation left nothing broken behind
    fine.add_particles(position=[[0.0, 0.0, 0.0]])
    fine.add_force("gravity")
    sim = Simulation(fine)
    sim.step(1)
    assert sim.positions()[0, 1] < 0
