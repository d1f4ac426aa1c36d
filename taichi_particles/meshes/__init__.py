"""Mesh builders that turn shapes into particles and springs (cloth grids; ropes and soft bodies later)."""
from .cloth import add_cloth, cloth_grid

__all__ = ["add_cloth", "cloth_grid"]
