"""Read a scene file (TOML or JSON), apply `--set` overrides, validate it."""
from __future__ import annotations

import json
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from ..errors import SceneError
from .schema import Scene, validated


def read_raw(path: str | Path) -> dict:
    """The file's contents as a dict; malformed files raise SceneError with the line."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise SceneError((), "no such file", file=str(path)) from None
    except OSError as err:
        raise SceneError((), f"cannot read file ({err.strerror})", file=str(path)) from None
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise SceneError((), f"malformed JSON at line {err.lineno}, column {err.colno}: {err.msg}", file=str(path)) from None
    else:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise SceneError((), f"malformed TOML: {err}", file=str(path)) from None
    if not isinstance(data, dict):
        raise SceneError((), "the top level must be a table of sections", file=str(path))
    return data


def parse_value(text: str):
    """A --set value as TOML (numbers, booleans, arrays, quoted strings); else a plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(data: dict, assignment: str) -> None:
    """Apply one `PATH=VALUE` (e.g. `forces.1.kd=0.3`) to the raw scene dict in place."""
    if "=" not in assignment:
        raise SceneError((), f"--set {assignment!r}: expected PATH=VALUE, e.g. simulation.dt=5e-4")
    key_path, text = assignment.split("=", 1)
    keys = [int(k) if k.lstrip("-").isdigit() else k for k in key_path.strip().split(".")]
    node = data
    for depth, key in enumerate(keys):
        last = depth == len(keys) - 1
        where = tuple(keys[: depth + 1])
        if isinstance(node, list):
            if not isinstance(key, int) or not -len(node) <= key < len(node):
                raise SceneError(where, f"--set: no list item {key} (the list has {len(node)} items)")
        elif isinstance(node, dict):
            if isinstance(key, int):
                raise SceneError(where, "--set: expected a key name here, not an index")
            if not last and key not in node:
                node[key] = {}
        else:
            raise SceneError(where, "--set: cannot index into a value")
        if last:
            node[key] = parse_value(text.strip())
        else:
            node = node[key]


def load_scene(path: str | Path, overrides: list[str] = ()) -> Scene:
    """Load, override and validate a scene file. Errors name the file and key path."""
    data = read_raw(path)
    try:
        for assignment in overrides:
            apply_override(data, assignment)
        return validated(Scene, data)
    except SceneError as err:
        err.file = str(path)
        raise
