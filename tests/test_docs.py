"""The docs site cannot rot: its code runs, its scenes load, its links resolve, and the
scene-file reference lists every field of the models with its description.

A block preceded by the line `<!-- no-test: REASON -->` is skipped (docs/extending.md)."""
import re
import unicodedata
from pathlib import Path

import numpy as np
import pytest

from taichi_particles import load_scene

ROOT = Path(__file__).parent.parent
DOCS = ROOT / "docs"
PAGES = sorted(p.relative_to(ROOT).as_posix() for p in DOCS.rglob("*.md"))
SKIP = re.compile(r"<!--\s*no-test:\s*\S.*-->")
PLACEHOLDER = "<!-- scene-reference -->"
MINIMAL_SIMULATION = "[simulation]\ndt = 1e-3\nsteps = 1\n\n"


def blocks(text: str, language: str) -> list[tuple[int, str]]:
    """(line number, code) of every fenced block in `language` not marked no-test."""
    found, lines = [], text.split("\n")
    k = 0
    while k < len(lines):
        fence = re.match(r"(\s*)```(\w*)\s*$", lines[k])
        if not fence:
            k += 1
            continue
        end = next(j for j in range(k + 1, len(lines)) if lines[j].strip() == "```")
        before = next((lines[j] for j in range(k - 1, -1, -1) if lines[j].strip()), "")
        if fence.group(2) == language and not SKIP.search(before):
            indent = len(fence.group(1))
            found.append((k + 1, "\n".join(line[indent:] for line in lines[k + 1:end]) + "\n"))
        k = end + 1
    return found


def pages_with(language: str) -> list[str]:
    return [p for p in PAGES + ["README.md"] if blocks((ROOT / p).read_text(), language)]


def python_example(namespace, folder):
    """README.md's quick start and docs/guide/python.md (the README's section before)."""
    traj = namespace["traj"]
    assert len(traj) == 201
    assert np.all(traj.x[:, 0] == 0.0)  # the pinned anchor
    assert (folder / "out" / "spring.npz").exists()


CHECKS = {"README.md": python_example, "docs/guide/python.md": python_example}
"""what a page's blocks must have made, beyond running"""


@pytest.fixture
def own_registries():
    """The name tables as they were before the test: parts a page registers do not outlive it."""
    from taichi_particles import registry

    tables = [registry.FORCES, registry.COLLIDERS, registry.INTEGRATORS, registry.EMITTER_SHAPES]
    saved = [dict(table) for table in tables]
    yield
    for table, before in zip(tables, saved):
        table.clear()
        table.update(before)


@pytest.mark.parametrize("page", pages_with("python"))
def test_python_blocks_run(page, tmp_path, monkeypatch, own_registries):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__docs__"}
    for line, code in blocks((ROOT / page).read_text(), "python"):
        source = tmp_path / f"{Path(page).stem}_line_{line}.py"  # a real file: Taichi reads @ti.func sources
        source.write_text(code)
        exec(compile(code, str(source), "exec"), namespace)
    if page in CHECKS:
        CHECKS[page](namespace, tmp_path)


@pytest.mark.parametrize("page", pages_with("toml"))
def test_toml_blocks_are_valid_scenes(page, tmp_path):
    for line, code in blocks((ROOT / page).read_text(), "toml"):
        path = tmp_path / f"line_{line}.toml"
        path.write_text(code if re.search(r"^\[simulation\]", code, re.M) else MINIMAL_SIMULATION + code)
        scene = load_scene(path)
        assert scene.simulation.dt > 0, f"{page}:{line}"


def test_the_skip_marker_is_recognised():
    text = "<!-- no-test: needs a file -->\n```python\nraise SystemExit\n```\n\n```python\nx = 1\n```\n"
    assert blocks(text, "python") == [(6, "x = 1\n")]


# -- links -------------------------------------------------------------------------------
def slug(heading: str) -> str:
    """Python-Markdown's toc slug (mkdocs' default): ASCII, lower case, words joined by '-'."""
    heading = re.sub(r"\s*\{[^}]*\}\s*$", "", heading)
    text = re.sub(r"[`*]|\[([^\]]*)\]\([^)]*\)", lambda m: m.group(1) or "", heading)
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def without_code(text: str) -> str:
    return re.sub(r"^\s*```.*?^\s*```", "", text, flags=re.S | re.M)


def anchors(path: Path) -> set[str]:
    text = path.read_text()
    if PLACEHOLDER in text:
        import taichi_particles  # noqa: F401  (the registries)
        from taichi_particles.scene.reference import scene_reference

        text = text.replace(PLACEHOLDER, scene_reference())
    text = without_code(text)
    found = {slug(h) for h in re.findall(r"^#{1,6} (.+)$", text, re.M)}
    return found | set(re.findall(r"\{[^}]*#([\w-]+)[^}]*\}", text)) | set(re.findall(r'id="([\w-]+)"', text))


def links(page: str) -> list[str]:
    text = re.sub(r"`[^`\n]*`", "", without_code((ROOT / page).read_text()))
    return re.findall(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)", text)


@pytest.mark.parametrize("page", ["README.md"] + PAGES)
def test_every_relative_link_resolves(page):
    broken = []
    for target in links(page):
        if re.match(r"[a-z]+:", target):
            continue
        path, _, anchor = target.partition("#")
        file = (ROOT / page).parent / path if path else ROOT / page
        if not file.exists():
            broken.append(target)
        elif anchor and file.suffix == ".md" and anchor not in anchors(file):
            broken.append(target)
    assert not broken, f"{page}: broken links {broken}"


def test_the_link_checker_sees_a_broken_link_and_anchor(tmp_path):
    assert links("README.md"), "the README has links to check"
    assert slug("Camera, playback speed, a quiet terminal") == "camera-playback-speed-a-quiet-terminal"
    assert slug("`[[emitters]] shape` { #model-x }") == "emitters-shape"
    assert "the-docs-and-their-tests" in anchors(DOCS / "extending.md")
    assert "no-such-heading" not in anchors(DOCS / "extending.md")


# -- the generated references -------------------------------------------------------------
def sections(markdown: str) -> dict[str, str]:
    """{heading id: text up to the next heading of that level or higher} of the reference."""
    found = {}
    for m in re.finditer(r"^(#{2,4}) .*\{ #([\w-]+) \}$", markdown, re.M):
        rest = markdown[m.end():]
        stop = re.search(rf"^#{{2,{len(m.group(1))}}} ", rest, re.M)
        found[m.group(2)] = rest[:stop.start()] if stop else rest
    return found


def test_the_scene_reference_lists_every_field_with_its_description():
    import taichi_particles  # noqa: F401
    from taichi_particles.registry import COLLIDERS, EMITTER_SHAPES, FORCES
    from taichi_particles.scene.reference import anchor, description, nested_models, scene_models, scene_reference

    text = scene_reference()
    by_id = sections(text)
    models = [model for _, model in scene_models()]
    package = [c for c in [*FORCES.values(), *COLLIDERS.values(), *EMITTER_SHAPES.values()]
               if c.__module__.startswith("taichi_particles.")]
    for cls in package:  # (tests register parts of their own too)
        queue = [cls.Params] if getattr(cls, "Params", None) else []
        while queue:
            model = queue.pop()
            models.append(model)
            queue += [inner for _, inner in nested_models(model)]
    assert len(models) > 40
    for model in models:
        if model.__name__ == "Params":  # a type's own parameters: its section is named by the type
            shapes = [n for n, c in EMITTER_SHAPES.items() if c.Params is model]
            (name,) = shapes or [n for n, c in {**FORCES, **COLLIDERS}.items() if getattr(c, "Params", None) is model]
            part = text.split("## Emitter shapes", 1)[1] if shapes else text.split("## Emitter shapes", 1)[0]
            section = part.split(f"### `{name}`\n", 1)[1].split("\n### ", 1)[0]
        else:
            section = by_id[anchor(model)]
        for field_name, field in model.model_fields.items():
            described = description(model, field_name, field)
            assert described, f"{model.__module__}.{model.__qualname__}.{field_name} has no description"
            row = re.search(rf"^\| `{field_name}` \|.*$", section, re.M)
            assert row, f"{model.__name__}.{field_name} is missing from the reference"
            assert described.replace("|", "\\|") in row.group(0)


def test_every_scene_table_and_every_registered_type_has_a_section():
    import taichi_particles  # noqa: F401
    from taichi_particles.registry import COLLIDERS, EMITTER_SHAPES, FORCES, INTEGRATORS
    from taichi_particles.scene.reference import scene_reference
    from taichi_particles.scene.schema import Scene

    text = scene_reference()
    for name in Scene.model_fields:
        assert f"`[{name}]`" in text or f"`[[{name}]]`" in text
    for name in [*FORCES, *COLLIDERS]:
        assert f"### `{name}`\n" in text
    assert set(EMITTER_SHAPES) >= {"point", "sphere", "disk", "box", "cone"}
    for name in EMITTER_SHAPES:
        assert f"### `{name}`\n" in text.split("## Emitter shapes", 1)[1]
    for name in INTEGRATORS:
        assert f"- `{name}`: " in text
    assert "`drag` | number | `0.1` | ≥ 0 |" not in text  # kd is drag's key, not drag
    assert re.search(r"^\| `kd` \| number \| `0.1` \| ≥ 0 \| drag coefficient \[N·s/m\]", text, re.M)


def test_the_api_page_documents_every_public_name():
    import taichi_particles

    api = (DOCS / "reference" / "api.md").read_text()
    documented = {line.rsplit(".", 1)[1].strip() for line in re.findall(r"^::: (\S+)$", api, re.M)}
    assert set(taichi_particles.__all__) <= documented, set(taichi_particles.__all__) - documented
