"""GGUI renderer (Vulkan, offscreen): orientation, depth, agreement with the software renderer.

Skipped where the subprocess probe cannot open a GGUI window; on Debian/Ubuntu
``apt-get install mesa-vulkan-drivers libvulkan1`` gives a CPU Vulkan it runs on.
"""
import numpy as np
import pytest

from taichi_particles.render import Camera, SoftwareRenderer, make_renderer, probe_info, vulkan_available

W, H = 160, 90
BLACK = (0.0, 0.0, 0.0)
CAM = Camera(position=(0.0, 0.0, 3.0), lookat=(0.0, 0.0, 0.0), fov=45.0)


@pytest.fixture(scope="module")
def gr():
    if not vulkan_available():
        pytest.skip(f"GGUI offscreen rendering unavailable: {probe_info()['reason']} "
                    "(install mesa-vulkan-drivers libvulkan1 for a CPU Vulkan)")
    r, name = make_renderer("ggui", W, H)
    assert name == "ggui"
    yield r
    r.close()


def render(r, cam=CAM, bg=BLACK, **draws):
    r.begin_frame(cam, background=bg)
    for kind, calls in draws.items():
        for args in calls:
            getattr(r, kind)(**args)
    return r.end_frame()


def mask_of(img):
    return img.max(axis=2) > 20


def test_probe_reports_a_device(gr):
    info = probe_info()
    assert info["ok"] and info["raw_shape"] == [64, 48, 4]


def test_red_particle_upper_left_lands_at_projected_position(gr):
    p = np.array([[-0.8, 0.4, 0.0]])
    img = render(gr, particles=[dict(positions=p, colors=(1, 0, 0), radii=0.1)])
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    red = (img[..., 0] > 40) & (img[..., 1] < 30) & (img[..., 2] < 30)
    assert red.sum() > 10
    ys, xs = np.nonzero(red)
    cx, cy = xs.mean() + 0.5, ys.mean() + 0.5
    assert cx < W / 2 and cy < H / 2
    (px, py), = CAM.project(p, W, H)[0]
    assert abs(cx - px) < 1.5 and abs(cy - py) < 1.5
    rp = CAM.pixel_radius(0.1, 3.0, H)  # radius corrected for GGUI's width-based sprite size
    assert red.sum() == pytest.approx(np.pi * rp ** 2, rel=0.25)


def test_nearer_particle_hides_farther_one(gr):
    far = dict(positions=[[0.0, 0.0, -1.0]], colors=(1, 0, 0), radii=0.4)
    near = dict(positions=[[0.0, 0.0, 1.0]], colors=(0, 1, 0), radii=0.1)
    for order in ([far, near], [near, far]):
        c = render(gr, particles=order)[H // 2, W // 2]
        assert c[1] > 100 and c[0] < 30


def test_lines_and_mesh_land_where_projected(gr):
    a, b = np.array([[-1.0, 0.5, 0.0]]), np.array([[1.0, 0.5, 0.0]])
    img = render(gr, lines=[dict(a=a, b=b, color=(1, 1, 0), width_px=1)])
    (xa, ya), (xb, _) = CAM.project(np.r_[a, b], W, H)[0]
    ys, xs = np.nonzero(mask_of(img))
    assert abs(np.median(ys) + 0.5 - ya) <= 1.0 and np.ptp(ys) <= 1
    assert abs(xs.min() - xa) <= 2 and abs(xs.max() + 1 - xb) <= 2

    tri = np.array([[-0.8, -0.5, 0.0], [0.8, -0.5, 0.0], [0.0, 0.6, 0.0]])
    xy, _ = CAM.project(tri, W, H)
    cx, cy = xy.mean(axis=0)
    for t in ([[0, 1, 2]], [[0, 2, 1]]):  # both windings: two-sided
        img = render(gr, mesh=[dict(vertices=tri, triangles=t, color=(0.2, 0.9, 0.3))])
        c = img[int(cy), int(cx)]
        assert c[1] > 100 and c[1] > c[0] and c[1] > c[2]
        ys, xs = np.nonzero(mask_of(img))
        assert xs.min() >= xy[:, 0].min() - 2 and xs.max() <= xy[:, 0].max() + 2
        assert ys.min() >= xy[:, 1].min() - 2 and ys.max() <= xy[:, 1].max() + 2


def test_ggui_and_software_silhouettes_agree(gr):
    rng = np.random.default_rng(3)
    pos = rng.uniform([-1.5, -0.8, -1.0], [1.5, 0.8, 1.0], (40, 3))
    col = rng.uniform(0.4, 1.0, (40, 3))
    rad = rng.uniform(0.05, 0.15, 40)
    tri = np.array([[-1.0, -1.0, -1.5], [1.0, -1.0, -1.5], [0.0, 0.2, -1.5]])
    draws = dict(particles=[dict(positions=pos, colors=col, radii=rad)],
                 lines=[dict(a=[[-1.5, 0.9, 0.0]], b=[[1.5, 0.9, 0.0]], color=(1, 1, 1), width_px=2)],
                 mesh=[dict(vertices=tri, triangles=[[0, 1, 2]], color=(0.8, 0.8, 0.2))])
    sw = SoftwareRenderer(W, H)
    ms, mg = mask_of(render(sw, **draws)), mask_of(render(gr, **draws))
    iou = (ms & mg).sum() / (ms | mg).sum()
    assert iou > 0.8, iou


def test_transparent_particles_blend(gr):
    smoke = dict(positions=[[0, 0, 0]], colors=(0, 0, 0), radii=0.3, blend="alpha", alpha=0.5)
    c = int(render(gr, bg=(1, 1, 1), particles=[smoke])[H // 2, W // 2, 0])
    assert 100 < c < 160


def test_ground_is_drawn_below_the_horizon(gr):
    cam = Camera(position=(0.0, 1.0, 4.0), lookat=(0.0, 0.5, 0.0))
    img = render(gr, cam=cam, bg=(0.0, 0.0, 1.0), ground=[dict(height=0.0, color=(0.8, 0.8, 0.8), tile=0.5)])
    assert (img[0] == [0, 0, 255]).all()
    bottom = img[-5:]
    assert (bottom[..., 0] > 20).all() and len(np.unique(bottom[..., 0])) >= 2  # lit checker tiles


def test_auto_prefers_ggui_only_on_hardware_vulkan(gr):
    r, name = make_renderer("auto", 32, 24)
    r.close()
    info = probe_info()
    assert name == ("software" if info["software_vulkan"] else "ggui")


def test_probe_reports_failures_instead_of_crashing(monkeypatch):
    from taichi_particles.render import probe

    try:
        monkeypatch.setenv("VK_ICD_FILENAMES", "/nonexistent/vulkan_icd.json")  # no Vulkan driver
        info = probe_info(refresh=True)
        assert not info["ok"] and "GGUI probe exited" in info["reason"]
        assert make_renderer("auto", 32, 24)[1] == "software"
        with pytest.raises(RuntimeError, match="GGUI renderer unavailable"):
            make_renderer("ggui", 32, 24)
        hung = probe_info(timeout=0.01, refresh=True)
        assert not hung["ok"] and "hung" in hung["reason"]
    finally:
        probe._cache.clear()  # later callers probe the real set-up again
