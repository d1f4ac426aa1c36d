"""A Lennard-Jones liquid freezes into a crystal as a Langevin thermostat cools it: the radial
distribution function's peaks sharpen and the second one splits.

500 atoms (ε = σ = m = 1, reduced units; cutoff 2.5 σ with the force shift) fill a periodic
box at number density ρ = 0.95 σ⁻³. They start on an fcc lattice at T = 4, which melts at
once; a Langevin thermostat (τ = 1) ramps the temperature from 2.0 to 0.45 ε/k_B over the
first 20 τ and then holds it there (a `[[thermostats]]` ramp runs over the scene's duration,
so the scene lasts 20 τ and the demo steps on past it: the target stays at its end) while
the undercooled liquid nucleates and the crystal grows (from about t = 60 τ with this seed:
nucleation is a chance event).

The right-hand panel is g(r) = (2 / (N ρ)) n_pairs(r) / (4π r² Δr) (as engine/observables.py,
over a k-d tree's pairs): grey the first frame (the liquid, after 2 τ of melting), white now.
A liquid has one broad first peak near 2^{1/6} σ and a smooth second one; an fcc crystal
(edge a = (4/ρ)^{1/3}) has sharp peaks at a/√2, a, a√(3/2), a√2, so the liquid's second peak
splits in two. Atoms turn gold when their
neighbourhood is crystalline (Steinhardt q6: at least 7 of their neighbours within 1.4 σ have
bond orders aligned with theirs, q̂6(i)·q̂6(j) > 0.7; ten Wolde, Ruiz-Montero & Frenkel 1996).
The full run ends 90 % crystalline (a tenth at 61 τ, three quarters at 80 τ), its g(r) first
peak up from 2.6 to 4.6 and the liquid's second peak (1.99 σ) split into 1.61 and 1.96 σ.
tests/test_md_demos.py checks, on a 256-atom run, that the last frame's first peak is higher
than the liquid's and at a/√2, most atoms crystalline, and the second peak split (in the
frozen structure quenched to T = 0.05, where the 256-atom crystal's shells stand clear).
"""
import sys

import numpy as np

from taichi_particles import Scene

DENSITY = 0.95  # ρ [σ⁻³]
T_MELT, T_HOLD = 2.0, 0.45  # the ramp [ε/k_B]: from the liquid to the undercooled liquid that freezes
DT = 0.005  # [τ]
FULL = dict(cells=5, ramp=20.0, duration=100.0, frames=200, seed=1)  # 500 atoms; 98 steps per frame
SMALL = dict(cells=4, ramp=10.0, duration=60.0, frames=60, seed=2, hold=0.5)  # 256 atoms (the test's)
LIQUID, CRYSTAL = np.array([0.35, 0.6, 1.0]), np.array([1.0, 0.75, 0.25])
R_MAX, BINS = 3.2, 128  # g(r) up to [σ] (under half the smaller box), bins
MELT = 2.0  # [τ] run before the first frame: the lattice has melted when filming starts
STILL = 1.0  # the gallery's still: the last frame


def box_edge(cells: int) -> float:
    """L [σ] of a cubic box holding 4 cells³ atoms at DENSITY."""
    return (4 * cells**3 / DENSITY) ** (1 / 3)


def build(small: bool = False) -> Scene:
    """The LJ liquid in its periodic box, cooled by a Langevin ramp (the ramp ends at the scene's duration)."""
    p = SMALL if small else FULL
    L = box_edge(p["cells"])
    scene = Scene.create(dt=DT, duration=p["ramp"], integrator="verlet", seed=p["seed"],
                         box=dict(lo=[0, 0, 0], hi=[L, L, L], periodic=[True, True, True]))
    scene.add_particles(lattice=dict(type="fcc", cells=[p["cells"]] * 3, density=DENSITY), temperature=4.0,
                        color=LIQUID.tolist(), radius=0.3)
    scene.add_force("lennard_jones", epsilon=1.0, sigma=1.0, cutoff=2.5, shift="force")
    scene.thermostats = [dict(type="langevin", temperature=(T_MELT, p.get("hold", T_HOLD)), tau=1.0)]
    scene = Scene.model_validate(scene.model_dump())
    spec = scene.render
    spec.background, spec.ground, spec.shadows = (0.05, 0.055, 0.08), False, False
    c = L / 2
    spec.camera = {"position": [c + 1.4 * L, c + 0.95 * L, c + 2.15 * L], "lookat": [c, c - 0.02 * L, c], "fov": 36.0}
    return scene


def neighbour_pairs(x: np.ndarray, L: float, r_max: float):
    """(i, j, d, r): every ordered pair closer than r_max [σ] in the periodic box of edge L, with
    d = x_i − x_j by minimum image and r = |d| (a k-d tree on the wrapped positions)."""
    from scipy.spatial import cKDTree

    x = np.mod(x, L)
    pairs = cKDTree(x, boxsize=L).query_pairs(r_max, output_type="ndarray")
    i, j = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
    d = x[i] - x[j]
    d -= L * np.round(d / L)
    return i, j, d, np.sqrt((d * d).sum(1))


def rdf(r_pairs: np.ndarray, n: int, L: float, bins: int = BINS, r_max: float = R_MAX):
    """g(r) as engine/observables.radial_distribution computes it, from the ordered pairs' distances."""
    counts, edges = np.histogram(r_pairs, bins=bins, range=(0.0, r_max))
    shell = 4.0 / 3.0 * np.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
    return 0.5 * (edges[1:] + edges[:-1]), counts / (n * (n / L**3) * shell)  # ordered pairs: 2 n_pairs


def crystalline(x: np.ndarray, L: float, pairs=None, rc: float = 1.4, threshold: float = 0.7,
                bonds: int = 7) -> np.ndarray:
    """Which atoms sit in a crystal, bool (N,): q6m(i) = Σ_j Y6m(r̂_ij) / n_i over the neighbours
    within rc (minimum image), normalised; a bond is solid when Re q̂6(i)·q̂6(j)* > threshold; an
    atom is crystalline with at least `bonds` solid bonds."""
    from scipy.special import sph_harm_y

    i, j, d, r = neighbour_pairs(x, L, rc) if pairs is None else pairs
    near = r < rc
    i, j, b, rr = i[near], j[near], d[near], r[near]
    theta, phi = np.arccos(np.clip(b[:, 2] / rr, -1, 1)), np.arctan2(b[:, 1], b[:, 0])
    q = np.zeros((len(x), 13), complex)
    for k, m in enumerate(range(-6, 7)):
        q[:, k] = np.bincount(i, weights=sph_harm_y(6, m, theta, phi).real, minlength=len(x)) \
            + 1j * np.bincount(i, weights=sph_harm_y(6, m, theta, phi).imag, minlength=len(x))
    q /= np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-300)
    solid = np.real((q[i] * np.conj(q[j])).sum(1)) > threshold
    return np.bincount(i[solid], minlength=len(x)) >= bonds


def second_peaks(r: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The radii [σ] of the maxima of g(r) (smoothed over 3 bins, prominence ≥ 0.1) between the
    first minimum and 2.5 σ: one broad peak in a liquid; in an fcc crystal the split pair at its
    shells a and a√(3/2) (1.62 and 1.98 σ at this density)."""
    from scipy.signal import find_peaks

    smooth = np.convolve(g, np.ones(3) / 3, mode="same")
    window = (r > 1.3) & (r < 2.5)
    peaks, _ = find_peaks(smooth[window], prominence=0.1)
    return r[window][peaks]


class Extras:
    """draw_frame's overlay hooks: colours by crystallinity (the renderer draws the box's edges)."""

    def __init__(self):
        self.solid = None

    def colors(self, frame, color, alive):
        return np.where(self.solid[:, None], CRYSTAL, LIQUID).astype(np.float32)

    def draw_scene(self, renderer, frame, alive, color, background, t=None):
        pass

    def draw_image(self, image, camera, t):
        return image


class Panel:
    """g(r) drawn with matplotlib (blitted: the axes once, the curves each frame), w × h pixels."""

    def __init__(self, w: int, h: int, a: float):
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.figure import Figure
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        dpi = 100
        self.fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi, facecolor=(0.05, 0.055, 0.08))
        self.canvas = FigureCanvasAgg(self.fig)
        small = h < 300
        ax = self.fig.add_axes([0.2 if small else 0.14, 0.17 if small else 0.1, 0.76 if small else 0.82,
                                0.7 if small else 0.78], facecolor=(0.08, 0.085, 0.11))
        fs = 5 if small else 12
        ax.set_xlim(0, R_MAX)
        ax.set_ylim(0, 7.5)
        ax.set_xlabel("r [σ]", color="w", fontsize=fs)
        ax.set_ylabel("g(r)", color="w", fontsize=fs)
        ax.tick_params(colors="w", labelsize=fs)
        for s in ax.spines.values():
            s.set_color((0.6, 0.6, 0.65))
        for k, c in enumerate((a / np.sqrt(2), a, a * np.sqrt(1.5), a * np.sqrt(2))):  # fcc shells
            ax.axvline(c, color=CRYSTAL, lw=0.6, ls=":", alpha=0.8)
        ax.text(a / np.sqrt(2) + 0.04, 7.0, "fcc", color=CRYSTAL, fontsize=fs)
        self.ax = ax
        self.liquid, = ax.plot([], [], color=(0.55, 0.55, 0.6), lw=1.0 if small else 2.0, label="liquid (start)")
        self.now, = ax.plot([], [], color="w", lw=0.8 if small else 1.6, label="now")
        ax.legend(loc="upper right", fontsize=fs, facecolor=(0.08, 0.085, 0.11), labelcolor="w", edgecolor="none")
        self.title = self.fig.text(0.5, 0.95 if not small else 0.93, "", color="w", ha="center", va="top",
                                   fontsize=fs + (2 if not small else 1))
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def draw(self, r, g_now, g_liquid, title: str) -> np.ndarray:
        self.canvas.restore_region(self.background)
        self.liquid.set_data(r, g_liquid)
        self.now.set_data(r, g_now)
        self.title.set_text(title)
        for artist in (self.liquid, self.now, self.title):
            self.fig.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()


def film_freezing(out, small: bool = False, renderer: str = "auto", frames=None, dump=None,
                  quiet: bool = False) -> dict:
    """Cool the liquid into a crystal, writing the video `out` (and PNG `frames`, trajectory `dump`);
    returns {"r": bin centres, "g_first", "g_last": g(r) of the first and last frames, "a": the
    fcc edge [σ], "crystalline": fraction of crystalline atoms per frame, "t": frame times [τ],
    "temperature": kinetic T per frame}."""
    from taichi_particles import Simulation
    from taichi_particles.app.demos import SMALL_VIDEO
    from taichi_particles.app.demos import FilmedOutputs
    from taichi_particles.render import make_renderer
    from taichi_particles.render.draw import draw_frame
    from taichi_particles.render.look import look_for_simulation
    from taichi_particles.scene.lattice import kinetic_temperature

    where = "lj_freezing.py"
    outputs = FilmedOutputs(where, out, frames, dump)
    p = SMALL if small else FULL
    scene = build(small)
    L, a = box_edge(p["cells"]), (4 / DENSITY) ** (1 / 3)
    width, height, fps = SMALL_VIDEO if small else (scene.render.width, scene.render.height, scene.render.fps)
    side = height  # the 3D view is square, the plot takes the rest
    scene.render.width, scene.render.height = side, side
    sim = Simulation(scene)
    look = look_for_simulation(sim)
    draw, _ = make_renderer(renderer, side, side)
    panel = Panel(width - side, height, a)
    extras = Extras()
    outputs.start(sim, fps)
    steps = round((p["duration"] - MELT) / DT) // p["frames"]
    mass = np.ones(sim.state.n)
    result = {"t": [], "crystalline": [], "temperature": []}
    history = []
    sim.step(round(MELT / DT))
    for k in range(p["frames"] + 1):
        if k:
            sim.step(steps)
        frame = sim.snapshot()
        x = np.asarray(frame["x"], np.float64)
        pairs = neighbour_pairs(x, L, R_MAX)
        r, g = rdf(pairs[3], len(x), L)
        history.append(g)
        extras.solid = crystalline(x, L, pairs)
        temperature = kinetic_temperature(mass, np.asarray(frame["v"], np.float64))
        result["t"].append(sim.time)
        result["crystalline"].append(float(extras.solid.mean()))
        result["temperature"].append(float(temperature))
        outputs.record(sim.time, frame)
        image = draw_frame(draw, look, frame, overlays=extras, t=sim.time)
        title = (f"t = {sim.time:.0f} τ  T = {temperature:.2f}  crystal {100 * extras.solid.mean():.0f} %" if small else
                 f"t = {sim.time:5.1f} τ   T = {temperature:.2f} ε/k_B   "
                 f"crystalline {100 * extras.solid.mean():3.0f} %")
        plot = panel.draw(r, g, history[0], title)
        sheet = np.concatenate([image, plot], axis=1)
        outputs.write(sheet)
    outputs.close()
    draw.close()
    result.update(r=r, g_first=history[0], g_last=history[-1], a=a, x=np.asarray(frame["x"], np.float64), L=L)
    if not quiet:
        print(f"{where}: {sim.state.n} atoms, T {result['temperature'][0]:.2f} → {result['temperature'][-1]:.2f}; "
              f"crystalline {100 * result['crystalline'][-1]:.0f} % at the end; first g(r) peak "
              f"{result['g_first'].max():.2f} → {result['g_last'].max():.2f}")
        print(f"{where}: wrote {k + 1} frames to {', '.join(str(q) for q in (out, frames) if q)}")
    return result


def main(argv=None) -> int:
    """Write the video (python demos/lj_freezing.py --help for the options); returns the exit status."""
    from taichi_particles.app.demos import filmed_demo_main

    return filmed_demo_main(film_freezing, "lj_freezing", __doc__, "256 atoms at 320×180 (what the tests use)", argv)


if __name__ == "__main__":
    sys.exit(main())
