"""Cloth draped over a sphere: a square sheet falls onto a ball and drapes over it, its hem on the floor.

Implicit Euler (Baraff & Witkin 1998) takes one step per frame at stiffnesses
where explicit methods would need dozens of substeps; friction on the sphere
holds the top of the drape.
"""
import sys

from taichi_particles import Scene, demo_main


def build(small: bool = False) -> Scene:
    """A cloth draped over a sphere."""
    n = 12 if small else 40  # particles per side
    size = 2.0  # [m]
    scene = Scene.create(dt=1 / 120, duration=0.5 if small else 5.0, integrator="implicit_euler")
    scene.add_cloth(resolution=[n, n], spacing=size / (n - 1), plane="xz", origin=[-size / 2, 1.3, -size / 2],
                    mass=2.0 / n**2, stretch={"ks": 400.0, "kd": 0.5}, shear={"ks": 100.0, "kd": 0.2},
                    bend={"ks": 20.0, "kd": 0.05}, color=[0.85, 0.25, 0.2], back_color=[0.95, 0.8, 0.3],
                    radius=0.012)
    scene.add_force("gravity")
    scene.add_force("drag", kd=0.002)
    scene.add_collider("sphere", center=[0.0, 0.6, 0.0], radius=0.6, restitution=0.0, friction=0.3)
    scene.add_collider("plane", restitution=0.0, friction=1.0)
    scene.render.camera = {"position": [2.2, 1.7, 2.8], "lookat": [0.0, 0.45, 0.0], "fov": 40.0}
    return scene


def main(argv=None) -> int:
    """Write the video (python demos/cloth_over_sphere.py --help for the options); returns the exit status."""
    return demo_main(build, "cloth_over_sphere", argv)


if __name__ == "__main__":
    sys.exit(main())
