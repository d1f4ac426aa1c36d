"""Three balls dropped side by side onto a floor with restitution e = 0.9, 0.7 and 0.5: each
bounce rises to e² of the one before.

At the floor the normal velocity reverses and shrinks, v' = −e v (the course notes' v' =
−k_r v_N + v_T). A ball that hits at speed v = √(2 g h) leaves at e v and climbs to
h' = (e v)²/(2 g) = e² h, so its n-th bounce peaks at h_n = e^{2n} h_0 (heights of the
ball's bottom above the floor). tests/test_demos.py checks the ratio of successive peaks.
"""
import sys

from taichi_particles import Scene, demo_main

G = 9.81  # [m/s²]
RESTITUTION = (0.9, 0.7, 0.5)  # e of each ball's strip of floor
COLORS = ((0.35, 0.75, 1.0), (1.0, 0.8, 0.3), (1.0, 0.4, 0.35))
DROP = 2.0  # h_0 [m]: the balls' bottoms start this high
RADIUS = 0.12  # [m]
SPACING = 0.8  # [m] between the balls (x)
STILL = 0.3  # the gallery's still: this far through the run


def build(small: bool = False) -> Scene:
    """Three balls bouncing with restitution 0.9, 0.7 and 0.5."""
    scene = Scene.create(dt=1 / 1000, duration=2.2 if small else 5.0)
    for k, color in enumerate(COLORS):
        scene.add_particles(position=[[(k - 1) * SPACING, DROP + RADIUS, 0.0]], color=list(color), radius=RADIUS)
    scene.add_force("gravity", g=[0.0, -G, 0.0])
    for k, e in enumerate(RESTITUTION):  # each ball over its own strip of floor (a box), with its own e
        scene.add_collider("box", center=[(k - 1) * SPACING, -0.05, 0.0], half_extents=[SPACING / 2 - 0.03, 0.05, 0.5],
                           restitution=e, friction=0.0)
    scene.add_collider("plane", point=[0.0, -0.1, 0.0], normal=[0.0, 1.0, 0.0])  # the ground the slabs lie on
    scene.output.every = 1  # every step into --dump (the test finds each bounce's peak)
    scene.render.background = (0.12, 0.13, 0.16)
    scene.render.hud = True  # the time and a scale bar: read the heights off the picture
    scene.render.camera = {"position": [0.0, 1.0, 4.3], "lookat": [0.0, 1.0, 0.0], "fov": 40.0}
    return scene


def main(argv=None) -> int:
    """Write the video (python demos/bounce_heights.py --help for the options); returns the exit status."""
    return demo_main(build, "bounce_heights", argv)


if __name__ == "__main__":
    sys.exit(main())
