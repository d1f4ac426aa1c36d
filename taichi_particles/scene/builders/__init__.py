"""Mesh builders: shapes turned into particles, springs and triangles as numpy arrays.

cloth.py (grids, `cloth_grid`/`add_cloth` helpers too), rope.py, soft_body.py (lattices
and tetrahedral meshes), obj.py (OBJ surfaces, TetGen), topology.py (edges, boundary
faces). The scene entries `[[cloth]]`, `[[rope]]`, `[[soft_body]]` (scene/meshes.py)
call these builders.
"""
from .cloth import add_cloth, cloth_arrays, cloth_grid
from .obj import load_obj, mesh_tets, tetrahedralize
from .rope import rope_arrays
from .soft_body import lattice_body, tet_body

__all__ = ["add_cloth", "cloth_arrays", "cloth_grid", "lattice_body", "load_obj", "mesh_tets", "rope_arrays",
           "tet_body", "tetrahedralize"]
