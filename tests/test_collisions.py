"""Plane collisions against closed forms: bounce apexes, friction decay, resting contact.

Particles have radius R: their centre meets the plane offset by R, so at rest it sits at y = R."""
import numpy as np
import pytest
from helpers import INTEGRATORS, run

from taichi_particles import Scene

G = 9.81
R = 2.0**-5  # particle radius [m], exact in float32 (the record stores radii as f32)


def floor_scene(dt, steps, position, velocity, integrator="symplectic_euler", restitution=0.8, friction=0.0,
                epsilon=1e-3, forces=()):
    scene = Scene.create(dt=dt, steps=steps, integrator=integrator, precision="f64")
    scene.add_particles(position=[position], velocity=velocity, radius=R)
    scene.add_force("gravity", g=[0, -G, 0])
    for force in forces:
        scene.add_force(**force)
    scene.add_collider("plane", point=[0, 0, 0], normal=[0, 2, 0], restitution=restitution, friction=friction,
                       epsilon=epsilon)
    return scene


def apexes(y):
    """Heights of the local maxima of a sampled curve (after the start)."""
    inner = (y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])
    return y[1:-1][inner]


@pytest.mark.parametrize("integrator", ["symplectic_euler", "verlet", "rk4"])
def test_bouncing_ball_apex_heights(integrator):
    e, h0 = 0.8, 1.0
    t, x, v, _ = run(floor_scene(1e-4, 30000, [0, h0, 0], [0, 0, 0], integrator, restitution=e, epsilon=1e-5))
    heights = apexes(x[:, 0, 1])[:3]
    expected = R + (h0 - R) * e ** (2 * np.arange(1, 4))  # apex after k bounces: the fall h0 − R shrinks by e^{2k}
    np.testing.assert_allclose(heights, expected, rtol=3e-3)


def test_friction_decay_on_plane():
    kf, v0 = 0.5, 1.5
    t, x, v, _ = run(floor_scene(1e-4, 5000, [0, R, 0], [v0, 0, 0], friction=kf))
    # Contact force cancels N·f = −m g; friction −k_f (−N·f) v_T ⇒ v_T(t) = v_T(0) e^{−k_f g t}
    np.testing.assert_allclose(v[:, 0, 0], v0 * np.exp(-kf * G * t), rtol=2e-3)
    assert np.all(x[:, 0, 1] == R)  # slides on the surface, never sinks
    assert np.all(v[:, 0, 1] == 0.0)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_resting_ball_neither_sinks_nor_jitters(integrator):
    t, x, v, _ = run(floor_scene(1e-3, 5000, [0.3, R, -0.2], [0, 0, 0], integrator))
    assert np.all(x[:, 0] == [0.3, R, -0.2])
    assert np.all(v[:, 0] == 0.0)


def test_ball_pushed_away_leaves_freely():
    # A steady upward push of 20 m/s² (wind, unit mass) beats gravity: y = ½ (20 − g) t²
    push = dict(type="wind", k=1.0, velocity=[0, 20.0, 0])
    t, x, v, _ = run(floor_scene(1e-3, 500, [0, R, 0], [0, 0, 0], "verlet", forces=[push]))
    np.testing.assert_allclose(x[:, 0, 1], R + 0.5 * (20 - G) * t**2, atol=1e-9)


def test_ball_thrown_up_from_rest_reaches_ballistic_apex():
    t, x, v, _ = run(floor_scene(1e-4, 3000, [0, R, 0], [0, 2.0, 0], "verlet"))
    assert x[:, 0, 1].max() - R == pytest.approx(2.0**2 / (2 * G), rel=1e-4)


def test_dropped_ball_comes_to_rest_on_the_floor():
    # Exact rest needs ε > k_r g h (0.5 · 9.81 · 1e-4 < 1e-3): once it bounces every step, each
    # rebound k_r (g h − u) is below ε and zeroed (with ε < k_r g h a rebound k_r g h / (1 + k_r) persists)
    t, x, v, _ = run(floor_scene(1e-4, 20000, [0, 0.5, 0], [0, 0, 0], restitution=0.5), every=100)
    assert abs(x[-1, 0, 1] - R) < 1e-12 and abs(v[-1, 0, 1]) < 1e-12
    assert x[:, 0, 1].min() >= R  # never closer than its radius at a frame
