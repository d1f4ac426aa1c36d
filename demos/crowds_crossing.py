"""Two crowds cross a square: 2 × 800 walkers (boids kept on the ground, plane = "xz"), red
heading east and blue heading north, each aligned with its own crowd and keeping its distance
from everyone; they weave through each other and around a fountain (a sphere collider) in the
middle of the square. Separation counts every walker, alignment only one's own crowd.
"""
import sys

from taichi_particles import Scene, demo_main

WALKER = dict(speed=[1.0, 1.4], max_speed=1.5, min_speed=0.3, plane="xz", radius=0.22,
              separation={"weight": 1.0, "radius": 0.6}, alignment={"weight": 1.0, "radius": 2.0},
              cohesion={"weight": 0.0, "radius": 2.0}, view_angle=220.0, max_force=200.0, mass=70.0,
              avoid={"weight": 3.0, "distance": 1.5})
"""a walker: 70 kg, about 1.3 m/s, keeps 0.6 m from others, sees 220° ahead; no cohesion (a
crowd walking to a goal is held together by the goal, not by its members)"""


STILL = 0.7
"""the gallery's still: the crowds in each other"""


def build(small: bool = False) -> Scene:
    """2 × 800 walkers (small: 2 × 150) for 18 s (small: 1 s)."""
    count, duration = (150, 1.0) if small else (800, 18.0)
    scene = Scene.create(dt=1 / 30, duration=duration, seed=11)
    y = WALKER["radius"]
    scene.add_flock(count=count, box=[[-24, y, -8], [-10, y, 8]], goal={"point": [60, y, 0], "weight": 1.0},
                    color=[0.85, 0.25, 0.2], **WALKER)
    scene.add_flock(count=count, box=[[-8, y, 10], [8, y, 24]], goal={"point": [0, y, -60], "weight": 1.0},
                    color=[0.2, 0.4, 0.9], **WALKER)
    scene.add_collider("sphere", center=[0, 0, 0], radius=1.5)
    scene.add_collider("plane", point=[0, 0, 0], normal=[0, 1, 0])
    spec = scene.render
    spec.background, spec.fps = (0.62, 0.7, 0.78), 25.0
    spec.camera = {"position": [-20, 30, 36], "lookat": [-2, 0, 2], "fov": 55.0}
    return scene


def main(argv=None) -> int:
    return demo_main(build, "crowds_crossing", argv)


if __name__ == "__main__":
    sys.exit(main())
