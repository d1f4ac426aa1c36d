"""Errors a user can act on: each names the file, the key path and what is wrong; the exit
statuses of the commands; one-line warnings.

    InputError                 bad input (exit status 2): a file, a key in it or an option, and what is wrong
      SceneError               a scene's content: `path` is the key path, e.g. ("forces", 1, "kd")
        ParameterError         a bad `Simulation.set_param` / `set_dt`: `path` is the parameter path
      TrajectoryError          a trajectory file, or an entry stored in it, that cannot be read
      OptionError              a command-line option or argument (--particles, --camera, a demo name)
      OutputPathError          an output path that cannot be written, found before anything runs
    SimulationBlowUp           the watchdog stopped the run (exit status 3)
"""
from __future__ import annotations

import re
import sys
import types
import typing

from pydantic import BaseModel, ValidationError


class _AtKeyPath:
    """A message about the scene key at `path`, e.g. ("forces", 1, "kd"), in `file` if known."""

    def __init__(self, path: tuple | list = (), message: str = "", file: str | None = None):
        if isinstance(path, str) and not message:  # rebuilt from its text alone (pickling, pytest-xdist)
            path, message = (), path
        super().__init__(message)
        self.path = tuple(path)
        self.message = message
        self.file = file

    def where(self) -> str:
        return ".".join(str(p) for p in self.path)

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.where()) if p]
        return ": ".join(parts + [self.message])


BAD_INPUT = 2
"""exit status: bad input (one line naming the file, the key and the problem)"""
BLOW_UP = 3
"""exit status: the numerical watchdog stopped the run (the good frames are kept)"""
OUTPUT_FAULT = 4
"""exit status: an output could not be written (disk full, I/O error)"""


class InputError(_AtKeyPath, Exception):
    """Bad input a user can fix: `file` (a scene, a trajectory, a script), the key `path` in
    it or the option, and what is wrong. The commands print it as one line, exit status 2."""


class SceneError(InputError):
    """Bad scene input. `path` is the key path, e.g. ("forces", 1, "kd")."""


class TrajectoryError(InputError):
    """A trajectory file that cannot be read, or an entry stored in it (`path`: the entry)."""


class OptionError(InputError):
    """A bad command-line option or argument (`path`: the option, e.g. ("--particles",))."""


class OutputPathError(InputError):
    """An output path that cannot be written, found before anything is simulated."""


class SceneWarning(_AtKeyPath, UserWarning):
    """Valid but suspicious scene input (e.g. the same spring twice); the run goes on."""


class ParameterError(SceneError, ValueError):
    """A bad `Simulation.set_param` / `set_dt` call: `path` is the parameter path."""


class SimulationBlowUp(Exception):
    """The watchdog found a non-finite or out-of-bounds particle."""

    def __init__(self, step: int, particle: int, what: str, hint: str):
        super().__init__(f"numerical blow-up at step {step}: particle {particle} {what}; {hint}")
        self.step, self.particle = step, particle


def one_line_warnings(where, fallback):
    """A warnings.showwarning that prints a SceneWarning as `warning: FILE: KEY: message`
    (`where` names the file when the warning does not)."""
    def show(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, SceneWarning):
            return fallback(message, category, filename, lineno, file, line)
        if message.file is None and where is not None:
            message.file = str(where)
        print(f"warning: {message}", file=sys.stderr)
    return show


def _inner(annotation):
    """The model class a field annotation leads to for a key path, if any."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _inner(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(annotation):
            found = _inner(arg)
            if found is not None:
                return found
        return None
    if origin in (list, tuple):
        args = typing.get_args(annotation)
        return _inner(args[0]) if args else None
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    return None


def _clean_loc(root: type[BaseModel], loc: tuple) -> tuple:
    """Drop the union-member tags pydantic puts in locations ("float", "list[float]")."""
    model, kept = root, []
    for key in loc:
        if isinstance(key, int):
            kept.append(key)
        elif model is not None and key in model.model_fields:
            kept.append(key)
            model = _inner(model.model_fields[key].annotation)
        elif model is not None and model.model_config.get("extra") == "forbid":
            kept.append(key)  # an unknown key: keep it, it is the error
            model = None
    return tuple(kept)


def _model_at(root: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    model = root
    for key in loc:
        if isinstance(key, int):
            continue
        if model is None or key not in model.model_fields:
            return None
        model = _inner(model.model_fields[key].annotation)
    return model


def from_validation_error(err: ValidationError, root: type[BaseModel], prefix: tuple = ()) -> SceneError:
    """Turn pydantic's first error into a one-line SceneError with the key path."""
    errors = err.errors()
    first = errors[0]
    loc = _clean_loc(root, tuple(first["loc"]))
    message = first["msg"].removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        parent = _model_at(root, loc[:-1])
        valid = ", ".join(sorted(parent.model_fields)) if parent else ""
        message = f"unknown key (valid keys: {valid})" if valid else "unknown key"
    elif first["type"] == "missing":
        message = "required key is missing"
    elif first["type"] == "finite_number":
        message = f"must be a finite number, got {first.get('input')!r}"
    else:
        match = re.match(r"^(\w+): (.*)$", message)
        if match and _model_at(root, loc) and match.group(1) in _model_at(root, loc).model_fields:
            loc, message = loc + (match.group(1),), match.group(2)
        if "input" in first and first["type"] not in ("value_error", "assertion_error"):
            message += f" (got {first['input']!r})"
    extra = len({_clean_loc(root, tuple(e["loc"])) for e in errors}) - 1
    if extra:
        message += f" (and {extra} more problem{'s' if extra > 1 else ''})"
    return SceneError(prefix + loc, message)
