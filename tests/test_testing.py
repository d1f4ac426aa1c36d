"""taichi_particles.testing: the checker flags a sign error, a pair force that breaks momentum
and an integrator whose declared order is wrong; the package's own forces and integrators pass;
the command line exits 0 / 1 / 2."""
import subprocess
import sys
from pathlib import Path

import pytest
import taichi as ti

from taichi_particles.forces import FORCES, NaryForce, ParamsModel, UnaryForce, register_force
from taichi_particles.integrators import INTEGRATORS, register_integrator
from taichi_particles.integrators.explicit_euler import ExplicitEuler
from taichi_particles.testing import check_force, check_integrator
from taichi_particles.testing.__main__ import main

SOLUTIONS = Path(__file__).parent / "assignment_solutions"


@register_force("test_anchor_sign_error")
class AnchorSignError(UnaryForce):
    """U = ½ k |x|², but f = +k x (should be −k x): the gradient check sees |f + ∇U| = 2|f|."""

    conservative = True

    class Params(ParamsModel):
        k: float = 3.0

    @ti.func
    def force(self, i, x, v, m):
        return self.k[None] * x

    @ti.func
    def potential(self, i, x, v, m):
        return 0.5 * self.k[None] * x.dot(x)


@register_force("test_one_sided_pairs")
@ti.data_oriented
class OneSidedPairs(NaryForce):
    """Pulls particle a towards a + 1 (f = −k (x_a − x_{a+1})) and forgets the reaction on a + 1."""

    class Params(ParamsModel):
        k: float = 2.0

    @ti.func
    def accumulate(self, state):
        for a in range(state.n - 1):
            state.f[a] += -self.k[None] * (state.x[a] - state.x[a + 1])


@register_integrator("test_euler_declared_second_order")
class EulerDeclaredSecondOrder(ExplicitEuler):
    order = 2


def test_a_sign_error_is_flagged_by_the_gradient():
    report = check_force("test_anchor_sign_error")
    assert not report.passed and not report["gradient"].passed
    assert report.numbers["gradient"] == pytest.approx(2.0, rel=1e-6)  # |f + ∇U| / |f| = |2 k x| / |k x|
    assert report["finite"].passed and report["shape"].passed
    assert report.numbers["mass"] == 0.0  # f = k x: no mass in it, one power for every particle


def test_a_pair_force_that_breaks_momentum_is_flagged():
    report = check_force("test_one_sided_pairs")
    assert not report["momentum"].passed
    assert report.numbers["momentum"] > 0.1  # Σ f = −k (x_0 − x_3) against Σ|f_i|
    assert report["finite"].passed and report["coincident"].passed


def test_an_integrator_whose_order_is_wrong_fails():
    report = check_integrator("test_euler_declared_second_order")
    assert not report.passed
    for problem in ("oscillator", "kepler"):
        assert not report[f"order ({problem})"].passed
        assert report.numbers[f"order ({problem})"] == pytest.approx(1.0, abs=0.1)  # measured: Euler's 1
    assert report["stability run"].passed and report.numbers["stability run"] == 0.0  # Euler: unstable at any ωh


PACKAGE_FORCES = sorted(name for name, cls in FORCES.items() if cls.__module__.startswith("taichi_particles."))


@pytest.mark.parametrize("name", PACKAGE_FORCES + ["springs"])
def test_the_package_forces_pass(name):
    report = check_force(name)
    assert report.passed, report.text()
    if "gradient" in report.numbers:  # gravity, springs: f = −∇U to ~1e-10 by central differences
        assert report.numbers["gradient"] < 1e-8


PACKAGE_INTEGRATORS = sorted(n for n, c in INTEGRATORS.items() if c.__module__.startswith("taichi_particles."))
LIMITS = {"explicit_euler": 0.0, "midpoint": 0.0, "symplectic_euler": 2.0, "verlet": 2.0, "rk4": 2.0 * 2**0.5,
          "implicit_euler": float("inf")}
"""largest stable ωh on the undamped oscillator (closed forms: 2 for the symplectic pair, 2√2 for RK4)"""


@pytest.mark.parametrize("name", PACKAGE_INTEGRATORS)
def test_the_package_integrators_pass(name):
    report = check_integrator(name)
    assert report.passed, report.text()
    assert report.numbers["stability limit"] == pytest.approx(LIMITS[name], rel=1e-3)
    assert report.numbers["order (oscillator)"] == pytest.approx(INTEGRATORS[name].order, abs=0.1)


def test_the_command_line_exits_0_1_and_2(tmp_path, capsys):
    bad = tmp_path / "broken.py"
    bad.write_text("def force(:\n")
    run = subprocess.run([sys.executable, "-m", "taichi_particles.testing", str(bad)], capture_output=True, text=True)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert run.stderr.strip() == f"error: {bad}: syntax error at line 1: invalid syntax"
    nothing = tmp_path / "nothing.py"
    nothing.write_text("x = 1\n")
    assert main([str(nothing)]) == 2 and "registers no force" in capsys.readouterr().err
    assert main([str(SOLUTIONS / "planet_gravity.py")]) == 0
    assert "PASS  gradient" in capsys.readouterr().out
    wrong = tmp_path / "planet_wrong.py"
    wrong.write_text((SOLUTIONS / "planet_gravity.py").read_text().replace("-self.gm[None] * m * r", "self.gm[None] * m * r"))
    assert main([str(wrong)]) == 1
    assert "FAIL  gradient" in capsys.readouterr().out


def test_a_package_name_cannot_be_taken_over(tmp_path):
    clash = tmp_path / "clash.py"
    clash.write_text(Path(SOLUTIONS / "planet_gravity.py").read_text().replace('"planet_gravity"', '"gravity"'))
    gravity = FORCES["gravity"]
    assert main([str(clash)]) == 2
    assert FORCES["gravity"] is gravity  # the package's own class is back
