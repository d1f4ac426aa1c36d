"""A flock of 10,000 birds migrating through a colonnade: Reynolds' boids (separation,
alignment, cohesion) on the neighbour grid, turning around three stone pillars before they reach
them (three box colliders: each one compiled into the step costs about ten seconds of the
first frame's compile on this machine), kept between the ground and a ceiling by soft walls. A distant goal far along +x gives the
flock its direction: it starts as a loose cloud on the left, aligns and passes the pillars.
"""
import sys

from taichi_particles import Scene, demo_main

PILLARS = [(-4.0, -2.5), (0.0, 2.0), (4.0, -1.0)]
"""(x, z) [m] of each pillar's axis"""
STILL = 0.6
"""the gallery's still: the flock among the pillars"""


def build(small: bool = False) -> Scene:
    """10,000 birds (small: 600) flying through three pillars for 8 s (small: 1 s)."""
    count, duration = (600, 1.0) if small else (10_000, 8.0)
    scene = Scene.create(dt=1 / 30, duration=duration, seed=7)
    start = [[-22, 2, -7], [-12, 8, 7]] if not small else [[-9, 2, -3], [-6, 6, 3]]
    scene.add_flock(count=count, box=start, speed=[2.0, 3.0], max_speed=3.5, min_speed=1.5,
                    separation={"weight": 3.0, "radius": 0.45}, alignment={"weight": 1.0, "radius": 1.0},
                    cohesion={"weight": 0.6, "radius": 1.0}, goal={"point": [1e4, 5, 0], "weight": 0.4},
                    avoid={"weight": 4.0, "distance": 1.5},
                    walls={"lo": [-1e3, 1.0, -12], "hi": [1e3, 9, 12], "margin": 1.5, "weight": 1.0},
                    radius=0.06, color=[0.95, 0.9, 0.8])
    for x, z in PILLARS[:1] if small else PILLARS:  # small: the one in their way (each box compiles for ~10 s)
        scene.add_collider("box", center=[x, 5, z], half_extents=[0.5, 5, 0.5])
    scene.add_collider("plane", point=[0, 0, 0], normal=[0, 1, 0])
    spec = scene.render
    spec.background = (0.55, 0.68, 0.82)
    spec.camera = {"position": [-6, 4.5, 23], "lookat": [-6, 4.5, 0], "fov": 60.0}
    return scene


def main(argv=None) -> int:
    return demo_main(build, "flock_pillars", argv)


if __name__ == "__main__":
    sys.exit(main())
