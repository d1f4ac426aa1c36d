"""Load a student's file (one module outside the package) and find what it registered.

The file runs as a module with a unique name, so loading it twice (or two files that
use the same registered name) works: the later class replaces the earlier one. A name
that one of taichi_particles' own forces or integrators uses is refused (LoadError):
replacing `gravity` for the whole process would silently change every other scene.
"""
from __future__ import annotations

import itertools
import linecache
import sys
import types
from pathlib import Path

from ...engine.forces import FORCES
from ...engine.integrators import INTEGRATORS

_serial = itertools.count()


class LoadError(Exception):
    """A file that cannot be checked: missing, a syntax or import error, or nothing registered."""


def _package_owned(cls) -> bool:
    return getattr(cls, "__module__", "").startswith("taichi_particles.")


def load_file(path) -> tuple[dict[str, type], dict[str, type]]:
    """Run the file at `path`; returns (forces, integrators) it registered, each {name: class}.
    Raises LoadError with a one-line message naming the file."""
    path = Path(path)
    linecache.checkcache(str(path))  # Taichi reads @ti.func sources through linecache
    if path.is_dir():
        raise LoadError(f"{path}: is a folder, not a .py file")
    if not path.is_file():
        raise LoadError(f"{path}: no such file")
    if path.suffix != ".py":
        raise LoadError(f"{path}: not a .py file (a force or an integrator) nor a .toml scene (the cloth assignment)")
    module_name = f"taichi_particles_user_{path.stem.replace('-', '_')}_{next(_serial)}"
    before = {"force": dict(FORCES), "integrator": dict(INTEGRATORS)}
    module = types.ModuleType(module_name)
    module.__file__ = str(path)
    sys.modules[module_name] = module  # dataclasses, pydantic and Taichi look classes up by module
    try:
        # compiled from the text on disk, never from a cached .pyc (an edit within the same second
        # as the last check would otherwise be missed)
        exec(compile(path.read_text(encoding="utf-8"), str(path), "exec", dont_inherit=True), module.__dict__)
    except SyntaxError as err:
        if err.lineno is None:  # a TaichiSyntaxError raised by a decorator at import time
            raise LoadError(f"{path}{_user_line(err, path)}: {type(err).__name__}: {err}") from None
        raise LoadError(f"{path}: syntax error at line {err.lineno}: {err.msg}") from None
    except UnicodeDecodeError as err:
        raise LoadError(f"{path}: not a UTF-8 text file ({err.reason})") from None
    except SystemExit as err:  # the file may define and register, not end the checker
        raise LoadError(f"{path}: called sys.exit({err.code!r}) while loading; a checked file only defines and "
                        "registers its classes") from None
    except Exception as err:  # an import error, a NameError at import time, a bad decorator...
        line = _user_line(err, path)
        raise LoadError(f"{path}{line}: {type(err).__name__}: {err}") from None
    found = {}
    for kind, table in (("force", FORCES), ("integrator", INTEGRATORS)):
        found[kind] = {}
        for name, cls in list(table.items()):
            if getattr(cls, "__module__", None) != module_name:
                continue
            old = before[kind].get(name)
            if old is not None and old is not cls and _package_owned(old):
                table[name] = old  # put the package's own class back
                raise LoadError(f"{path}: registers {kind} {name!r}, a name taichi_particles already uses "
                                f"({old.__module__}.{old.__qualname__}); choose another name")
            found[kind][name] = cls
    if not found["force"] and not found["integrator"]:
        raise LoadError(f"{path}: registers no force (@register_force(\"name\")) and no integrator "
                        f"(@register_integrator(\"name\"))")
    return found["force"], found["integrator"]


def _user_line(err: BaseException, path: Path) -> str:
    """", line N" of the deepest frame of the traceback inside the user's file, or ""."""
    tb, line = err.__traceback__, ""
    while tb is not None:
        if Path(tb.tb_frame.f_code.co_filename).resolve() == path.resolve():
            line = f", line {tb.tb_lineno}"
        tb = tb.tb_next
    return line
