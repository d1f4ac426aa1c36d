"""`taichi-particles check` and stable_dt_for on implicit-Euler scenes."""
import math

import numpy as np
import pytest

from taichi_particles import Scene, Simulation
from taichi_particles.cli import main
from taichi_particles.engine.stability import check, stable_dt_for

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


@pytest.mark.parametrize("hc", [1.8, 2.2, 50.0])
def test_drag_is_implicit_in_implicit_euler_so_it_limits_no_step(hc):
    # drag f = −k_d v enters the matrix as M + h k_d (∂f/∂v = −k_d I): backward Euler's
    # v' = v / (1 + h c), c = k_d/m, decays at any h·c; explicit Euler's (1 − h c) v would
    # grow for h·c > 2
    c, m = 50.0, 2.0
    h = hc / c
    scene = Scene.create(dt=h, steps=20, integrator="implicit_euler", precision="f64")
    scene.add_particles(position=[[0, 0, 0]], velocity=[[1.0, 0, 0]], mass=m)
    scene.add_force("drag", kd=c * m)
    sim = Simulation(scene)
    assert stable_dt_for(sim) == math.inf and check(sim)["verdict"] == "no_limit"
    v = sim.run(every=20).v[-1, 0, 0]
    assert v == pytest.approx((1 + hc) ** -20, rel=1e-12)


def test_drag_and_springs_together_match_the_dense_backward_euler_step():
    # one step of a pinned spring pendulum with drag against (M + h c − h² K) Δv = h (f + h K v)
    # written out for one free particle on a spring along x (K = −k_s along x, −k_s(1 − r/L) across)
    ks, kd, m, h, length, rest = 400.0, 3.0, 0.5, 0.05, 1.2, 1.0
    v0 = np.array([0.3, -0.4, 0.2])
    scene = Scene.create(dt=h, steps=1, integrator="implicit_euler", precision="f64", cg_tolerance=1e-12)
    scene.add_particles(position=[[0, 0, 0], [length, 0, 0]], velocity=[[0, 0, 0], v0.tolist()], mass=m, pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=ks, rest_length=rest)
    scene.add_force("drag", kd=kd)
    sim = Simulation(scene)
    K = -ks * np.diag([1.0, 1 - rest / length, 1 - rest / length])
    f = np.array([-ks * (length - rest), 0.0, 0.0]) - kd * v0
    A = (m + h * kd) * np.eye(3) - h * h * K
    dv = np.linalg.solve(A, h * (f + h * K @ v0))
    sim.step(1)
    np.testing.assert_allclose(sim.velocities()[1], v0 + dv, rtol=1e-10, atol=1e-12)


def test_without_drag_implicit_euler_has_no_step_limit():
    scene = Scene.create(dt=10.0, steps=1, integrator="implicit_euler")
    scene.add_particles(position=[[0, 0, 0], [1, 0, 0]], pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=1e4, kd=100.0)
    assert stable_dt_for(Simulation(scene)) == math.inf
