"""The assignments' checks pass on the reference solutions (tests/assignment_solutions) and fail on
typical wrong answers, each generated from the solution's text by one edit."""
from pathlib import Path

import pytest

from taichi_particles.testing import check_file

SOLUTIONS = Path(__file__).parent / "assignment_solutions"
STARTERS = Path(__file__).parent.parent / "docs" / "assignments"


def variant(tmp_path, name: str, old: str, new: str) -> Path:
    """The solution file `name` with `old` replaced by `new` (which must occur), in a new file."""
    text = (SOLUTIONS / name).read_text()
    assert old in text, old
    path = tmp_path / f"wrong_{len(list(tmp_path.iterdir()))}_{name}"
    path.write_text(text.replace(old, new))
    return path


def test_force_solution_passes_and_typical_mistakes_fail(tmp_path):
    right = check_file(SOLUTIONS / "stiffening_chain.py").reports[0]
    assert right.passed and right.numbers["gradient"] <= 1e-6 and right.numbers["momentum"] <= 1e-12
    wrong = {
        "sign error": (variant(tmp_path, "stiffening_chain.py", "f = -self.k[None]", "f = self.k[None]"), "gradient"),
        "missing ½": (variant(tmp_path, "stiffening_chain.py", "0.5 * s**2", "s**2"), "gradient"),
        "one end only": (variant(tmp_path, "stiffening_chain.py", "                state.f[a + 1] -= f\n", ""),
                         "momentum"),
        "no guard": (variant(tmp_path, "stiffening_chain.py", "if length > 0:", "if True:"), "coincident"),
    }
    for what, (path, check) in wrong.items():
        report = check_file(path).reports[0]
        assert not report[check].passed, what
    # the sign error and the missing ½ are caught by f = −∇U: the relative error is 2 and ~O(1)
    assert check_file(wrong["sign error"][0]).reports[0].numbers["gradient"] == pytest.approx(2.0, rel=1e-6)


def test_planet_solution_passes_and_a_forgotten_mass_fails(tmp_path):
    right = check_file(SOLUTIONS / "planet_gravity.py").reports[0]
    assert right.passed and right.numbers["mass"] == pytest.approx(1.0, abs=1e-9)
    forgot = check_file(variant(tmp_path, "planet_gravity.py", "-self.gm[None] * m * r", "-self.gm[None] * r"))
    report = forgot.reports[0]
    assert report.numbers["mass"] == pytest.approx(0.0, abs=1e-9) and not report["mass"].passed
    sign = check_file(variant(tmp_path, "planet_gravity.py", "return -self.gm[None] * m / ti.sqrt", "return self.gm[None] * m / ti.sqrt"))
    assert sign.reports[0].numbers["gradient"] == pytest.approx(2.0, rel=1e-6)


def test_integrator_solution_passes_and_a_missing_half_fails(tmp_path):
    right = check_file(SOLUTIONS / "leapfrog.py").reports[0]
    assert right.passed
    assert right.numbers["order (oscillator)"] == pytest.approx(2.0, abs=0.05)
    assert right.numbers["stability run"] == pytest.approx(2.0, rel=1e-3)  # leapfrog: ωh < 2
    assert abs(right.numbers["energy"]) < 1e-6  # bounded over 100 periods
    half = variant(tmp_path, "leapfrog.py", "            v = v + 0.5 * h * dv\n            x = x + h * v",
                   "            v = v + h * dv\n            x = x + h * v")
    report = check_file(half).reports[0]
    assert not report["order (oscillator)"].passed and not report.passed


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
    # the integrator's starter (a step that changes nothing) fails its order: see test_testing's CLI run
    for path in ("force/my_force.py", "planet/my_gravity.py"):
        assert not check_file(STARTERS / path).passed, path
