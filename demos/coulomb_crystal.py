"""A hundred ions in a harmonic trap, cooled by a drag, settle into a Coulomb crystal of nested
shells.

Each ion (charge q, mass m) feels every other one by Coulomb's law, f = k q² d / r³, the
trap's pull f = −m ω² x (a Paul or Penning trap's time average; `harmonic_trap`) and a
drag f = −k_d v (laser cooling, `drag`). Starting as a hot cloud they lose their kinetic
energy and freeze where the forces balance. A cold cloud in a harmonic trap has the uniform
density n₀ = 3 m ω² / (4π k q²) of a charged sphere whose own field cancels the trap's, so
N ions fill a sphere of radius R = (N k q² / (m ω²))^{1/3} (4.64 here, in units with
k = q = m = ω = 1), and they order in concentric shells (this run ends with 70 ions on an outer
shell at r = 3.92, 26 on an inner one at 2.42 and 4 near the centre; the drag freezes the
cloud into one of its many nearly degenerate minima). Ions are coloured by their distance
from the centre.

The label shows the total energy K + U_trap + U_coulomb falling, and the shells found.
tests/test_md_demos.py checks on a run of 40 ions that the energy only falls, the ions end
at rest where trap and Coulomb forces cancel (the net force on each under 1 % of the trap's
pull), that the radii split into shells with an empty gap and the outer shell lies inside R.
"""
import sys

import numpy as np

from taichi_particles import Scene

K, Q, M, OMEGA = 1.0, 1.0, 1.0, 1.0  # Coulomb constant, charge, mass, trap frequency (reduced units)
DRAG = 0.25  # k_d [N·s/m]: the cooling, a damping time m / k_d = 4
DT = 0.01
FULL = dict(ions=100, duration=60.0, frames=300, seed=3)
SMALL = dict(ions=40, duration=50.0, frames=50, seed=3)
START = 0.8  # the hot cloud's spread: positions ~ N(0, (START R)²) per axis
STILL = 1.0  # the gallery's still: the last frame


def cloud_radius(n: int) -> float:
    """R = (N k q² / (m ω²))^{1/3}: the cold cloud's radius [m]."""
    return (n * K * Q * Q / (M * OMEGA**2)) ** (1 / 3)


def build(small: bool = False) -> Scene:
    """A hot cloud of ions in a harmonic trap, with a drag that cools it."""
    p = SMALL if small else FULL
    n, R = p["ions"], cloud_radius(p["ions"])
    rng = np.random.default_rng(p["seed"])
    x = rng.normal(0.0, START * R, (n, 3))
    v = rng.normal(0.0, 1.5, (n, 3))
    v -= v.mean(axis=0)
    scene = Scene.create(dt=DT, duration=p["duration"], integrator="verlet", precision="f64")
    scene.add_particles(position=x.tolist(), velocity=v.tolist(), charge=Q, mass=M, radius=0.32,
                        color=[0.5, 0.8, 1.0])
    scene.add_force("coulomb", k=K)
    scene.add_force("harmonic_trap", omega=OMEGA)
    scene.add_force("drag", kd=DRAG)
    spec = scene.render
    spec.background, spec.ground, spec.shadows = (0.03, 0.035, 0.06), False, False
    spec.camera = {"position": [-0.45 * R, 0.45 * R, 3.7 * R], "lookat": [-0.45 * R, 0.15 * R, 0.0], "fov": 40.0}
    return scene


def shells(r: np.ndarray, gap: float = 0.45) -> list[np.ndarray]:
    """The radii [m] grouped into shells: sorted, split wherever two neighbours differ by more
    than `gap` (in units of the Wigner-Seitz radius (k q² / (m ω²))^{1/3}, 1 here)."""
    order = np.sort(r)
    cuts = np.flatnonzero(np.diff(order) > gap) + 1
    return np.split(order, cuts)


def net_forces(x: np.ndarray) -> np.ndarray:
    """Coulomb plus trap force on each ion (N, 3) [N] at positions x (N, 3), in numpy."""
    d = x[:, None, :] - x[None, :, :]
    r2 = (d * d).sum(-1)
    np.fill_diagonal(r2, np.inf)
    return (K * Q * Q * d / r2[..., None] ** 1.5).sum(1) - M * OMEGA**2 * x


class Extras:
    """draw_frame's overlay hooks: ions coloured by their distance from the centre."""

    def __init__(self, R: float):
        from matplotlib import colormaps

        self.cmap, self.R = colormaps["plasma"], R

    def colors(self, frame, color, alive):
        r = np.linalg.norm(np.asarray(frame["x"], np.float64), axis=1)
        return self.cmap(np.clip(0.15 + 0.85 * r / (1.05 * self.R), 0, 1))[:, :3].astype(np.float32)

    def draw_scene(self, renderer, frame, alive, color, background, t=None):
        pass

    def draw_image(self, image, camera, t):
        return image


def film_crystal(out, small: bool = False, renderer: str = "auto", frames=None, dump=None, quiet: bool = False) -> dict:
    """Cool the ions into a crystal, writing the video `out` (and PNG `frames`, trajectory
    `dump`); returns {"t", "energy": K + U per frame, "x": final positions, "v": final velocities}."""
    from taichi_particles import Simulation
    from taichi_particles.app.demos import SMALL_VIDEO
    from taichi_particles.app.demos import FilmedOutputs
    from taichi_particles.render.overlays import text_lines
    from taichi_particles.engine.energy import EnergyMeter
    from taichi_particles.render import make_renderer
    from taichi_particles.render.draw import draw_frame
    from taichi_particles.render.look import look_for_simulation

    where = "coulomb_crystal.py"
    outputs = FilmedOutputs(where, out, frames, dump)
    p = SMALL if small else FULL
    scene = build(small)
    R = cloud_radius(p["ions"])
    width, height, fps = SMALL_VIDEO if small else (scene.render.width, scene.render.height, scene.render.fps)
    scene.render.width, scene.render.height = width, height
    sim = Simulation(scene)
    meter = EnergyMeter(sim)
    look = look_for_simulation(sim)
    draw, _ = make_renderer(renderer, width, height)
    extras = Extras(R)
    outputs.start(sim, fps)
    steps = round(p["duration"] / DT) // p["frames"]
    result = {"t": [], "energy": []}
    for k in range(p["frames"] + 1):
        if k:
            sim.step(steps)
        frame = sim.snapshot()
        meter.measure()
        energy = float(meter.totals.to_numpy().sum())  # K + U_trap + U_coulomb
        result["t"].append(sim.time)
        result["energy"].append(energy)
        outputs.record(sim.time, frame)
        r = np.linalg.norm(np.asarray(frame["x"], np.float64), axis=1)
        found = shells(r)
        image = draw_frame(draw, look, frame, overlays=extras, t=sim.time)
        lines = [f"{p['ions']} ions   t = {sim.time:4.1f}/ω   E = K + U_trap + U_Coulomb = {energy:.2f}",
                 f"kinetic energy K = {float(meter.totals.to_numpy()[0]):.3g}"]
        if len(found) > 1 and float(meter.totals.to_numpy()[0]) < 1e-3 * p["ions"]:  # cold: the shells have formed
            lines.append("shells: " + ", ".join(f"{len(s)} at r = {s.mean():.2f}" for s in reversed(found)))
            lines.append(f"cold-cloud radius R = (N k q²/(m ω²))^(1/3) = {R:.2f}")
        image = text_lines(image, lines if not small else lines[:1] + lines[2:3], size=max(9, image.shape[0] // 30))
        outputs.write(image)
    outputs.close()
    draw.close()
    result.update(x=sim.positions(), v=sim.velocities(), R=R)
    if not quiet:
        print(f"{where}: E {result['energy'][0]:.2f} → {result['energy'][-1]:.4f}; shells "
              + ", ".join(f"{len(s)} at r = {s.mean():.3f}"
                          for s in reversed(shells(np.linalg.norm(result['x'], axis=1))))
              + f"; R = {R:.3f}")
        print(f"{where}: wrote {k + 1} frames to {', '.join(str(q) for q in (out, frames) if q)}")
    return result


def main(argv=None) -> int:
    """Write the video (python demos/coulomb_crystal.py --help for the options); returns the exit status."""
    from taichi_particles.app.demos import filmed_demo_main

    return filmed_demo_main(film_crystal, "coulomb_crystal", __doc__, "40 ions at 320×180 (what the tests use)", argv)


if __name__ == "__main__":
    sys.exit(main())
