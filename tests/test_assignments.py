"""The assignments' checks pass on the reference solutions (tests/assignment_solutions) and fail on
typical wrong answers, each generated from the solution's text by one edit. Each file is checked
once (module fixtures) and its report asserted by the tests that need it; the planet solution and
its sign error are graded through the command line in test_testing.py."""
from pathlib import Path

import pytest

from taichi_particles.tools.grader import check_file

SOLUTIONS = Path(__file__).parent / "assignment_solutions"
STARTERS = Path(__file__).parent.parent / "docs" / "assignments"


def variant(folder: Path, name: str, old: str, new: str) -> Path:
    """The solution file `name` with `old` replaced by `new` (which must occur), in a new file."""
    text = (SOLUTIONS / name).read_text()
    assert old in text, old
    path = folder / f"wrong_{len(list(folder.iterdir()))}_{name}"
    path.write_text(text.replace(old, new))
    return path


def report_of(path):
    return check_file(path).reports[0]


# -- assignment 1: a force (the stiffening chain) ------------------------------------------------
FORCE_MISTAKES = {  # what: (old, new, the check that must fail)
    "sign error": ("f = -self.k[None]", "f = self.k[None]", "gradient"),
    "missing ½": ("0.5 * s**2", "s**2", "gradient"),
    "one end only": ("                state.f[a + 1] -= f\n", "", "momentum"),
    "no guard": ("if length > 0:", "if True:", "coincident"),
}


@pytest.fixture(scope="module")
def force_reports(tmp_path_factory):
    """{"solution" or a mistake's name: Report}, each file checked once."""
    folder = tmp_path_factory.mktemp("force")
    reports = {"solution": report_of(SOLUTIONS / "stiffening_chain.py")}
    for what, (old, new, _) in FORCE_MISTAKES.items():
        reports[what] = report_of(variant(folder, "stiffening_chain.py", old, new))
    return reports


def test_force_solution_passes(force_reports):
    right = force_reports["solution"]
    assert right.passed, right.text()
    assert right.numbers["gradient"] <= 1e-6 and right.numbers["momentum"] <= 1e-12


@pytest.mark.parametrize("what", FORCE_MISTAKES)
def test_force_typical_mistakes_fail(force_reports, what):
    report = force_reports[what]
    assert not report[FORCE_MISTAKES[what][2]].passed and not report.passed, report.text()


def test_force_sign_error_is_measured_by_the_gradient(force_reports):
    # f = −∇U with f of the wrong sign: |f + ∇U| / |f| = |2f| / |f| = 2
    assert force_reports["sign error"].numbers["gradient"] == pytest.approx(2.0, rel=1e-6)


# -- assignment 2: the planet's gravity ----------------------------------------------------------
def test_planet_forgotten_mass_and_potential_sign_fail(tmp_path):
    forgot = report_of(variant(tmp_path, "planet_gravity.py", "-self.gm[None] * m * r", "-self.gm[None] * r"))
    assert forgot.numbers["mass"] == pytest.approx(0.0, abs=1e-9) and not forgot["mass"].passed  # f ∝ m^0
    sign = report_of(variant(tmp_path, "planet_gravity.py", "return -self.gm[None] * m / ti.sqrt",
                             "return self.gm[None] * m / ti.sqrt"))
    assert sign.numbers["gradient"] == pytest.approx(2.0, rel=1e-6)  # U of the wrong sign: |f + ∇U| = 2|f|


# -- assignment 3: the leapfrog integrator -------------------------------------------------------
@pytest.fixture(scope="module")
def leapfrog_reports(tmp_path_factory):
    """{"solution", "full first kick", "starter": Report}, each file checked once."""
    folder = tmp_path_factory.mktemp("leapfrog")
    half = variant(folder, "leapfrog.py", "            v = v + 0.5 * h * dv\n            x = x + h * v",
                   "            v = v + h * dv\n            x = x + h * v")
    return {"solution": report_of(SOLUTIONS / "leapfrog.py"), "full first kick": report_of(half),
            "starter": report_of(STARTERS / "integrator" / "my_integrator.py")}


def test_integrator_solution_passes(leapfrog_reports):
    right = leapfrog_reports["solution"]
    assert right.passed, right.text()
    assert right.numbers["order (oscillator)"] == pytest.approx(2.0, abs=0.05)
    assert right.numbers["stability run"] == pytest.approx(2.0, rel=1e-3)  # leapfrog: ωh < 2
    assert abs(right.numbers["energy"]) < 1e-6  # bounded over 100 periods


def test_integrator_missing_half_fails_its_order(leapfrog_reports):
    report = leapfrog_reports["full first kick"]
    assert not report["order (oscillator)"].passed and not report.passed


def test_integrator_starter_fails_its_order(leapfrog_reports):
    # the starter's step changes nothing: the error at t = 0.7 T is the same for every h, slope 0
    report = leapfrog_reports["starter"]
    assert not report.passed
    for problem in ("oscillator", "kepler"):
        assert not report[f"order ({problem})"].passed
        assert report.numbers[f"order ({problem})"] == pytest.approx(0.0, abs=1e-9)


# -- assignment 4: the cloth scene ---------------------------------------------------------------
def test_cloth_solution_passes_and_the_starter_and_too_few_substeps_fail(tmp_path):
    right = check_file(SOLUTIONS / "my_cloth.toml").reports[0]
    assert right.passed and right.numbers["lowest"] >= -0.15
    # steps per frame (1/30 s over dt = 0.01 s) × substeps × springs (symplectic Euler: 1 stage)
    assert right.numbers["cost"] == pytest.approx(1 / (30 * 0.01) * 8 * 264, rel=1e-12)
    starter = check_file(STARTERS / "cloth" / "my_cloth.toml").reports[0]
    assert not starter["lowest"].passed and starter.numbers["lowest"] < -1.0  # ks = 20 N/m sags a metre
    unstable = variant(tmp_path, "my_cloth.toml", "substeps = 8", "substeps = 7")
    assert not check_file(unstable).reports[0]["stable"].passed


def test_force_starters_do_not_pass():
    for path in ("force/my_force.py", "planet/my_gravity.py"):
        assert not check_file(STARTERS / path).passed, path
