"""Shading that reads: soft ground shadows, supersampling (aa) and motion blur, checked
on pixels against the closed forms of taichi_particles.render.kernels.shadow and base."""
import numpy as np
import pytest

from taichi_particles.render import Camera, SoftwareRenderer, make_renderer
from taichi_particles.render.base import AMBIENT, DIFFUSE, MOTION_BLUR_ALPHA, MOTION_BLUR_SHADE, light_world
from taichi_particles.render.kernels import shadow as SH

W, H = 160, 90
GREY = (0.6, 0.6, 0.6)
BG = (0.1, 0.1, 0.12)
CAM = Camera(position=(0.0, 4.0, 6.0), lookat=(0.0, 0.5, 0.0), fov=45.0)
BALL, R = np.array([[0.0, 1.0, 0.0]]), 0.4


@pytest.fixture(scope="module")
def plain():
    return SoftwareRenderer(W, H)


@pytest.fixture(scope="module")
def shadowed():
    return SoftwareRenderer(W, H, shadows=True)


@pytest.fixture(scope="module")
def aa2():
    return SoftwareRenderer(W, H, aa=2)


def frame(r, cam=CAM, balls=None, mesh=None, ground=True, velocities=None):
    r.begin_frame(cam, background=BG)
    if ground:
        r.ground(0.0, color=GREY, checker=False)
    if mesh is not None:
        r.mesh(*mesh, color=(0.2, 0.5, 0.9))
    if balls is not None:
        r.particles(balls, (0.9, 0.3, 0.2), R, velocities=velocities)
    return r.end_frame().astype(float)


def ground_points(cam):
    """World point (H, W, 3) [m] of the ground y = 0 seen through each pixel centre (NaN: sky)."""
    m = cam.kernel_params(W, H)
    right, up, fwd, eye, (f, cx, cy) = m[0, :3], m[1, :3], m[2, :3], m[3, :3], m[:3, 3]
    ys, xs = np.mgrid[0:H, 0:W] + 0.5
    ray = fwd + ((xs - cx) / f)[..., None] * right + ((cy - ys) / f)[..., None] * up
    t = -eye[1] / ray[..., 1]
    t[t <= 0] = np.nan
    return eye + t[..., None] * ray


def lit_ratio(occlusion):
    """Ground shade with the key light occluded by `occlusion`, over the unshadowed shade."""
    ly = light_world(CAM)[1]
    return (AMBIENT + DIFFUSE * ly * (1 - occlusion)) / (AMBIENT + DIFFUSE * ly)


def test_a_ball_darkens_the_floor_under_it_along_the_light_and_nowhere_else(plain, shadowed):
    off, on = frame(plain, balls=BALL), frame(shadowed, balls=BALL)
    diff = on - off
    assert diff.max() <= 0 and (diff < 0).any()  # only darker
    l = light_world(CAM)
    assert l[1] > 0.3  # the key light is above
    # the shadow's axis meets the ground at q = p - l p_y / l_y; rho = distance of a ground point to it
    q = BALL[0] - l * BALL[0, 1] / l[1]
    d = ground_points(CAM) - q
    rho = np.sqrt(np.maximum((d * d).sum(-1) - (d @ l) ** 2, 0))
    sigma = min(SH.LIGHT_TAN * BALL[0, 1] / l[1], SH.SOFT_MAX * R) + SH.SOFT_MIN * R
    changed = (diff != 0).any(-1)
    footprint = 0.02  # [m]: a pixel of this camera on the floor there, and a texel
    assert np.all(rho[changed] <= R + sigma + footprint)  # nowhere outside the penumbra
    floor = (off == off[-1, 0]).all(-1)  # the flat floor is seen there, not the ball
    core = (rho < R - sigma - footprint) & floor  # inside |r - sigma|: the key light is fully hidden
    assert core.sum() > 20 and changed[core].all()
    expected = off[core] * lit_ratio(SH.MAX_OCCLUSION)
    assert np.abs(on[core] - expected).max() <= 1.5  # uint8 rounding
    ball = ~floor & (off != off[0, 0]).any(-1)  # neither floor nor sky
    assert ball.sum() > 50 and np.array_equal(on[ball], off[ball])  # the ball itself looks the same


def test_a_horizontal_square_casts_its_translated_square(plain, shadowed):
    a, h = 0.5, 1.0  # a square of side 2a at height h
    v = np.array([[-a, h, -a], [a, h, -a], [a, h, a], [-a, h, a]])
    mesh = (v, np.array([[0, 2, 1], [0, 3, 2]]))
    off, on = frame(plain, mesh=mesh), frame(shadowed, mesh=mesh)
    l = light_world(CAM)
    g = ground_points(CAM) + l * h / l[1]  # the point of the square's plane that shades ground point g
    margin = 0.03  # [m]: a texel and a pixel
    inside = (np.abs(g[..., 0]) < a - margin) & (np.abs(g[..., 2]) < a - margin)
    outside = ~((np.abs(g[..., 0]) < a + margin) & (np.abs(g[..., 2]) < a + margin))
    seen_floor = (np.abs(on - off) > 1).any(-1) | (np.abs(off - off[-1, 0]) <= 1).all(-1)  # not the square itself
    shade = inside & seen_floor
    assert shade.sum() > 50
    assert np.abs(on[shade] - off[shade] * lit_ratio(SH.MESH_OCCLUSION)).max() <= 1.5
    assert np.array_equal(on[outside], off[outside])


def test_no_shadows_from_below_the_floor_or_without_a_floor(plain, shadowed):
    below = Camera(position=(0.0, -2.0, 6.0), lookat=(0.0, 0.5, 0.0), fov=45.0)
    assert np.array_equal(frame(shadowed, below, BALL), frame(plain, below, BALL))
    assert np.array_equal(frame(shadowed, balls=BALL, ground=False), frame(plain, balls=BALL, ground=False))


FRONT = Camera(position=(0.0, 0.0, 5.0), lookat=(0.0, 0.0, 0.0), fov=45.0)


def square_at(x_px: float):
    """A quad facing FRONT whose left edge projects to pixel x = x_px (its right one is off screen); lit flat."""
    f, cx = FRONT.focal_px(H), W / 2
    x0 = (x_px - cx) * 5.0 / f
    v = np.array([[x0, -1, 0], [x0 + 6, -1, 0], [x0 + 6, 1, 0], [x0, 1, 0]], float)
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def test_aa2_gives_the_covered_fraction_on_an_edge_and_keeps_flat_colours(plain, aa2):
    k = 60
    mesh = square_at(k + 0.4)  # the edge crosses pixel k at 40%: its centre is covered, 2 of its 4 samples
    hard = frame(plain, FRONT, mesh=mesh, ground=False)
    soft = frame(aa2, FRONT, mesh=mesh, ground=False)
    y = H // 2
    inner, bg = hard[y, k + 5], hard[y, k - 5]
    assert np.array_equal(hard[y, k], inner)  # aa = 1: hard
    assert np.abs(soft[y, k] - (inner + bg) / 2).max() <= 1.0  # aa = 2: half the samples
    band = slice(y - 10, y + 10)  # rows away from the square's top and bottom edges
    assert {tuple(c) for c in hard[band].reshape(-1, 3)} == {tuple(inner), tuple(bg)}
    # flat regions keep their colour; the edge's column is the only one that changes
    changed_cols = np.nonzero((np.abs(soft[band] - hard[band]) > 1).any(-1).any(0))[0]
    assert set(changed_cols) == {k}
    assert np.abs(soft[band, k + 3:].mean((0, 1)) - hard[band, k + 3:].mean((0, 1))).max() < 0.5


def test_motion_blur_spreads_a_moving_ball_behind_it_along_its_velocity():
    s, vx = 0.1, 16.0  # shutter [s], speed [m/s]: a tail 1.6 m long, 4 radii
    f, cy = FRONT.focal_px(H), H / 2
    y_w = (cy - (H // 2 + 0.5)) * 5.0 / f  # the ball's centre on a row of pixel centres
    ball, v = np.array([[1.0, y_w, 0.0]]), np.array([[vx, 0.0, 0.0]])
    r, _ = make_renderer("software", W, H, motion_blur_s=s)
    with r:
        still = frame(r, FRONT, ball, ground=False)
        blurred = frame(r, FRONT, ball, ground=False, velocities=v)
    changed = (np.abs(blurred - still) > 1).any(-1)
    xy, _ = FRONT.project(np.array([ball[0], ball[0] - v[0] * s]), W, H)
    (hx, hy), (tx, _) = xy
    r_px = R * f / 5.0
    ys, xs = np.nonzero(changed)
    assert xs.min() + 0.5 >= tx - r_px - 1 and xs.max() + 0.5 <= hx  # behind the ball, as long as v·s
    assert np.all(np.abs(ys + 0.5 - hy) <= r_px + 1)
    mid = int((hx + tx) / 2)  # on the tail's axis, past the ball: bg (1 - alpha) + alpha colour·shade
    expected = 255 * ((1 - MOTION_BLUR_ALPHA) * np.array(BG)
                      + MOTION_BLUR_ALPHA * MOTION_BLUR_SHADE * np.array([0.9, 0.3, 0.2]))
    assert np.abs(blurred[H // 2, mid] - expected).max() <= 1.5


def test_render_keys_are_validated_and_reach_the_renderer():
    from taichi_particles import SceneError
    from taichi_particles.render.base import shading_options
    from taichi_particles.scene.schema import RenderSpec, validated

    spec = validated(RenderSpec, {"aa": 2, "motion_blur": True, "fps": 25})
    assert shading_options(spec) == dict(shadows=True, aa=2, motion_blur_s=0.02)  # 1 / (2 fps)
    assert shading_options(validated(RenderSpec, {})) == dict(shadows=True, aa=1, motion_blur_s=0.0)
    with pytest.raises(SceneError, match="aa"):
        validated(RenderSpec, {"aa": 5})
    with pytest.raises(ValueError, match="aa must be"):
        SoftwareRenderer(W, H, aa=5)


def arc_mesh(n: int = 12):
    """A curved strip, a third of a cylinder of radius 0.8 m and length 1.2 m along z (vertices (2n, 3)
    [m], triangles (2n − 2, 3)): its interpolated normals turn across every face."""
    th = np.linspace(-1.2, 1.2, n)
    top = np.stack([1.2 + 0.8 * np.sin(th), 0.2 + 0.8 * np.cos(th), np.full(n, -0.8)], 1)
    tris = [[i, i + 1, n + i] for i in range(n - 1)] + [[i + 1, n + i + 1, n + i] for i in range(n - 1)]
    return np.concatenate([top, top + [0.0, 0.0, 1.2]]), np.array(tris)


def test_adaptive_aa_matches_full_supersampling_within_two_levels():
    # the adaptive pass shades a pixel whose 4 samples see one triangle or one floor tile once at its
    # centre: it may differ from the mean of the 4 shaded samples (adaptive=False) only by the
    # shading's variation across one pixel (here the checker's distance fade and the arc's turning
    # normals); balls, edges and tile borders are shaded per sample in both
    full = SoftwareRenderer(W, H, shadows=True, aa=2, adaptive=False)
    fast = SoftwareRenderer(W, H, shadows=True, aa=2)
    balls, radii = np.array([[-1.0, 1.0, 0.0], [-0.3, 0.5, 0.8]]), np.array([0.4, 0.25])
    images = []
    for r in (full, fast):
        r.begin_frame(CAM, background=BG)
        r.ground(0.0, color=GREY, checker=True, tile=0.5)
        r.mesh(*arc_mesh(), color=(0.2, 0.5, 0.9))
        r.particles(balls, (0.9, 0.3, 0.2), radii)
        images.append(r.end_frame().astype(int))
    a, b = images
    assert len({tuple(c) for c in a.reshape(-1, 3)}) > 200  # a scene with many shades: checker, fade, shadows
    d = np.abs(a - b).max(-1)
    assert d.max() <= 2  # ≤ 2/255: measured 1 (7 of 14,400 pixels differ)
    assert (d > 0).mean() < 0.01
