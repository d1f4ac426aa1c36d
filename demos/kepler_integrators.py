"""A planet's orbit (the Kepler problem) with four integrators side by side: explicit Euler
spirals out, symplectic Euler and Verlet keep their energy bounded, RK4 is exact to the eye.

The planet (e = 0.5, a = 1 m) feels `central_gravity`, f = −GM m r̂/r² (potential
U = −GM m/r); its energy per kilogram E = ½|v|² − GM/r = −GM/(2a) is conserved, and the
orbit closes after one period T = 2π √(a³/GM). Each integrator runs its own Simulation
with the same step h = T/200; each tile is labelled with its integrator and its energy
drift (E − E0)/|E0|. tests/test_demos.py checks the drifts after one orbit rank as theory
says (explicit Euler grows, the symplectic ones stay bounded) and that Verlet and RK4
return to the start.
"""
import argparse
import math
import sys

import numpy as np

from taichi_particles import Scene

GM, A, E = 1.0, 1.0, 0.5  # [m³/s²], semi-major axis [m], eccentricity
PERIOD = 2 * math.pi * math.sqrt(A**3 / GM)  # T [s]
STEPS_PER_ORBIT, FRAMES_PER_ORBIT = 200, 100  # h = T/200; 2 steps per movie frame (--small: 4, 50 frames)
INTEGRATORS = ("explicit_euler", "symplectic_euler", "verlet", "rk4")
PLANET = 1  # particle 0 is the Sun, pinned at the centre (the force is 0 there)
START = np.array([A * (1 - E), 0.0, 0.0])  # perihelion [m]
V_PERIHELION = math.sqrt(GM / A * (1 + E) / (1 - E))  # vis-viva at r = a(1 − e) [m/s]
STILL = 1.0  # the gallery's still: the last frame


def build(integrator: str, small: bool = False) -> Scene:
    """The orbit for one integrator, started at perihelion."""
    orbits = 1 if small else 3
    scene = Scene.create(dt=PERIOD / STEPS_PER_ORBIT, duration=orbits * PERIOD, integrator=integrator)
    scene.add_particles(position=[[0.0, 0.0, 0.0]], pinned=[0], color=[1.0, 0.78, 0.25], radius=0.12)  # the Sun
    scene.add_particles(position=[list(START)], velocity=[0.0, V_PERIHELION, 0.0], color=[0.35, 0.65, 1.0], radius=0.07)
    scene.add_force("central_gravity", gm=GM)
    spec = scene.render
    spec.background, spec.ground, spec.shadows = (0.02, 0.02, 0.05), False, False
    spec.trails = FRAMES_PER_ORBIT * orbits  # the whole path, fading
    spec.camera = {"position": [-1.0, 0.25, 5.0], "lookat": [-1.0, 0.25, 0.0], "fov": 45.0}
    return scene


def energy(x: np.ndarray, v: np.ndarray) -> float:
    """E/m = ½|v|² − GM/r [J/kg] of the planet at x [m], v [m/s] (3,)."""
    return 0.5 * float(v @ v) - GM / float(np.linalg.norm(x))


def film_orbits(out, small: bool = False, renderer: str = "auto", frames=None, quiet: bool = False) -> dict:
    """Run the four integrators, write the tiled video `out` (and PNG `frames`); returns, per
    integrator, {"drift": (E − E0)/|E0| after each orbit (list), "worst": max |drift| over the
    run, "return": |x(T) − x(0)| after the first orbit [m]}."""
    from taichi_particles import Simulation
    from taichi_particles.app.demos import SMALL_VIDEO
    from taichi_particles.app.run import check_outputs
    from taichi_particles.render import FrameWriter, make_renderer
    from taichi_particles.render.draw import draw_frame
    from taichi_particles.render.look import look_for_simulation
    from taichi_particles.render.overlays import Overlays
    from taichi_particles.render.tiles import tile

    where = "kepler_integrators.py"
    check_outputs(where, {"video": (out, ("--out",)), "frames": (frames, ("--frames",))})
    sims = [Simulation(build(name, small)) for name in INTEGRATORS]
    spec = sims[0].scene.render
    width, height, fps = SMALL_VIDEO if small else (spec.width, spec.height, spec.fps)
    tile_w, tile_h = width // 2 // 2 * 2, height // 2 // 2 * 2  # 2 × 2 tiles, even sizes
    looks = [look_for_simulation(sim) for sim in sims]
    for look in looks:
        look.spec = look.spec.model_copy(update={"width": tile_w, "height": tile_h})
    overlays = [Overlays(look.spec, sim.state.n) for look, sim in zip(looks, sims)]
    draw, _ = make_renderer(renderer, tile_w, tile_h)
    writers = [FrameWriter(path, fps=fps) for path in (out, frames) if path]
    e0 = energy(START, np.array([0.0, V_PERIHELION, 0.0]))
    result = {name: {"drift": [], "worst": 0.0, "return": None} for name in INTEGRATORS}
    orbits = round(sims[0].scene.simulation.duration / PERIOD)
    per_orbit = FRAMES_PER_ORBIT // 2 if small else FRAMES_PER_ORBIT
    every = STEPS_PER_ORBIT // per_orbit
    for k in range(orbits * per_orbit + 1):
        images, labels = [], []
        for name, sim, look, extra in zip(INTEGRATORS, sims, looks, overlays):
            if k:
                sim.step(every)
            frame = sim.snapshot()
            drift = (energy(frame["x"][PLANET], frame["v"][PLANET]) - e0) / abs(e0)  # (E − E0)/|E0|
            row = result[name]
            row["worst"] = max(row["worst"], abs(drift))
            if k and k % per_orbit == 0:
                row["drift"].append(drift)
                if row["return"] is None:
                    row["return"] = float(np.linalg.norm(frame["x"][PLANET] - START))
            images.append(draw_frame(draw, look, frame, overlays=extra, t=sim.time))
            extra.advance()
            labels.append(f"{name.replace('_', ' ')}: ΔE/|E0| = {100 * drift:+.2g} %")
        sheet = tile(images, labels, columns=2)
        for writer in writers:
            writer.write(sheet)
    for writer in writers:
        writer.close()
    draw.close()
    if not quiet:
        for name in INTEGRATORS:
            print(f"{where}: {name}: energy drift after each orbit {', '.join(f'{100 * d:+.3g} %' for d in result[name]['drift'])}")
        print(f"{where}: wrote {k + 1} frames to {', '.join(str(p) for p in (out, frames) if p)}")
    return result


def main(argv=None) -> int:
    """Write the video (python demos/kepler_integrators.py --help for the options); returns the exit status."""
    from taichi_particles import SceneError

    parser = argparse.ArgumentParser(prog="kepler_integrators.py", description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="out/kepler_integrators.mp4", help="video (.mp4 or .gif)")
    parser.add_argument("--frames", help="also write every video frame as a PNG into this folder")
    parser.add_argument("--small", action="store_true", help="one orbit at 320×180 (what the tests use)")
    parser.add_argument("--renderer", choices=["auto", "ggui", "software"], default="auto")
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")
    args = parser.parse_args(argv)
    try:
        film_orbits(args.out, args.small, args.renderer, args.frames, args.quiet)
    except SceneError as err:
        print(f"error: kepler_integrators.py: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
