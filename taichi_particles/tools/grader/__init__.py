"""The checker students and teachers run on their own forces and integrators.

    python -m taichi_particles.tools.grader my_force.py     # exit 0: every check passes, 1: one fails,
                                                       # 2: the file cannot be loaded
                                                       # (each file checked in a process of its own)

or from Python:

    from taichi_particles.tools.grader import check_file, check_force, check_integrator
    report = check_file("my_force.py")      # FileReport: .passed, .reports, .text()
    report = check_force("gravity")          # Report: .passed, .numbers, .checks, .text()
    report = check_integrator("verlet")

In a notebook (docs/assignments/*/*.ipynb), code defined in a cell (cells.py):

    report = check_cell(StiffeningChain)     # prints the checks and PASSED / NOT DONE YET
    report = check_cell(scene_toml)          # the cloth assignment's scene, as TOML text

`python -m taichi_particles.tools.grader scene.toml` grades the cloth assignment instead (cloth_goal.py).

What is checked, and why each number: force_checks.py and integrator_checks.py.
"""
from .cells import check_cell, check_classes, check_toml, verdict
from .force_checks import check_force
from .integrator_checks import check_integrator
from .load import LoadError, load_file
from .report import Check, FileReport, Report


def check_file(path) -> FileReport:
    """Load the file (LoadError if it cannot be loaded) and check every force and integrator it
    registers; a .toml scene file is graded as the cloth assignment (cloth_goal.py)."""
    from ... import runtime
    from ...errors import SceneError

    runtime.init("cpu")
    if str(path).endswith(".toml"):
        from .cloth_goal import check_cloth

        try:
            return FileReport(str(path), [check_cloth(path)])
        except SceneError as err:
            raise LoadError(str(err) if err.file else f"{path}: {err}") from None
    return check_loaded(path, *load_file(path))


def check_loaded(path, forces: dict, integrators: dict) -> FileReport:
    """The FileReport of what `load_file(path)` returned (forces, integrators)."""
    reports = [check_force(cls) for cls in forces.values()] + [check_integrator(cls) for cls in integrators.values()]
    return FileReport(str(path), reports)


__all__ = ["check_file", "check_force", "check_integrator", "load_file", "LoadError", "Check", "Report",
           "FileReport", "check_cell", "check_classes", "check_toml", "verdict"]
