"""Checks of an integrator, on the harmonic oscillator (a bank of them) and the Kepler orbit
(e = 0.5, T = 2π, bench/problems.py), both in one float64 Simulation (bank.py) reused for
every run (`reset()`, `set_dt`, `set_param` and new spring stiffnesses do not recompile).

    order        global error at t = 0.7 T, e = ‖(x − x_exact, (v − v_exact)/ω)‖, for h, h/2, h/4,
                 h/8; the least-squares slope of log e against log h ≈ the declared `order` ± 0.3
    one-step map M(h), (2, 2), measured by one engine step on ẍ = −ω²x (bank.py: 100 values of
                 ωh at once); where the method gives its linear model (`one_step`), max|M − M_theory| ≤ 1e-9
    stability    the largest stable ωh three ways: from the map (spectral radius ρ(M) ≤ 1 + 1e-9;
                 against stability.theory_limit where known), and by running the oscillator
                 RUN_STEPS steps (bounded: the largest |y| of the last quarter ≤ 1.01 × that of
                 the second quarter), against what the map predicts for such a run, ρ^(N/2) ≤ 1.01
    energy       E = ½|v|² + ½ω²|x|² over 100 periods at ωh = 2π/126: the change between the
                 first and the last period's mean, against the map's det M per step
                 (E_last/E_first = det(M)^(99·126) for a pair of complex eigenvalues);
                 a method that declares `symplectic = True` must keep |E_last/E_first − 1| ≤ 1e-3
"""
from __future__ import annotations

import math

import numpy as np

from ...engine.integrators import INTEGRATORS
from ...engine.stability import ONE_STEP, amplification, theory_limit
from ...errors import SimulationBlowUp
from .bank import OscillatorBank, largest, radius
from .report import Report

ORDER_TOL = 0.3
BASE_STEPS = {"oscillator": {1: 400, 2: 50, 3: 25}, "kepler": {1: 4000, 2: 400, 3: 100}}
"""steps per period of the coarsest run, by declared order (1, 2, ≥ 3): errors in the asymptotic range"""
LEVELS = 4
END = 0.7
"""the errors are measured at t = END × T: a generic phase (at t = T symplectic Euler's error is O(h²))"""
RHO_TOL = 1e-9
RUN_STEPS = 2000
GROWTH = 1.01
BANK = 100  # values of ωh per pass
ENERGY_STEPS, PERIODS = 126, 100


def resolve(integrator) -> type:
    if isinstance(integrator, str):
        if integrator not in INTEGRATORS:
            raise KeyError(f"no integrator named {integrator!r} (registered: {', '.join(sorted(INTEGRATORS))})")
        return INTEGRATORS[integrator]
    return integrator


def _kepler_error(bank, steps: int) -> float:
    """e at t = END × T on the Kepler orbit after `steps` steps of h = END·T/steps (nan if it blew up)."""
    from ..bench.problems import PROBLEMS, phase_errors

    problem = PROBLEMS["kepler"]
    h = END * problem.period / steps
    try:
        x, v = bank.kepler(h, steps)
    except SimulationBlowUp:
        return math.nan
    return float(phase_errors(problem, np.array([steps * h]), x[None, None], v[None, None])[0])


def _oscillator_error(bank, steps: int) -> float:
    """e at t = END × 2π on ẍ = −x from (x, ẋ) = (1, 0) after `steps` steps of h = t/steps: the bank's
    first oscillator at ωh = h (step 1 s, so its velocity is h ẋ): e = ‖(x − cos t, ẋ + sin t)‖."""
    t = END * 2 * math.pi
    h = t / steps
    y, v = bank.y(bank.run(np.full(bank.count, h), steps, every=steps)[-1][1])
    x, v = y[0, 0], v[0, 0] / h
    return math.hypot(x - math.cos(t), v + math.sin(t))


def order_check(report, error, problem: str, title: str, declared: int) -> None:
    """Slope of log e against log h for `error(steps)` at LEVELS step counts."""
    base = BASE_STEPS[problem][min(max(int(declared), 1), 3)]
    steps = [base * 2**k for k in range(LEVELS)]
    errors = np.array([error(n) for n in steps])
    h = 1.0 / np.array(steps)
    ok = np.isfinite(errors) & (errors > 0)
    slope = float(np.polyfit(np.log(h[ok]), np.log(errors[ok]), 1)[0]) if ok.sum() >= 2 else math.nan
    table = ", ".join(f"e({n} steps) = {e:.3g}" for n, e in zip(steps, errors))
    report.add(f"order ({problem})", abs(slope - declared) <= ORDER_TOL, slope, f"{declared} ± {ORDER_TOL}",
               f"slope of log e against log h at t = {END} T on the {title}", note=table)


# -- the one-step map and stability, on a bank of oscillators (bank.py) ------------------------
def stability_checks(report, bank, name: str) -> None:
    probe = np.array([0.1, 0.7, 1.9] + [1.0] * (bank.count - 3))
    maps = bank.maps(probe)[:3]
    if name in ONE_STEP:
        theory = np.stack([amplification(name, [1.0], omega=s)[0] for s in probe[:3]])
        diff = float(np.abs(maps - theory).max())
        report.add("one-step map", diff <= 1e-9, diff, "≤ 1e-9", f"max|M − M_theory| at ωh = 0.1, 0.7, 1.9 "
                   f"({name}'s one_step)")
    else:
        report.notes.append(f"one-step map at ωh = 0.1: {np.round(maps[0], 8).tolist()} (no linear model to "
                            f"compare with: give the integrator a one_step, see integrators/base.py)")
    map_limit = largest(bank, lambda b, s: radius(b.maps(s)) <= 1 + RHO_TOL)
    if name in ONE_STEP:
        theory = theory_limit(name)
        same = (map_limit == theory) if math.isinf(theory) or theory == 0 else abs(map_limit - theory) <= 1e-3 * theory
        report.add("stability limit", same, map_limit, f"{theory:.6g} ± 0.1% (stability.theory_limit)",
                   "largest ωh with spectral radius ρ(M) ≤ 1 + 1e-9 (measured map)")
    else:
        report.notes.append(f"stability limit from the measured map: ωh < {map_limit:.6g}")
    threshold = math.log(GROWTH)
    predicted = largest(bank, lambda b, s: RUN_STEPS / 2 * np.log(radius(b.maps(s))) <= threshold)
    run = largest(bank, lambda b, s: b.growth(s, RUN_STEPS) <= threshold)
    close = (run == predicted) if math.isinf(predicted) else abs(run - predicted) <= 0.03 * predicted + 2e-3
    report.add("stability run", close, run, f"{predicted:.6g} ± 3% (where the map gives ρ^{RUN_STEPS // 2} ≤ {GROWTH})",
               f"largest ωh at which a {RUN_STEPS}-step run of the oscillator stays bounded "
               f"(max|y| of the last quarter ≤ {GROWTH} × the second quarter's)")


def energy_check(report, bank, cls) -> None:
    h = 2 * math.pi / ENERGY_STEPS
    s = np.full(bank.count, h)

    def energy(frames):  # E = ½ ẋ² + ½ x² of the first oscillator (ẋ = v/h in the bank), mean over the frames
        return np.mean([0.5 * (v[0, 0] / h) ** 2 + 0.5 * y[0, 0] ** 2 for y, v in (bank.y(f) for _, f in frames)])

    try:
        first = energy(bank.run(s, ENERGY_STEPS, every=1))
        bank.sim.step((PERIODS - 2) * ENERGY_STEPS)
        last = energy(bank.sim.step(ENERGY_STEPS, every=1))
        drift = math.log(last / first)
    except (SimulationBlowUp, ValueError, ZeroDivisionError):
        drift = math.nan
    det = float(np.linalg.det(bank.maps(np.full(bank.count, h))[0]))
    predicted = (PERIODS - 1) * ENERGY_STEPS * math.log(det) if det > 0 else math.nan
    ok = abs(drift - predicted) <= 1e-3 + 0.02 * abs(predicted)
    report.add("energy", ok, math.expm1(drift) if math.isfinite(drift) else drift,
               f"{math.expm1(predicted):.4g} (det M = {det:.10g} per step)",
               f"relative energy change E_last/E_first − 1 over {PERIODS} periods at ωh = 2π/{ENERGY_STEPS}",
               note="bounded (a symplectic map: det M = 1)" if abs(det - 1) < 1e-12 else
               ("drifts: gains energy" if det > 1 else "drifts: loses energy"))
    if cls.symplectic:
        change = math.expm1(drift) if math.isfinite(drift) else math.inf
        report.add("symplectic", abs(change) <= 1e-3, change, "|change| ≤ 0.001 (declared symplectic)",
                   f"relative energy change over {PERIODS} periods")


def check_integrator(integrator) -> Report:
    """Run the integrator checks (registered name or class); returns a Report."""
    cls = resolve(integrator)
    report = Report("integrator", cls.name)
    try:
        bank = OscillatorBank(cls.name, BANK)
        bank.sim.step(1)  # compile now: a student's error shows here
    except Exception as err:
        first = str(err).strip().splitlines()[-1] if str(err).strip() else type(err).__name__
        report.add("evaluates", False, math.nan, "a step", "building and compiling the test problems",
                   note=f"{type(err).__name__}: {first}")
        return report
    order_check(report, lambda n: _oscillator_error(bank, n), "oscillator", "harmonic oscillator (ω = 1)", cls.order)
    order_check(report, lambda n: _kepler_error(bank, n), "kepler", "Kepler orbit (e = 0.5)", cls.order)
    stability_checks(report, bank, cls.name)
    energy_check(report, bank, cls)
    return report
