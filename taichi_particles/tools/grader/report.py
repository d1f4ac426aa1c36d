"""What the checker found, in a form a student can read and a test can assert on.

A `Check` is one graded measurement: what was measured, the value expected, the tolerance,
and PASS/FAIL. A `Report` is the list of checks for one force or integrator; `.passed` is
True when every check passed, `.numbers` maps each check's name to its measured value.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field


@dataclass
class Check:
    """One graded measurement: name, passed, measured value (a float, or nan when it could not be
    measured), expected (text, e.g. "2 ± 0.3"), what was measured (text), and notes."""

    name: str
    passed: bool
    measured: float
    expected: str
    what: str
    note: str = ""

    def line(self) -> str:
        mark = "PASS" if self.passed else "FAIL"
        value = "n/a" if isinstance(self.measured, float) and math.isnan(self.measured) else f"{self.measured:.6g}"
        text = f"  {mark}  {self.name}: {self.what}: measured {value}, expected {self.expected}"
        return text + (f"\n        {self.note}" if self.note else "")


@dataclass
class Report:
    """The checks of one force or integrator (`kind` "force" or "integrator", `name` as registered)."""

    kind: str
    name: str
    checks: list[Check] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    """lines about checks that do not apply to this force (e.g. momentum for a unary force)"""

    def add(self, name: str, passed: bool, measured: float, expected: str, what: str, note: str = "") -> Check:
        check = Check(name, bool(passed), float(measured), expected, what, note)
        self.checks.append(check)
        return check

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(c.passed for c in self.checks)

    @property
    def numbers(self) -> dict[str, float]:
        """measured value of each check, by name"""
        return {c.name: c.measured for c in self.checks}

    def __getitem__(self, name: str) -> Check:
        return next(c for c in self.checks if c.name == name)

    def text(self) -> str:
        failed = sum(not c.passed for c in self.checks)
        verdict = "all checks pass" if not failed else f"{failed} of {len(self.checks)} checks FAIL"
        lines = [f"{self.kind} {self.name!r}: {verdict}"] + [c.line() for c in self.checks]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


@dataclass
class FileReport:
    """The reports of everything one file registered."""

    path: str
    reports: list[Report]

    @property
    def passed(self) -> bool:
        return bool(self.reports) and all(r.passed for r in self.reports)

    def to_dict(self) -> dict:
        """Plain data (JSON-able: measured values may be nan or inf), as `from_dict` reads it back."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "FileReport":
        reports = [Report(r["kind"], r["name"], [Check(**c) for c in r["checks"]], list(r["notes"]))
                   for r in data["reports"]]
        return cls(str(data["path"]), reports)

    def text(self) -> str:
        body = "\n\n".join(r.text() for r in self.reports)
        verdict = "PASSED" if self.passed else "FAILED"
        return f"{self.path}\n\n{body}\n\n{verdict}"
