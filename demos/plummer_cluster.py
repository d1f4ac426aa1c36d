"""A Plummer star cluster of 1,500 stars stays in virial equilibrium for ten crossing times:
2K/|W| holds at 1 within a few per cent while every star orbits.

The stars (total mass M = 1, G = 1, scale radius a = 3π/16: the N-body units, total energy
E = −1/4, crossing time t_cross = 2√2) are drawn from the Plummer sphere's distribution
function (taichi_particles.scene.clusters.plummer_sphere: density ρ ∝ (1 + r²/a²)^{−5/2},
Aarseth, Hénon & Wielen 1974) and pull on each other over every pair (`gravitation`,
f = −G m_i m_j d / (r² + ε²)^{3/2}, O(N²) a step) with velocity Verlet at dt = 0.01, in
float32 (the energies are summed in float64). A cluster in equilibrium obeys the virial
theorem 2K + W = 0; the softening ε = 0.01 is kept small against a (0.017 a), because a
softened cluster's equilibrium is 2K = −Σ x·f, not −W (at ε = 0.05 the ratio settles about
1.5 % low). The right-hand panel plots 2K/|W| and
E/E₀ against t / t_cross with the ±5 % band; stars are coloured by speed.
tests/test_md_demos.py checks, on a 1,000-star run over two crossing times, that 2K/|W|
stays within 5 % of 1 and E within 1 % of its start.
"""
import math
import sys

import numpy as np

from taichi_particles import Scene

G, SOFTENING, DT = 1.0, 0.01, 0.01
SCALE = 3 * math.pi / 16  # a [m] in N-body units
T_CROSS = 2 * math.sqrt(2)
FULL = dict(stars=1500, crossings=10, every=10, seed=11)
SMALL = dict(stars=1000, crossings=2, every=12, seed=11)
STILL = 0.6  # the gallery's still: this far through the run


def build(small: bool = False) -> Scene:
    """A Plummer sphere in N-body units under its own gravity."""
    from taichi_particles.scene.clusters import plummer_sphere

    p = SMALL if small else FULL
    x, v, m = plummer_sphere(p["stars"], rng=np.random.default_rng(p["seed"]))
    scene = Scene.create(dt=DT, duration=p["crossings"] * T_CROSS, integrator="verlet", precision="f32")
    scene.add_particles(position=x.tolist(), velocity=v.tolist(), mass=m.tolist(), radius=0.018,
                        color=[1.0, 0.9, 0.7])
    scene.add_force("gravitation", G=G, softening=SOFTENING)
    spec = scene.render
    spec.background, spec.ground, spec.shadows = (0.01, 0.012, 0.03), False, False
    spec.camera = {"position": [0.0, 0.8, 6.2], "lookat": [0.0, 0.0, 0.0], "fov": 40.0}
    return scene


class Extras:
    """draw_frame's overlay hooks: stars coloured by speed (slow red, fast blue-white)."""

    def __init__(self):
        from matplotlib.colors import LinearSegmentedColormap

        self.cmap = LinearSegmentedColormap.from_list("stars", [(1.0, 0.45, 0.25), (1.0, 0.85, 0.55), (0.85, 0.9, 1.0),
                                                                (0.55, 0.7, 1.0)])

    def colors(self, frame, color, alive):
        speed = np.linalg.norm(np.asarray(frame["v"], np.float64), axis=1)
        return self.cmap(np.clip(speed / 1.3, 0, 1))[:, :3].astype(np.float32)

    def draw_scene(self, renderer, frame, alive, color, background, t=None):
        pass

    def draw_image(self, image, camera, t):
        return image


class Panel:
    """2K/|W| and E/E₀ against t / t_cross, drawn with matplotlib (the axes once, the curves each frame)."""

    def __init__(self, w: int, h: int, crossings: float):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        bg, axes_bg = (0.01, 0.012, 0.03), (0.05, 0.055, 0.08)
        dpi = 100
        self.fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi, facecolor=bg)
        self.canvas = FigureCanvasAgg(self.fig)
        small = h < 300
        fs = 5 if small else 12
        ax = self.fig.add_axes([0.22 if small else 0.17, 0.17 if small else 0.1, 0.72 if small else 0.77,
                                0.68 if small else 0.76], facecolor=axes_bg)
        ax.set_xlim(0, crossings)
        ax.set_ylim(0.88, 1.12)
        ax.axhspan(0.95, 1.05, color=(0.3, 0.45, 0.3), alpha=0.35, lw=0, label="±5 %")
        ax.axhline(1.0, color=(0.6, 0.6, 0.65), lw=0.6)
        ax.set_xlabel("t / t_cross", color="w", fontsize=fs)
        ax.tick_params(colors="w", labelsize=fs)
        for spine in ax.spines.values():
            spine.set_color((0.6, 0.6, 0.65))
        self.ratio, = ax.plot([], [], color=(1.0, 0.8, 0.45), lw=1.0 if small else 2.0, label="2K/|W|")
        self.energy, = ax.plot([], [], color=(0.55, 0.75, 1.0), lw=0.8 if small else 1.6, label="E/E₀")
        ax.legend(loc="upper right", fontsize=fs, facecolor=axes_bg, labelcolor="w", edgecolor="none")
        self.title = self.fig.text(0.5, 0.95 if not small else 0.94, "", color="w", ha="center", va="top",
                                   fontsize=fs + (2 if not small else 1))
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def draw(self, t, ratio, energy, title: str) -> np.ndarray:
        self.canvas.restore_region(self.background)
        self.ratio.set_data(t, ratio)
        self.energy.set_data(t, energy)
        self.title.set_text(title)
        for artist in (self.ratio, self.energy, self.title):
            self.fig.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()


def film_cluster(out, small: bool = False, renderer: str = "auto", frames=None, dump=None, quiet: bool = False) -> dict:
    """Run the cluster, writing the video `out` (and PNG `frames`, trajectory `dump`); returns
    {"t": frame times, "ratio": 2K/|W| per frame, "energy": K + W per frame}."""
    from taichi_particles import Simulation
    from taichi_particles.app.demos import SMALL_VIDEO
    from taichi_particles.app.demos import FilmedOutputs
    from taichi_particles.engine.energy import EnergyMeter
    from taichi_particles.render import make_renderer
    from taichi_particles.render.draw import draw_frame
    from taichi_particles.render.look import look_for_simulation

    where = "plummer_cluster.py"
    outputs = FilmedOutputs(where, out, frames, dump)
    p = SMALL if small else FULL
    scene = build(small)
    width, height, fps = SMALL_VIDEO if small else (scene.render.width, scene.render.height, scene.render.fps)
    side = height
    scene.render.width, scene.render.height = side, side
    sim = Simulation(scene)
    meter = EnergyMeter(sim)
    look = look_for_simulation(sim)
    draw, _ = make_renderer(renderer, side, side)
    panel = Panel(width - side, height, p["crossings"])
    extras = Extras()
    outputs.start(sim, fps)
    count = scene.simulation.step_count() // p["every"]
    result = {"t": [], "ratio": [], "energy": []}
    for k in range(count + 1):
        if k:
            sim.step(p["every"])
        frame = sim.snapshot()
        meter.measure()
        kinetic, potential = meter.totals.to_numpy()[:2]
        result["t"].append(sim.time)
        result["ratio"].append(float(2 * kinetic / abs(potential)))
        result["energy"].append(float(kinetic + potential))
        outputs.record(sim.time, frame)
        image = draw_frame(draw, look, frame, overlays=extras, t=sim.time)
        t = np.array(result["t"]) / T_CROSS
        e = np.array(result["energy"]) / result["energy"][0]
        title = (f"{p['stars']} stars   t = {t[-1]:.1f} t_cross   2K/|W| = {result['ratio'][-1]:.3f}" if not small else
                 f"2K/|W| = {result['ratio'][-1]:.3f}")
        plot = panel.draw(t, result["ratio"], e, title)
        sheet = np.concatenate([image, plot], axis=1)
        outputs.write(sheet)
    outputs.close()
    draw.close()
    if not quiet:
        ratio = np.array(result["ratio"])
        print(f"{where}: {p['stars']} stars over {p['crossings']} crossing times: 2K/|W| from {ratio.min():.4f} to "
              f"{ratio.max():.4f}; E drift {100 * (result['energy'][-1] / result['energy'][0] - 1):+.3f} %")
        print(f"{where}: wrote {k + 1} frames to {', '.join(str(q) for q in (out, frames) if q)}")
    return result


def main(argv=None) -> int:
    """Write the video (python demos/plummer_cluster.py --help for the options); returns the exit status."""
    from taichi_particles.app.demos import filmed_demo_main

    return filmed_demo_main(film_cluster, "plummer_cluster", __doc__, "1,000 stars, two crossing times, 320×180 (the tests')", argv)


if __name__ == "__main__":
    sys.exit(main())
