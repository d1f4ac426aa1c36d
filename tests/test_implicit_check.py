"""`taichi-particles check` and stable_dt_for on implicit-Euler scenes."""
import math

import numpy as np
import pytest

from taichi_particles.cli import main
from taichi_particles.errors import SimulationBlowUp
from taichi_particles.scene import Scene
from taichi_particles.simulation import Simulation
from taichi_particles.stability import check, stable_dt_for

STIFF_SPRING = """
[simulation]
dt = 0.01
steps = 20
integrator = "implicit_euler"

[[particles]]
position = [[0, 0, 0], [1, 0, 0]]
pinned = [0]

[[springs]]
pairs = [[0, 1]]
ks = 1e6
rest_length = 0.0
"""


def test_check_reports_no_limit_and_what_explicit_would_need(tmp_path, capsys):
    # ω = √(k/m) = 1000 rad/s, h·ω = 10: symplectic Euler needs h·ω < 2·0.9, i.e. ceil(10 / 1.8) = 6 substeps
    path = tmp_path / "stiff.toml"
    path.write_text(STIFF_SPRING)
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "ω_max ≈ 1000 rad/s" in out and "h·ω_max ≈ 10" in out and "substeps = 6" in out
    assert "stable at any step" in out and "cg_tolerance = 1e-06" in out
    assert "Largest stable step: unbounded" in out and "Verdict: OK" in out
    assert main(["run", str(path), "--quiet"]) == 0
    assert "warning" not in capsys.readouterr().err  # and run does not warn


@pytest.mark.parametrize("hc,stable", [(1.8, True), (2.2, False)])
def test_drag_is_explicit_in_implicit_euler_so_it_limits_the_step(hc, stable):
    # implicit Euler's matrix holds only the n-ary forces' Jacobians: drag f = −k_d v enters f0, so
    # v' = (1 − h c) v with c = k_d/m, stable for h·c ≤ 2 (explicit Euler's rule), and check says so
    c, m = 50.0, 2.0
    h = hc / c
    scene = Scene.create(dt=h, steps=200, integrator="implicit_euler", precision="f64")
    scene.add_particles(position=[[0, 0, 0]], velocity=[[1.0, 0, 0]], mass=m)
    scene.add_force("drag", kd=c * m)
    sim = Simulation(scene)
    assert stable_dt_for(sim) == pytest.approx(2.0 / c, rel=1e-9)
    facts = check(sim)
    assert facts["bound_by"] == "drag" and facts["verdict"] == ("ok" if stable else "unstable")
    if stable:
        v = sim.run(steps=20, every=20).v[-1, 0, 0]
        assert v == pytest.approx((1 - hc) ** 20, rel=1e-12)  # (−0.8)^20: decays
    else:
        with pytest.raises(SimulationBlowUp):
            sim.run(every=200)  # (−1.2)^n: grows past the position limit


def test_without_drag_implicit_euler_has_no_step_limit():
    scene = Scene.create(dt=10.0, steps=1, integrator="implicit_euler")
    scene.add_particles(position=[[0, 0, 0], [1, 0, 0]], pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=1e4, kd=100.0)
    assert stable_dt_for(Simulation(scene)) == math.inf
