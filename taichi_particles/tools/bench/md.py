"""`taichi-particles bench md`: LAMMPS's own Lennard-Jones benchmark (bench/in.lj) beside ours.

The workload: 32,000 atoms, fcc at reduced density 0.8442 (20 × 20 × 20 cells), T = 1.44, lj/cut at
2.5 σ, neighbour skin 0.3 σ, NVE velocity Verlet at LAMMPS's lj-units default dt = 0.005 τ, 100 steps.
LAMMPS's side is `IN_LJ`, its file verbatim (the current one: `variable x index 1` scales 20 cells,
`create_atoms 1 box`; the older `variable x index 20` / `create_atoms 1` no longer parses), sized with
`-var x S -var y S -var z S` as LAMMPS's bench/README says; ours is scenes/lj_benchmark.toml, with
temporary copies for other steps, precisions and sizes (`scene_copy`).

Timing. Ours: the whole `taichi-particles run` command in a new process, (wall of a long run − wall of
a 10-step run) / (extra steps), so start-up, import, lattice building and JIT cancel. LAMMPS: its
own "Loop time" of `run 100` (setup and the first neighbour build excluded, as LAMMPS reports it); one
rank through the Python module (`lammps.lammps(...).commands_string`), several ranks with
`mpirun -np P lmp`. Equal cores: one core is one pinned CPU for both (ours with
TI_CPU_MAX_NUM_THREADS=1, LAMMPS one rank, OMP_NUM_THREADS=1); "all" is every CPU this process may
use (ours: Taichi's threads; LAMMPS: that many MPI ranks). Every configuration is sampled once per
round, rounds repeated; medians are reported, and a ratio is the median of the ratios within rounds.

Options: --repeats R: ⌈R/2⌉ rounds (a round times each configuration once: two runs of ours);
--quick: at most 2 rounds, sizes 10, 20, 40 cells, 100 extra steps, f64 on every core only;
--steps: our long run's extra steps at 32,000 atoms (default 500; other sizes get as many atom-steps,
50 to 8× as many steps); --dims "4,5": other sizes (fcc cells per axis, ≥ 4; the first is then
the main table's unless 20 is among them).

Check. Both sides' thermo at steps 0 and 100 (T, total energy per atom; ours from a trajectory with
scipy's periodic k-d tree for the pair energy). The lattice is the same, so E at step 0 must agree
to 1e-4; the velocities are drawn differently, so at step 100 only loosely: T within 10 %, E within
1e-3. At in.lj's size these are enforced (exit status 1); without LAMMPS, against REFERENCE.

Rebuilds differ on purpose: in.lj rebuilds every 20 steps unconditionally (`neigh_modify delay 0
every 20 check no`); ours when an atom has moved skin/2 (docs/guide/spatial-forces.md).
"""
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import git_revision, machine_line, write_csv, write_result

IN_LJ = """# 3d Lennard-Jones melt

variable        x index 1
variable        y index 1
variable        z index 1

variable        xx equal 20*$x
variable        yy equal 20*$y
variable        zz equal 20*$z

units           lj
atom_style      atomic

lattice         fcc 0.8442
region          box block 0 ${xx} 0 ${yy} 0 ${zz}
create_box      1 box
create_atoms    1 box
mass            1 1.0

velocity        all create 1.44 87287 loop geom

pair_style      lj/cut 2.5
pair_coeff      1 1 1.0 1.0 2.5

neighbor        0.3 bin
neigh_modify    delay 0 every 20 check no

fix             1 all nve

run             100
"""
"""LAMMPS's bench/in.lj (lammps/lammps), verbatim."""

LJ_UNITS_DT = 0.005
"""`units lj`'s default timestep [τ] (in.lj sets none)"""
BASE_CELLS = 20
"""in.lj's cells per axis at x = y = z = 1"""
SCENE = Path(__file__).resolve().parents[2] / "scenes" / "lj_benchmark.toml"
SIZES, QUICK_SIZES = (10, 20, 40, 63), (10, 20, 40)
"""cells per axis of the scaling row: 4,000, 32,000, 256,000, 1,000,188 atoms"""
SHORT_STEPS = 10
EXTRA_STEPS, QUICK_EXTRA_STEPS = 500, 100
"""ours: steps of a long run beyond the short one, at in.lj's size (scaled to equal atom-steps elsewhere)"""
REFERENCE = {"source": "LAMMPS 22 Jul 2025 (Update 4), in.lj, log printed on a run of it",
             0: {"temp": 1.44, "etotal": -4.6134356, "epair": -6.7733681},
             100: {"temp": 0.7574531, "etotal": -4.6223613, "epair": -5.7585055}}
"""LAMMPS's thermo for in.lj at 32,000 atoms (the check without LAMMPS installed)"""
E0_RTOL, E100_RTOL, T100_RTOL = 1e-4, 1e-3, 0.10
NOT_INSTALLED = "LAMMPS: not installed (pip install lammps)"


# ---------------------------------------------------------------- the two systems, described alike

def describe_in_lj(script: str = IN_LJ, scale: float = 1.0) -> dict:
    """The system an in.lj-style script sets up (`scale`: its -var x/y/z), read off its commands:
    atoms, cells, box edge, density, cutoff, skin, dt, steps, temperature, rebuild policy."""
    variables, out = {"x": scale, "y": scale, "z": scale}, {"dt": None}

    def subst(text: str) -> str:
        text = re.sub(r"\$\{(\w+)\}", lambda m: f"{variables[m.group(1)]:.15g}", text)
        return re.sub(r"\$(\w)", lambda m: f"{variables[m.group(1)]:.15g}", text)

    for raw in script.splitlines():
        words = raw.split("#", 1)[0].split()
        if not words:
            continue
        cmd, rest = words[0], words[1:]
        if cmd == "variable":
            name, style, value = rest[0], rest[1], " ".join(rest[2:])
            if style == "index":
                variables.setdefault(name, float(subst(value)))
            elif style == "equal":
                expr = subst(value)
                if not re.fullmatch(r"[\d.eE+\-*/() ]+", expr):
                    raise ValueError(f"in.lj: cannot evaluate {expr!r}")
                variables[name] = float(eval(expr, {"__builtins__": {}}))  # digits and + − × / only
        elif cmd == "units":
            out["units"] = rest[0]
            if rest[0] == "lj":
                out["dt"] = LJ_UNITS_DT
        elif cmd == "timestep":
            out["dt"] = float(rest[0])
        elif cmd == "lattice":
            out["lattice"], out["density"] = rest[0], float(rest[1])
        elif cmd == "region":
            bounds = [float(subst(w)) for w in rest[2:8]]
            out["cells"] = tuple(round(hi - lo) for lo, hi in zip(bounds[::2], bounds[1::2]))
        elif cmd == "mass":
            out["mass"] = float(rest[1])
        elif cmd == "velocity":
            out["temperature"] = float(rest[2])
        elif cmd == "pair_coeff":
            out["epsilon"], out["sigma"] = float(rest[2]), float(rest[3])
        elif cmd == "pair_style":
            out["pair_style"], out["cutoff"] = rest[0], float(rest[1])
        elif cmd == "neighbor":
            out["skin"] = float(rest[0])
        elif cmd == "neigh_modify":
            out["rebuild"] = " ".join(rest)
        elif cmd == "fix":
            out["ensemble"] = rest[2]
        elif cmd == "run":
            out["steps"] = int(rest[0])
    per_cell = {"fcc": 4, "bcc": 2, "sc": 1}[out["lattice"]]
    a = (per_cell / out["density"]) ** (1 / 3)
    out["spacing"] = a
    out["box"] = tuple(c * a for c in out["cells"])
    out["atoms"] = per_cell * math.prod(out["cells"])
    return out


def describe_scene(text: str) -> dict:
    """The same description of one of our scene files (its TOML text)."""
    import tomllib

    scene = tomllib.loads(text)
    sim, (group,) = scene["simulation"], scene["particles"]
    (lj,) = [f for f in scene["forces"] if f["type"] == "lennard_jones"]
    lattice = group["lattice"]
    per_cell = {"fcc": 4, "bcc": 2, "sc": 1}[lattice["type"]]
    box = sim["box"]
    return {"atoms": per_cell * math.prod(lattice["cells"]), "cells": tuple(lattice["cells"]),
            "lattice": lattice["type"], "density": lattice["density"],
            "box": tuple(h - lo for lo, h in zip(box["lo"], box["hi"])),
            "periodic": tuple(box.get("periodic", (True, True, True))),
            "mass": group.get("mass", 1.0), "temperature": group["temperature"],
            "cutoff": lj.get("cutoff", 2.5), "epsilon": lj["epsilon"], "sigma": lj["sigma"],
            "shift": lj.get("shift", "none"), "skin": sim["neighbours"]["skin"], "dt": sim["dt"],
            "steps": sim["steps"], "integrator": sim["integrator"], "precision": sim.get("precision", "f32")}


def box_edge(cells: int, density: float = 0.8442) -> float:
    """Edge of `cells` fcc unit cells at `density`: cells · (4/ρ)^(1/3)."""
    return cells * (4 / density) ** (1 / 3)


def scene_copy(steps: int, precision: str = "f32", cells: int = BASE_CELLS, text: str | None = None) -> str:
    """lj_benchmark.toml's text with its steps, precision and size replaced (each key must be there
    exactly once: a scene whose layout changed is refused, not silently benchmarked as it is)."""
    text = SCENE.read_text() if text is None else text
    edge = repr(box_edge(cells))
    for pattern, new in ((r"^steps = \d+$", f"steps = {steps}"),
                         (r'^precision = "f\d\d"$', f'precision = "{precision}"'),
                         (r"cells = \[[^\]]*\]", f"cells = [{cells}, {cells}, {cells}]"),
                         (r"hi = \[[^\]]*\]", f"hi = [{edge}, {edge}, {edge}]")):
        text, hits = re.subn(pattern, new, text, count=0, flags=re.M)
        if hits != 1:
            raise ValueError(f"{SCENE.name}: expected one {pattern!r}, found {hits}")
    return text


# ---------------------------------------------------------------- thermo (both sides' step 0 and 100)

def thermo_of(x: np.ndarray, v: np.ndarray, mass: np.ndarray, size: np.ndarray, cutoff: float = 2.5) -> dict:
    """T (3N − 3 degrees of freedom) and the energies per atom LAMMPS prints (lj/cut, unshifted)."""
    from scipy.spatial import cKDTree

    x = np.mod(np.asarray(x, np.float64), size)
    v = np.asarray(v, np.float64)
    n = len(x)
    ke = 0.5 * float((mass[:, None] * v * v).sum())
    pairs = cKDTree(x, boxsize=size).query_pairs(cutoff, output_type="ndarray")
    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    d -= size * np.round(d / size)
    s6 = 1.0 / ((d * d).sum(axis=1) ** 3)
    pe = float((4.0 * (s6 * s6 - s6)).sum())
    return {"temp": 2 * ke / (3 * n - 3), "epair": pe / n, "etotal": (ke + pe) / n}


def verdicts(ours: dict, theirs: dict) -> list[str]:
    """What disagrees between two {0: thermo, 100: thermo} (empty: they agree)."""
    bad = []
    if abs(ours[0]["etotal"] - theirs[0]["etotal"]) > E0_RTOL * abs(theirs[0]["etotal"]):
        bad.append(f"E at step 0: {ours[0]['etotal']:.7f} vs {theirs[0]['etotal']:.7f} (same lattice: within {E0_RTOL:g})")
    if abs(ours[100]["temp"] - theirs[100]["temp"]) > T100_RTOL * theirs[100]["temp"]:
        bad.append(f"T at step 100: {ours[100]['temp']:.4f} vs {theirs[100]['temp']:.4f} (within {T100_RTOL:.0%})")
    if abs(ours[100]["etotal"] - theirs[100]["etotal"]) > E100_RTOL * abs(theirs[100]["etotal"]):
        bad.append(f"E at step 100: {ours[100]['etotal']:.5f} vs {theirs[100]['etotal']:.5f} (within {E100_RTOL:g})")
    return bad


def parse_log(text: str) -> dict:
    """A LAMMPS log's version, box, atoms, thermo rows by step and Loop time [s]."""
    out = {"thermo": {}}
    if m := re.search(r"^LAMMPS \((.+?)\)", text, re.M):
        out["version"] = m.group(1)
    if m := re.search(r"Created orthogonal box = \(([^)]*)\) to \(([^)]*)\)", text):
        out["box"] = tuple(float(h) - float(lo) for lo, h in zip(m.group(1).split(), m.group(2).split()))
    if m := re.search(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text):
        out["loop_s"], out["procs"], out["steps"], out["atoms"] = (float(m.group(1)), int(m.group(2)),
                                                                   int(m.group(3)), int(m.group(4)))
    header = None
    for line in text.splitlines():
        words = line.split()
        if words[:1] == ["Step"]:
            header = [w.lower() for w in words]
        elif header and len(words) == len(header) and re.fullmatch(r"\d+", words[0]):
            row = dict(zip(header, map(float, words)))
            out["thermo"][int(words[0])] = {"temp": row["temp"], "epair": row["e_pair"], "etotal": row["toteng"]}
        elif header and words[:2] == ["Loop", "time"]:
            header = None
    return out


# ---------------------------------------------------------------- LAMMPS: is it there, and running it

def _mpich() -> tuple[str | None, str | None, str | None]:
    """(libmpi's folder, mpirun, version) of the pip package mpich, which the lammps wheel links."""
    from importlib import metadata

    try:
        files = metadata.files("mpich") or []
        version = metadata.version("mpich")
    except metadata.PackageNotFoundError:
        return None, None, None
    lib = next((str(f.locate().resolve().parent) for f in files if f.name.startswith("libmpi.so")), None)
    run = next((str(f.locate().resolve()) for f in files if f.name == "mpirun" and "bin" in f.parts), None)
    return lib, run, version


LAMMPS_CHILD = """import sys, lammps
script, scale, log = sys.argv[1:4]
lmp = lammps.lammps(cmdargs=["-log", log, "-screen", "none"] + [a for v in "xyz" for a in ("-var", v, scale)])
lmp.commands_string(open(script).read())
print(lmp.get_natoms(), lmp.version(), int(lmp.has_mpi_support))
lmp.close()
"""


class Lammps:
    """LAMMPS through the pip package `lammps` (a wheel built with MPICH: it needs the `mpich` package's
    libmpi, found here and put on the child's LD_LIBRARY_PATH)."""

    def __init__(self, tmp: Path):
        import importlib.util

        self.tmp, self.ok, self.mpi_ok, self.mpi_note = tmp, False, False, ""
        if importlib.util.find_spec("lammps") is None:
            self.message = NOT_INSTALLED
            return
        lib, self.mpirun, self.mpich_version = _mpich()
        self.env = dict(os.environ, OMP_NUM_THREADS="1")
        if lib:
            self.env["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (self.env.get("LD_LIBRARY_PATH"), lib) if p)
        self.script = tmp / "in.lj"
        self.script.write_text(IN_LJ)
        try:
            probe = self.run(4, cores=None)  # 500 atoms, a second
        except RuntimeError as err:
            hint = "" if lib else " (its wheel links libmpi: pip install mpich)"
            self.message = f"LAMMPS: installed but does not run: {err}{hint}"
            return
        self.ok, self.version = True, probe["version"]
        import lammps

        self.exe = Path(lammps.__file__).parent / "lmp"
        self.message = (f"LAMMPS {self.version} (Python module lammps {_dist_version('lammps')}, "
                        f"{'MPI: MPICH ' + str(self.mpich_version) if probe['mpi'] else 'serial'})")

    def probe_mpi(self, ranks: int) -> None:
        if not (self.mpirun and self.exe.exists()):
            self.mpi_note = "no mpirun (pip install mpich) or no lmp executable"
            return
        try:
            self.run(4, ranks=ranks)
            self.mpi_ok = True
        except RuntimeError as err:
            self.mpi_note = f"mpirun -np {ranks} failed: {err}"

    def run(self, cells: int, cores=None, ranks: int = 1) -> dict:
        """in.lj at `cells` per axis: its log, parsed. ranks 1: the Python module, pinned to `cores` (a
        set of CPUs) if given; ranks > 1: mpirun -np ranks lmp."""
        scale = f"{cells / BASE_CELLS:.12g}"
        log = self.tmp / f"log.{cells}.{ranks}.lammps"
        if ranks == 1:
            command = [sys.executable, "-c", LAMMPS_CHILD, str(self.script), scale, str(log)]
        else:
            command = [self.mpirun, "-np", str(ranks), str(self.exe), "-in", str(self.script), "-log", str(log),
                       "-screen", "none"] + [a for v in "xyz" for a in ("-var", v, scale)]
        done = subprocess.run(command, capture_output=True, text=True, env=self.env, preexec_fn=_pin(cores))
        if done.returncode != 0 or not log.exists():
            tail = (done.stderr or done.stdout).strip().splitlines()
            raise RuntimeError(tail[-1] if tail else f"exit status {done.returncode}")
        parsed = parse_log(log.read_text())
        parsed["mpi"] = ranks > 1 or done.stdout.split()[-1:] == ["1"]
        if parsed.get("atoms") != 4 * cells**3:
            raise RuntimeError(f"in.lj at x = {scale} made {parsed.get('atoms')} atoms, not {4 * cells**3}")
        return parsed


def _dist_version(name: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "?"


def _pin(cores):
    if not cores:
        return None
    return lambda: os.sched_setaffinity(0, cores)


# ---------------------------------------------------------------- ours: the whole command

class Ours:
    """`taichi-particles run` of lj_benchmark.toml copies, in new processes."""

    def __init__(self, tmp: Path):
        self.tmp = tmp

    def scene(self, steps: int, precision: str, cells: int) -> Path:
        path = self.tmp / f"lj_{cells}_{precision}_{steps}.toml"
        if not path.exists():
            path.write_text(scene_copy(steps, precision, cells))
        return path

    def wall(self, steps: int, precision: str, cells: int, cores=None) -> float:
        env = dict(os.environ, **({"TI_CPU_MAX_NUM_THREADS": str(len(cores))} if cores else {}))
        command = [sys.executable, "-m", "taichi_particles", "run", str(self.scene(steps, precision, cells)), "--quiet"]
        t0 = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, env=env, preexec_fn=_pin(cores))
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError(f"taichi-particles run failed ({done.returncode}): {done.stderr.strip()[-500:]}")
        return wall

    def per_step(self, extra: int, precision: str, cells: int, cores=None) -> float:
        """Seconds per step: (long run − short run) / extra steps."""
        long = self.wall(SHORT_STEPS + extra, precision, cells, cores)
        short = self.wall(SHORT_STEPS, precision, cells, cores)
        return (long - short) / extra

    def thermo(self, precision: str, cells: int, steps: int = 100) -> tuple[dict, str]:
        """Our thermo at steps 0 and `steps` (a trajectory of those two frames), and the run's
        neighbour line ("built N times")."""
        path = self.tmp / f"check_{cells}_{precision}.npz"
        command = [sys.executable, "-m", "taichi_particles", "run", str(self.scene(steps, precision, cells)),
                   "--dump", str(path), "--set", f"output.every={steps}"]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"taichi-particles run failed ({done.returncode}): {done.stderr.strip()[-500:]}")
        built = re.search(r"built (\d+) times", done.stdout)
        data = np.load(path)
        box = json.loads(str(data["box"]))
        box = box[0] if isinstance(box, list) else box
        size = np.subtract(box["hi"], box["lo"])
        mass = np.asarray(data["mass"], np.float64)
        frames = {0: 0, steps: len(data["t"]) - 1}
        return ({step: thermo_of(data["x"][k], data["v"][k], mass, size) for step, k in frames.items()},
                built.group(1) if built else "?")


# ---------------------------------------------------------------- the benchmark

def parse_sizes(text: str | None, quick: bool) -> tuple[int, ...]:
    """--dims "10,20" (cells per axis) or the defaults; each at least 4 (the 2.8 σ list needs an edge of
    two radii)."""
    if not text:
        return QUICK_SIZES if quick else SIZES
    cells = tuple(int(part) for part in text.split(","))
    if min(cells) < 4:
        from ...errors import OptionError

        raise OptionError(("--dims",), f"each size (fcc cells per axis) must be at least 4, got {min(cells)}")
    return cells


def extra_steps(cells: int, base: int) -> int:
    """Our long run's extra steps at `cells`: about base · 32,000 atom-steps, 50 to 8·base steps."""
    scaled = round(base * 4 * BASE_CELLS**3 / (4 * cells**3))
    return max(min(50, base), min(8 * base, scaled))


def bench_md(quick: bool = False, repeats: int = 7, dims: str | None = None, steps: int | None = None) -> dict:
    sizes = parse_sizes(dims, quick)
    main_cells = BASE_CELLS if BASE_CELLS in sizes else sizes[0]
    base = steps or (QUICK_EXTRA_STEPS if quick else EXTRA_STEPS)
    rounds = max(1, (repeats + 1) // 2) if not quick else max(1, min(2, (repeats + 1) // 2))
    allowed = sorted(os.sched_getaffinity(0))
    one, every = {allowed[0]}, len(allowed)
    core_counts = [1] + ([every] if every > 1 else [])
    precisions = {1: ("f32",) if quick else ("f32", "f64"), every: ("f32", "f64")}
    notes = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        ours, lmp = Ours(tmp), Lammps(tmp)
        print(lmp.message, flush=True)
        notes.append(lmp.message)
        if lmp.ok and every > 1:
            lmp.probe_mpi(every)
            if not lmp.mpi_ok:
                notes.append(f"LAMMPS on {every} ranks: {lmp.mpi_note}")
        ranks = every if (lmp.ok and (every == 1 or lmp.mpi_ok)) else None  # LAMMPS on every core
        # the check first: thermo at steps 0 and 100 (its runs also fill the offline cache for every core)
        checks, failures = [], []
        theirs = lmp.run(main_cells, None, ranks or 1)["thermo"] if lmp.ok else None
        source = f"LAMMPS {lmp.version}, run here" if lmp.ok else REFERENCE["source"] + " (not run here)"
        if theirs is None and main_cells == BASE_CELLS:
            theirs = {0: REFERENCE[0], 100: REFERENCE[100]}
        for precision in ("f32", "f64"):
            mine, built = ours.thermo(precision, main_cells)
            bad = verdicts(mine, theirs) if theirs else []
            if main_cells == BASE_CELLS:
                failures += [f"{precision}: {b}" for b in bad]
            checks.append({"precision": precision, "ours": mine, "built": built, "bad": bad})
        # the configurations of the main table, sampled once per round each
        configs = []
        for cores in core_counts:
            pin = one if cores == 1 else None
            if lmp.ok and (cores == 1 or lmp.mpi_ok):
                configs.append(("LAMMPS", "f64", cores, lambda c=cores, p=pin: lmp.run(main_cells, p, c)["loop_s"] / 100))
            for precision in precisions[cores]:
                configs.append(("ours", precision, cores,
                                lambda pr=precision, p=pin: ours.per_step(extra_steps(main_cells, base), pr, main_cells, p)))
        for precision in precisions[1]:  # JIT into the offline cache, outside any timing
            ours.wall(SHORT_STEPS, precision, main_cells, one)
        samples = {c[:3]: [] for c in configs}
        for _ in range(rounds):
            for side, precision, cores, sample in configs:
                samples[side, precision, cores].append(sample())
        n = 4 * main_cells**3
        rows = []
        for (side, precision, cores), s in samples.items():
            per_step = statistics.median(s)
            row = {"table": "main", "side": side, "precision": precision, "cores": cores, "atoms": n,
                   "steps": "100 (Loop time)" if side == "LAMMPS" else f"{SHORT_STEPS + extra_steps(main_cells, base)} − {SHORT_STEPS}",
                   "ms_per_step": per_step * 1e3, "M_atom_steps_per_s": n / per_step / 1e6, "ratio": None,
                   "rounds": len(s)}
            beside = samples.get(("LAMMPS", "f64", cores))
            if side == "ours" and beside:
                row["ratio"] = statistics.median(o / t for o, t in zip(s, beside))
            rows.append(row)
        # the size scaling row: ours f32 on every core beside LAMMPS on as many ranks
        scaling = []
        for cells in sizes:
            m = 4 * cells**3
            if cells == main_cells:
                o, t = samples["ours", "f32", every], samples.get(("LAMMPS", "f64", ranks))
            else:
                o, t = [], []
                ours.wall(SHORT_STEPS, "f32", cells)  # JIT for this size (a field's size is compiled in)
                for _ in range(rounds):
                    o.append(ours.per_step(extra_steps(cells, base), "f32", cells))
                    if ranks:
                        t.append(lmp.run(cells, None, ranks)["loop_s"] / 100)
            scaling.append({"table": "scaling", "cells": cells, "atoms": m, "box": box_edge(cells),
                            "extra_steps": extra_steps(cells, base),
                            "ours_ns": statistics.median(o) / m * 1e9,
                            "lammps_ns": statistics.median(t) / m * 1e9 if t else None,
                            "ratio": statistics.median(a / b for a, b in zip(o, t)) if t else None})
    return {"rows": rows, "scaling": scaling, "checks": checks, "theirs": theirs, "source": source,
            "failures": failures, "notes": notes, "rounds": rounds, "main_cells": main_cells, "every": every,
            "ranks": ranks, "lammps": lmp.message}


def _num(value, digits: int, suffix: str = "") -> str:
    """A measured figure, or "< noise" where long − short came out ≤ 0 (tiny systems)."""
    if value is None:
        return "—"
    return f"{value:.{digits}f}{suffix}" if value > 0 else "< noise"


def markdown(result: dict, repeats_note: str) -> str:
    r = result
    n = 4 * r["main_cells"] ** 3
    lines = [f"LAMMPS's Lennard-Jones benchmark (bench/in.lj: fcc at ρ = 0.8442, T = 1.44, lj/cut 2.5 σ, skin 0.3 σ, "
             f"NVE, dt = 0.005 τ) at {n:,} atoms; ours is `taichi-particles run` of scenes/lj_benchmark.toml end to "
             f"end, long run − short run; LAMMPS's is its Loop time of `run 100`; medians of {r['rounds']} rounds "
             f"{repeats_note} (git {git_revision()}; {machine_line()}).", "", *(f"- {note}" for note in r["notes"]), "",
             "| side | precision | cores | atoms | steps timed | ms/step | M atom-steps/s | time ours / LAMMPS, equal cores |",
             "|---|---|---:|---:|---|---:|---:|---:|"]
    for row in r["rows"]:
        lines.append(f"| {row['side']} | {row['precision']} | {row['cores']} | {row['atoms']:,} | {row['steps']} "
                     f"| {_num(row['ms_per_step'], 2)} | {_num(row['M_atom_steps_per_s'], 2)} | {_num(row['ratio'], 2, '×')} |")
    lam = f"LAMMPS {r['ranks']} rank{'s' if r['ranks'] != 1 else ''}" if r["ranks"] else "LAMMPS"
    lines += ["", f"Size scaling: ns per atom-step, ours f32 on {r['every']} core(s) beside {lam} (in.lj with -var x = cells/20):",
              "", "| cells/axis | atoms | box edge σ | ours extra steps | ours ns/atom-step | LAMMPS ns/atom-step | ours / LAMMPS |",
              "|---:|---:|---:|---:|---:|---:|---:|"]
    for s in r["scaling"]:
        lines.append(f"| {s['cells']} | {s['atoms']:,} | {s['box']:.4f} | {s['extra_steps']} | {_num(s['ours_ns'], 1)} "
                     f"| {_num(s['lammps_ns'], 1)} | {_num(s['ratio'], 2, '×')} |")
    lines += ["", f"Check (thermo per atom; theirs: {r['source'] if r['theirs'] else 'none at this size'}; E at step 0 "
                  f"within {E0_RTOL:g}, T at step 100 within {T100_RTOL:.0%}, E within {E100_RTOL:g}; enforced at 32,000 atoms):",
              "", "| side | T step 0 | E step 0 | T step 100 | E step 100 | neighbour builds in 100 steps | verdict |",
              "|---|---:|---:|---:|---:|---:|---|"]
    if r["theirs"]:
        t = r["theirs"]
        lines.append(f"| LAMMPS | {t[0]['temp']:.4f} | {t[0]['etotal']:.7f} | {t[100]['temp']:.4f} "
                     f"| {t[100]['etotal']:.7f} | 5 (every 20, check no) | |")
    for c in r["checks"]:
        o = c["ours"]
        verdict = "—" if not r["theirs"] else ("agree" if not c["bad"] else "**" + "; ".join(c["bad"]) + "**")
        lines.append(f"| ours {c['precision']} | {o[0]['temp']:.4f} | {o[0]['etotal']:.7f} | {o[100]['temp']:.4f} "
                     f"| {o[100]['etotal']:.7f} | {c['built']} (moved > skin/2) | {verdict} |")
    return "\n".join(lines) + "\n"


def main(args) -> int:
    quick = getattr(args, "quick", False)
    repeats = getattr(args, "repeats", 7)
    result = bench_md(quick, repeats, getattr(args, "dims", None), getattr(args, "steps", None))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "md.csv", result["rows"] + result["scaling"])
    write_result(out, "md.md", markdown(result, f"(--repeats {repeats}: a round per two runs{', --quick' if quick else ''})"))
    if result["failures"]:
        print("error: ours and LAMMPS disagree on in.lj: " + "; ".join(result["failures"]), file=sys.stderr)
        return 1
    return 0
