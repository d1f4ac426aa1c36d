"""Mesh rendering: two-sided colours, smooth (Phong) shading, depth against particles, and
GGUI agreeing with the software renderer.  Expected shades are the shared lighting formula
colour · (AMBIENT + DIFFUSE · max(0, n · l)) evaluated here in numpy."""
import numpy as np
import pytest

from taichi_particles.render import Camera, SoftwareRenderer, make_renderer, probe_info, vulkan_available
from taichi_particles.render.base import AMBIENT, DIFFUSE, light_world

W, H = 160, 90
BLACK = (0.0, 0.0, 0.0)
CAM = Camera(position=(0.0, 0.0, 3.0), lookat=(0.0, 0.0, 0.0), fov=45.0)
FRONT, BACK = (0.9, 0.2, 0.2), (0.2, 0.3, 0.9)
QUAD = np.array([[-1.0, -0.6, 0.0], [1.0, -0.6, 0.0], [1.0, 0.6, 0.0], [-1.0, 0.6, 0.0]])
FACING = np.array([[0, 1, 2], [0, 2, 3]])  # counter-clockwise seen from +z: the front faces the camera
TURNED = FACING[:, ::-1].copy()  # the same quad, its back towards the camera


@pytest.fixture(scope="module")
def sr():
    return SoftwareRenderer(W, H)


def render(r, cam=CAM, **draws):
    r.begin_frame(cam, background=BLACK)
    for kind, calls in draws.items():
        for args in calls:
            getattr(r, kind)(**args)
    return r.end_frame()


def shade(color, normal, cam=CAM):
    """uint8 RGB of the shared Lambert model for a unit normal (3,)."""
    f = AMBIENT + DIFFUSE * max(0.0, float(np.dot(normal, light_world(cam))))
    return np.round(np.clip(np.asarray(color) * f, 0, 1) * 255).astype(int)


def quad_interior(cam=CAM):
    """Pixel mask well inside the projected quad (3 px margin)."""
    xy, _ = cam.project(QUAD, W, H)
    ys, xs = np.mgrid[0:H, 0:W] + 0.5
    return ((xs > xy[:, 0].min() + 3) & (xs < xy[:, 0].max() - 3)
            & (ys > xy[:, 1].min() + 3) & (ys < xy[:, 1].max() - 3))


def test_quad_shows_front_colour_from_the_front_and_back_colour_from_behind(sr):
    inside = quad_interior()
    expect = shade(FRONT, [0, 0, 1]), shade(BACK, [0, 0, 1])  # each side lit with the normal facing the eye
    for tris, want in zip((FACING, TURNED), expect):
        img = render(sr, mesh=[dict(vertices=QUAD, triangles=tris, color=FRONT, back_color=BACK)])
        assert np.abs(img[inside].astype(int) - want).max() <= 1
    # seen from behind (camera at -z), the facing quad shows its back colour
    behind = Camera(position=(0.0, 0.0, -3.0), lookat=(0.0, 0.0, 0.0), fov=45.0)
    img = render(sr, cam=behind, mesh=[dict(vertices=QUAD, triangles=FACING, color=FRONT, back_color=BACK)])
    assert np.abs(img[quad_interior(behind)].astype(int) - shade(BACK, [0, 0, -1], behind)).max() <= 1


def test_back_colour_per_triangle_and_front_colour_on_both_sides_by_default(sr):
    per_tri = np.array([[0.0, 0.8, 0.0], [0.8, 0.8, 0.0]])
    img = render(sr, mesh=[dict(vertices=QUAD, triangles=TURNED, color=FRONT, back_color=per_tri)])
    xy, _ = CAM.project(QUAD, W, H)
    for k, corners in enumerate(([0, 1, 2], [0, 2, 3])):  # TURNED[k] is triangle k reversed
        x, y = xy[corners].mean(axis=0)
        assert np.abs(img[int(y), int(x)].astype(int) - shade(per_tri[k], [0, 0, 1])).max() <= 1
    plain = render(sr, mesh=[dict(vertices=QUAD, triangles=TURNED, color=FRONT)])
    assert np.abs(plain[quad_interior()].astype(int) - shade(FRONT, [0, 0, 1])).max() <= 1


def grid(n=8, spacing=0.15):
    """An n x n vertex grid in z = 0 centred on the origin, two triangles per cell (front +z)."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    verts = np.stack([(i - (n - 1) / 2) * spacing, ((n - 1) / 2 - j) * spacing, 0.0 * i], -1).reshape(-1, 3)
    a = (i[:-1, :-1] * n + j[:-1, :-1]).ravel()
    return verts, np.concatenate([np.stack([a, a + 1, a + n + 1], 1), np.stack([a, a + n + 1, a + n], 1)])


def test_shared_edges_leave_no_cracks():
    """Pixel centres exactly on the grid's diagonals (this symmetric view has many) belong to
    one of the two triangles: every edge function is evaluated in one vertex order."""
    verts, tris = grid()
    r = SoftwareRenderer(120, 90)  # the size and view where the diagonals once showed the background
    for z in (2.5, -2.5):
        cam = Camera(position=(0.0, 0.0, z), lookat=(0.0, 0.0, 0.0), fov=45.0)
        r.begin_frame(cam, background=BLACK)
        r.mesh(verts, tris, color=FRONT, back_color=BACK)
        img = r.end_frame()
        xy, _ = cam.project(verts, 120, 90)
        ys, xs = np.mgrid[0:90, 0:120] + 0.5
        lo, hi = xy.min(axis=0) + 1, xy.max(axis=0) - 1
        inside = (xs > lo[0]) & (xs < hi[0]) & (ys > lo[1]) & (ys < hi[1])
        assert inside.sum() > 1500 and (img[inside].max(axis=1) > 60).all()


def uv_sphere(n_lat=32, n_lon=64, radius=0.8):
    """Vertices (V, 3) and outward counter-clockwise triangles (T, 3) of a latitude-longitude sphere."""
    theta = np.linspace(0, np.pi, n_lat + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.cos(t), -np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    verts = radius * np.concatenate([[[0, 1, 0]], ring, [[0, -1, 0]]])
    top, bottom = 0, len(verts) - 1
    idx = 1 + np.arange((n_lat - 1) * n_lon).reshape(n_lat - 1, n_lon)
    nxt = np.roll(idx, -1, axis=1)
    tris = [np.stack([np.full(n_lon, top), idx[0], nxt[0]], 1),
            np.stack([idx[:-1], idx[1:], nxt[1:]], -1).reshape(-1, 3),
            np.stack([idx[:-1], nxt[1:], nxt[:-1]], -1).reshape(-1, 3),
            np.stack([np.full(n_lon, bottom), nxt[-1], idx[-1]], 1)]
    return verts, np.concatenate(tris)


def analytic_sphere(radius, color, cam=CAM):
    """Per-pixel Lambert shade of the exact sphere (H, W, 3) and the pixels whose ray meets it
    at least 0.3 away from grazing (off the tessellated silhouette)."""
    ys, xs = np.mgrid[0:H, 0:W] + 0.5
    f = H / 2 / np.tan(np.radians(cam.fov) / 2)
    d = np.stack([(xs - W / 2) / f, -(ys - H / 2) / f, -np.ones_like(xs)], -1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    eye = np.asarray(cam.position, float)
    b = d @ eye
    disc = b ** 2 - (eye @ eye - radius ** 2)
    t = -b - np.sqrt(np.maximum(disc, 0))
    n = (eye + t[..., None] * d) / radius
    lit = AMBIENT + DIFFUSE * np.maximum(0, n @ light_world(cam))
    mask = (disc > 0) & (-(n * d).sum(-1) > 0.3)
    return np.clip(lit[..., None] * color, 0, 1) * 255, mask


def test_smooth_sphere_matches_the_exact_sphere_and_flat_facets_do_not(sr):
    verts, tris = uv_sphere()
    color = np.array([0.9, 0.9, 0.9])
    exact, mask = analytic_sphere(0.8, color)
    smooth = render(sr, mesh=[dict(vertices=verts, triangles=tris, color=color)]).astype(float)
    flat_v = verts[tris].reshape(-1, 3)  # unshared vertices: every vertex normal is its face's normal
    flat = render(sr, mesh=[dict(vertices=flat_v, triangles=np.arange(len(flat_v)).reshape(-1, 3),
                                 color=color)]).astype(float)
    err_smooth = np.abs(smooth[mask] - exact[mask]).max(axis=1)
    err_flat = np.abs(flat[mask] - exact[mask]).max(axis=1)
    assert err_smooth.mean() < 0.6 and err_smooth.max() <= 2, (err_smooth.mean(), err_smooth.max())  # 0.29, 1.4
    assert err_flat.mean() > 2 * err_smooth.mean() + 1.0  # 2.7
    # neighbouring pixels: the smooth shade changes by about what the exact sphere's does, facets jump
    inner = mask[:, 1:] & mask[:, :-1]
    step = lambda img: np.abs(np.diff(img[..., 0], axis=1))[inner]  # noqa: E731
    assert step(smooth).max() <= step(exact).max() + 3
    assert step(flat).max() >= step(exact).max() + 6


def test_mesh_and_particles_share_one_depth_test(sr):
    inside = dict(vertices=QUAD, triangles=FACING, color=FRONT)
    for z, particle_wins in ((0.5, True), (-0.5, False), (0.0, True)):  # in front, behind, half through
        img = render(sr, mesh=[inside], particles=[dict(positions=[[0.0, 0.0, z]], colors=(0, 1, 0), radii=0.25)])
        c = img[H // 2, W // 2].astype(int)
        assert (c[1] > 100 and c[0] < 20) == particle_wins, (z, c)
        if not particle_wins:
            assert np.abs(c - shade(FRONT, [0, 0, 1])).max() <= 1
    # the half-buried sphere shows a disc of its front half, smaller than the whole sphere's disc
    front_half = render(sr, mesh=[inside], particles=[dict(positions=[[0, 0, 0]], colors=(0, 1, 0), radii=0.25)])
    whole = render(sr, particles=[dict(positions=[[0, 0, 0]], colors=(0, 1, 0), radii=0.25)])
    green = lambda img: ((img[..., 1] > 40) & (img[..., 0] < 20)).sum()  # noqa: E731
    assert green(front_half) == pytest.approx(green(whole), rel=0.1)  # the disc's silhouette is the equator


def test_bad_back_colour_fails_loudly(sr):
    sr.begin_frame(CAM)
    with pytest.raises(ValueError, match="back_color"):
        sr.mesh(QUAD, FACING, back_color=np.ones((3, 3)))
    sr.end_frame()


# --- GGUI ----------------------------------------------------------------

@pytest.fixture(scope="module")
def gr():
    if not vulkan_available():
        pytest.skip(f"GGUI offscreen rendering unavailable: {probe_info()['reason']}")
    r, name = make_renderer("ggui", W, H)
    assert name == "ggui"
    yield r
    r.close()


def test_ggui_quad_front_and_back_colours_match_the_software_renderer(gr, sr):
    inside = quad_interior()
    for tris in (FACING, TURNED):
        draws = dict(mesh=[dict(vertices=QUAD, triangles=tris, color=FRONT, back_color=BACK)])
        g, s = render(gr, **draws), render(sr, **draws)
        assert np.abs(g[inside].astype(int) - s[inside]).max() <= 3
    g = render(gr, mesh=[dict(vertices=QUAD, triangles=TURNED, color=FRONT, back_color=BACK)])
    assert np.abs(g[inside].astype(int) - shade(BACK, [0, 0, 1])).max() <= 3


def test_ggui_smooth_sphere_matches_the_software_renderer(gr, sr):
    verts, tris = uv_sphere()
    draws = dict(mesh=[dict(vertices=verts, triangles=tris, color=(0.9, 0.9, 0.9))])
    g, s = render(gr, **draws).astype(int), render(sr, **draws).astype(int)
    _, mask = analytic_sphere(0.8, 1.0)
    diff = np.abs(g[mask] - s[mask]).max(axis=1)
    assert diff.mean() < 0.5 and diff.max() <= 3  # measured on lavapipe: 0.02, 1
