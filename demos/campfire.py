"""A campfire with smoke: flames rising from a teepee of logs in a ring of stones, smoke
drifting up above them, and embers. The scene is the bundled file
taichi_particles/scenes/campfire.toml (`taichi-particles run --show` it to tune it live);
this script films it, with the flames flickering: `flicker(sim)` changes the fire's
rate every frame with `sim.set_param`, no recompiling.

Fire rises by buoyancy, f = m β (T − T_ambient) up, and cools as T = T0 exp(−cooling·age);
tests/test_demos.py checks both.
"""
import math
import sys

from taichi_particles import Scene, demo_main, load_scene
from taichi_particles.app.demos import bundled_scene

FIRE, SMOKE, EMBERS = 0, 1, 2  # emitter indices in the file
FIRE_RATE = 1800.0  # [particles/s], the file's


def build(small: bool = False) -> Scene:
    """A campfire with smoke."""
    scene = load_scene(bundled_scene("campfire"))
    if small:
        scene.simulation.duration = 1.0
    return scene


def flicker(sim) -> None:
    """The fire's rate for the next frame: ±25 % in two incommensurate sines."""
    t = sim.time
    sim.set_param(f"emitters.{FIRE}.rate", FIRE_RATE * (1.0 + 0.15 * math.sin(7.3 * t) + 0.1 * math.sin(17.9 * t + 1.0)))


def main(argv=None) -> int:
    """Write the video (python demos/campfire.py --help for the options); returns the exit status."""
    return demo_main(build, "campfire", argv, each_frame=flicker)


if __name__ == "__main__":
    sys.exit(main())
