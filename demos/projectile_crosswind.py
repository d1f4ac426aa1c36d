"""Three balls thrown alike into a crosswind: linear drag pulls each towards the wind, the
lightest most, and their trails show the paths bending downwind.

Drag in a wind of velocity u, f = −k (v − u) (`drag` with `air_velocity`), with gravity:
m v' = m g − k (v − u), so v relaxes to v∞ = u + m g/k with the time constant τ = m/k:

    v(t) = v∞ + (v0 − v∞) e^{−t/τ}
    x(t) = x0 + v∞ t + τ (v0 − v∞)(1 − e^{−t/τ})

Across the throw the ball drifts z(t) = u_z (t − τ (1 − e^{−t/τ})) downwind (v0_z = 0): a
light ball (small τ) is carried along, a heavy one hardly. tests/test_demos.py checks
every recorded position of the flight against x(t).
"""
import sys

from taichi_particles import Scene, demo_main

G = (0.0, -9.81, 0.0)  # [m/s²]
WIND = (0.0, 0.0, 3.0)  # u [m/s]: a crosswind, across the throw (+x)
KD = 0.1  # k [N·s/m]
MASSES = (0.03, 0.1, 1.0)  # [kg]: τ = m/k = 0.3, 1 and 10 s
COLORS = ((1.0, 0.45, 0.3), (1.0, 0.85, 0.3), (0.4, 0.7, 1.0))  # light: red, middle: yellow, heavy: blue
X0, V0 = (-2.5, 0.3, 0.0), (5.0, 6.5, 0.0)  # [m], [m/s]
RADIUS = 0.08  # [m]: the floor stops a ball's centre this high
STILL = 0.62  # the gallery's still: this far through the run (all three just landed)


def build(small: bool = False) -> Scene:
    """Three balls thrown into a crosswind, with drag, drawn with their trails."""
    scene = Scene.create(dt=1 / 240, duration=1.5 if small else 2.0, integrator="rk4", seed=1)
    for m, color in zip(MASSES, COLORS):
        scene.add_particles(position=[list(X0)], velocity=list(V0), mass=m, color=list(color), radius=RADIUS)
    scene.add_force("gravity", g=list(G))
    scene.add_force("drag", kd=KD, air_velocity=list(WIND))  # f = −k (v − u)
    scene.add_collider("plane", point=[0.0, 0.0, 0.0], normal=[0.0, 1.0, 0.0], restitution=0.3, friction=0.6)
    scene.output.every = 1  # every step into --dump (the test compares each with x(t))
    scene.render.trails = 90  # the whole flight (3 s of frames)
    scene.render.background = (0.55, 0.68, 0.82)  # a sky
    scene.render.camera = {"position": [0.6, 2.8, 7.6], "lookat": [0.9, 1.0, 1.3], "fov": 45.0}
    return scene


def main(argv=None) -> int:
    """Write the video (python demos/projectile_crosswind.py --help for the options); returns the exit status."""
    return demo_main(build, "projectile_crosswind", argv)


if __name__ == "__main__":
    sys.exit(main())
