"""Checks of a force, run in a tiny float64 Simulation (probe.py) with a few particles at
chosen positions and velocities (different masses, so mass is a field we can change).

    shape        each unary force returns a 3-vector [N] (a scalar would broadcast silently)
    finite       the force is finite at the probe state
    coincident   no NaN/inf when particles 0 and 1 share a point, nor when all do
    mass         f(2m) = 2^p f(m): the measured power p against the declared `mass_power`
                 (gravity f = m g: 1; springs, drag: 0); undeclared: one p for every particle
    momentum     n-ary forces only (internal ones): Σ_i f_i = 0, |Σ f| ≤ 1e-12 Σ|f_i|
    gradient     conservative forces only: f = −∇U by central differences,
                 ∂U/∂x_ic ≈ (U(x + ε e_ic) − U(x − ε e_ic)) / 2ε, ε = 1e-5 m, at rest (v = 0:
                 velocity terms such as spring damping vanish); max‖f + ∇U‖ / max‖f‖ ≤ 1e-6

Units: the force is read in newtons as the engine uses it (v̇ = f/m); the gradient check
ties it to the potential in joules (U and f·dx in the same units), the mass check ties it
to the particle's mass.
"""
from __future__ import annotations

import math

import numpy as np

from ...engine.forces import FORCES, NaryForce, Springs, UnaryForce
from ...errors import SceneError
from ...scene import Scene
from .probe import ForceProbe
from .report import Report

MASSES = np.array([1.0, 2.0, 0.5, 1.5])
EPS = 1e-5  # finite-difference step [m]
GRADIENT_TOL = 1e-6
MOMENTUM_TOL = 1e-12
MASS_TOL = 1e-9

KNOWN = {
    "gravity": {"mass_power": 1},
    "drag": {"mass_power": 0},
    "wind": {"mass_power": 0},
    "buoyancy": {"mass_power": 1, "params": {"ambient": -50.0}},  # T = 0 K, 50 K above ambient
    "turbulence": {"mass_power": 0},
    "vortex": {"mass_power": 0},
    "central_gravity": {"mass_power": 1},
    "springs": {"mass_power": 0},
    "aerodynamic": {"mass_power": 0, "external": True},  # the air pushes: Σ f ≠ 0
}
"""what the package's own forces declare beyond their classes: mass_power, external, params"""


def _spec(cls, key, default=None):
    return getattr(cls, key, KNOWN.get(cls.type_name, {}).get(key, default))


def probe_scene(cls, params: dict) -> Scene:
    """A float64 scene with the force `cls` on a few particles (springs: a chain; aerodynamic:
    one loose particle and a 2×2 cloth; a class may add its own `check_setup(scene)`)."""
    scene = Scene.create(dt=1e-3, steps=1, precision="f64", position_limit=1e6)
    n = len(MASSES)
    rng = np.random.default_rng(11)
    scene.add_particles(position=rng.uniform(-1, 1, (n, 3)).tolist(), mass=MASSES.tolist())
    if cls is Springs:
        scene.add_springs(pairs=[[0, 1], [1, 2], [2, 3], [0, 2]], ks=[40.0, 55.0, 70.0, 30.0], kd=0.3,
                          rest_length=0.4)
    elif cls.type_name == "aerodynamic":
        scene.add_cloth(resolution=[2, 2], spacing=0.5, origin=[0, 1, 0])
        scene.add_force(cls.type_name, **params)
    else:
        scene.add_force(cls.type_name, **params)
    if hasattr(cls, "check_setup"):
        cls.check_setup(scene)
    return scene


def probe_states(n: int) -> dict[str, np.ndarray]:
    """The states the checks use: x, v (n, 3) generic; x_pair (0 and 1 coincide); x_all (one point)."""
    rng = np.random.default_rng(5)
    x = rng.uniform(-1, 1, (n, 3)) + np.array([0.3, 1.2, -0.4])  # away from the origin (attractors)
    v = rng.uniform(-1, 1, (n, 3))
    pair = x.copy()
    pair[1] = pair[0]
    return {"x": x, "v": v, "x_pair": pair, "x_all": np.tile(x[:1], (n, 1))}


def resolve(force) -> type:
    """The class of a force given by name (FORCES, or "springs") or as a class."""
    if isinstance(force, str):
        if force == "springs":
            return Springs
        if force not in FORCES:
            raise KeyError(f"no force named {force!r} (registered: {', '.join(sorted(FORCES))})")
        return FORCES[force]
    return force


def check_force(force, params: dict | None = None) -> Report:
    """Run the force checks on a force (registered name or class); returns a Report."""
    cls = resolve(force)
    report = Report("force", cls.type_name)
    params = dict(_spec(cls, "check_params") or KNOWN.get(cls.type_name, {}).get("params", {}), **(params or {}))
    try:
        from ...engine.simulation import Simulation

        sim = Simulation(probe_scene(cls, params))
        probe = ForceProbe(sim)
        n = sim.state.n
        states = probe_states(n)
        mass = sim.state.values("mass").astype(np.float64)
        f = probe.forces(states["x"], states["v"])
    except (SceneError, Exception) as err:  # a compile error in the student's @ti.func, a bad Params...
        first = str(err).strip().splitlines()[-1] if str(err).strip() else type(err).__name__
        report.add("evaluates", False, math.nan, "a force for every particle", "building the probe scene and "
                   "compiling the force", note=f"{type(err).__name__}: {first}")
        return report

    shapes = set(probe.shapes) or {(3,)}
    bad = [s for s in shapes if s != (3,)]
    report.add("shape", not bad, float(bad[0][0] if bad and bad[0] else (0 if bad else 3)), "3 (a 3-vector [N])",
               "components of force(i, x, v, m)'s return value", note=f"returned shape {bad[0]}" if bad else "")

    report.add("finite", np.isfinite(f).all(), float((~np.isfinite(f)).sum()), "0",
               f"non-finite components of f over {n} particles at a generic state")

    pair = probe.forces(states["x_pair"], states["v"])
    same = probe.forces(states["x_all"], states["v"])
    nonfinite = int((~np.isfinite(pair)).sum() + (~np.isfinite(same)).sum())
    report.add("coincident", nonfinite == 0, float(nonfinite), "0",
               "non-finite components with particles 0 and 1 at one point, then all at one point")

    _mass_check(report, cls, probe, states, mass, f)

    if cls.kind == "nary":
        if _spec(cls, "external", False):
            report.notes.append(f"momentum: not checked ({cls.type_name} is declared external: Σ f = "
                                f"{np.linalg.norm(f.sum(0)):.3g} N comes from outside the particles)")
        else:
            total, scale = np.linalg.norm(f.sum(axis=0)), np.linalg.norm(f, axis=1).sum()
            ratio = total / scale if scale > 0 else (0.0 if total == 0 else math.inf)
            report.add("momentum", scale > 0 and ratio <= MOMENTUM_TOL, ratio, f"≤ {MOMENTUM_TOL:g}",
                       "|Σ_i f_i| / Σ_i |f_i| (an internal force conserves momentum)",
                       note="" if scale > 0 else "the force is zero at the probe state: nothing to measure")
    else:
        report.notes.append("momentum: not applicable (a unary force acts from outside the particles)")

    made = [part for part in (*sim.parts.unary, *sim.parts.nary) if isinstance(part, cls)]  # the probe's own
    potential = any(part.offers("potential") for part in made)  # the class overrides the bases' placeholder
    declared = declared_conservative(cls)
    if potential and declared is False:
        report.notes.append("gradient: not checked (the class defines potential, but declares conservative = False: "
                            "it opts out of the check, and the energy plots leave its U out)")
    elif potential or cls.conservative:
        if not cls.conservative:  # a potential without the flag: checked all the same
            for part in made:
                part.conservative = True  # this probe's own instance: its EnergyMeter then sums the U
            report.notes.append("gradient: checked because the class defines potential; it does not declare "
                                "conservative = True, so the engine's energy plots leave its U out (add "
                                "conservative = True, or conservative = False to opt out of this check)")
        _gradient_check(report, probe, states, sim)
    else:
        report.notes.append("gradient: not applicable (the force defines no potential)")
    return report


def _defined_by(cls, name: str):
    """The class in cls's MRO whose own body defines `name` (None: none does)."""
    return next((klass for klass in cls.__mro__ if name in vars(klass)), None)


def declared_conservative(cls) -> bool | None:
    """`conservative` as the force (or a class it derives from, other than the bases) sets it; None:
    left at the base classes' default."""
    owner = _defined_by(cls, "conservative")
    return None if owner in (None, UnaryForce, NaryForce) else bool(cls.conservative)


def _mass_check(report, cls, probe, states, mass, f) -> None:
    declared = _spec(cls, "mass_power")
    expected = f"{declared} (declared mass_power)" if declared is not None else "one power p for every particle"
    what = "p in f(2m) = 2^p f(m)"
    if not probe.state.is_field("mass"):
        report.add("mass", False, math.nan, expected, what, note="every particle of the probe has the same mass")
        return
    f2 = probe.forces(states["x"], states["v"], 2 * mass)
    probe.load(states["x"], states["v"], mass)
    size, size2 = np.linalg.norm(f), np.linalg.norm(f2)
    if size == 0 or size2 == 0 or not (np.isfinite(size) and np.isfinite(size2)):
        report.add("mass", False, math.nan, expected, what, note="the force is zero or not finite at the probe state")
        return
    p = math.log2(size2 / size)
    spread = np.abs(f2 - 2.0**p * f).max() / np.abs(f).max()
    ok = spread <= MASS_TOL and (declared is None or abs(p - declared) <= MASS_TOL)
    report.add("mass", ok, p, expected, what,
               note="" if spread <= MASS_TOL else f"no single power: max|f(2m) − 2^p f(m)| / max|f| = {spread:.3g}")


def _gradient_check(report, probe, states, sim) -> None:
    x, n = states["x"], sim.state.n
    zero = np.zeros_like(x)
    f = probe.forces(x, zero)
    grad = np.zeros_like(x)
    for i in range(n):
        for c in range(3):
            up, down = x.copy(), x.copy()
            up[i, c] += EPS
            down[i, c] -= EPS
            grad[i, c] = (probe.potential(up) - probe.potential(down)) / (2 * EPS)  # central difference
    scale = np.linalg.norm(f, axis=1).max()
    err = np.linalg.norm(f + grad, axis=1).max() / scale if scale > 0 else math.inf
    report.add("gradient", bool(err <= GRADIENT_TOL), err, f"≤ {GRADIENT_TOL:g}",
               "max_i |f_i + ∇_i U| / max_i |f_i|, central differences (ε = 1e-5 m) at rest",
               note="" if err <= GRADIENT_TOL else "f should equal −∇U: look for a sign error, a missing ½ or a "
                                                   "missing factor in force or potential")
