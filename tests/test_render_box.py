"""The simulation box ([simulation] box, the header's `box`) drawn as a wireframe: its 12 edges,
where the camera's own projection puts them, hidden by particles in front, framed whole by the
automatic camera, and off with [render] box = false or without a box."""
import numpy as np
import pytest

from taichi_particles.io.header import BoxShape, Header
from taichi_particles.render import SoftwareRenderer, make_renderer, probe_info, vulkan_available
from taichi_particles.render.camera import in_view
from taichi_particles.render.draw import BOX_COLOR, box_edges, draw_frame
from taichi_particles.render.look import look_from_header
from taichi_particles.scene.schema import RenderSpec, validated

W, H = 192, 128
LO, HI = np.array([0.0, 0.0, 0.0]), np.array([2.0, 1.5, 1.0])
AMBER = 255 * np.asarray(BOX_COLOR)


def header(x, box=True, radius=0.03, color=(0.9, 0.1, 0.1)):
    n = len(x)
    shape = BoxShape(lo=tuple(LO), hi=tuple(HI), periodic=(True, True, True)) if box else None
    return Header(n=n, color=np.tile(np.float32(color), (n, 1)), radius=np.full(n, radius, np.float32), box=shape)


def spec(**render):
    return validated(RenderSpec, dict(width=W, height=H, renderer="software", shadows=False, **render))


def frame(x):
    return {"x": np.asarray(x, np.float64), "alive": np.ones(len(x), bool)}


def centre_particles():
    """A few small balls around the box's centre, far from every edge in the picture."""
    return 0.5 * (LO + HI) + np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]])


def edge_samples(camera, inner=(0.15, 0.85), k=9):
    """Pixels (row, column) (12 k, 2) along the 12 edges' projections, from the camera's own math."""
    a, b = box_edges(LO, HI)
    t = np.linspace(*inner, k)[None, :, None]
    points = (a[:, None] + t * (b - a)[:, None]).reshape(-1, 3)
    xy, depth = camera.project(points, W, H)
    assert (depth > 0).all()
    return np.floor(xy[:, ::-1]).astype(int)


def near(img, rows_cols, rgb, tol=40.0, reach=1):
    """Per pixel: whether some pixel within `reach` of it has colour `rgb` (each channel within tol)."""
    pad = np.pad(img.astype(float), ((reach, reach), (reach, reach), (0, 0)), constant_values=-1e3)
    hits = []
    for r, c in rows_cols:
        window = pad[r:r + 2 * reach + 1, c:c + 2 * reach + 1]
        hits.append(bool((np.abs(window - rgb).max(axis=2) <= tol).any()))
    return np.array(hits)


@pytest.fixture(scope="module")
def sr():
    return SoftwareRenderer(W, H)


def test_box_edges_are_the_twelve_edges_of_the_box():
    a, b = box_edges(LO, HI)
    assert a.shape == b.shape == (12, 3)
    d = b - a
    axis = np.argmax(np.abs(d), axis=1)
    assert np.bincount(axis, minlength=3).tolist() == [4, 4, 4]  # 4 edges along each axis
    assert np.allclose(d[np.arange(12), axis], (HI - LO)[axis])  # the whole length, lo to hi
    assert np.count_nonzero(d) == 12  # along one axis only
    corners = {tuple(p) for p in np.concatenate([a, b])}
    assert corners == {(x, y, z) for x in (LO[0], HI[0]) for y in (LO[1], HI[1]) for z in (LO[2], HI[2])}
    ends = np.concatenate([a, b])
    for corner in corners:  # three edges meet at each corner
        assert np.all(ends == corner, axis=1).sum() == 3


def test_auto_camera_frames_the_whole_box():
    x = centre_particles()
    look = look_from_header(header(x), spec(), x)
    assert look.box is not None and np.allclose(look.box[0], LO) and np.allclose(look.box[1], HI)
    corners = np.concatenate(box_edges(LO, HI))
    assert in_view(look.camera, corners, W, H).all()
    # the particles alone would be framed far closer: the box's corners would leave the picture
    alone = look_from_header(header(x, box=False), spec(), x)
    assert not in_view(alone.camera, corners, W, H).all()


def test_box_much_bigger_than_the_particles_is_still_framed_whole():
    """A collider that big would be framed only near the particles (colliders.FRAME_WHOLE); the box is
    the domain the particles wrap in, framed whole."""
    x = np.array([[0.1, 0.1, 0.1]]) * 1e-3
    h = header(x)
    h.box = BoxShape(lo=(0, 0, 0), hi=(50.0, 50.0, 50.0), periodic=(True, True, True))
    look = look_from_header(h, spec(), x)
    assert in_view(look.camera, np.concatenate(box_edges((0, 0, 0), (50, 50, 50))), W, H).all()


def test_edges_are_drawn_where_the_camera_projects_them(sr):
    x = centre_particles()
    look = look_from_header(header(x), spec(), x)
    img = draw_frame(sr, look, frame(x))
    samples = edge_samples(look.camera)
    hit = near(img, samples, AMBER)
    assert hit.all(), f"{(~hit).sum()} of {len(hit)} points along the edges show no box colour"
    bg = 255 * np.asarray(look.spec.background)
    assert np.abs(AMBER - bg).max() > 100  # the colour reads on the default background
    # the same view without a box: nothing amber there, every sampled neighbourhood is background
    plain = look_from_header(header(x, box=False), spec(), x)
    plain.camera = look.camera
    empty = draw_frame(sr, plain, frame(x))
    assert not near(empty, samples, AMBER).any()
    assert near(empty, samples, bg, tol=2).all()
    assert np.abs(img.astype(int) - empty).max(axis=2).astype(bool).sum() > 12 * 20  # the edges' pixels


def test_render_box_false_draws_no_box(sr):
    x = centre_particles()
    look = look_from_header(header(x), spec(box=False), x)
    assert look.box is None and look.spec.box is False
    boxed = look_from_header(header(x), spec(), x)
    look.camera = boxed.camera
    img = draw_frame(sr, look, frame(x))
    assert not near(img, edge_samples(boxed.camera), AMBER).any()
    assert RenderSpec().box is True  # drawn by default


def test_a_particle_in_front_hides_the_edge(sr):
    """A ball straddling the edge nearest the camera (x = hi, z = hi, running up y) covers its middle;
    the rest of the edge still shows: depth-tested lines."""
    x = centre_particles()
    look = look_from_header(header(x), spec(), x)
    starts, ends = box_edges(LO, HI)
    corners = np.concatenate([starts, ends])
    assert np.allclose(corners[np.argmin(np.linalg.norm(corners - look.camera.position, axis=1))], HI)
    edge = next(k for k, a in enumerate(starts) if np.allclose(a, [HI[0], LO[1], HI[2]]))
    assert np.allclose(ends[edge], HI)
    balls = np.concatenate([x, [0.5 * (starts[edge] + ends[edge])]])
    h = header(balls, color=(0.1, 0.9, 0.1))
    h.radius[-1] = 0.15
    covered = look_from_header(h, spec(), x)
    covered.camera = look.camera
    img = draw_frame(sr, covered, frame(balls))
    per_edge = edge_samples(look.camera, inner=(0.5, 0.5), k=1)
    r, c = per_edge[edge]
    assert img[r, c, 1] > 100 and img[r, c, 0] < 100  # the green ball, not the amber edge
    assert not near(img, [(r, c)], AMBER, reach=2).any()
    beside = edge_samples(look.camera, inner=(0.1, 0.2), k=3).reshape(12, 3, 2)[edge]  # away from the ball
    assert near(img, beside, AMBER).all()


def test_ggui_draws_the_box_where_the_software_renderer_does():
    if not vulkan_available():
        pytest.skip(f"GGUI offscreen rendering unavailable: {probe_info()['reason']}")
    x = centre_particles()
    look = look_from_header(header(x), spec(), x)
    r, name = make_renderer("ggui", W, H)
    try:
        img = draw_frame(r, look, frame(x))
    finally:
        r.close()
    hit = near(img, edge_samples(look.camera), AMBER, tol=60, reach=2)
    assert hit.mean() > 0.9, f"{(~hit).sum()} of {len(hit)} points along the edges show no box colour"
