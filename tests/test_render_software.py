"""Software renderer and camera math: pixels land where the camera math says."""
import numpy as np
import pytest

from taichi_particles.render import Camera, SoftwareRenderer, auto_frame, make_renderer
from taichi_particles.tools.bench.render_timing import bench_render

W, H = 160, 90
BLACK = (0.0, 0.0, 0.0)
CAM = Camera(position=(0.0, 0.0, 3.0), lookat=(0.0, 0.0, 0.0), fov=45.0)


@pytest.fixture(scope="module")
def sr():
    return SoftwareRenderer(W, H)


def render(r, cam=CAM, bg=BLACK, **draws):
    r.begin_frame(cam, background=bg)
    for kind, calls in draws.items():
        for args in calls:
            getattr(r, kind)(**args)
    return r.end_frame()


def mask_of(img, rgb_min=None):
    return img.max(axis=2) > 20 if rgb_min is None else np.all(img >= rgb_min, axis=2)


def centroid(mask):
    ys, xs = np.nonzero(mask)
    return xs.mean() + 0.5, ys.mean() + 0.5


# --- camera math --------------------------------------------------------

def test_camera_projects_lookat_to_centre_and_up_left_to_top_left():
    xy, z = CAM.project([[0, 0, 0], [-0.5, 0.3, 0.0]], W, H)
    assert np.allclose(xy[0], [W / 2, H / 2]) and z[0] == pytest.approx(3.0)
    assert xy[1, 0] < W / 2 and xy[1, 1] < H / 2


def test_camera_project_matches_view_projection_matrices():
    p = np.array([[0.3, -0.2, 0.5], [-1.0, 0.7, -2.0]])
    clip = (CAM.projection_matrix(W / H) @ CAM.view_matrix() @ np.c_[p, np.ones(2)].T).T
    ndc = clip[:, :3] / clip[:, 3:]
    px = np.c_[(ndc[:, 0] + 1) * W / 2, (1 - ndc[:, 1]) * H / 2]
    xy, z = CAM.project(p, W, H)
    assert np.allclose(xy, px) and np.allclose(z, clip[:, 3])
    assert np.allclose(CAM.view_matrix() @ [0, 0, 3, 1], [0, 0, 0, 1])


def test_auto_frame_fits_the_cloud_from_above_and_front():
    rng = np.random.default_rng(1)
    pts = rng.uniform([-3, 0, -1], [5, 2, 1], (500, 3))
    cam = auto_frame(pts, aspect=W / H)
    xy, z = cam.project(pts, W, H)
    assert (z > 0).all()
    assert xy[:, 0].min() > 0 and xy[:, 0].max() < W and xy[:, 1].min() > 0 and xy[:, 1].max() < H
    # tight: the cloud spans most of the picture in at least one direction
    assert max(np.ptp(xy[:, 0]) / W, np.ptp(xy[:, 1]) / H) > 0.6
    centre = 0.5 * (pts.min(0) + pts.max(0))
    assert cam.position[1] > centre[1] and cam.position[2] > centre[2]
    assert np.allclose(cam.lookat, centre)
    assert auto_frame(np.zeros((1, 3))).position != (0.0, 0.0, 0.0)  # degenerate clouds still work


# --- particles ----------------------------------------------------------

def test_red_particle_upper_left_lands_at_projected_position(sr):
    p = np.array([[-0.8, 0.4, 0.0]])
    img = render(sr, particles=[dict(positions=p, colors=(1, 0, 0), radii=0.1)])
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    red = (img[..., 0] > 40) & (img[..., 1] < 10) & (img[..., 2] < 10)
    assert red.sum() > 20 and red.sum() == mask_of(img).sum()
    cx, cy = centroid(red)
    assert cx < W / 2 and cy < H / 2
    (px, py), = CAM.project(p, W, H)[0]
    assert abs(cx - px) < 1.0 and abs(cy - py) < 1.0
    # perspective-correct radius: disc area = pi r_px^2
    rp = CAM.pixel_radius(0.1, 3.0, H)
    assert red.sum() == pytest.approx(np.pi * rp ** 2, rel=0.1)


def test_nearer_particle_hides_farther_one_in_any_draw_order(sr):
    far = dict(positions=[[0.0, 0.0, -1.0]], colors=(1, 0, 0), radii=0.4)
    near = dict(positions=[[0.0, 0.0, 1.0]], colors=(0, 1, 0), radii=0.1)
    for order in ([far, near], [near, far]):
        img = render(sr, particles=order)
        c = img[H // 2, W // 2]
        assert c[1] > 100 and c[0] == 0
        assert (img[..., 0] > 40).any()  # the far red disc is larger and shows around the green one


def test_spheres_are_lit_brighter_towards_the_upper_left_light(sr):
    img = render(sr, particles=[dict(positions=[[0, 0, 0]], colors=(1, 1, 1), radii=0.5)])
    rp = int(CAM.pixel_radius(0.5, 3.0, H))
    ul = img[H // 2 - rp // 2, W // 2 - rp // 2, 0]
    lr = img[H // 2 + rp // 2, W // 2 + rp // 2, 0]
    assert ul > lr > 0


def test_additive_particles_brighten_overlaps_without_hiding(sr):
    one = dict(positions=[[0, 0, 0]], colors=(0.4, 0.2, 0.05), radii=0.2, blend="additive", alpha=1.0)
    two = dict(one, positions=[[0, 0, 0], [0.02, 0, 0.5]])
    a = render(sr, particles=[one])[H // 2, W // 2].astype(int)
    b = render(sr, particles=[two])[H // 2, W // 2].astype(int)
    assert a[0] > 50 and b[0] > a[0] + 50 and b[1] > a[1]
    # additive particles behind an opaque one are hidden (depth test), no depth write otherwise
    wall = dict(positions=[[0, 0, 1.0]], colors=(0, 0, 1), radii=0.3)
    c = render(sr, particles=[one, wall])[H // 2, W // 2]
    assert c[0] == 0 and c[2] > 100


def test_alpha_particles_composite_over_background(sr):
    smoke = dict(positions=[[0, 0, 0]], colors=(0, 0, 0), radii=0.3, blend="alpha", alpha=0.5)
    c1 = int(render(sr, bg=(1, 1, 1), particles=[smoke])[H // 2, W // 2, 0])
    smoke2 = dict(smoke, positions=[[0, 0, 0], [0, 0, 0.2]])
    c2 = int(render(sr, bg=(1, 1, 1), particles=[smoke2])[H // 2, W // 2, 0])
    assert 110 < c1 < 145  # ~ (1 - 0.5) * 255 at the disc centre
    assert 50 < c2 < 80  # two layers: transmittance 0.25
    assert render(sr, bg=(1, 1, 1), particles=[smoke])[0, 0, 0] == 255


def test_buffers_grow_and_old_particles_do_not_linger(sr):
    rng = np.random.default_rng(0)
    many = rng.uniform(-1, 1, (5000, 3))
    img = render(sr, particles=[dict(positions=many, colors=(1, 1, 1), radii=0.01)])
    assert mask_of(img).mean() > 0.2
    img = render(sr, particles=[dict(positions=[[0, 0, 0]], colors=(1, 1, 1), radii=0.05)])
    assert mask_of(img).sum() < 40


def test_float32_float64_and_per_particle_attributes_agree(sr):
    rng = np.random.default_rng(2)
    p = rng.uniform(-1, 1, (50, 3))
    col = rng.uniform(0, 1, (50, 3))
    rad = rng.uniform(0.02, 0.08, 50)
    a = render(sr, particles=[dict(positions=p, colors=col, radii=rad)])
    b = render(sr, particles=[dict(positions=p.astype(np.float32), colors=col.astype(np.float32),
                                   radii=rad.astype(np.float32))])
    assert np.abs(a.astype(int) - b).max() <= 1


# --- lines, meshes, ground ----------------------------------------------

def test_line_pixels_follow_the_projected_segment(sr):
    a, b = np.array([[-1.0, 0.5, 0.0]]), np.array([[1.0, 0.5, 0.0]])
    img = render(sr, lines=[dict(a=a, b=b, color=(1, 1, 0), width_px=1)])
    m = mask_of(img)
    (xa, ya), (xb, _) = CAM.project(np.r_[a, b], W, H)[0]
    rows = np.unique(np.nonzero(m)[0])
    assert len(rows) == 1 and abs(rows[0] + 0.5 - ya) <= 1.0
    cols = np.nonzero(m[rows[0]])[0]
    assert abs(cols.min() - xa) <= 1.5 and abs(cols.max() + 1 - xb) <= 1.5
    assert (img[m] == [255, 255, 0]).all()
    img3 = render(sr, lines=[dict(a=a, b=b, color=(1, 1, 0), width_px=3)])
    assert len(np.unique(np.nonzero(mask_of(img3))[0])) == 3


def test_lines_are_hidden_behind_particles(sr):
    img = render(sr, particles=[dict(positions=[[0, 0, 0.5]], colors=(0, 0, 1), radii=0.2)],
                 lines=[dict(a=[[-1, 0, 0]], b=[[1, 0, 0]], color=(1, 1, 0))])
    assert img[H // 2, W // 2, 2] > 100 and img[H // 2, W // 2, 0] == 0
    assert (img[:, 45:55, 0] > 200).any()  # the line is visible away from the sphere


TRI = np.array([[-0.8, -0.5, 0.0], [0.8, -0.5, 0.0], [0.0, 0.6, 0.0]])


def test_mesh_covers_its_projected_triangle_and_is_two_sided(sr):
    imgs = [render(sr, mesh=[dict(vertices=TRI, triangles=t, color=(0.2, 0.9, 0.3))])
            for t in ([[0, 1, 2]], [[0, 2, 1]])]
    xy, _ = CAM.project(TRI, W, H)
    cx, cy = xy.mean(axis=0)
    for img in imgs:
        c = img[int(cy), int(cx)]
        assert c[1] > 100 and c[1] > c[0] and c[1] > c[2]
        m = mask_of(img)
        (ux, uy), (vx, vy) = xy[1] - xy[0], xy[2] - xy[0]
        assert abs(m.sum() - 0.5 * abs(ux * vy - uy * vx)) < 0.1 * m.sum()
        ys, xs = np.nonzero(m)
        assert xs.min() >= int(xy[:, 0].min()) - 1 and xs.max() <= xy[:, 0].max() + 1
    assert np.array_equal(imgs[0], imgs[1])  # back face lit like the front


def test_mesh_per_vertex_colour_interpolates(sr):
    cols = np.eye(3)
    img = render(sr, mesh=[dict(vertices=TRI, triangles=[[0, 1, 2]], color=cols)])
    xy, _ = CAM.project(TRI, W, H)
    for k in range(3):  # near each corner, that corner's channel dominates
        p = 0.8 * xy[k] + 0.2 * xy.mean(axis=0)
        c = img[int(p[1]), int(p[0])]
        assert c.argmax() == k


def test_ground_plane_with_depth(sr):
    cam = Camera(position=(0.0, 1.0, 4.0), lookat=(0.0, 0.5, 0.0))
    bg = (0.0, 0.0, 1.0)
    img = render(sr, cam=cam, bg=bg, ground=[dict(height=0.0, color=(0.8, 0.8, 0.8), tile=0.5)])
    assert (img[0] == [0, 0, 255]).all()  # sky above the horizon
    bottom = img[-5:]
    assert (bottom[..., 2] < 255).all() and (bottom[..., 0] > 20).all()
    assert len(np.unique(bottom[..., 0])) >= 2  # checker tiles
    # a sphere resting on the ground hides it; a sphere below the ground is hidden by it
    ball = dict(positions=[[0.0, 0.3, 0.0]], colors=(1, 0, 0), radii=0.3)
    buried = dict(positions=[[0.0, -1.0, 2.5]], colors=(0, 1, 0), radii=0.3)
    img2 = render(sr, cam=cam, bg=bg, ground=[dict(height=0.0)], particles=[ball, buried])
    (bx, by), = cam.project(ball["positions"], W, H)[0]
    assert img2[int(by), int(bx), 0] > 100
    assert not ((img2[..., 1] > 100) & (img2[..., 0] < 50)).any()


# --- errors, factory, bench ---------------------------------------------

def test_bad_inputs_fail_loudly(sr):
    with pytest.raises(RuntimeError):
        sr.particles(np.zeros((1, 3)))
    sr.begin_frame(CAM)
    with pytest.raises(ValueError, match=r"positions must have shape \(N, 3\)"):
        sr.particles(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="colors"):
        sr.particles(np.zeros((4, 3)), colors=np.ones((3, 3)))
    with pytest.raises(ValueError, match="blend"):
        sr.particles(np.zeros((4, 3)), blend="screen")
    with pytest.raises(ValueError, match="triangle indices"):
        sr.mesh(TRI, [[0, 1, 3]])
    assert sr.end_frame().shape == (H, W, 3)
    with pytest.raises(ValueError, match="kind"):
        make_renderer("opengl", W, H)


def test_make_renderer_software_and_bench_rows():
    r, name = make_renderer("software", 64, 48)
    assert name == "software" and isinstance(r, SoftwareRenderer)
    rows = bench_render(sizes=(200,), width=64, height=48, renderers=("software",), repeats=2)
    assert len(rows) == 1 and rows[0]["status"] == "ok" and rows[0]["median_ms"] > 0 and rows[0]["frames"] == 2


# --- visibility paths, buffer growth inside a frame, abandoned frames ----

def mixed_scene(r, rng_seed=4):
    rng = np.random.default_rng(rng_seed)
    cam = Camera(position=(0.5, 1.2, 4.0), lookat=(0.0, 0.3, 0.0))
    r.begin_frame(cam, background=(0.1, 0.1, 0.2))
    r.ground(height=-0.5, tile=0.4)
    r.particles(rng.uniform(-1, 1, (300, 3)), rng.uniform(0.2, 1, (300, 3)), rng.uniform(0.02, 0.1, 300))
    r.mesh(TRI + [0, 0, -0.3], [[0, 1, 2]], color=(0.2, 0.4, 0.9))
    r.lines(rng.uniform(-1, 1, (20, 3)), rng.uniform(-1, 1, (20, 3)), color=(1, 1, 0), width_px=2)
    r.particles(rng.normal(0, 0.3, (100, 3)), (1.0, 0.5, 0.1), 0.1, blend="additive", alpha=0.3)
    r.particles(rng.normal(0, 0.3, (100, 3)) + [0.6, 0.6, 0], (0.5, 0.5, 0.5), 0.15, blend="alpha", alpha=0.3)
    return r.end_frame()


def test_two_pass_visibility_matches_packed():
    """The 32-bit path (archs without 64-bit atomics) draws the same picture as the packed one."""
    packed = mixed_scene(SoftwareRenderer(W, H, visibility="packed"))
    two = mixed_scene(SoftwareRenderer(W, H, visibility="two_pass"))
    diff = np.abs(packed.astype(int) - two).max(axis=2)
    assert (diff > 2).mean() < 0.002, (diff > 2).sum()


def test_buffers_outgrown_mid_frame_keep_earlier_draws(sr):
    rng = np.random.default_rng(5)
    left = rng.uniform([-1.6, -0.6, -0.5], [-0.6, 0.6, 0.5], (800, 3))
    right = rng.uniform([0.6, -0.6, -0.5], [1.6, 0.6, 0.5], (3000, 3))
    img = render(sr, particles=[dict(positions=left, colors=(1, 0, 0), radii=0.02),
                                dict(positions=right, colors=(0, 1, 0), radii=0.02)])
    assert (img[:, : W // 3, 0] > 40).mean() > 0.1 and (img[:, -W // 3:, 1] > 40).mean() > 0.1
    assert (img[:, : W // 3, 1] < 5).all()


def test_abandoned_frame_leaves_nothing_behind(sr):
    sr.begin_frame(CAM)
    sr.particles([[0, 0, 0]], colors=(1, 1, 1), radii=0.5)
    sr.particles([[0, 0, 0]], colors=(1, 1, 1), radii=0.5, blend="additive")
    sr.begin_frame(CAM, background=BLACK)  # no end_frame for the first one
    assert sr.end_frame().max() == 0


def overlapping_balls(r, cam):
    """A frame of heavily overlapping, intersecting balls (~100 deep; 3–11 px radii, a few big ones
    reaching past the screen's edge or the near plane) drawn in two calls, over a floor, with a mesh
    and lines."""
    rng = np.random.default_rng(11)
    r.begin_frame(cam, background=(0.1, 0.1, 0.12))
    r.ground(-1.2, tile=0.5)
    r.mesh(np.array([[-1.0, -0.8, -0.3], [1.0, -0.8, -0.3], [0.0, 0.9, 0.2]]), np.array([[0, 1, 2]]), (0.2, 0.5, 0.9))
    r.particles(rng.uniform(-0.8, 0.8, (1500, 3)), rng.uniform(0.2, 1, (1500, 3)), rng.uniform(0.12, 0.35, 1500))
    big = np.array([[0.0, 0.0, 2.5], [-1.6, 0.4, 0.0], [0.3, -0.2, 0.4], [1.9, 1.0, -0.5]])
    r.particles(big, (0.9, 0.8, 0.3), np.array([0.6, 0.5, 0.3, 0.4]))
    r.lines(rng.uniform(-1, 1, (50, 3)), rng.uniform(-1, 1, (50, 3)), (1.0, 1.0, 1.0))
    return r.end_frame()


@pytest.mark.parametrize("aa", [1, 2])
def test_banded_splat_changes_no_pixel(aa):
    """The banded splat draws bands of sample rows, one thread each, without atomics: the picture
    is the atomic splat's, bit for bit (a minimum does not depend on the order), also in a frame
    after one seen from elsewhere (nothing lingers)."""
    cam = Camera(position=(0.0, 0.3, 3.2), lookat=(0.0, 0.0, 0.0), fov=50.0)
    banded = SoftwareRenderer(W, H, visibility="packed", shadows=True, aa=aa)
    overlapping_balls(banded, Camera(position=(1.5, 0.3, 2.5), lookat=(0.3, 0.0, 0.0)))
    image = overlapping_balls(banded, cam)
    assert banded.splat_path == "bands"
    atomic = SoftwareRenderer(W, H, visibility="packed", shadows=True, aa=aa, bands=False)
    reference = overlapping_balls(atomic, cam)
    assert atomic.splat_path == "atomic"
    assert len({tuple(c) for c in image.reshape(-1, 3)}) > 300  # many balls and shades on screen
    assert np.array_equal(image, reference)
    two_pass = overlapping_balls(SoftwareRenderer(W, H, visibility="two_pass", shadows=True, aa=aa), cam)
    assert np.mean(np.any(two_pass != reference, axis=2)) < 0.01  # (ties of depth may resolve apart)


def test_banded_splat_puts_taichis_loop_settings_back():
    """The band loops are compiled under runtime.TASK_LOOP_CONFIG (one band per task: Taichi's CPU
    default gives a thread at least 512 iterations, so the bands would all run on one thread);
    Taichi's settings are restored after every call, for the kernels compiled next."""
    import taichi as ti

    r = SoftwareRenderer(W, H, aa=2)
    r.begin_frame(CAM, background=BLACK)
    r.particles(np.zeros((3, 3)), colors=(1, 1, 1), radii=0.2)
    r.end_frame()
    assert r.splat_path == "bands"
    config = ti.lang.impl.current_cfg()
    assert (config.make_cpu_multithreading_loop, config.cpu_block_dim_adaptive,
            config.default_cpu_block_dim) == (True, True, 32)


def test_banded_shadow_map_equals_the_atomic_one():
    """The shadow map splatted by bands of texel rows without atomics holds the atomic splat's
    optical depths up to the order of the sums (float32 rounding), for balls big and small."""
    rng = np.random.default_rng(5)
    pos = np.concatenate([rng.uniform(-1, 1, (3000, 3)), [[0.0, 0.5, 0.0], [0.5, -0.9, 0.2]]]).astype(np.float32)
    rad = np.concatenate([rng.uniform(0.003, 0.05, 3000), [0.4, 0.1]]).astype(np.float32)
    maps = []
    for bands in (True, False):
        r = SoftwareRenderer(W, H, shadows=True, bands=bands)
        r.begin_frame(Camera(position=(0.0, 1.5, 4.0), lookat=(0.0, -0.5, 0.0)), background=BLACK)
        r.ground(-1.0)
        r.particles(pos, colors=(1, 1, 1), radii=rad)
        r.end_frame()
        maps.append(r._shadow.tau.to_numpy())
    banded, atomic = maps
    assert banded.max() > 1.0 and (banded > 0).sum() > 10_000  # deep and wide shadows
    assert np.allclose(banded, atomic, rtol=1e-5, atol=1e-6)
