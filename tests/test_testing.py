"""taichi_particles.tools.grader: the checker flags a sign error, a pair force that breaks momentum
and an integrator whose declared order is wrong; the package's own forces and integrators pass;
the command line exits 0 / 1 / 2."""
import subprocess
import sys
from pathlib import Path

import pytest
import taichi as ti

from taichi_particles import NaryForce, ParamsModel, UnaryForce, register_force, register_integrator
from taichi_particles.engine.forces import FORCES
from taichi_particles.engine.integrators import INTEGRATORS
from taichi_particles.engine.integrators.explicit_euler import ExplicitEuler
from taichi_particles.tools.grader import check_force, check_integrator
from taichi_particles.tools.grader.__main__ import main
from taichi_particles.tools.grader.bank import oscillator_force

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


@register_force("test_damped_trap_without_the_flag")
class DampedTrapWithoutTheFlag(UnaryForce):
    """f = −k x − c v with U = ½ k |x|² and no `conservative = True`: f = −∇U at rest (v = 0)."""

    class Params(ParamsModel):
        k: float = 3.0
        c: float = 0.7

    @ti.func
    def force(self, i, x, v, m):
        return -self.k[None] * x - self.c[None] * v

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


def test_a_velocity_dependent_force_with_a_potential_is_gradient_checked_at_rest():
    report = check_force("test_damped_trap_without_the_flag")
    assert report.passed, report.text()
    assert report.numbers["gradient"] < 1e-8  # the damping −c v vanishes at v = 0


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


def test_the_oscillators_force_suits_the_integrator():
    # staged methods see forces only through the derivative: the unary trap (one stage loop);
    # implicit Euler takes the springs' Jacobian, so it gets springs (bank.py)
    assert oscillator_force(INTEGRATORS["rk4"]) == "trap"
    assert oscillator_force(EulerDeclaredSecondOrder) == "trap"
    assert oscillator_force(INTEGRATORS["implicit_euler"]) == "springs"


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


@pytest.fixture(scope="module", params=PACKAGE_INTEGRATORS)
def package_integrator(request):
    """(name, report) of each package integrator, checked once for the tests below."""
    return request.param, check_integrator(request.param)


def test_the_package_integrators_pass(package_integrator):
    name, report = package_integrator
    assert report.passed, report.text()
    assert report.numbers["stability limit"] == pytest.approx(LIMITS[name], rel=1e-3)
    assert report.numbers["order (oscillator)"] == pytest.approx(INTEGRATORS[name].order, abs=0.1)


def test_the_package_integrators_runs_stay_bounded_where_the_closed_form_says(package_integrator):
    # a 2000-step run stays bounded (growth ≤ 1.01) where ρ(ωh)^1000 ≤ 1.01: below the stability
    # limit for the symplectic pair, RK4 and implicit Euler; for explicit Euler ρ² = 1 + (ωh)²
    # (bound at ωh = 0.0045, below the search's 0.01: reported 0), for midpoint ρ² = 1 + (ωh)⁴/4
    name, report = package_integrator
    run = report.numbers["stability run"]
    if name == "explicit_euler":
        assert run == 0.0
    elif name == "midpoint":
        assert run == pytest.approx((4 * (1.01 ** (1 / 500) - 1)) ** 0.25, rel=0.03)  # 0.0945
    else:
        assert run == pytest.approx(LIMITS[name], rel=1e-3)


def test_the_command_line_exits_0_1_and_2(tmp_path, capsys):
    # one subprocess (the exit status and stderr of a real `python -m`); the rest in-process
    # through the same main(argv) the __main__ runs
    bad = tmp_path / "broken.py"
    bad.write_text("def force(:\n")
    run = subprocess.run([sys.executable, "-m", "taichi_particles.tools.grader", str(bad)], capture_output=True, text=True)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert run.stderr.strip() == f"error: {bad}: syntax error at line 1: invalid syntax"
    nothing = tmp_path / "nothing.py"
    nothing.write_text("x = 1\n")
    assert main([str(nothing)]) == 2 and "registers no force" in capsys.readouterr().err
    # the planet assignment's solution and its sign error (test_assignments grades its other mistakes)
    reports = []
    assert main([str(SOLUTIONS / "planet_gravity.py")], reports) == 0
    assert "PASS  gradient" in capsys.readouterr().out
    right = reports[-1].reports[0]
    assert right.passed and right.numbers["mass"] == pytest.approx(1.0, abs=1e-9)  # f = −GM m r/|r|³: p = 1
    wrong = tmp_path / "planet_wrong.py"
    wrong.write_text((SOLUTIONS / "planet_gravity.py").read_text().replace("-self.gm[None] * m * r", "self.gm[None] * m * r"))
    assert main([str(wrong)], reports) == 1
    assert "FAIL  gradient" in capsys.readouterr().out
    assert reports[-1].reports[0].numbers["gradient"] == pytest.approx(2.0, rel=1e-6)  # f of the wrong sign: |f + ∇U| = 2|f|


def test_taichi_particles_grade_is_the_same_checker(tmp_path, capsys):
    from taichi_particles.cli import main as cli

    bad = tmp_path / "broken.py"
    bad.write_text("def force(:\n")
    assert cli(["grade", str(bad)]) == 2
    assert capsys.readouterr().err.strip() == f"error: {bad}: syntax error at line 1: invalid syntax"
    assert cli(["grade", str(SOLUTIONS / "planet_gravity.py")]) == 0 and "PASS  gradient" in capsys.readouterr().out


def test_a_package_name_cannot_be_taken_over(tmp_path):
    clash = tmp_path / "clash.py"
    clash.write_text(Path(SOLUTIONS / "planet_gravity.py").read_text().replace('"planet_gravity"', '"gravity"'))
    gravity = FORCES["gravity"]
    assert main([str(clash)]) == 2
    assert FORCES["gravity"] is gravity  # the package's own class is back


# -- a force with a potential is gradient-checked, flag or not (conservative = False opts out) ----
PLANET = (SOLUTIONS / "planet_gravity.py").read_text()
SIGN_ERROR = ("-self.gm[None] * m * r", "self.gm[None] * m * r")
FLAG = "    conservative = True\n"


def planet(folder: Path, name: str, *edits) -> Path:
    """The planet solution with each (old, new) edit made (each must occur), as folder/name."""
    text = PLANET
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = folder / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("flag", ["conservative = True", "no flag"])
def test_a_sign_error_in_a_force_with_a_potential_fails_with_or_without_the_flag(tmp_path, capsys, flag):
    edits = [SIGN_ERROR] + ([] if flag == "conservative = True" else [(FLAG, "")])
    reports = []
    assert main([str(planet(tmp_path, "sign_error.py", *edits))], reports) == 1
    out = capsys.readouterr().out
    assert "FAIL  gradient" in out and "declares no potential" not in out and out.rstrip().endswith("FAILED")
    assert reports[-1].reports[0].numbers["gradient"] == pytest.approx(2.0, rel=1e-6)  # |f + ∇U| = 2|f|


def test_a_right_force_with_a_potential_and_no_flag_passes_its_gradient_check(tmp_path, capsys):
    reports = []
    assert main([str(planet(tmp_path, "no_flag.py", (FLAG, "")))], reports) == 0
    out = capsys.readouterr().out
    assert "PASS  gradient" in out and reports[-1].reports[0].numbers["gradient"] < 1e-8
    assert "does not declare conservative = True" in out  # its U is left out of the energy plots: says so


def test_conservative_false_opts_out_of_the_gradient_check_and_the_report_says_so(tmp_path, capsys):
    path = planet(tmp_path, "opt_out.py", SIGN_ERROR, (FLAG, "    conservative = False\n"))
    reports = []
    assert main([str(path)], reports) == 0  # the sign error is not looked for: the file says f ≠ −∇U
    out = capsys.readouterr().out
    assert "gradient" not in reports[-1].reports[0].numbers
    assert "note: gradient: not checked (the class defines potential, but declares conservative = False" in out


# -- nothing a checked file does can change the checker's exit status -----------------------------
def grade(*paths) -> subprocess.CompletedProcess:
    """The checker as a student runs it: its own process, the real exit status."""
    return subprocess.run([sys.executable, "-m", "taichi_particles.tools.grader", *map(str, paths)],
                          capture_output=True, text=True)


def test_sys_exit_0_at_import_is_a_load_error(tmp_path):
    path = planet(tmp_path, "exits.py", ("import taichi as ti\n", "import sys\n\nimport taichi as ti\n"))
    path.write_text(path.read_text() + "\nsys.exit(0)\n")
    run = grade(path)
    assert run.returncode == 2 and "Traceback" not in run.stderr and "PASSED" not in run.stdout
    assert run.stderr.strip() == (f"error: {path}: called sys.exit(0) while loading; a checked file only defines "
                                  "and registers its classes")


def test_os_exit_0_at_import_is_a_load_error(tmp_path):
    path = planet(tmp_path, "os_exits.py")
    path.write_text(path.read_text() + "\nimport os\nos._exit(0)\n")
    run = grade(path)
    assert run.returncode == 2 and "PASSED" not in run.stdout
    assert run.stderr.strip().startswith(f"error: {path}: the checker's process ended while loading it (exit status 0)")


def test_os_exit_0_in_an_atexit_hook_cannot_forge_the_verdict_of_one_file_or_two(tmp_path):
    hook = "\nimport atexit\nimport os\n\natexit.register(lambda: os._exit(0))\n"
    wrong = planet(tmp_path, "wrong_with_hook.py", SIGN_ERROR)
    wrong.write_text(wrong.read_text() + hook)
    run = grade(wrong)
    assert run.returncode == 1 and "FAIL  gradient" in run.stdout and run.stdout.rstrip().endswith("FAILED")
    right = planet(tmp_path, "right_with_hook.py")
    right.write_text(right.read_text() + hook)
    both = grade(right, planet(tmp_path, "wrong.py", SIGN_ERROR))  # one passes (and exits 0 at exit), one fails
    assert both.returncode == 1
    assert [line for line in both.stdout.splitlines() if line in ("PASSED", "FAILED")] == ["PASSED", "FAILED"]


def test_a_load_error_does_not_stop_the_other_files(tmp_path, capsys):
    broken = tmp_path / "broken.py"
    broken.write_text("def force(:\n")
    reports = []
    assert main([str(broken), str(SOLUTIONS / "planet_gravity.py")], reports) == 2  # the worst of 2 and 0
    assert f"error: {broken}: syntax error" in capsys.readouterr().err
    assert len(reports) == 1 and reports[0].passed
