"""`taichi_particles.plot(traj, "energy")`: the same as a matplotlib Figure, for Python and notebooks.

`taichi-particles plot TRAJ energy | position | speed | temperature | pressure | rdf | msd`: a figure
(matplotlib, Agg) and its data as CSV beside it (fig.png → fig.csv, one row per recorded frame;
rdf: one row per distance).

- energy: t [s], kinetic [J], potential_<force> [J] per conservative force, potential, total
  (energy.py: the forces' own `potential`s); notes on what does not conserve energy.
- position: t, then p<i>_x, p<i>_y, p<i>_z [m] per chosen particle (empty while dead).
- speed: t, then p<i>_speed = |v_i| [m/s] per chosen particle.
- temperature: t, T = Σ m |v|² / (k_B (3N − 3)) [K] of the living particles (k_B: the scene's
  [simulation] boltzmann).
- pressure: t, P = (Σ m |v|² + W) / (3V) [Pa] in the recorded box of volume V, W = Σ_{i<j} d_ij · f_ij
  the spatial forces' pair virial (energy.py); Σ m |v|² = (3N − 3) k_B T, as LAMMPS's `Press`.
- rdf: r [m], then g(r) of the first, middle and last frames (engine/observables.py), in the
  periodic box the run recorded.
- msd: t, ⟨|x(t) − x(0)|²⟩ [m²] over the living particles, unwrapped by the recorded images
  (x + image · L); its slope is 6 D (D: the diffusion constant).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import OptionError, OutputPathError, TrajectoryError

KINDS = ("energy", "position", "speed", "temperature", "pressure", "rdf", "msd")
PER_PARTICLE = ("position", "speed")
"""plots of chosen particles (--particles)"""
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
DEFAULT_PARTICLES = 3
"""--particles default: the first few"""


def chosen_particles(text: str | None, n: int, where: str) -> list[int]:
    """Particle indices from "0,5" (default: the first DEFAULT_PARTICLES); each in [0, n)."""
    if text is None:
        return list(range(min(DEFAULT_PARTICLES, n)))
    chosen = []
    for part in text.split(","):
        part = part.strip()
        if not part.lstrip("-").isdigit():
            raise OptionError(("--particles",), f"expected particle indices like 0,5, got {text!r}", file=where)
        if not 0 <= int(part) < n:
            raise OptionError(("--particles",), f"no particle {part}: the trajectory has {n} "
                                               f"(0 to {n - 1})", file=where)
        chosen.append(int(part))
    return chosen


def table(data, kind: str, particles: list[int], where: str) -> tuple[list[str], np.ndarray, list[str]]:
    """(column names, rows (F, C), notes) of one plot's data."""
    t = np.asarray(data.t, np.float64)
    if kind == "energy":
        from ..engine.energy import trajectory_energies

        e = trajectory_energies(data, where)
        names = ["t", "kinetic", *(f"potential_{k}" for k in e.potentials), "potential", "total"]
        return names, np.column_stack([t, e.kinetic, *e.potentials.values(), e.potential, e.total]), e.notes
    if kind in ("temperature", "pressure", "rdf", "msd"):
        return md_table(data, kind, where)
    alive = data.stacked("alive")[:, particles]  # (F, P)
    if kind == "position":
        x = data.stacked("x")[:, particles].astype(np.float64)  # (F, P, 3)
        x[~alive] = np.nan
        names = ["t", *(f"p{i}_{c}" for i in particles for c in "xyz")]
        return names, np.column_stack([t, x.reshape(len(t), -1)]), []
    speed = np.linalg.norm(data.stacked("v")[:, particles].astype(np.float64), axis=2)  # (F, P)
    speed[~alive] = np.nan
    return ["t", *(f"p{i}_speed" for i in particles)], np.column_stack([t, speed]), []


def md_table(data, kind: str, where: str) -> tuple[list[str], np.ndarray, list[str]]:
    """The molecular-dynamics plots' (names, rows, notes): temperature, pressure, rdf, msd (module docstring)."""
    import json

    from ..engine.observables import radial_distribution
    from ..scene.lattice import kinetic_temperature

    header = data.header(where)
    t = np.asarray(data.t, np.float64)
    box = header.box
    if kind in ("temperature", "pressure"):
        if header.mass is None:
            raise TrajectoryError(("mass",), "this trajectory does not record its masses (emitters draw them "
                                             f"at birth): no {kind}", file=where)
        try:
            boltzmann = float(json.loads(header.scene)["simulation"].get("boltzmann", 1.0)) if header.scene else 1.0
        except (ValueError, KeyError, TypeError, AttributeError):
            boltzmann = 1.0
        mass = np.asarray(header.mass, np.float64)
        temps, twice_kinetic = [], []
        for frame in data.frames():
            alive = np.asarray(frame["alive"], bool)
            v = np.asarray(frame["v"], np.float64)[alive]
            temps.append(kinetic_temperature(mass[alive], v, boltzmann))
            twice_kinetic.append(float((mass[alive, None] * v * v).sum()))
        notes = [f"k_B = {boltzmann:g} J/K"]
        if kind == "temperature":
            return ["t", "temperature"], np.column_stack([t, temps]), notes
        if box is None:
            raise TrajectoryError(("box",), "pressure needs a run in a box ([simulation] box: its volume); this "
                                            "trajectory has none", file=where)
        from ..engine.energy import trajectory_energies

        virial = trajectory_energies(data, where).virial
        if virial is None:
            virial = np.zeros(len(t))
            notes.append("no spatial force: the ideal gas's kinetic pressure only")
        volume = float(np.prod(np.subtract(box.hi, box.lo)))
        pressure = (np.array(twice_kinetic) + virial) / (3 * volume)
        return ["t", "pressure"], np.column_stack([t, pressure]), notes
    if box is None or not all(box.periodic):
        raise TrajectoryError(("box",), f"{kind} needs a run in a periodic box ([simulation] box with periodic = "
                                        "[true, true, true]); this trajectory has none", file=where)
    size = np.subtract(box.hi, box.lo)
    if kind == "rdf":
        picks = sorted({0, len(data) // 2, len(data) - 1})
        columns, names = [], ["r"]
        for k in picks:
            frame = data.frame(k)
            alive = np.asarray(frame["alive"], bool)
            r, g = radial_distribution(np.asarray(frame["x"], np.float64)[alive], size)
            columns.append(g)
            names.append(f"g_t{t[k]:.4g}")
        return names, np.column_stack([r, *columns]), []
    first = data.frame(0)
    start = unwrapped(first, size)
    alive0 = np.asarray(first["alive"], bool)
    msd = []
    for frame in data.frames():
        alive = alive0 & np.asarray(frame["alive"], bool)
        d = unwrapped(frame, size)[alive] - start[alive]
        msd.append((d * d).sum(axis=1).mean() if alive.any() else np.nan)
    notes = [] if "image" in first or "unwrapped" in first else ["no images recorded (no particle crossed a face): positions as recorded"]
    return ["t", "msd"], np.column_stack([t, msd]), notes


def unwrapped(frame: dict, size: np.ndarray) -> np.ndarray:
    """A frame's positions x + image · L [m]: as [output] unwrapped recorded them, else from the
    recorded images (as recorded where it has none)."""
    from ..engine.passes.periodic import PeriodicWrap

    if "unwrapped" in frame:
        return np.asarray(frame["unwrapped"], np.float64)
    return PeriodicWrap.unwrapped(frame["x"], frame.get("image"), size)


UNITS = {"energy": "energy [J]", "speed": "speed [m/s]", "temperature": "T [K]", "pressure": "P [Pa]", "msd": "⟨Δx²⟩ [m²]", "rdf": "g(r)"}


def figure(kind: str, names: list[str], rows: np.ndarray, notes: list[str], title: str):
    """A matplotlib Figure of the table (no pyplot: it needs no display, and no backend is chosen)."""
    from matplotlib.figure import Figure

    t = rows[:, 0]
    if kind == "position":
        fig = Figure(figsize=(8, 7), layout="constrained")
        axes = fig.subplots(3, 1, sharex=True)
        for c, ax in enumerate(axes):
            for col in range(1 + c, len(names), 3):
                ax.plot(t, rows[:, col], label=names[col].rsplit("_", 1)[0])
            ax.set_ylabel(f"{'xyz'[c]} [m]")
        axes[0].legend(loc="best", fontsize="small")
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(title)
        return fig
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    for col in range(1, len(names)):
        style = {"linewidth": 2.5, "color": "black"} if names[col] == "total" else {}
        ax.plot(t, rows[:, col], label=names[col], **style)
    ax.set_xlabel("r [m]" if kind == "rdf" else "t [s]")
    ax.set_ylabel(UNITS[kind])
    ax.legend(loc="best", fontsize="small", title="\n".join(notes) or None, title_fontsize="x-small")
    ax.set_title(title)
    return fig


def plot_trajectory(path, kind: str, out, particles: str | None = None, quiet: bool = False) -> int:
    """Write the plot to `out` (.png, .pdf or .svg) and its data to out with suffix .csv."""
    from ..io import read_trajectory

    where, out = str(path), Path(out)
    if kind not in KINDS:
        raise OptionError((), f"unknown plot {kind!r} (choose from: {', '.join(KINDS)})", file=where)
    if out.suffix.lower() not in FIGURE_SUFFIXES:
        raise OptionError(("--out",), f"a figure is {', '.join(FIGURE_SUFFIXES)}, got {out}", file=where)
    with read_trajectory(path) as data:
        if not len(data):
            raise TrajectoryError((), "the trajectory has no frames: nothing to plot", file=where)
        chosen = chosen_particles(particles, data.n, where) if kind in PER_PARTICLE else []
        names, rows, notes = table(data, kind, chosen, where)
    csv = out.with_suffix(".csv")
    import matplotlib

    matplotlib.use("Agg")  # the command line draws headless
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(csv, rows, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
        figure(kind, names, rows, notes, f"{Path(where).name}: {kind}").savefig(out, dpi=120)
    except OSError as err:
        raise OutputPathError(("--out",), f"cannot write {out}: {err.strerror or err}", file=where) from None
    for note in notes:
        if not quiet:
            print(f"{where}: note: {note}")
    if not quiet:
        print(f"wrote {out} and {csv} ({len(rows)} {'distances' if kind == 'rdf' else 'frames'})")
    return 0


def particle_list(particles, n: int) -> list[int]:
    """plot()'s `particles`: None (the first DEFAULT_PARTICLES), an index, indices, or "0,5"; each in [0, n)."""
    if particles is None or isinstance(particles, str):
        return chosen_particles(particles, n, "plot")
    if isinstance(particles, (int, np.integer)) and not isinstance(particles, bool):
        particles = [particles]
    try:
        chosen = [int(i) for i in particles if isinstance(i, (int, np.integer)) and not isinstance(i, bool)]
    except TypeError:
        chosen = None
    if chosen is None or len(chosen) != len(list(particles)):
        raise TypeError(f"plot: particles is an index, a list of indices or \"0,5\", got {particles!r}")
    bad = [i for i in chosen if not 0 <= i < n]
    if bad:
        raise OptionError(("particles",), f"no particle {bad[0]}: the trajectory has {n} (0 to {n - 1})", file="plot")
    return chosen


def plot(traj, kind: str = "energy", particles=None):
    """A matplotlib Figure of one plot (KINDS, as `taichi-particles plot`) of a Trajectory
    (Simulation.run), an open TrajectoryData or a trajectory file (.npz, .h5); in a notebook a
    cell ending in it shows it. `particles` (position, speed): indices, default the first few.
    `fig.data` holds the plotted numbers: (column names, rows (F, C)), the command's CSV."""
    from pathlib import Path as _Path

    from ..io import Trajectory, read_trajectory
    from ..io.trajectory_read import TrajectoryData
    from .notebook import trajectory_data

    if kind not in KINDS:
        raise OptionError((), f"unknown plot {kind!r} (choose from: {', '.join(KINDS)})", file="plot")
    if isinstance(traj, (str, _Path)):
        with read_trajectory(traj) as data:
            return _plot_data(data, kind, particles, _Path(traj).name)
    if not isinstance(traj, (Trajectory, TrajectoryData)):
        raise TypeError(f"plot: expected a Trajectory (Simulation.run), a trajectory file's path or "
                        f"read_trajectory's data, got {type(traj).__name__}")
    if not len(traj):
        raise TrajectoryError((), "the trajectory has no frames: nothing to plot", file="plot")
    return _plot_data(trajectory_data(traj), kind, particles, "trajectory")


def _plot_data(data, kind: str, particles, name: str):
    if not len(data):
        raise TrajectoryError((), "the trajectory has no frames: nothing to plot", file=name)
    chosen = particle_list(particles, data.n) if kind in PER_PARTICLE else []
    names, rows, notes = table(data, kind, chosen, name)
    fig = figure(kind, names, rows, notes, f"{name}: {kind}")
    fig.data = (names, rows)  # the plotted numbers: column names, rows (F, C)
    return fig
