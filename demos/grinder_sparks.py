"""Sparks from an angle grinder cutting the edge of a steel block: a fast, narrow cone of
sparks aimed down and sideways at the floor, drawn as short additive streaks along their
velocity. Each bounces with restitution e (v_N' = −e v_N), loses 30 % of its life at
each hit, and dies on its third (the "sparks" preset's on_collision rule).
"""
import sys

from taichi_particles import Scene, demo_main

NOZZLE = (-0.5, 0.6, 0.0)  # [m]: where the disc meets the block's top edge
AIM = (1.0, -1.0, 0.3)  # down, sideways and a little towards the camera
RESTITUTION = 0.45
KILL_AFTER = 3
BLOCK = {"center": [-0.75, 0.3, 0.0], "half_extents": [0.25, 0.3, 0.2]}  # [m]


def build(small: bool = False) -> Scene:
    """Sparks from a grinder onto a floor."""
    scene = Scene.create(dt=1 / 240, duration=1.0 if small else 8.0, seed=11)
    scene.add_force("gravity")
    scene.add_force("drag", kd=4e-4)  # [N·s/m] on 1 g sparks: they slow by 0.4/s
    scene.add_collider("plane", point=[0.0, 0.0, 0.0], normal=[0.0, 1.0, 0.0], restitution=RESTITUTION,
                       friction=0.5)
    scene.add_collider("box", **BLOCK, restitution=0.2, friction=0.5)
    # added after the colliders: its on_collision rule names collider 0, the floor
    scene.add_emitter(effect="sparks", capacity=2600, rate=1600, position=list(NOZZLE), direction=list(AIM),
                      spread=14.0, speed=[4.0, 7.0], lifespan=[0.9, 1.6], size=0.006, streak=0.018, opacity=0.9,
                      on_collision=[{"collider": 0, "kill_after": KILL_AFTER, "life_loss": 0.3}])
    scene.render.background = (0.02, 0.02, 0.03)
    scene.render.camera = {"position": [0.75, 1.35, 3.1], "lookat": [0.75, 0.25, 0.0], "fov": 42.0}
    if small:  # --dump records every step: tests/test_demos.py follows each bounce step by step
        scene.output.every = 1
    return scene


def main(argv=None) -> int:
    """Write the video (python demos/grinder_sparks.py --help for the options); returns the exit status."""
    return demo_main(build, "grinder_sparks", argv)


if __name__ == "__main__":
    sys.exit(main())
