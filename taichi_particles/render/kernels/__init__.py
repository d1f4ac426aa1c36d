"""Taichi kernels of the renderers: the visibility buffer and camera math (common.py), the
transparent layer both renderers composite (transparent.py), and the software renderer's
rasteriser (raster.py), shading (shade.py), shadows (shadow.py) and row bands (bands.py)."""
