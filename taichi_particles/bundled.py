"""The scene files bundled with the package (taichi_particles/scenes/*.toml), for `demo`."""
from importlib import resources
from pathlib import Path


def bundled_scene(name: str) -> Path:
    return Path(str(resources.files("taichi_particles") / "scenes" / f"{name}.toml"))


def bundled_scenes() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("taichi_particles").joinpath("scenes").iterdir()
                  if p.name.endswith(".toml"))
