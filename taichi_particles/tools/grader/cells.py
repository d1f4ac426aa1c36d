"""The checker for code written in a notebook cell, not a file (docs/assignments/*/*.ipynb).

    report = check_cell(StiffeningChain)          # classes the cell defined and registered
    report = check_cell(scene_toml)               # the cloth assignment: a scene's TOML text

prints every check and a last line saying PASSED or NOT DONE YET, and returns the FileReport
(`.passed`, `.reports`, `.text()`). The classes are checked in this process (the notebook's
kernel), as `check_file` does; `taichi-particles grade FILE` checks a file in a process of its own.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from .report import FileReport

ACCEPTED = ("a force class (@register_force)", "an integrator class (@register_integrator)",
            "a scene's TOML text (the cloth assignment)")


def check_classes(*classes, name: str = "the starter cell") -> FileReport:
    """The FileReport of registered force and integrator classes (`name`: the report's title)."""
    from ... import runtime
    from ...engine.forces import NaryForce, UnaryForce
    from ...engine.integrators import Integrator
    from .force_checks import check_force
    from .integrator_checks import check_integrator

    if not classes:
        raise TypeError(f"check_classes: give the classes to check ({', '.join(ACCEPTED[:2])})")
    runtime.init("cpu")
    reports = []
    for cls in classes:
        if isinstance(cls, type) and issubclass(cls, (UnaryForce, NaryForce)):
            if not getattr(cls, "type_name", None):
                raise TypeError(f"check_classes: {cls.__name__} is not registered: decorate it with "
                                f'@register_force("name")')
            reports.append(check_force(cls))
        elif isinstance(cls, type) and issubclass(cls, Integrator):
            if not isinstance(getattr(cls, "name", None), str):
                raise TypeError(f"check_classes: {cls.__name__} is not registered: decorate it with "
                                f'@register_integrator("name")')
            reports.append(check_integrator(cls))
        else:
            raise TypeError(f"check_classes: cannot check {getattr(cls, '__name__', repr(cls))!r} "
                            f"(accepted: {', '.join(ACCEPTED[:2])})")
    return FileReport(name, reports)


def check_toml(text: str, name: str = "my_cloth.toml") -> FileReport:
    """The cloth assignment's FileReport of a scene given as TOML text (a LoadError for a scene
    that does not load, naming `name` and the key)."""
    from ... import runtime
    from ...errors import SceneError
    from .cloth_goal import check_cloth
    from .load import LoadError

    if not isinstance(text, str):
        raise TypeError(f"check_toml: expected a scene's TOML text (a str), got {type(text).__name__}")
    with tempfile.TemporaryDirectory(prefix="taichi_particles_cell_") as folder:
        path = Path(folder) / name
        path.write_text(text, encoding="utf-8")
        runtime.init("cpu")
        try:
            part = check_cloth(path)
        except SceneError as err:
            raise LoadError(str(err).replace(str(path), name) if err.file else f"{name}: {err}") from None
    part.name = name
    return FileReport(name, [part])


def verdict(report: FileReport) -> str:
    """The last line a checker cell prints: PASSED, or NOT DONE YET with the failing checks' names."""
    if report.passed:
        return "PASSED: every check passes"
    failing = [f"{r.name}: {c.name}" for r in report.reports for c in r.checks if not c.passed]
    total = sum(len(r.checks) for r in report.reports)
    return (f"NOT DONE YET: {len(failing)} of {total} checks FAIL ({', '.join(failing)}); edit the starter cell, "
            "run it again, then run this cell")


def check_cell(*what, name: str | None = None) -> FileReport:
    """Check what a notebook cell defined (classes, or one scene's TOML text), print the report and
    its verdict line, and return the FileReport."""
    from .load import LoadError

    if len(what) == 1 and isinstance(what[0], str):
        try:
            report = check_toml(what[0], name or "my_cloth.toml")
        except LoadError as err:
            print(f"NOT DONE YET: the scene does not load: {err}")
            raise
    else:
        report = check_classes(*what, name=name or "the starter cell")
    print(report.text())
    print()
    print(verdict(report))
    return report
