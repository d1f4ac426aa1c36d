"""Frames of cloth-like meshes: surfaces instead of balls and lines by default, both back on
when [render] asks, dead slots, and `render TRAJ` redrawing the mesh from an .npz."""
import imageio.v3 as iio
import numpy as np
import pytest

from taichi_particles import Trajectory
from taichi_particles.cli import main
from taichi_particles.render import Camera, SoftwareRenderer
from taichi_particles.render.base import Renderer
from taichi_particles.render.draw import draw_frame
from taichi_particles.render.look import Look
from taichi_particles.scene.schema import RenderSpec, validated

W, H = 120, 90
NX = NY = 8
SPACING = 0.15
RED, BLUE, GREEN = (1.0, 0.0, 0.0), (0.1, 0.2, 0.9), (0.0, 1.0, 0.0)
BEHIND = dict(position=[0.0, 0.0, -2.5], lookat=[0.0, 0.0, 0.0], fov=45.0)  # sees the cloth's back


def cloth_arrays():
    """An NX x NY hanging grid in z = 0 (front towards +z), structural springs, plus one free
    particle (the last) off the cloth with a spring to corner 0."""
    i, j = np.meshgrid(np.arange(NX), np.arange(NY), indexing="ij")
    x = np.stack([(i - (NX - 1) / 2) * SPACING, ((NY - 1) / 2 - j) * SPACING, np.zeros_like(i, float)], -1)
    x = np.concatenate([x.reshape(-1, 3), [[0.9, 0.0, -0.3]]])
    a = (i[:-1, :-1] * NY + j[:-1, :-1]).ravel()
    b, c, d = a + NY, a + NY + 1, a + 1  # (i+1, j), (i+1, j+1), (i, j+1); j grows downwards
    tris = np.concatenate([np.stack([a, d, c], 1), np.stack([a, c, b], 1)])  # counter-clockwise from +z
    assert np.all(np.cross(x[tris[:, 1]] - x[tris[:, 0]], x[tris[:, 2]] - x[tris[:, 0]])[:, 2] > 0)
    idx = (i * NY + j)
    springs = np.concatenate([np.stack([idx[:-1].ravel(), idx[1:].ravel()], 1),
                              np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1), [[len(x) - 1, 0]]])
    color = np.tile(RED, (len(x), 1)).astype(np.float32)
    color[-1] = GREEN
    radius = np.full(len(x), 0.05, np.float32)
    radius[-1] = 0.1
    return x, tris.astype(np.int64), springs.astype(np.int64), color, radius


def look(x, tris, springs, color, radius, back=BLUE, **render):
    spec = validated(RenderSpec, dict(width=W, height=H, background=[0, 0, 0], camera=BEHIND, **render))
    c = spec.camera
    cam = Camera(position=c.position, lookat=c.lookat, up=c.up, fov=c.fov)
    return Look(spec, cam, color, radius, springs, [], triangles=tris,
                back_color=None if back is None else np.asarray(back, np.float32))


def spec_camera():
    return Camera(position=tuple(BEHIND["position"]), lookat=tuple(BEHIND["lookat"]), fov=BEHIND["fov"])


def red(img):
    return (img[..., 0] > 60) & (img[..., 1] < 30) & (img[..., 2] < 60)


@pytest.fixture(scope="module")
def sr():
    return SoftwareRenderer(W, H)


def test_cloth_is_a_surface_without_balls_unless_asked(sr):
    x, tris, springs, color, radius = cloth_arrays()
    frame = {"x": x, "alive": np.ones(len(x), bool)}
    img = draw_frame(sr, look(x, tris, springs, color, radius), frame)
    blue = (img[..., 2] > 100) & (img[..., 0] < 60)
    green = (img[..., 1] > 100) & (img[..., 0] < 30)
    assert blue.sum() > 0.15 * W * H  # the back of the cloth: 1.05 m square at 2.5 m, about 19 % of the picture
    assert red(img).sum() == 0  # no red balls poke through the back
    # watertight: pixel centres on the grid's diagonals (this view has many) are covered too
    xy, _ = spec_camera().project(x[:-1], W, H)
    ys, xs = np.mgrid[0:H, 0:W] + 0.5
    lo, hi = xy.min(axis=0) + 1, xy.max(axis=0) - 1
    inside = (xs > lo[0]) & (xs < hi[0]) & (ys > lo[1]) & (ys < hi[1])
    assert inside.sum() > 1500 and (img[inside].max(axis=1) > 60).all()  # no background (black) shows through
    free = np.pi * spec_camera().pixel_radius(0.1, 2.5 - 0.3, H) ** 2
    assert green.sum() > 0.7 * free  # the free particle is still a ball
    on = look(x, tris, springs, color, radius, mesh_particles=True)
    img_on = draw_frame(sr, on, frame)
    px = spec_camera().pixel_radius(0.05, 2.5, H)
    # half of each ball is behind the cloth (towards the camera): 64 red discs of about π r² pixels
    assert red(img_on).sum() > 0.5 * NX * NY * np.pi * px ** 2


def test_without_back_colour_the_back_shows_the_front_colours(sr):
    x, tris, springs, color, radius = cloth_arrays()
    img = draw_frame(sr, look(x, tris, springs, color, radius, back=None), {"x": x, "alive": np.ones(len(x), bool)})
    assert red(img).sum() > 0.15 * W * H


class Recorder(Renderer):
    """Remembers what draw_frame asked for."""

    name = "recorder"

    def _begin(self, camera, background):
        self.calls = []

    def _draw_particles(self, pos, col, rad, blend, alpha):
        self.calls.append(("particles", pos))

    def _draw_lines(self, a, b, col, width_px):
        self.calls.append(("lines", a, b))

    def _draw_mesh(self, vertices, triangles, col, back):
        self.calls.append(("mesh", triangles, back))

    def _draw_ground(self, ground):
        pass

    def _end(self):
        return np.zeros((self.height, self.width, 3), np.uint8)

    def drawn(self, kind):
        return [c[1:] for c in self.calls if c[0] == kind]


def test_springs_between_mesh_vertices_are_off_by_default_and_dead_slots_drop_their_triangles():
    x, tris, springs, color, radius = cloth_arrays()
    r = Recorder(W, H)
    alive = np.ones(len(x), bool)
    per_tri_back = np.tile(BLUE, (len(tris), 1))
    per_tri_back[:, 0] = np.arange(len(tris)) / len(tris)  # tells the triangles apart
    draw_frame(r, look(x, tris, springs, color, radius, back=per_tri_back), {"x": x, "alive": alive})
    (a, b), = r.drawn("lines")
    assert np.allclose(a, x[[-1]]) and np.allclose(b, x[[0]])  # only the spring off the cloth
    (pos,), = r.drawn("particles")
    assert np.allclose(pos, x[[-1]])
    (t, back), = r.drawn("mesh")
    assert np.array_equal(t, tris)
    draw_frame(r, look(x, tris, springs, color, radius, mesh_springs=True, mesh_particles=True),
               {"x": x, "alive": alive})
    assert len(r.drawn("lines")[0][0]) == len(springs) and len(r.drawn("particles")[0][0]) == len(x)
    # a dead slot in the middle of the cloth: its six triangles go, with their back colours
    dead = 3 * NY + 3
    alive[dead] = False
    draw_frame(r, look(x, tris, springs, color, radius, back=per_tri_back), {"x": x, "alive": alive})
    (t, back), = r.drawn("mesh")
    keep = ~(tris == dead).any(axis=1)
    assert len(t) == len(tris) - 6 and np.array_equal(t, tris[keep])
    assert np.allclose(back, per_tri_back[keep])


def write_trajectory(path, back_color=BLUE):
    x, tris, springs, color, radius = cloth_arrays()
    spec = validated(RenderSpec, dict(width=W, height=H, background=[0, 0, 0], camera=BEHIND,
                                      renderer="software"))
    static = {"color": color, "radius": radius, "springs": springs, "triangles": tris,
              "ground": np.zeros(0), "render": spec.model_dump_json()}
    if back_color is not None:
        static["back_color"] = np.asarray(back_color, np.float32)
    traj = Trajectory(static)
    for k in range(2):
        xk = x + [0.0, 0.0, 0.05 * k]
        traj.add(k * 0.1, {"x": xk, "v": np.zeros_like(xk), "alive": np.ones(len(x), bool)})
    return traj.save(path)


def test_render_a_mesh_trajectory_through_the_cli(tmp_path):
    path = write_trajectory(tmp_path / "cloth.npz", back_color=np.tile(BLUE, (2 * (NX - 1) * (NY - 1), 1)))
    frames = tmp_path / "frames"
    assert main(["render", str(path), "--frames", str(frames), "--quiet", "--fps", "10"]) == 0  # t = 0, 0.1 s
    pngs = sorted(frames.glob("*.png"))
    assert len(pngs) == 2
    for png in pngs:
        img = iio.imread(png)
        blue = (img[..., 2] > 100) & (img[..., 0] < 60)
        assert blue.sum() > 0.15 * W * H and red(img).sum() == 0


@pytest.mark.parametrize("bad", [np.ones((5, 3)), np.array([0.1, np.nan, 0.2])])
def test_render_refuses_a_bad_back_colour_in_one_line(tmp_path, capsys, bad):
    with np.load(write_trajectory(tmp_path / "good.npz")) as z:
        arrays = {k: z[k] for k in z.files}
    path = tmp_path / "bad.npz"
    np.savez(path, **{**arrays, "back_color": bad})  # written by hand: the writer refuses it
    assert main(["render", str(path), "--frames", str(tmp_path / "f"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "back_color" in err[0] and "bad.npz" in err[0]


def test_a_soft_bodys_interior_particles_and_springs_are_not_drawn_but_a_rope_tied_to_it_is(tmp_path):
    from taichi_particles import Scene, Simulation, read_trajectory
    from taichi_particles.render.look import look_for_simulation, look_for_trajectory

    scene = Scene.create(dt=1e-3, steps=2)
    scene.add_soft_body(shape="box", center=[0.0, 1.0, 0.0], size=[0.4, 0.4, 0.4], spacing=0.1,
                        stiffness={"ks": 100.0})
    scene.add_rope(start=[0.0, 1.2, 0.0], end=[0.0, 2.0, 0.0], segments=4, stretch={"ks": 100.0}, pinned="end")
    rope, body = 0, 5  # ropes come before soft bodies: the rope is 0..4, the 5 × 5 × 5 lattice 5..129
    centre = body + 62  # the lattice's centre: on no surface triangle
    scene.add_springs(pairs=[[centre, rope]], ks=100.0)  # the body's centre to the rope's first particle
    sim = Simulation(scene)
    looks = [look_for_simulation(sim)]
    sim.record(tmp_path / "t.npz")
    with read_trajectory(tmp_path / "t.npz") as data:
        looks.append(look_for_trajectory(data, {}))
    for look in looks:
        assert centre not in set(look.triangles.ravel().tolist())
        assert look.shown[:body].all() and not look.shown[body:].any()
        drawn = {tuple(sorted(p)) for p in look.shown_springs.tolist()}
        assert (rope, centre) in drawn  # the tie between body and rope is a line
        assert all(a < body or b < body for a, b in drawn)  # no spring inside the body is
