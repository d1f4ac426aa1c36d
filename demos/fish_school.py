"""A school of 4,000 fish scatters around a predator: boids (separation, alignment, cohesion) kept
in a tank by soft walls, and a sphere (a collider) that circles through the school, moved every
frame with `sim.set_param` (no recompiling). The fish turn away before it reaches them (`avoid`)
and close ranks behind it: the school opens a hole around the sphere wherever it swims.
"""
import math
import sys

from taichi_particles import Scene, demo_main

CENTRE, ORBIT, PERIOD = (0.0, 4.0, 0.0), 4.0, 8.0
"""the predator circles CENTRE [m] at radius ORBIT [m] once every PERIOD [s]"""
PREDATOR = 0.8
"""the sphere's radius [m]"""
STILL = 0.5


def predator_at(t: float) -> list[float]:
    """Where the sphere is at time t [s]."""
    a = 2 * math.pi * t / PERIOD
    return [CENTRE[0] + ORBIT * math.cos(a), CENTRE[1] + 0.8 * math.sin(2 * a), CENTRE[2] + ORBIT * math.sin(a)]


def build(small: bool = False) -> Scene:
    """4,000 fish (small: 400) for 8 s (small: 1 s)."""
    count, duration = (400, 1.0) if small else (4000, 8.0)
    scene = Scene.create(dt=1 / 30, duration=duration, seed=5)
    scene.add_flock(count=count, box=[[-6, 1.5, -4], [6, 6.5, 4]], speed=[1.0, 2.0], max_speed=2.5, min_speed=0.8,
                    separation={"weight": 3.0, "radius": 0.35}, alignment={"weight": 1.0, "radius": 1.0},
                    cohesion={"weight": 0.8, "radius": 1.0}, view_angle=300.0, max_force=8.0,
                    avoid={"weight": 6.0, "distance": 2.0},
                    walls={"lo": [-8, 1, -6], "hi": [8, 7, 6], "margin": 1.5, "weight": 1.5},
                    radius=0.05, color=[0.78, 0.82, 0.86])
    scene.add_collider("sphere", center=predator_at(0.0), radius=PREDATOR, restitution=0.0)
    spec = scene.render
    spec.background, spec.ground, spec.shadows = (0.03, 0.12, 0.2), False, False
    spec.camera = {"position": [0, 9.5, 14], "lookat": [0, 3.8, 0], "fov": 52.0}
    return scene


def swim(sim) -> None:
    """Move the predator to where it is at the simulation's time."""
    sim.set_param("colliders.0.center", predator_at(sim.time))


def main(argv=None) -> int:
    return demo_main(build, "fish_school", argv, each_frame=swim)


if __name__ == "__main__":
    sys.exit(main())
