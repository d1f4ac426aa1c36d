"""Two disc galaxies of 3,000 stars each pass each other on a parabolic orbit and tear out
tidal tails and a bridge (Toomre & Toomre 1972).

Each galaxy is a softened core of mass M = 1 (its bulge and halo) with a disc of stars on
circular orbits, radii 0.5 to 1.7, speed v² = G M r² / (r² + ε²)^{3/2} (G = 1, Plummer
softening ε = 0.1). The stars are nearly test particles (10⁻⁷ M each: together 0.03 % of
a core), so the cores move on the parabola of two point masses, pericentre q = 2 (total
energy 0), starting 8 apart; the first disc turns with the orbit (prograde: the long tail),
the second is tilted 70° out of the orbit's plane. Every pair of bodies is summed
(`gravitation`, O(N²) a step, in float32): 6,002 bodies keep the video under a minute here.
The issue asks for about 20,000 stars a galaxy; with all pairs that is 44× the work a step
(1.6·10⁹ pairs against 3.6·10⁷), which needs a tree code (Barnes & Hut 1986) or a
particle-mesh solver the engine does not have yet. tests/test_md_demos.py checks on a small
run that the cores follow the two-body parabola (their pericentre within 5 % of q) and that
the prograde disc throws stars out beyond twice its radius.
"""
import math
import sys

import numpy as np

from taichi_particles import Scene

G, M_CORE, SOFTENING = 1.0, 1.0, 0.1
STAR_MASS = 1e-7  # [M]
DISC = (0.5, 1.7)  # inner, outer radius of the discs
PERICENTRE, START = 2.0, 8.0  # q and the starting separation of the cores
TILT = 70.0  # [degrees]: the second disc's inclination to the orbit's plane
DT = 0.025
FULL = dict(stars=3000, duration=21.0, every=3)
SMALL = dict(stars=300, duration=21.0, every=8)
COLORS = ((0.6, 0.8, 1.0), (1.0, 0.8, 0.45))
STILL = 0.75  # the gallery's still: this far through the run


def parabola(q: float, separation: float, mass: float):
    """Relative position and velocity (2,) each of a parabolic two-body orbit (total mass
    `mass`, pericentre q) at `separation`, on its way in: r = 2q / (1 + cos f), v_r =
    √(G M / 2q) sin f, v_t = √(G M / 2q) (1 + cos f), with f < 0."""
    f = -math.acos(2 * q / separation - 1)
    c = math.sqrt(G * mass / (2 * q))
    r_hat, t_hat = np.array([math.cos(f), math.sin(f)]), np.array([-math.sin(f), math.cos(f)])
    return separation * r_hat, c * (math.sin(f) * r_hat + (1 + math.cos(f)) * t_hat)


def disc(n: int, rng, tilt: float = 0.0):
    """Positions and velocities (n, 3) of stars on circular orbits about a core at the origin,
    uniform in area between the disc's radii, the disc turned `tilt` degrees about the x axis."""
    r = np.sqrt(rng.uniform(DISC[0] ** 2, DISC[1] ** 2, n))
    phi = rng.uniform(0, 2 * np.pi, n)
    speed = np.sqrt(G * M_CORE * r * r / (r * r + SOFTENING**2) ** 1.5)
    x = np.stack([r * np.cos(phi), r * np.sin(phi), np.zeros(n)], 1)
    v = np.stack([-speed * np.sin(phi), speed * np.cos(phi), np.zeros(n)], 1)  # counter-clockwise, as the orbit
    a = math.radians(tilt)
    turn = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    return x @ turn.T, v @ turn.T


def build(small: bool = False) -> Scene:
    """Two cores on a parabola, each with a disc of stars (particles 0 and 1 are the cores)."""
    p = SMALL if small else FULL
    rng = np.random.default_rng(7)
    rel_x, rel_v = parabola(PERICENTRE, START, 2 * M_CORE)
    centre = [np.array([*(-rel_x / 2), 0.0]), np.array([*(rel_x / 2), 0.0])]  # equal masses: ∓ half the relative vector
    motion = [np.array([*(-rel_v / 2), 0.0]), np.array([*(rel_v / 2), 0.0])]
    scene = Scene.create(dt=DT, duration=p["duration"], integrator="verlet", precision="f32")
    scene.add_particles(position=[c.tolist() for c in centre], velocity=[u.tolist() for u in motion], mass=M_CORE,
                        color=[1.0, 0.97, 0.9], radius=0.07)
    for k, (c, u, color) in enumerate(zip(centre, motion, COLORS)):
        x, v = disc(p["stars"], rng, tilt=TILT if k else 0.0)
        scene.add_particles(position=(x + c).tolist(), velocity=(v + u).tolist(), mass=STAR_MASS, color=list(color),
                            radius=0.03 if not small else 0.06)
    scene.add_force("gravitation", G=G, softening=SOFTENING)
    spec = scene.render
    spec.background, spec.ground, spec.shadows = (0.0, 0.0, 0.02), False, False
    spec.camera = {"position": [0.0, -7.0, 24.0], "lookat": [0.0, 0.3, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0}
    return scene


def film_collision(out, small: bool = False, renderer: str = "auto", frames=None, dump=None,
                   quiet: bool = False) -> dict:
    """Run the encounter, writing the video `out` (and PNG `frames`, trajectory `dump`); returns
    {"t": frame times, "cores": core positions (F, 2, 3), "x": the last frame's positions}."""
    from taichi_particles import Simulation
    from taichi_particles.app.demos import SMALL_VIDEO
    from taichi_particles.app.demos import FilmedOutputs
    from taichi_particles.render.overlays import text_lines
    from taichi_particles.render import make_renderer
    from taichi_particles.render.draw import draw_frame
    from taichi_particles.render.look import look_for_simulation

    where = "galaxy_collision.py"
    outputs = FilmedOutputs(where, out, frames, dump)
    p = SMALL if small else FULL
    scene = build(small)
    width, height, fps = SMALL_VIDEO if small else (scene.render.width, scene.render.height, scene.render.fps)
    scene.render.width, scene.render.height = width, height
    sim = Simulation(scene)
    look = look_for_simulation(sim)
    draw, _ = make_renderer(renderer, width, height)
    outputs.start(sim, fps)
    count = scene.simulation.step_count() // p["every"]
    result = {"t": [], "cores": []}
    for k in range(count + 1):
        if k:
            sim.step(p["every"])
        frame = sim.snapshot()
        result["t"].append(sim.time)
        result["cores"].append(np.asarray(frame["x"][:2], np.float64))
        outputs.record(sim.time, frame)
        image = draw_frame(draw, look, frame, t=sim.time)
        separation = float(np.linalg.norm(frame["x"][1] - frame["x"][0]))
        lines = [f"2 × {p['stars']:,} stars around two cores (G = M = 1)   t = {sim.time:4.1f}",
                 f"core separation {separation:.2f}   (parabola, pericentre q = {PERICENTRE:g})"]
        image = text_lines(image, lines if not small else lines[:1], color=(225, 225, 230))
        outputs.write(image)
    outputs.close()
    draw.close()
    result.update(cores=np.array(result["cores"]), x=sim.positions(), stars=p["stars"])
    if not quiet:
        gap = np.linalg.norm(result["cores"][:, 1] - result["cores"][:, 0], axis=1)
        print(f"{where}: {sim.state.n} bodies; closest approach of the cores {gap.min():.3f} (q = {PERICENTRE:g})")
        print(f"{where}: wrote {k + 1} frames to {', '.join(str(q) for q in (out, frames) if q)}")
    return result


def main(argv=None) -> int:
    """Write the video (python demos/galaxy_collision.py --help for the options); returns the exit status."""
    from taichi_particles.app.demos import filmed_demo_main

    return filmed_demo_main(film_collision, "galaxy_collision", __doc__, "2 × 300 stars at 320×180 (what the tests use)", argv)


if __name__ == "__main__":
    sys.exit(main())
