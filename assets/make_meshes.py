"""Writes the project's own OBJ surfaces in this folder (run: python assets/make_meshes.py).

- icosphere.obj: a unit-radius icosphere (2 subdivisions, 162 vertices, 320 triangles);
- torus.obj: a torus, major radius 1, minor radius 0.4 (24 × 12 sections);
- blob.obj: an icosphere (3 subdivisions) pushed out radially by
  r = 1 + 0.25·sin(3x)·cos(2y) + 0.15·cos(4z), a smooth lumpy body.

Every surface is closed (watertight) and consistently wound, as the soft-body
builder (TetGen) needs. Deterministic: rerunning rewrites identical files.
"""
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent


def blob() -> trimesh.Trimesh:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    v = sphere.vertices
    r = 1 + 0.25 * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1]) + 0.15 * np.cos(4 * v[:, 2])
    return trimesh.Trimesh(v * r[:, None], sphere.faces, process=False)


def meshes() -> dict[str, trimesh.Trimesh]:
    return {"icosphere": trimesh.creation.icosphere(subdivisions=2, radius=1.0),
            "torus": trimesh.creation.torus(major_radius=1.0, minor_radius=0.4, major_sections=24, minor_sections=12),
            "blob": blob()}


def write_obj(mesh: trimesh.Trimesh, path: Path) -> None:
    """A plain OBJ (v and f lines, 1-based), with fixed precision so reruns give the same bytes."""
    lines = [f"# {path.name}: written by assets/make_meshes.py"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    for name, mesh in meshes().items():
        assert mesh.is_watertight and mesh.is_winding_consistent, name
        write_obj(mesh, HERE / f"{name}.obj")
        print(f"{name}.obj: {len(mesh.vertices)} vertices, {len(mesh.faces)} triangles, volume {mesh.volume:.4f}")
