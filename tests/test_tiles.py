"""render/tiles.py: labelled tiles in a grid (sweeps' contact sheets, demo comparisons)."""
import numpy as np
import pytest

from taichi_particles.render.tiles import GAP, GAP_COLOR, grid_shape, tile


def test_grid_is_about_square_or_as_asked():
    assert grid_shape(1) == (1, 1)
    assert grid_shape(6) == (2, 3)
    assert grid_shape(10) == (3, 4)
    assert grid_shape(5, columns=5) == (1, 5)
    assert grid_shape(3, columns=8) == (1, 3)


def test_each_image_lands_in_its_cell_and_empty_cells_keep_the_gap_colour():
    h, w = 20, 30
    images = [np.full((h, w, 3), 40 * (k + 1), np.uint8) for k in range(5)]
    sheet = tile(images, columns=3)
    assert sheet.shape == (2 * h + 3 * GAP, 3 * w + 4 * GAP, 3)
    for k in range(5):
        r, c = divmod(k, 3)
        y, x = GAP + r * (h + GAP), GAP + c * (w + GAP)
        assert np.array_equal(sheet[y:y + h, x:x + w], images[k])
    y, x = GAP + h + GAP, GAP + 2 * (w + GAP)  # the sixth cell is empty
    assert np.all(sheet[y:y + h, x:x + w] == GAP_COLOR)


def test_labels_are_drawn_inside_their_own_tile_only():
    h, w = 64, 96
    images = [np.zeros((h, w, 3), np.uint8) for _ in range(2)]
    plain = tile(images, columns=2)
    sheet = tile(images, ["a = 1", ""], columns=2)
    changed = np.any(sheet != plain, axis=2)
    assert changed[GAP:GAP + h, GAP:GAP + w].sum() > 10  # the first tile's label
    assert not changed[:, GAP + w:].any()  # nothing in the second tile or the gaps beside it


def test_mismatched_images_are_refused():
    with pytest.raises(ValueError, match="image 1"):
        tile([np.zeros((4, 4, 3), np.uint8), np.zeros((4, 5, 3), np.uint8)])
    with pytest.raises(ValueError, match="2 labels for 1 images"):
        tile([np.zeros((4, 4, 3), np.uint8)], ["a", "b"])
