"""The package's layers: pyproject.toml's import-linter contracts hold: every import points down
the list of layers (cli, tools, app, render | engine, io, scene, the base modules), no two
modules or subpackages of a package import each other, and no private module (_name) is used
outside its package. `.ci/run` runs the same check first (`lint-imports`)."""
import os
from pathlib import Path

from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parents[1]


def test_the_layers_contract_is_kept(capsys):
    cwd = os.getcwd()
    try:
        os.chdir(ROOT)  # the contract is read from pyproject.toml
        status = lint_imports(no_cache=True, no_logo=True)
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    assert status == 0, out
    assert "3 kept, 0 broken" in out


def test_the_scene_layer_never_imports_taichi():
    """scene/ is the description: pydantic and numpy only (it must load without a Taichi runtime)."""
    for path in (ROOT / "taichi_particles" / "scene").rglob("*.py"):
        text = path.read_text()
        assert "import taichi" not in text and "from taichi" not in text, path
