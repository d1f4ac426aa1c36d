"""Grading of the cloth assignment (docs/assignments/cloth): a scene file, not code.

    lowest       min over the run of the lowest particle's height y [m] ≥ LINE
    cost         spring-term evaluations per frame of 1/FPS s (no timing: the same on every machine):
                 explicit methods  (steps per frame) × substeps × stages × S
                 implicit Euler    Σ over substeps of (3 + CG iterations) × S  (forces, ∂f/∂x v0,
                                   the preconditioner's diagonal, one Jacobian product per iteration)
                 strain limiting   + (steps per frame) × substeps × iterations × limited edges
                 with S the springs; ≤ BUDGET
    stable       the run ends without a watchdog stop
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import SimulationBlowUp
from ..sweep.metrics import CLOTH_FPS as FPS, spring_evaluations_per_frame
from .report import Report

LINE = -0.15
"""[m]: the lowest point of the cloth must stay above y = LINE"""
BUDGET = 8_000
"""spring-term evaluations per frame the reference solution stays under"""


def cloth_cost(sim, steps: int) -> float:
    """Spring-term evaluations per frame of 1/FPS s over a run of `steps` steps (see the module; the
    sweep's and tune's `cloth_cost` metric is the same count)."""
    return spring_evaluations_per_frame(sim, steps)


def check_cloth(path, line: float = LINE, budget: float = BUDGET) -> Report:
    """Run the scene file and grade it: lowest point, cost per frame, stability."""
    from ...engine.simulation import Simulation
    from ...scene import load_scene

    scene = load_scene(path)
    sim = Simulation(scene)
    report = Report("cloth scene", str(path))
    steps = scene.simulation.step_count()
    if sim.integrator.iterative:
        sim.integrator.reset_counts()
    lowest, blew = math.inf, False
    try:
        traj = sim.run(steps=steps, every=max(1, round(1 / (FPS * sim.dt))))
        lowest = float(np.min(traj.x[:, :, 1]))
    except SimulationBlowUp as err:
        blew = True
        report.notes.append(f"the run stopped: {err}")
    report.add("stable", not blew, float(blew), "0 (no watchdog stop)", "watchdog stops")
    report.add("lowest", not blew and lowest >= line, lowest, f"≥ {line:g} m", "lowest height of any particle over "
               f"the run [m]")
    cost = cloth_cost(sim, steps)
    report.add("cost", cost <= budget, cost, f"≤ {budget:,.0f}", "spring-term evaluations per frame of "
               f"1/{FPS} s", note=f"{sim.scene.simulation.integrator}, substeps = {sim.system.substeps}, "
                                 f"{sim.springs.count if sim.springs is not None else 0} springs")
    return report
