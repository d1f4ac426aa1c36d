"""A water fountain: a jet shot straight up from a stone pedestal with a small spread,
and a low ring of spray around it, falling back under gravity onto the floor, where
each drop splashes once and dies on its second hit.

A drop leaving the nozzle at speed v straight up rises h = v² / (2 g) above it (no
drag: the jet's top is set by its fastest drops); tests/test_demos.py checks that.
"""
import sys

from taichi_particles import Scene, demo_main

G = 9.81  # [m/s²]
NOZZLE = (0.0, 0.62, 0.0)  # [m], the top of the pedestal plus a little
JET_SPEED = (4.2, 4.6)  # [m/s]: the jet's top rises v_max² / (2 g) = 1.08 m above the nozzle
PEDESTAL = {"center": [0.0, 0.3, 0.0], "half_extents": [0.14, 0.3, 0.14]}  # [m]
WATER = [[0.3, 0.55, 1.0], [0.75, 0.88, 1.0]]  # blue-white


def build(small: bool = False) -> Scene:
    """A water fountain: a jet and a ring of spray over a floor."""
    scene = Scene.create(dt=1 / 240, duration=1.2 if small else 8.0, seed=3)
    scene.add_emitter(capacity=6000, rate=1400 if small else 2200, position=list(NOZZLE), direction=[0, 1, 0],
                      speed=list(JET_SPEED), spread=6.0, lifespan=[2.6, 3.2], size=[0.012, 0.018], color=WATER,
                      blend="alpha", opacity=0.85, opacity_over_life=[[0.0, 1.0], [0.8, 1.0], [1.0, 0.0]],
                      on_collision=[{"kill_after": 2, "life_loss": 0.5}])
    if not small:  # the spray (left out of the tests' small run: one kernel less to compile)
        scene.add_emitter(capacity=3000, rate=900, position=list(NOZZLE),
                          shape={"type": "disk", "radius": 0.05}, speed=[2.6, 3.1], spread=[18.0, 28.0],
                          lifespan=[1.6, 2.0], size=[0.01, 0.014], color=WATER, blend="alpha", opacity=0.6,
                          on_collision=[{"kill_after": 2, "life_loss": 0.5}])
    scene.add_force("gravity", g=[0.0, -G, 0.0])
    scene.add_collider("plane", point=[0.0, 0.0, 0.0], normal=[0.0, 1.0, 0.0], restitution=0.25, friction=0.3)
    scene.add_collider("box", **PEDESTAL, restitution=0.2)
    scene.render.background = (0.05, 0.06, 0.09)
    scene.render.camera = {"position": [0.0, 0.5, 3.4], "lookat": [0.0, 1.0, 0.0], "fov": 45.0}
    if small:  # --dump records every step: tests/test_demos.py follows each bounce step by step
        scene.output.every = 1
    return scene


def main(argv=None) -> int:
    """Write the video (python demos/fountain.py --help for the options); returns the exit status."""
    return demo_main(build, "fountain", argv)


if __name__ == "__main__":
    sys.exit(main())
