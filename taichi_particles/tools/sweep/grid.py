"""The sweep's grid: `--grid PATH=V1,V2,...` options, expanded to every combination.

    --grid forces.1.kd=0,0.1,0.5 --grid colliders.0.restitution=0.3,0.9

gives 3 × 2 = 6 combinations, the cartesian product in option order (the last path
varies fastest). A value is read like a `--set` value (TOML: numbers, booleans, arrays
such as [0,-1.6,0], quoted strings); commas inside brackets do not split values.
Every combination is applied to the scene file and validated, so a bad path or value is
a SceneError (one line naming the file and the --grid key, exit status 2) before any run.
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

from ...errors import OptionError, SceneError


@dataclass(frozen=True)
class Axis:
    """One swept path and its values, in the order given."""

    path: str
    values: tuple
    text: tuple
    """the values as written on the command line (for labels and overrides)"""


@dataclass(frozen=True)
class Combination:
    """One grid point: `index` in the product, {path: value} and its `--set` overrides."""

    index: int
    values: dict
    overrides: tuple

    def label(self) -> str:
        """"kd=0.1, restitution=0.9": the last key of each path with its value."""
        return ", ".join(f"{path.split('.')[-1] if not path.split('.')[-1].isdigit() else path}={show(v)}"
                         for path, v in self.values.items())


def show(value) -> str:
    """A value as the manifest and the labels write it: repr for numbers (round-trips bit
    for bit), JSON for lists, the text itself for strings."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value
    return json.dumps(value)


def split_values(text: str) -> list[str]:
    """"0,0.1,[1,2,3]" -> ["0", "0.1", "[1,2,3]"]: commas at bracket depth 0 split."""
    parts, depth, start = [], 0, 0
    for k, ch in enumerate(text):
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:k])
            start = k + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def parse_axis(option: str) -> Axis:
    """One `--grid PATH=V1,V2,...`; a malformed one is an OptionError naming it."""
    from ...scene.loader import parse_value

    where = ("--grid " + option.split("=", 1)[0].strip(),)
    if "=" not in option:
        raise OptionError(where, "expected PATH=V1,V2,..., e.g. --grid forces.1.kd=0,0.1,0.5")
    path, text = (s.strip() for s in option.split("=", 1))
    if not path or "" in path.split("."):
        raise OptionError(where, f"empty key in the path {path!r}")
    texts = split_values(text)
    if any(not t for t in texts):
        raise OptionError(where, f"empty value in {text!r} (values are separated by commas)")
    if len(set(texts)) != len(texts):
        raise OptionError(where, f"a value is given twice in {text!r}")
    return Axis(path, tuple(parse_value(t) for t in texts), tuple(texts))


def parse_grid(options: list[str]) -> list[Axis]:
    """The axes of the `--grid` options, each path once."""
    if not options:
        raise OptionError(("--grid",), "give at least one --grid PATH=V1,V2,...")
    axes = [parse_axis(o) for o in options]
    each_once([a.path for a in axes], "--grid", ": put all its values in one --grid")
    return axes


def each_once(paths: list[str], option: str, advice: str = "") -> None:
    """An OptionError "<option> PATH: is given twice<advice>" for the first path given in two options."""
    for path in paths:
        if paths.count(path) > 1:
            raise OptionError((f"{option} {path}",), "is given twice" + advice)


def expand(axes: list[Axis]) -> list[Combination]:
    """Every combination (cartesian product), index 0, 1, ... with the last axis fastest."""
    combos = []
    for index, picks in enumerate(itertools.product(*(range(len(a.values)) for a in axes))):
        combos.append(Combination(index, {a.path: a.values[k] for a, k in zip(axes, picks)},
                                  tuple(f"{a.path}={a.text[k]}" for a, k in zip(axes, picks))))
    return combos


def validate(scene_path: str | Path, combos: list[Combination], base_overrides=(), option: str = "--grid") -> list:
    """The validated Scene of every combination (the scene file, `--set` overrides, then the
    combination's); a bad path or value is a SceneError naming the file and the `option` key
    (--grid; tune's --param)."""
    from ...scene.loader import load_scene

    scenes = []
    for combo in combos:
        try:
            scenes.append(load_scene(scene_path, [*base_overrides, *combo.overrides]))
        except SceneError as err:
            grid_key = next((p for p in combo.values if err.path and tuple(map(str, err.path))[:len(p.split("."))]
                             == tuple(p.split("."))[:len(err.path)]), None)
            if grid_key is not None:
                err.path = (f"{option} {grid_key}",) + tuple(err.path)[len(grid_key.split(".")):]
            err.message = err.message.replace("--set: ", "")
            raise
    return scenes
