"""Reference problems with closed-form solutions, for the accuracy benchmark and its tests.

Each `Problem` builds a scene for an integrator, precision and step, and gives the exact
state of one tracked particle at any time. Errors are measured in phase space with the
norm e(t) = ‖(x − x_exact, (v − v_exact)/ω)‖₂ [m], ω = 2π/T the problem's frequency scale.

Kepler's attractor is the package's `central_gravity` force (forces/central.py).
"""
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...errors import SimulationBlowUp
from ...scene import Scene


@dataclass(frozen=True)
class Problem:
    name: str
    title: str
    period: float
    """T [s]: steps are dt = T·2^-k; ω = 2π/T weighs velocity errors"""
    duration: float
    """simulated time [s]"""
    particle: int
    """index of the tracked particle"""
    scene: Callable
    """(integrator, precision, dt) -> Scene"""
    exact: Callable
    """t (F,) [s] -> (x (F, 3) [m], v (F, 3) [m/s])"""
    energy: Callable | None = None
    """(x (F, 3), v (F, 3)) -> energy per unit mass (F,) [J/kg], for conserved-energy problems"""
    norm: str = "phase"
    """"phase": e = ‖(Δx, Δv/ω)‖₂; "position": e = ‖Δx‖₂ (where v jumps at events)"""

    @property
    def omega(self) -> float:
        return 2 * math.pi / self.period

    def steps(self, dt: float, duration: float | None = None) -> int:
        return int(round((self.duration if duration is None else duration) / dt))


def _create(integrator, precision, dt):
    return Scene.create(dt=dt, steps=1, integrator=integrator, precision=precision, position_limit=1e12)


# -- harmonic oscillator: a zero-rest-length spring to a pinned anchor, ω0 = 1 ---------------
HO_X0, HO_V0 = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.5, 0.0])


def _oscillator_scene(integrator, precision, dt, kd=0.0):
    scene = _create(integrator, precision, dt)
    scene.add_particles(position=[[0, 0, 0], list(HO_X0)], velocity=[[0, 0, 0], list(HO_V0)], mass=[1.0, 1.0], pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=1.0, kd=kd, rest_length=0.0)
    return scene


def _oscillator_exact(t):
    c, s = np.cos(t)[:, None], np.sin(t)[:, None]
    return HO_X0 * c + HO_V0 * s, -HO_X0 * s + HO_V0 * c


# -- damped oscillator: ζ = 0.1 by the spring's own damping; 1-D motion along x -----------
ZETA = 0.1
DAMPED_X0 = np.array([1.0, 0.0, 0.0])


def _damped_scene(integrator, precision, dt):
    scene = _create(integrator, precision, dt)
    scene.add_particles(position=[[0, 0, 0], list(DAMPED_X0)], mass=[1.0, 1.0], pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=1.0, kd=2 * ZETA, rest_length=0.0)
    return scene


def _damped_exact(t):
    wd = math.sqrt(1 - ZETA**2)
    decay = np.exp(-ZETA * t)
    x = decay * (np.cos(wd * t) + ZETA / wd * np.sin(wd * t))
    v = -decay * np.sin(wd * t) / wd
    return x[:, None] * DAMPED_X0, v[:, None] * DAMPED_X0


# -- projectile with linear drag and wind --------------------------------------------------
P_M, P_KD, P_K = 2.0, 0.5, 0.3
P_G, P_WIND = np.array([0.0, -9.81, 0.0]), np.array([4.0, 0.0, -1.0])
P_X0, P_V0 = np.array([0.0, 1.0, 0.0]), np.array([3.0, 8.0, 0.0])


def _projectile_scene(integrator, precision, dt):
    scene = _create(integrator, precision, dt)
    scene.add_particles(position=[list(P_X0)], velocity=list(P_V0), mass=P_M)
    scene.add_force("gravity", g=list(P_G))
    scene.add_force("drag", kd=P_KD)
    scene.add_force("wind", k=P_K, velocity=list(P_WIND))
    return scene


def _projectile_exact(t):
    # m v' = m g − kd v + k w  ⇒  v = v∞ + (v0 − v∞) e^{−t/τ},  τ = m/kd,  v∞ = (m g + k w)/kd
    tau, v_inf = P_M / P_KD, (P_M * P_G + P_K * P_WIND) / P_KD
    decay = np.exp(-t / tau)[:, None]
    return P_X0 + v_inf * t[:, None] + tau * (P_V0 - v_inf) * (1 - decay), v_inf + (P_V0 - v_inf) * decay


# -- Kepler orbit: e = 0.5, a = 1, GM = 1 (T = 2π), starting at perihelion ------------------
K_E, K_A, K_GM = 0.5, 1.0, 1.0


def _kepler_scene(integrator, precision, dt):
    scene = _create(integrator, precision, dt)
    v_peri = math.sqrt(K_GM / K_A * (1 + K_E) / (1 - K_E))
    scene.add_particles(position=[[K_A * (1 - K_E), 0.0, 0.0]], velocity=[0.0, v_peri, 0.0])
    scene.add_force("central_gravity", gm=K_GM)
    return scene


def eccentric_anomaly(mean_anomaly: np.ndarray, e: float) -> np.ndarray:
    """Solve Kepler's equation E − e sin E = M by Newton's method (to rounding), (F,)."""
    E = mean_anomaly + e * np.sin(mean_anomaly)
    for _ in range(50):
        delta = (E - e * np.sin(E) - mean_anomaly) / (1 - e * np.cos(E))
        E = E - delta
        if np.max(np.abs(delta)) < 1e-15:
            break
    return E


def _kepler_exact(t):
    n = math.sqrt(K_GM / K_A**3)
    E = eccentric_anomaly(n * t, K_E)
    b, denom = math.sqrt(1 - K_E**2), 1 - K_E * np.cos(E)
    zero = np.zeros_like(t)
    x = np.stack([K_A * (np.cos(E) - K_E), K_A * b * np.sin(E), zero], axis=1)
    v = np.stack([-K_A * n * np.sin(E) / denom, K_A * n * b * np.cos(E) / denom, zero], axis=1)
    return x, v


def _kepler_energy(x, v):
    return 0.5 * (v**2).sum(1) - K_GM / np.linalg.norm(x, axis=1)


def _oscillator_energy(x, v):
    return 0.5 * (v**2).sum(1) + 0.5 * (x**2).sum(1)


# -- bouncing ball: dropped from h0 onto a plane with restitution e -----------------------
B_H0, B_E, B_G, B_VX, B_EPS = 1.0, 0.8, 9.81, 0.3, 1e-9
B_R = 2.0**-5  # the ball's radius [m] (exact in float32): its centre bounces at y = B_R


def _ball_scene(integrator, precision, dt):
    scene = _create(integrator, precision, dt)
    scene.add_particles(position=[[0.0, B_H0, 0.0]], velocity=[B_VX, 0.0, 0.0], radius=B_R)
    scene.add_force("gravity", g=[0.0, -B_G, 0.0])
    scene.add_collider("plane", point=[0, 0, 0], normal=[0, 1, 0], restitution=B_E, friction=0.0, epsilon=B_EPS)
    return scene


def _ball_exact(t):
    # piecewise parabolas: the centre falls h = h0 − r to the contact height r; impact k at t_k
    # with rebound speed u_k = e^k √(2 g h); apex r + e^{2k} h
    t = np.asarray(t, dtype=np.float64)
    fall = B_H0 - B_R
    y, vy = B_H0 - 0.5 * B_G * t**2, -B_G * t
    t_k, u = math.sqrt(2 * fall / B_G), math.sqrt(2 * B_G * fall)
    end = t.max() if len(t) else -1.0
    while t_k <= end:
        u *= B_E
        after = t >= t_k
        s = t[after] - t_k
        y[after], vy[after] = B_R + u * s - 0.5 * B_G * s**2, u - B_G * s
        t_k += 2 * u / B_G
    zero = np.zeros_like(t)
    return np.stack([B_VX * t, y, zero], axis=1), np.stack([np.full_like(t, B_VX), vy, zero], axis=1)


PROBLEMS = {p.name: p for p in [
    Problem("oscillator", "harmonic oscillator (ω = 1, 10 periods)", 2 * math.pi, 20 * math.pi, 1,
            _oscillator_scene, _oscillator_exact, _oscillator_energy),
    Problem("damped", "damped oscillator (ω = 1, ζ = 0.1, 10 periods)", 2 * math.pi, 20 * math.pi, 1,
            _damped_scene, _damped_exact),
    Problem("projectile", "projectile with linear drag and wind (3 s)", 3.0, 3.0, 0,
            _projectile_scene, _projectile_exact),
    Problem("kepler", "Kepler orbit (e = 0.5, 10 periods)", 2 * math.pi, 20 * math.pi, 0,
            _kepler_scene, _kepler_exact, _kepler_energy),
    Problem("ball", "bouncing ball (h0 = 1 m, e = 0.8, 3 bounces in 2 s)", 2.0, 2.0, 0,
            _ball_scene, _ball_exact, norm="position"),
]}
"""The reference problems, by name."""


def phase_errors(problem: Problem, t, x, v) -> np.ndarray:
    """e(t) [m] of the tracked particle at each frame, (F,); x, v (F, N, 3): ‖(Δx, Δv/ω)‖₂,
    or ‖Δx‖₂ for problem.norm == "position"."""
    t = np.asarray(t, dtype=np.float64)
    xe, ve = problem.exact(t)
    p = problem.particle
    dx = np.asarray(x[:, p], np.float64) - xe
    dv = (np.asarray(v[:, p], np.float64) - ve) / problem.omega
    if problem.norm == "position":
        return np.sqrt((dx**2).sum(1))
    return np.sqrt((dx**2).sum(1) + (dv**2).sum(1))


def scale(problem: Problem) -> float:
    """Largest norm of the exact state over the run [m] (same norm as the errors)."""
    t = np.linspace(0.0, problem.duration, 4097)
    x, v = problem.exact(t)
    if problem.norm == "position":
        return float(np.sqrt((x**2).sum(1)).max())
    return float(np.sqrt((x**2).sum(1) + (v**2).sum(1) / problem.omega**2).max())


def solve(sim, problem: Problem, dt: float, duration: float | None = None):
    """Run `sim` (built from problem.scene) from the start with step dt, recording every step.

    Returns (t (F,), x (F, N, 3), v (F, N, 3), blew_up: bool); after a watchdog stop the
    arrays hold the good frames."""
    sim.reset()
    sim.set_dt(dt)
    try:
        traj, blew = sim.run(steps=problem.steps(dt, duration), every=1), False
    except SimulationBlowUp as err:
        traj, blew = err.trajectory, True
    return np.asarray(traj.t), traj.x, traj.v, blew


def convergence_order(dts, errors, precision: str = "f64", scale: float = 1.0, keep: int = 5):
    """Least-squares slope of log e against log dt over the asymptotic range, and the dts used.

    Rule: candidates are the points with a finite error below 0.3·scale (the solution is
    not lost) and above the rounding floor 1e4·ε·scale (ε of the precision). The fit starts
    with the 3 smallest candidate dts and takes in coarser ones, up to `keep` points, while
    the slope from the new point to its finer neighbour is within 0.25 of the current fit.
    Fewer than 3 candidates: nan."""
    eps = np.finfo(np.float64 if precision == "f64" else np.float32).eps
    dts, errors = np.asarray(dts, float), np.asarray(errors, float)
    ok = np.isfinite(errors) & (errors < 0.3 * scale) & (errors > 1e4 * eps * scale)
    chosen = [k for k in np.argsort(dts) if ok[k]]
    if len(chosen) < 3:
        return math.nan, []
    fit = lambda idx: float(np.polyfit(np.log(dts[idx]), np.log(errors[idx]), 1)[0])  # noqa: E731
    window = chosen[:3]
    slope = fit(window)
    for k in chosen[3:keep]:
        local = math.log(errors[k] / errors[window[-1]]) / math.log(dts[k] / dts[window[-1]])
        if abs(local - slope) > 0.25:
            break
        window.append(k)
        slope = fit(window)
    return slope, sorted(float(dts[k]) for k in window)
