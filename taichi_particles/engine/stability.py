"""Stable time steps: linear stability of the integrators and the fastest spring mode of a scene.

Theory. On the linear test system ẍ = −ω² x − c ẋ (damping ratio ζ = c/2ω)
one step of an integrator is y' = M(h) y with y = (x, v). Each integrator gives,
beside its stage, `one_step`: a numpy transcription of its update (including how it
evaluates velocity-dependent forces), read here through `ONE_STEP`; M(h) is built by
applying it to the unit vectors. A step h is stable when both eigenvalues of M(h) lie in the
closed unit disc (Jury's test |det M| ≤ 1, |tr M| ≤ 1 + det M, to a
tolerance of 1e-13·max(1, max|M_ij|²)). `theory_limit(name, ζ)` is the largest
h·ω below which every step is stable, scanned from h·ω = 1e-3 upwards: 0.0
when the method is unstable already at 1e-3 (explicit Euler and midpoint on an
undamped spring: no usable step; limits below 1e-3/ω are not resolved),
math.inf when stable up to h·ω = 100 (implicit Euler).

Scenes. Linearising the springs about the initial configuration gives the
stiffness K (3n × 3n): each spring of stiffness k, length L, rest length r
and direction d contributes the block k [d dᵀ + max(0, 1 − r/L)(I − d dᵀ)].
ω_max² is the largest eigenvalue of M⁻¹K over the free particles (pinned ones
do not move). `omega_max` gives a power-iteration estimate (from below; the
Rayleigh quotient of M^-1/2 K M^-1/2) and Gershgorin's bound on M⁻¹K (above).
Forces other than springs and drag (gravity, wind, custom forces, colliders)
are not part of the estimate.
"""
import math
from collections.abc import MutableMapping
from functools import lru_cache

import numpy as np

from ..registry import INTEGRATORS
from ..scene.schema import Scene
from .build import build
from .model import Model

TOL = 1e-13  # on the Jury conditions, times max(1, max|M_ij|²) (the rounding of det M)
SCAN = np.geomspace(1e-3, 100.0, 20001)  # h·ω (or h·c) grid
POWER_ITERATIONS = 1000  # at most; fewer for very large scenes (POWER_WORK spring updates in all)
POWER_WORK = 3e7
POWER_TOL = 1e-5  # stop when the Rayleigh quotient changes less than this (relative) over 50 iterations

# -- the integrators' one-step maps on y' = A y, y = (x, v) ------------------------------------
class LinearModels(MutableMapping):
    """integrator name -> its one-step map on ẏ = A y: each registered integrator's own
    `one_step` (integrators/base.py), read live, so a method and its model live in one file.
    A map set here models a method that is not registered (to compare variants); deleting a
    name hides its model (the method is then "not assessed")."""

    def __init__(self):
        self.extra, self.hidden = {}, set()

    def __getitem__(self, name: str):
        if name in self.extra:
            return self.extra[name]
        cls = INTEGRATORS.get(name)
        if name in self.hidden or cls is None or cls.one_step is None:
            raise KeyError(name)
        return cls.one_step

    def __setitem__(self, name: str, step) -> None:
        self.extra[name] = step
        self.hidden.discard(name)

    def __delitem__(self, name: str) -> None:
        self[name]  # KeyError when there is none
        if self.extra.pop(name, None) is None:
            self.hidden.add(name)

    def __iter__(self):
        registered = [n for n, cls in INTEGRATORS.items() if cls.one_step is not None and n not in self.hidden]
        return iter(dict.fromkeys([*registered, *self.extra]))

    def __len__(self) -> int:
        return sum(1 for _ in self)


ONE_STEP = LinearModels()
"""integrator name -> step(A (2, 2), y (N, 2), h (N,)) -> y' (N, 2); numpy, vectorised over h"""


def amplification(name: str, h, omega: float = 1.0, c: float = 0.0) -> np.ndarray:
    """M(h), (N, 2, 2), of integrator `name` on ẍ = −ω² x − c ẋ for steps h [s], (N,)."""
    h = np.atleast_1d(np.asarray(h, dtype=np.float64))
    A = np.array([[0.0, 1.0], [-omega * omega, -c]])
    step = ONE_STEP[name]
    cols = [step(A, np.tile(e, (len(h), 1)), h) for e in np.eye(2)]
    return np.stack(cols, axis=2)


def spectral_radius(name: str, h, omega: float = 1.0, c: float = 0.0) -> np.ndarray:
    """max |eigenvalue| of M(h), (N,)."""
    return np.abs(np.linalg.eigvals(amplification(name, h, omega, c))).max(axis=1)


def _stable(M: np.ndarray) -> np.ndarray:
    det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
    tr = M[:, 0, 0] + M[:, 1, 1]
    tol = TOL * np.maximum(1.0, np.abs(M).max(axis=(1, 2)) ** 2)
    return (np.abs(det) <= 1 + tol) & (np.abs(tr) <= 1 + det + tol)


def _first_limit(name: str, omega: float, c: float) -> float:
    ok = _stable(amplification(name, SCAN, omega, c))
    if not ok[0]:
        return 0.0
    if ok.all():
        return math.inf
    j = int(np.argmin(ok))
    lo, hi = SCAN[j - 1], SCAN[j]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _stable(amplification(name, [mid], omega, c))[0] else (lo, mid)
    return float(lo)


@lru_cache(maxsize=None)
def theory_limit(name: str, zeta: float = 0.0) -> float:
    """Largest stable h·ω on ẍ = −ω² x − 2ζω ẋ (dimensionless; 0.0 none, inf unbounded).

    Raises KeyError when `name` has no linear model in ONE_STEP."""
    return _first_limit(name, 1.0, 2.0 * zeta)


@lru_cache(maxsize=None)
def drag_limit(name: str) -> float:
    """Largest stable h·c on pure drag v̇ = −c v (dimensionless; inf unbounded)."""
    return _first_limit(name, 0.0, 1.0)


def stable_step(name: str, omega: float, c: float = 0.0) -> float:
    """Largest stable step h [s] for a mode of frequency ω [rad/s] and damping rate c [1/s]."""
    if omega > 0:
        return theory_limit(name, round(c / (2.0 * omega), 12)) / omega
    if c > 0:
        return drag_limit(name) / c
    return math.inf


# -- the scene's springs, linearised ------------------------------------------------------
def spring_data(obj) -> dict:
    """Numpy arrays of a Scene, Model or Simulation at its initial configuration.

    Returns x (n, 3) [m], mass (n,) [kg], pinned (n,) bool, pairs (S, 2), ks [N/m],
    kd [N·s/m], rest [m] (S,), drag (total drag coefficient [N·s/m], float).
    A Simulation's spring and drag parameters are read from its live fields."""
    if isinstance(obj, Scene):
        obj = build(obj)
    if isinstance(obj, Model):
        arrays, springs = obj.initial, obj.springs
        drag = sum(spec.cls.damping_rate(spec.params) for spec in obj.parts if spec.cls.kind == "unary")
    else:
        arrays = obj.arrays
        springs = obj.springs.arrays() if obj.springs is not None else obj.model.springs
        drag = sum(f.damping_rate(f.params) for f in obj.forces if f.kind == "unary")
    data = {"x": arrays["x"], "mass": arrays["mass"], "pinned": arrays["pinned"]}
    data.update(pairs=springs["pairs"], ks=springs["ks"], kd=springs["kd"], rest=springs["rest"], drag=float(drag))
    return data


class SpringOperator:
    """Linearised springs on the free particles, in mass-weighted coordinates.

    `stiffness(u)` = M^-1/2 K M^-1/2 u and `damping(u)` = M^-1/2 C M^-1/2 u for u (n, 3),
    where C holds the springs' k_d d dᵀ blocks and the drag k_d I; eigenvalues [1/s²] and [1/s]."""

    def __init__(self, data: dict):
        x, self.pairs = data["x"], data["pairs"]
        self.n = len(x)
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        l = x[a] - x[b]
        length = np.linalg.norm(l, axis=1)
        safe = np.where(length > 0, length, 1.0)
        self.d = np.where(length[:, None] > 0, l / safe[:, None], 0.0)
        geometric = np.where(length > 0, np.clip(1.0 - data["rest"] / safe, 0.0, None), 0.0)
        self.geometric = np.where((length == 0) & (data["rest"] == 0), 1.0, geometric)
        self.ks, self.kd = data["ks"], data["kd"]
        self.free = ~np.asarray(data["pinned"], bool) & (data["mass"] > 0)
        self.scale = np.where(self.free, 1.0 / np.sqrt(np.where(self.free, data["mass"], 1.0)), 0.0)
        self.drag = data["drag"]

    def _gather(self, f):
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        out = np.empty((self.n, 3))
        for c in range(3):
            out[:, c] = np.bincount(a, f[:, c], self.n) - np.bincount(b, f[:, c], self.n)
        return out

    def stiffness(self, u):
        w = u * self.scale[:, None]
        du = w[self.pairs[:, 0]] - w[self.pairs[:, 1]]
        g = self.geometric[:, None]
        along = (du * self.d).sum(axis=1)[:, None] * self.d
        f = self.ks[:, None] * ((1 - g) * along + g * du)
        return self._gather(f) * self.scale[:, None]

    def damping(self, u):
        w = u * self.scale[:, None]
        du = w[self.pairs[:, 0]] - w[self.pairs[:, 1]]
        f = self.kd[:, None] * (du * self.d).sum(axis=1)[:, None] * self.d
        return (self._gather(f) + self.drag * w) * self.scale[:, None]

    def gershgorin(self) -> float:
        """Upper bound on λ_max(M⁻¹K) [1/s²]: the largest absolute row sum over free coordinates."""
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        g = self.geometric[:, None]
        # Σ_c' |B[c, c']| for B = k[(1 − g) d dᵀ + g I]; counted twice when the other end is free
        row = self.ks[:, None] * ((1 - g) * np.abs(self.d) * np.abs(self.d).sum(1, keepdims=True) + g)
        at_a, at_b = row * (1.0 + self.free[b])[:, None], row * (1.0 + self.free[a])[:, None]
        sums = np.zeros((self.n, 3))
        for c in range(3):
            sums[:, c] = np.bincount(a, at_a[:, c], self.n) + np.bincount(b, at_b[:, c], self.n)
        inv_mass = self.scale**2
        return float((sums * inv_mass[:, None]).max()) if self.n else 0.0


def power_iteration(apply, free: np.ndarray, iterations: int = POWER_ITERATIONS, tol: float = POWER_TOL, seed: int = 0):
    """(λ, u): Rayleigh-quotient estimate of the largest eigenvalue of the symmetric PSD map `apply`
    on (n, 3) arrays that vanish off `free`, and its unit vector; stops when λ changes by less
    than `tol` (relative) over 50 iterations."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((len(free), 3)) * free[:, None]
    norm = np.linalg.norm(u)
    if norm == 0:
        return 0.0, u
    u /= norm
    lam, previous = 0.0, 0.0
    for k in range(iterations):
        y = apply(u)
        lam = float((u * y).sum())
        ny = np.linalg.norm(y)
        if ny == 0:
            return 0.0, u
        u = y / ny
        if k % 50 == 49:
            if abs(lam - previous) <= tol * abs(lam):
                break
            previous = lam
    return lam, u


def top_mode(obj) -> dict:
    """Fastest linearised mode of a Scene or Simulation: omega (power estimate) and
    gershgorin (bound) [rad/s], c_mode (damping rate of that mode [1/s]), c_max (largest
    damping rate [1/s]), springs, free (counts)."""
    data = spring_data(obj)
    op = SpringOperator(data)
    out = {"springs": len(data["pairs"]), "free": int(op.free.sum()), "omega": 0.0, "gershgorin": 0.0,
           "c_mode": 0.0, "c_max": 0.0}
    if out["free"] and data["drag"] > 0:
        out["c_max"] = data["drag"] / float(data["mass"][op.free].min())
    if not out["springs"] or not out["free"]:
        return out
    iterations = int(min(POWER_ITERATIONS, max(50, POWER_WORK // out["springs"])))
    lam, u = power_iteration(op.stiffness, op.free, iterations)
    out["omega"] = math.sqrt(max(lam, 0.0))
    out["gershgorin"] = math.sqrt(max(op.gershgorin(), 0.0))
    out["c_mode"] = float((u * op.damping(u)).sum())
    if data["kd"].any():
        out["c_max"] = max(out["c_max"], power_iteration(op.damping, op.free, iterations // 2)[0])
    return out


def omega_max(obj) -> tuple[float, float]:
    """(power-iteration estimate, Gershgorin upper bound) of the highest linearised spring
    frequency [rad/s] of a Scene or Simulation; (0.0, 0.0) without springs."""
    mode = top_mode(obj)
    return mode["omega"], mode["gershgorin"]


# -- the helper behind substeps = "auto", `taichi-particles check` and the warning in `run` ------
def _limits(name: str, mode: dict) -> dict:
    """Largest stable steps [s] of integrator `name`: spring (fastest mode at its damping ratio,
    power estimate), spring_safe (the same with Gershgorin's ω bound), drag (fastest damping rate)."""
    zeta = mode["c_mode"] / (2 * mode["omega"]) if mode["omega"] > 0 else 0.0
    out = {"spring": math.inf, "spring_safe": math.inf, "drag": math.inf, "zeta": zeta}
    if mode["omega"] > 0:
        out["spring"] = stable_step(name, mode["omega"], 2 * zeta * mode["omega"])
        out["spring_safe"] = stable_step(name, mode["gershgorin"], 2 * zeta * mode["gershgorin"])
    if mode["c_max"] > 0:
        out["drag"] = stable_step(name, 0.0, mode["c_max"])
    return out


AUTO_MARGIN = 0.9  # substeps = "auto" aims at this fraction of the largest stable step


def substeps_for(dt: float, limit: float) -> int:
    """Substeps that bring dt/substeps under AUTO_MARGIN × limit [s]; 1 when there is no
    finite positive limit (unbounded, or unstable at every step so substeps cannot help)."""
    if not (math.isfinite(limit) and limit > 0):
        return 1
    return max(1, math.ceil(dt / (AUTO_MARGIN * limit)))


def stable_dt_for(sim) -> float:
    """Largest stable integrator step h = dt/substeps [s] for the Simulation's integrator: the
    linear-theory limit h·ω (at the fastest mode's damping ratio) over the power estimate of
    ω_max, or the pure-damping limit over the fastest damping rate if smaller.

    math.inf: no springs and no drag, or a method stable at any step (implicit Euler);
    0.0: unstable at every step (explicit Euler or midpoint on undamped springs): no number of
    substeps helps; math.nan: the integrator has no linear model in ONE_STEP."""
    name = sim.scene.simulation.integrator
    if name not in ONE_STEP:
        return math.nan
    limits = _limits(name, top_mode(sim))
    return min(limits["spring"], limits["drag"])


def check(sim) -> dict:
    """The facts behind `check_report`: integrator, dt [s], substeps, h = dt/substeps [s], mode
    (see top_mode), zeta, limit and limit_safe [s] (power estimate / Gershgorin bound), bound_by
    ("springs" or "drag"), verdict: "ok", "unstable", "never_stable", "no_limit" or "no_model"."""
    name = sim.scene.simulation.integrator
    substeps = sim.system.substeps
    mode = top_mode(sim)
    out = {"integrator": name, "dt": sim.dt, "substeps": substeps, "h": sim.dt / substeps, "mode": mode,
           "zeta": mode["c_mode"] / (2 * mode["omega"]) if mode["omega"] > 0 else 0.0}
    if name not in ONE_STEP:
        out.update(limit=math.nan, limit_safe=math.nan, bound_by=None, verdict="no_model")
        return out
    lim = _limits(name, mode)
    out.update(limit=min(lim["spring"], lim["drag"]), limit_safe=min(lim["spring_safe"], lim["drag"]),
               bound_by="springs" if lim["spring"] <= lim["drag"] else "drag")
    if math.isinf(out["limit"]):
        out["verdict"] = "no_limit"
    elif out["limit"] == 0.0:
        out["verdict"] = "never_stable"
    else:
        out["verdict"] = "ok" if out["h"] <= out["limit"] else "unstable"
    return out


def check_report(sim) -> str:
    """One paragraph for `taichi-particles check SCENE`: ω_max estimates, integrator, current
    step, largest stable step and the verdict (linear theory about the initial state)."""
    c = check(sim)
    m, name = c["mode"], c["integrator"]
    step = f"dt = {c['dt']:.4g} s" + (f" in {c['substeps']} substeps (h = {c['h']:.4g} s)" if c["substeps"] > 1 else "")
    if m["springs"]:
        plural = "s" if m["springs"] != 1 else ""
        text = (f"{m['springs']} spring{plural} on {m['free']} free particle{'s' if m['free'] != 1 else ''}: fastest "
                f"linearised mode ω_max ≈ {m['omega']:.4g} rad/s (power iteration; Gershgorin bound "
                f"{m['gershgorin']:.4g} rad/s), its damping ratio ζ ≈ {c['zeta']:.3g}. ")
    else:
        text = "No springs: no stiffness limit. "
    if m["c_max"] > 0:
        text += f"Fastest damping rate c = {m['c_max']:.4g} 1/s. "
    text += f"Integrator {name}, {step}. "
    verdict = c["verdict"]
    if verdict == "no_model":
        return text + f"No linear model for {name} (its `one_step`, integrators/base.py): not assessed."
    if verdict == "no_limit":
        return text + no_limit_note(sim, c) + ("Largest stable step: unbounded. Verdict: OK (forces other than "
                                                "springs and drag, and collisions, are not assessed).")
    if verdict == "never_stable":
        return text + (f"{name} amplifies the fastest mode at every step (no stable h·ω at ζ ≈ {c['zeta']:.3g}): "
                       f"no dt or substep count is stable. Verdict: UNSTABLE AT ANY dt; {never_stable_advice(c)}.")
    why = (f"h·ω_max < {c['limit'] * m['omega']:.4g} at this ζ" if c["bound_by"] == "springs"
           else f"damping: h·c < {c['limit'] * m['c_max']:.4g}")
    text += (f"Largest stable step ≈ {c['limit']:.4g} s (linear theory: {why}; {c['limit_safe']:.4g} s with the "
             f"Gershgorin bound); the step is {c['h'] / c['limit']:.2g}× that. ")
    if verdict == "ok":
        note = "" if c["h"] <= c["limit_safe"] else " (above the Gershgorin-safe step: little margin)"
        return text + f"Verdict: OK{note}."
    return text + f"Verdict: UNSTABLE: expect a blow-up; {unstable_advice(c)}."


def no_limit_note(sim, c: dict) -> str:
    """For an implicit method with no step limit: what the step costs instead (CG iterations,
    growing with h·ω_max) and how many substeps symplectic Euler would need at this dt."""
    solver = sim.integrator
    if not solver.iterative or c["mode"]["omega"] <= 0:
        return ""
    m = c["mode"]
    explicit = stable_step("symplectic_euler", m["omega"], m["c_mode"])
    return (f"{c['integrator']} is stable at any step on the linearised springs (backward Euler), so it needs no "
            f"substeps; at this step h·ω_max ≈ {c['h'] * m['omega']:.3g}, where symplectic_euler would need "
            f"substeps = {substeps_for(c['dt'], explicit)}. Each step costs conjugate-gradient iterations instead, "
            f"more as h·ω_max grows (cg_tolerance = {solver.tolerance:g}, at most cg_max_iterations = "
            f"{solver.max_iterations}; `run` reports the iterations per step). ")


def never_stable_advice(c: dict) -> str:
    """What to do when no step is stable (the facts of `check`)."""
    if c["zeta"] < 0:
        return "the damping is negative (kd < 0 feeds energy in): no integrator is stable; make kd >= 0"
    others = [m for m in ("symplectic_euler", "verlet", "rk4") if m != c["integrator"]]
    return f"use {', '.join(others[:-1])} or {others[-1]}"


def unstable_advice(c: dict) -> str:
    """What to do when the step exceeds the stable one (the facts of `check`)."""
    need = substeps_for(c["dt"], c["limit"])
    return f"use dt ≤ {c['limit'] * c['substeps']:.3g} s, substeps ≥ {need} (substeps = {need}), or substeps = \"auto\""


def warning_line(sim, where: str) -> str | None:
    """The one-line warning `run` prints when the step is unstable for the scene, else None."""
    c = check(sim)
    if c["verdict"] == "never_stable":
        return (f"warning: {where}: {c['integrator']} amplifies the fastest spring mode at any dt "
                f"(ω_max ≈ {c['mode']['omega']:.4g} rad/s); {never_stable_advice(c)}")
    if c["verdict"] == "unstable":
        return (f"warning: {where}: step {c['h']:.4g} s exceeds the largest stable step ≈ {c['limit']:.4g} s for "
                f"{c['integrator']} (ω_max ≈ {c['mode']['omega']:.4g} rad/s); {unstable_advice(c)} "
                f"(taichi-particles check tells more)")
    return None
