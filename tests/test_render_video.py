"""FrameWriter: MP4, GIF and PNG directories read back with the right count and size."""
import imageio.v2 as iio
import numpy as np
import pytest

from taichi_particles.render import Camera, FrameWriter, SoftwareRenderer

W, H = 64, 48


def frames(n=5, w=W, h=H):
    """Distinct frames: a bright square moving right over a dark background."""
    out = []
    for i in range(n):
        f = np.full((h, w, 3), 30, np.uint8)
        f[10:20, 5 + 8 * i:15 + 8 * i] = (250, 200, 20)
        out.append(f)
    return out


def test_mp4_has_frame_count_size_and_content(tmp_path):
    path = tmp_path / "out.mp4"
    with FrameWriter(path, fps=10) as w:
        for f in frames():
            w.write(f)
    assert w.frame_count == len(w) == 5
    reader = iio.get_reader(path)
    try:
        assert reader.count_frames() == 5
        assert tuple(reader.get_meta_data()["size"]) == (W, H)
        last = reader.get_data(4)
    finally:
        reader.close()
    assert last.shape == (H, W, 3)
    assert np.abs(last.astype(int) - frames()[4]).mean() < 10  # lossy, but the same picture


def test_mp4_pads_odd_sizes_to_even(tmp_path):
    path = tmp_path / "odd.mp4"
    with FrameWriter(path) as w:
        for f in frames(3, w=W - 1, h=H - 1):
            w.write(f)
    reader = iio.get_reader(path)
    try:
        assert tuple(reader.get_meta_data()["size"]) == (W, H) and reader.count_frames() == 3
    finally:
        reader.close()


def test_gif_round_trip(tmp_path):
    path = tmp_path / "out.gif"
    with FrameWriter(path, fps=20) as w:
        for f in frames():
            w.write(f)
    back = iio.mimread(path)
    assert len(back) == 5 and back[0].shape[:2] == (H, W)
    assert np.abs(back[2][..., :3].astype(int) - frames()[2]).max() < 20


def test_png_directory_of_rendered_frames(tmp_path):
    out = tmp_path / "frames"
    r = SoftwareRenderer(W, H)
    cam = Camera(position=(0, 0, 3), lookat=(0, 0, 0))
    with FrameWriter(out) as w:
        for i in range(3):
            r.begin_frame(cam)
            r.particles([[0.3 * i - 0.3, 0.0, 0.0]], colors=(1, 0, 0), radii=0.2)
            w.write(r.end_frame())
    names = sorted(p.name for p in out.iterdir())
    assert names == ["frame_00000.png", "frame_00001.png", "frame_00002.png"]
    xs = []
    for name in names:
        img = iio.imread(out / name)
        assert img.shape == (H, W, 3) and img.dtype == np.uint8
        xs.append(np.nonzero(img[..., 0] > 40)[1].mean())
    assert xs[0] < xs[1] < xs[2]  # lossless and in order: the particle moves right


def test_bad_paths_and_frames_fail_loudly(tmp_path):
    with pytest.raises(ValueError, match=r"out\.avi.*\.mp4.*\.gif.*directory"):
        FrameWriter(tmp_path / "out.avi")
    w = FrameWriter(tmp_path / "x.gif")
    w.write(frames(1)[0])
    with pytest.raises(ValueError, match="shape"):
        w.write(np.zeros((H + 2, W, 3), np.uint8))
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        w.write(np.zeros((H, W), np.uint8))
    w.close()
    with pytest.raises(RuntimeError, match="closed"):
        w.write(frames(1)[0])
