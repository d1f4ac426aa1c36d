"""A chain of six masses on springs, hanging from a fixed point, released from the side: it
swings as a pendulum and stretches and bounces as a spring at the same time.

Each spring pulls with Hooke's law, f = −k_s (|x_a − x_b| − L) x̂_ab (plus a damping
k_d along it). At rest under gravity spring j (from the top, j = 1 … N) carries the weight
of the N − j + 1 masses below it, so it is stretched by

    Δ_j = (N − j + 1) m g / k_s

and mass k hangs at y_k = y_0 − Σ_{j ≤ k} (L + Δ_j). tests/test_demos.py lets the chain
settle under strong air drag (set_param, no recompile) and checks every mass's height.
"""
import math
import sys

from taichi_particles import Scene, demo_main

G = 9.81  # [m/s²]
N, MASS, KS, REST = 6, 0.1, 60.0, 0.25  # masses, [kg] each, [N/m], rest length L [m]
TOP = (0.0, 2.6, 0.0)  # the fixed point [m]
RELEASE = 80.0  # [degrees] from the vertical: where the straight, unstretched chain starts
AIR_DRAG = 0.002  # k_d [N·s/m] of `drag` (forces.1): a little air
STILL = 0.25  # the gallery's still: this far through the run


def build(small: bool = False, release: float = RELEASE) -> Scene:
    """A spring pendulum chain released from the side."""
    scene = Scene.create(dt=1 / 1000, duration=1.0 if small else 8.0)
    s, c = math.sin(math.radians(release)), math.cos(math.radians(release))
    points = [[TOP[0] + k * REST * s, TOP[1] - k * REST * c, TOP[2]] for k in range(N + 1)]
    scene.add_particles(position=points[:1], pinned=[0], color=[0.7, 0.7, 0.75], radius=0.04)  # the hook
    scene.add_particles(position=points[1:], mass=MASS, color=[1.0, 0.55, 0.25], radius=0.07)
    scene.add_springs(pairs=[[k, k + 1] for k in range(N)], ks=KS, kd=0.02, rest_length=REST)
    scene.add_force("gravity", g=[0.0, -G, 0.0])
    scene.add_force("drag", kd=AIR_DRAG)
    scene.render.trails = 20
    scene.render.background = (0.1, 0.11, 0.14)
    scene.render.ground = False
    scene.render.camera = {"position": [0.0, 1.6, 4.4], "lookat": [0.0, 1.5, 0.0], "fov": 45.0}
    return scene


def main(argv=None) -> int:
    """Write the video (python demos/spring_chain.py --help for the options); returns the exit status."""
    return demo_main(build, "spring_chain", argv)


if __name__ == "__main__":
    sys.exit(main())
