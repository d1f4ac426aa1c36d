"""A rope bridge: a deck (a cloth strip) pinned at its four corners to four posts, two
slack hand ropes above it tied to the posts' tops, suspender springs from the ropes down
to the deck's edges, and a lantern hung under the middle of the deck. The posts are box
colliders standing on the ground (drawn solid, and the deck cannot pass through them).

The suspenders are plain [[springs]] between particles of different meshes, so
the script shows the global index layout: the [[particles]] groups first, then
every [[cloth]], then every [[rope]] (README, "Cloth, ropes and soft bodies").
"""
import sys

from taichi_particles import Scene, demo_main

SPAN, ROWS = 3.0, 4  # [m], deck particles across
DECK_Y, ROPE_Y = 1.0, 1.7  # [m]
POST_HALF = 0.05  # [m] half the width of a post; 2 cm from the deck's and ropes' pinned ends
LANTERN_MASS = 0.5  # [kg]: 2 kg pulled the deck's middle into a V


def build(small: bool = False) -> Scene:
    """A rope bridge."""
    n = 13 if small else 31  # deck particles along the span (and particles per hand rope)
    spacing = SPAN / (n - 1)
    z0 = -(ROWS - 1) * spacing / 2  # the deck is centred on z = 0
    scene = Scene.create(dt=1 / 120, duration=0.5 if small else 5.0, integrator="implicit_euler")
    scene.add_particles(position=[[0.0, DECK_Y - 0.3, 0.0]], mass=LANTERN_MASS, color=[1.0, 0.8, 0.3], radius=0.07)
    lantern = 0  # global index of the lantern: the [[particles]] groups come first
    scene.add_cloth(resolution=[n, ROWS], spacing=spacing, plane="xz",
                    origin=[-SPAN / 2, DECK_Y, z0], mass=0.05, stretch={"ks": 3000.0, "kd": 2.0},
                    shear={"ks": 800.0, "kd": 1.0}, bend={"ks": 60.0, "kd": 0.2}, pinned="corners",
                    color=[0.6, 0.42, 0.25], back_color=[0.4, 0.28, 0.18])
    deck = 1  # then the cloth: particle (i, j) is deck + j·n + i
    rails = []
    for z in (z0, -z0):
        scene.add_rope(start=[-SPAN / 2, ROPE_Y, z], end=[SPAN / 2, ROPE_Y, z], segments=n - 1, length=1.06 * SPAN,
                       mass=0.02, stretch={"ks": 4000.0, "kd": 2.0}, pinned="both", color=[0.85, 0.75, 0.55],
                       radius=0.015)
        rails.append(deck + n * ROWS + len(rails) * n)  # then the ropes, n particles each
    suspenders = [(rails[side] + i, deck + row * n + i) for side, row in ((0, 0), (1, ROWS - 1))
                  for i in range(2, n - 2, 2)]
    middle = n // 2
    ties = [(lantern, deck + j * n + i) for i in (middle - 1, middle, middle + 1) for j in (1, 2)]
    scene.add_springs(pairs=suspenders, ks=1500.0, kd=1.0)  # rest lengths: the initial distances
    scene.add_springs(pairs=ties, ks=3000.0, kd=2.0)
    scene.add_force("gravity")
    scene.add_force("drag", kd=0.01)
    scene.add_collider("plane", restitution=0.2, friction=0.5)  # the valley floor, far below
    top = ROPE_Y + 0.1
    for x in (-SPAN / 2 - 0.02 - POST_HALF, SPAN / 2 + 0.02 + POST_HALF):
        for z in (z0, -z0):  # a post at each corner, from the ground to just above its rope's end
            scene.add_collider("box", center=[x, top / 2, z], half_extents=[POST_HALF, top / 2, POST_HALF],
                               restitution=0.2, friction=0.5)
    scene.render.camera = {"position": [1.7, 1.9, 2.9], "lookat": [0.0, 1.1, 0.0], "fov": 45.0}
    return scene


def main(argv=None) -> int:
    """Write the video (python demos/rope_bridge.py --help for the options); returns the exit status."""
    return demo_main(build, "rope_bridge", argv)


if __name__ == "__main__":
    sys.exit(main())
