"""Chaos: two double pendulums of stiff springs, started 1e-9 m apart, swing together for
seconds and then go their own ways.

Each arm is a stiff spring (k_s = 2·10⁴ N/m, 1 m long: it stretches by millimetres), so
the pair is a double pendulum, whose motion from large angles is chaotic: a separation δ
grows on average as δ(t) ≈ δ_0 e^{λ t} (λ > 0, the largest Lyapunov exponent) until it is
as large as the pendulum. The two copies hang from the same fixed point, differ only in
the lower bob's start (δ_0 = 1e-9 m in x), and never interact; the run is in float64
(float32 could not even represent δ_0 at 1 m). tests/test_demos.py checks that δ grows
from 1e-9 m past 1e-3 m and that a line fitted to log δ(t) rises (λ > 0).
"""
import math
import sys

from taichi_particles import Scene, demo_main

G = 9.81  # [m/s²]
L, MASS, KS = 1.0, 1.0, 2.0e4  # arm length [m], bob mass [kg], arm stiffness [N/m]
TOP = (0.0, 2.4, 0.0)  # the fixed point [m]
ANGLES = (175.0, 150.0)  # [degrees] from straight down: upper arm, lower arm
DELTA0 = 1e-9  # [m]: copy B's lower bob starts this far from copy A's (in x)
COLORS = ((1.0, 0.55, 0.2), (0.3, 0.8, 1.0))  # copy A orange, copy B cyan
LOWER_A, LOWER_B = 2, 4  # particle indices of the lower bobs (0 is the fixed point)
STILL = 1.0  # the gallery's still: the last frame


def build(small: bool = False) -> Scene:
    """Two double pendulums of stiff springs started 1e-9 m apart."""
    scene = Scene.create(dt=1 / 1000, duration=7.5 if small else 16.0, integrator="rk4", precision="f64")
    a1, a2 = (math.radians(a) for a in ANGLES)
    upper = [TOP[0] + L * math.sin(a1), TOP[1] - L * math.cos(a1), TOP[2]]
    lower = [upper[0] + L * math.sin(a2), upper[1] - L * math.cos(a2), TOP[2]]
    scene.add_particles(position=[list(TOP)], pinned=[0], color=[0.75, 0.75, 0.8], radius=0.05)  # particle 0
    for copy, color in enumerate(COLORS):  # particles 1, 2 (A) and 3, 4 (B)
        shifted = [lower[0] + copy * DELTA0, lower[1], lower[2]]
        scene.add_particles(position=[upper, shifted], mass=MASS, color=list(color), radius=0.09)
    arms = [[0, 1], [1, 2], [0, 3], [3, 4]]
    scene.add_springs(pairs=arms, ks=KS, rest_length=L)  # rest lengths L: B's lower arm starts stretched by ~1e-9 m
    scene.add_force("gravity", g=[0.0, -G, 0.0])
    scene.render.trails = 45  # the last 1.5 s of each lower bob (and upper bob)
    scene.render.background = (0.06, 0.06, 0.09)
    scene.render.ground = False
    scene.render.camera = {"position": [0.0, 2.3, 5.9], "lookat": [0.0, 2.3, 0.0], "fov": 45.0}
    return scene


def separation(x) -> "np.ndarray":
    """δ = |x_B − x_A| [m] of the lower bobs, (F,), from positions x (F, N, 3)."""
    import numpy as np

    return np.linalg.norm(x[:, LOWER_B] - x[:, LOWER_A], axis=1)


def main(argv=None) -> int:
    """Write the video (python demos/double_pendulum.py --help for the options); returns the exit status."""
    return demo_main(build, "double_pendulum", argv)


if __name__ == "__main__":
    sys.exit(main())
