"""A soft body dropped on the floor: a jelly ball (a tetrahedralised mesh from
assets/) falls, squashes, bounces and settles."""
import sys
from pathlib import Path

from taichi_particles import Scene, demo_main

ASSETS = Path(__file__).resolve().parent.parent / "assets"


def build(small: bool = False) -> Scene:
    """A soft body dropped on the floor."""
    scene = Scene.create(dt=1 / 240, duration=0.6 if small else 3.0, integrator="implicit_euler")
    scene.add_soft_body(mesh=str(ASSETS / "blob.obj"), center=[-0.4, 0.9 if small else 1.4, 0.0], scale=0.5 if small else 0.6,
                        stiffness={"ks": 300.0, "kd": 1.0}, total_mass=1.0, velocity=[0.3, 0.0, 0.0],
                        color=[0.3, 0.75, 0.4], particle_radius=0.015)
    scene.add_force("gravity")
    scene.add_collider("plane", restitution=0.3, friction=0.5)
    scene.render.camera = {"position": [1.0, 1.4, 3.6], "lookat": [0.0, 0.6, 0.0], "fov": 45.0}
    return scene


def main(argv=None) -> int:
    """Write the video (python demos/soft_body_drop.py --help for the options); returns the exit status."""
    return demo_main(build, "soft_body_drop", argv)


if __name__ == "__main__":
    sys.exit(main())
