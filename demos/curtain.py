"""A curtain pinned along its top edge: a gusty breeze (air pressure on its triangles)
billows it against a ball behind it, over and over."""
import math
import sys

from taichi_particles import Scene, demo_main


def build(small: bool = False) -> Scene:
    """A curtain pinned along its top edge."""
    nx, ny = (10, 10) if small else (30, 34)
    scene = Scene.create(dt=1 / 120, duration=0.5 if small else 6.0, integrator="implicit_euler")
    scene.add_cloth(resolution=[nx, ny], spacing=1.6 / (nx - 1), plane="xy", origin=[-0.8, 2.0, 0.0],
                    mass=0.6 / (nx * ny), stretch={"ks": 600.0, "kd": 0.5}, shear={"ks": 100.0, "kd": 0.2},
                    bend={"ks": 4.0, "kd": 0.02}, pinned="top_edge", max_stretch=1.1,
                    color=[0.75, 0.15, 0.3], back_color=[0.9, 0.85, 0.75])
    scene.add_force("gravity")
    scene.add_force("aerodynamic", velocity=[0.0, 0.0, -3.0])  # the breeze through a window, towards −z
    scene.add_collider("sphere", center=[0.2, 0.9, -0.45], radius=0.3, restitution=0.0, friction=0.5)
    scene.add_collider("plane", point=[0.0, 0.0, 0.0], restitution=0.0, friction=1.0)
    scene.render.camera = {"position": [2.6, 1.5, 1.6], "lookat": [0.0, 1.0, -0.25], "fov": 45.0}
    return scene


def breeze(sim) -> None:
    """The breeze for the next frame, between 0.5 and 4.5 m/s (a live parameter change, no recompiling)."""
    t = sim.time
    speed = 2.5 * (1.0 + 0.8 * math.sin(1.6 * t))
    sim.set_param("forces.1.velocity", [0.6 * math.sin(0.7 * t), 0.0, -speed])


def main(argv=None) -> int:
    """Write the video (python demos/curtain.py --help for the options); returns the exit status."""
    return demo_main(build, "curtain", argv, each_frame=breeze)


if __name__ == "__main__":
    sys.exit(main())
