"""Side-by-side pictures: several frames laid out as labelled tiles in one grid.

    sheet = tile([frame_a, frame_b, frame_c], ["kd = 0", "kd = 0.1", "kd = 0.5"])

Used by sweeps' contact sheets and by demos that compare runs (integrators, seeds).
"""
from __future__ import annotations

import math

import numpy as np

GAP = 4
"""pixels between tiles (and around the grid)"""
GAP_COLOR = (18, 18, 22)
LABEL_COLOR = (235, 235, 235)
LABEL_SHADOW = (0, 0, 0)


def grid_shape(count: int, columns: int | None = None) -> tuple[int, int]:
    """(rows, columns) of a grid for `count` tiles: `columns` if given, else about square
    (columns = ⌈√count⌉, rows = ⌈count / columns⌉)."""
    if count < 1:
        raise ValueError("tile() needs at least one image")
    cols = columns or math.ceil(math.sqrt(count))
    if cols < 1:
        raise ValueError(f"columns must be ≥ 1, got {cols}")
    cols = min(cols, count)
    return math.ceil(count / cols), cols


def tile(images, labels=None, columns: int | None = None, gap: int = GAP) -> np.ndarray:
    """One (H', W', 3) uint8 picture of `images` (a list of (H, W, 3) uint8 arrays, all the
    same shape) in a grid, row by row, each with its label (a list of str, or None) written
    in its top-left corner. Empty cells of the last row stay the gap colour."""
    images = [np.asarray(image) for image in images]
    rows, cols = grid_shape(len(images), columns)
    h, w = images[0].shape[:2]
    for k, image in enumerate(images):
        if image.shape != (h, w, 3) or image.dtype != np.uint8:
            raise ValueError(f"tile(): image {k} is {image.shape} {image.dtype}, expected ({h}, {w}, 3) uint8")
    if labels is not None and len(labels) != len(images):
        raise ValueError(f"tile(): {len(labels)} labels for {len(images)} images")
    sheet = np.empty((rows * h + (rows + 1) * gap, cols * w + (cols + 1) * gap, 3), np.uint8)
    sheet[:] = GAP_COLOR
    for k, image in enumerate(images):
        r, c = divmod(k, cols)
        y, x = gap + r * (h + gap), gap + c * (w + gap)
        sheet[y:y + h, x:x + w] = image
    if labels:
        sheet = _label(sheet, labels, rows, cols, h, w, gap)
    return sheet


def _label(sheet: np.ndarray, labels, rows: int, cols: int, h: int, w: int, gap: int) -> np.ndarray:
    """Write each label in its tile's top-left corner (white on a dark shadow, readable on any
    background), in matplotlib's DejaVu font at a size that scales with the tile."""
    from PIL import Image, ImageDraw

    from .overlays import font

    pil = Image.fromarray(sheet)
    draw = ImageDraw.Draw(pil)
    face = font(max(10, min(h, w) // 16))
    margin = max(4, min(h, w) // 50)
    for k, text in enumerate(labels):
        r, c = divmod(k, cols)
        x, y = gap + c * (w + gap) + margin, gap + r * (h + gap) + margin
        draw.text((x + 1, y + 1), str(text), fill=LABEL_SHADOW, font=face)
        draw.text((x, y), str(text), fill=LABEL_COLOR, font=face)
    return np.asarray(pil)
