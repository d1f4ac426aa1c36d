"""The scene-file reference, as Markdown, from the models themselves (docs/reference/scene.md).

Every table of a scene file is a pydantic model; each row of the reference is one of its
fields: key, type, default, constraints and the field's own `description` (or, for a
force's or collider's parameter model, the attribute docstring under the field). The docs
build calls `scene_reference()` (docs/hooks/scene_reference.py), so the page cannot drift
from the code. Force, collider and integrator names come from the registry tables, which
the engine fills when the package is imported.
"""
from __future__ import annotations

import ast
import inspect
import textwrap
import types
import typing

import annotated_types
from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from ..registry import COLLIDERS, EMITTER_SHAPES, FORCES, INTEGRATORS
from .emitters import ShapeParams
from .schema import Scene, TypedSpec

_PLAIN = {float: "number", int: "integer", bool: "boolean", str: "string", list: "list", dict: "table"}
TYPED_SECTIONS = {"forces": "force-types", "colliders": "collider-types", "emitters shape": "emitter-shapes"}
"""the heading ids of the sections that list each registered force and collider type and emitter shape"""
_BOUNDS = [("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤"),
           ("min_length", "length ≥"), ("max_length", "length ≤")]


def anchor(model: type) -> str:
    """The heading id of a model's section."""
    return "model-" + model.__name__.lower()


def type_name(annotation) -> str:
    """A short, readable name for a field's type: `number`, `[x, y, z]`, `"a" | "b"`, `list of …`."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        return type_name(args[0])
    if origin is typing.Literal:
        return " \\| ".join(f'`"{a}"`' if isinstance(a, str) else f"`{a}`" for a in args)
    if origin in (typing.Union, types.UnionType):
        return " \\| ".join(type_name(a) for a in args if a is not type(None))
    if origin is list:
        return f"list of {type_name(args[0])}" if args else "list"
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {type_name(args[0])}"
        if len(args) == 3 and all(typing.get_args(a)[:1] == (float,) or a is float for a in args):
            return "[x, y, z]"
        return "[" + ", ".join(type_name(a) for a in args) + "]"
    if origin is dict:
        return f"table of {type_name(args[1])}"
    if annotation is ShapeParams:
        return f"[table](#{TYPED_SECTIONS['emitters shape']})"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return f"[table](#{anchor(annotation)})"
    return _PLAIN.get(annotation, getattr(annotation, "__name__", str(annotation)))


def constraints(field) -> str:
    """The field's bounds (`> 0`, `≤ 1`, …), from its own and its type's metadata."""
    found = list(field.metadata)
    stack = [field.annotation]
    while stack:
        t = stack.pop()
        if typing.get_origin(t) is typing.Annotated:
            found += [m for m in typing.get_args(t)[1:]]
            stack.append(typing.get_args(t)[0])
        elif typing.get_origin(t) in (typing.Union, types.UnionType):
            stack += list(typing.get_args(t))
    parts = []
    for m in found:
        items = m.metadata if hasattr(m, "metadata") and not isinstance(m, annotated_types.BaseMetadata) else [m]
        for item in items:
            for name, sign in _BOUNDS:
                value = getattr(item, name, None)
                if isinstance(item, annotated_types.BaseMetadata) and value is not None:
                    part = f"{sign} {value:g}" if isinstance(value, float) else f"{sign} {value}"
                    if part not in parts:
                        parts.append(part)
    return ", ".join(parts)


def default_text(field) -> str:
    """The default as it would be written in TOML, `required`, or `—` (not set)."""
    if field.default_factory is not None:
        value = field.default_factory()
        if isinstance(value, BaseModel):
            return "(a table of defaults)"
        return "`[]`" if value == [] else f"`{value!r}`"
    if field.default is PydanticUndefined:
        return "**required**"
    value = field.default
    if value is None:
        return "—"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, tuple):
        return "`[" + ", ".join(f"{v:g}" if isinstance(v, float) else str(v).lower() for v in value) + "]`"
    return f"`{value:g}`" if isinstance(value, float) else f"`{value}`"


def attribute_docstrings(model: type) -> dict[str, str]:
    """{field: docstring} for the `name: T = ...` lines followed by a string, in `model` and its bases."""
    docs: dict[str, str] = {}
    for cls in reversed(model.__mro__):
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)) or cls is BaseModel:
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for stmt, after in zip(body, body[1:]):
            if (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name) and isinstance(after, ast.Expr)
                    and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str)):
                docs[stmt.target.id] = " ".join(after.value.value.split())
    return docs


def description(model: type, name: str, field) -> str:
    """The field's description, or its attribute docstring; '' when it has neither."""
    return " ".join((field.description or attribute_docstrings(model).get(name, "")).split())


def cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def table(model: type) -> list[str]:
    """The Markdown rows of one model's fields."""
    rows = ["| key | type | default | constraints | description |", "|---|---|---|---|---|"]
    for name, field in model.model_fields.items():
        rows.append(f"| `{name}` | {type_name(field.annotation)} | {default_text(field)} | {cell(constraints(field))} "
                    f"| {cell(description(model, name, field))} |")
    return rows


def nested_models(model: type) -> list[tuple[str, type]]:
    """(field, model) for the models a model's fields hold (tables inside tables), in field order."""
    return [(name, m) for name, field in model.model_fields.items()
            for m in nested_models_of_annotation(field.annotation)]


def scene_models() -> list[tuple[str, type]]:
    """(where it is written, model) for every table of a scene file: top-level first, then the
    tables inside them (`[simulation] box`); forces and colliders have their own sections."""
    heading = {"simulation": "[simulation]", "output": "[output]", "render": "[render]"}
    out, seen = [], {Scene, TypedSpec, ShapeParams}  # ShapeParams: each registered shape's own section
    for name, field in Scene.model_fields.items():
        for model in nested_models_of_annotation(field.annotation):
            if model not in seen:
                out.append((heading.get(name, f"[[{name}]]"), model))
                seen.add(model)
    queue = list(out)
    while queue:
        written, parent = queue.pop(0)
        for name, inner in nested_models(parent):
            if inner not in seen:
                seen.add(inner)
                kind = typing.get_args(inner.model_fields["type"].annotation) if "type" in inner.model_fields else ()
                out.append((f"{written} {name}" + (f' (type = "{kind[0]}")' if len(kind) == 1 else ""), inner))
                queue.append(out[-1])
    return out


def nested_models_of_annotation(annotation) -> list[type]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in typing.get_args(annotation) for m in nested_models_of_annotation(a)]


def first_line(cls: type, module_too: bool = False) -> str:
    """The first paragraph of the class's own docstring (else, with `module_too`, of its module's)."""
    doc = cls.__dict__.get("__doc__") or (module_too and getattr(inspect.getmodule(cls), "__doc__", None)) or ""
    return " ".join(inspect.cleandoc(doc).split("\n\n", 1)[0].split())


def typed_section(title: str, table_name: str, registered: dict[str, type]) -> list[str]:
    """A section per registered force or collider type: its docstring and its Params fields."""
    section = TYPED_SECTIONS[table_name.replace("[", "").replace("]", "")]
    lines = [f"## {title} {{ #{section} }}", "", f'`{table_name}` entries: `type = "NAME"` and the parameters below.', ""]
    for name, cls in sorted(registered.items()):
        lines += [f"### `{name}`", "", first_line(cls, module_too=True), ""]
        params = getattr(cls, "Params", None)
        if params is not None and params.model_fields:
            lines += table(params) + [""]
            queue = [(name, params)]
            while queue:  # tables inside the parameters (lennard_jones' species and pairs)
                where, model = queue.pop(0)
                for key, inner in nested_models(model):
                    if f"#{anchor(inner)} " not in "\n".join(lines):
                        lines += [f"#### `{where}` `{key}` {{ #{anchor(inner)} }}", "", *table(inner), ""]
                        queue.append((f"{where} {key}", inner))
        else:
            lines += ["No parameters.", ""]
    return lines


def scene_reference() -> str:
    """The whole reference page's body (Markdown)."""
    lines = ["## Tables of a scene file", "", "| table | what |", "|---|---|"]
    for name, field in Scene.model_fields.items():
        written = {"simulation": "[simulation]", "output": "[output]", "render": "[render]"}.get(name, f"[[{name}]]")
        (model,) = nested_models_of_annotation(field.annotation)
        target = TYPED_SECTIONS.get(name, anchor(model))
        lines.append(f"| [`{written}`](#{target}) | {cell(description(Scene, name, field))} |")
    lines.append("")
    for written, model in scene_models():
        summary = first_line(model)
        lines += [f"## `{written}` {{ #{anchor(model)} }}", "",
                  f"`{model.__module__}.{model.__name__}`." + (f" {summary}" if summary else ""), ""]
        lines += table(model) + [""]
    integrators = ", ".join(f"`{name}`" for name in sorted(INTEGRATORS))
    lines += ["## Integrators", "", f"`[simulation] integrator =` one of: {integrators}.", ""]
    for name, cls in sorted(INTEGRATORS.items()):
        lines.append(f"- `{name}`: {first_line(cls)}")
    lines.append("")
    lines += typed_section("Force types", "[[forces]]", FORCES)
    lines += typed_section("Collider types", "[[colliders]]", COLLIDERS)
    lines += typed_section("Emitter shapes", "[[emitters]] shape", EMITTER_SHAPES)
    return "\n".join(lines) + "\n"
