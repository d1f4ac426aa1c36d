"""A flag in a gusty wind: a cloth pinned along its pole edge, pushed by air pressure on
each of its triangles (the `aerodynamic` force) in a wind whose strength and heading
change every frame. The pole is a thin box collider standing on the ground.

The gusts show live tuning: `gust(sim)` runs between frames and changes the
wind's velocity with `sim.set_param` — no recompiling.
"""
import math
import sys

from taichi_particles import Scene, demo_main

NX, NY = 30, 20  # particles along the flag, and down the pole
NX_SMALL, NY_SMALL = 10, 7
POLE_TOP = 2.15  # [m] the pole's height; the flag's top edge is at 2 m
POLE_HALF = 0.025  # [m] half its width, with a 1.5 cm gap to the flag's pinned edge at x = 0 (its radius is 1 cm)


def build(small: bool = False) -> Scene:
    """A flag in a gusty wind."""
    nx, ny = (NX_SMALL, NY_SMALL) if small else (NX, NY)
    width = 1.5  # [m]
    spacing = width / (nx - 1)
    scene = Scene.create(dt=1 / 120, duration=0.5 if small else 6.0, integrator="implicit_euler")
    scene.add_cloth(resolution=[nx, ny], spacing=spacing, plane="xy", origin=[0.0, 2.0, 0.0],
                    mass=0.3 / (nx * ny), stretch={"ks": 300.0, "kd": 0.3}, shear={"ks": 60.0, "kd": 0.1},
                    bend={"ks": 5.0, "kd": 0.02}, pinned=[j * nx for j in range(ny)],  # the column i = 0: the pole
                    color=[0.15, 0.35, 0.8], back_color=[0.95, 0.95, 0.95], radius=0.01)
    scene.add_force("gravity")
    scene.add_force("aerodynamic", velocity=[6.0, 0.0, 0.0], density=1.2, drag=1.2)  # pressure on each triangle
    scene.add_collider("plane", restitution=0.0, friction=1.0)
    scene.add_collider("box", center=[-POLE_HALF - 0.015, POLE_TOP / 2, 0.0], half_extents=[POLE_HALF, POLE_TOP / 2,
                       POLE_HALF], restitution=0.0, friction=0.5)  # the pole, from the ground up, drawn solid
    scene.render.camera = {"position": [1.8, 1.4, 3.9], "lookat": [0.65, 1.1, 0.0], "fov": 38.0}  # pole foot to tip
    return scene


def gust(sim) -> None:
    """Wind speed and heading for the next frame: two incommensurate sines make it irregular."""
    t = sim.time
    speed = 6.0 * (1.0 + 0.5 * math.sin(2.1 * t) + 0.3 * math.sin(5.3 * t + 1.0))
    heading = 0.35 * math.sin(1.3 * t)  # [rad] about the vertical
    sim.set_param("forces.1.velocity", [speed * math.cos(heading), 0.0, speed * math.sin(heading)])


def main(argv=None) -> int:
    """Write the video (python demos/flag_in_wind.py --help for the options); returns the exit status."""
    return demo_main(build, "flag_in_wind", argv, each_frame=gust)


if __name__ == "__main__":
    sys.exit(main())
