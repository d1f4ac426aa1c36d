"""Sphere and box colliders against closed forms: rest at the particle's radius, restitution,
friction and inclines by the plane formulas, push-out through the nearest face; bad
parameters; drawing, framing and the trajectory's `colliders` record."""
import json
import math

import imageio.v3 as iio
import numpy as np
import pytest
from helpers import run

from taichi_particles import Scene, SceneError, Simulation, load_scene, read_trajectory
from taichi_particles.cli import main
from taichi_particles.errors import TrajectoryError
from taichi_particles.registry import COLLIDERS
from taichi_particles.render.draw import COLLIDER_COLOR
from taichi_particles.render.look import camera_for, look_for_simulation, look_for_trajectory
from taichi_particles.scene.schema import RenderSpec

G = 9.81
R = 2.0**-5  # particle radius [m], exact in float32 (the record stores radii as f32)


def one_particle(kind, params, position, velocity=(0, 0, 0), dt=1e-4, steps=10000, gravity=True,
                 restitution=0.5, friction=0.0, epsilon=1e-3, integrator="symplectic_euler"):
    scene = Scene.create(dt=dt, steps=steps, precision="f64", integrator=integrator)
    scene.add_particles(position=[list(position)], velocity=list(velocity), radius=R)
    if gravity:
        scene.add_force("gravity", g=[0, -G, 0])
    scene.add_collider(kind, restitution=restitution, friction=friction, epsilon=epsilon, **params)
    return scene


def rot_z(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rot_y(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def quaternion_matrix(axis, deg):
    """Rotation matrix of the unit quaternion (cos θ/2, k sin θ/2): independent of Rodrigues."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    w, (x, y, z) = math.cos(math.radians(deg) / 2), k * math.sin(math.radians(deg) / 2)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


# Each case: collider, drop point, and the distance [m] of a centre x from the surface, written out
# by hand for that shape (independent of the collider's code).
YAW = rot_y(30)
REST_CASES = {
    "sphere top": ("sphere", dict(center=[0.3, -1.0, 0.2], radius=1.0), [0.3, 0.3, 0.2],
                   lambda x: np.linalg.norm(x - [0.3, -1.0, 0.2]) - 1.0),
    "inside a sphere": ("sphere", dict(center=[0.0, 0.0, 0.0], radius=1.0, inside=True), [0.0, -0.7, 0.0],
                        lambda x: 1.0 - np.linalg.norm(x)),
    "box top": ("box", dict(center=[0.1, -0.5, 0.0], half_extents=[1.0, 0.5, 0.7]), [0.4, 0.3, -0.2],
                lambda x: x[1] - 0.0),
    # 90° about x: local y → world z, local z → world −y, so the top face is local −z at y = h_z
    "box turned about x": ("box", dict(center=[0.0, -0.4, 0.0], half_extents=[1.0, 0.7, 0.4], axis=[1, 0, 0],
                                       angle=90.0), [0.2, 0.3, 0.5], lambda x: x[1] - 0.0),
    # 30° about y (yaw): the top stays horizontal, the footprint turns
    "box turned about y": ("box", dict(center=[0.0, -0.5, 0.0], half_extents=[1.0, 0.5, 0.2], axis=[0, 1, 0],
                                       angle=30.0), list(YAW @ [0.8, 0.8, 0.15] + [0, -0.5, 0]),
                           lambda x: x[1] - 0.0),
}


@pytest.mark.parametrize("case", sorted(REST_CASES))
def test_dropped_particle_rests_at_its_radius_from_the_surface(case):
    kind, params, start, distance = REST_CASES[case]
    # ε = 1e-3 > k_r g h = 0.5 · 9.81 · 1e-4: bounces die out into exact rest (see test_collisions)
    t, x, v, _ = run(one_particle(kind, params, start), every=500)
    assert abs(distance(x[-1, 0]) - R) < 1e-12
    assert np.abs(v[-1, 0]).max() < 1e-12
    assert min(distance(p) for p in x[:, 0]) >= R - 1e-12  # never closer than its radius at a frame
    if kind == "box":  # landed straight down: on the top face, where it was dropped
        np.testing.assert_allclose(x[-1, 0, [0, 2]], np.asarray(start)[[0, 2]], atol=1e-12)


@pytest.mark.parametrize("integrator", ["rk4", "verlet", "implicit_euler"])
def test_other_integrators_rest_on_a_sphere_at_the_radius(integrator):
    kind, params, start, distance = REST_CASES["sphere top"]
    t, x, v, _ = run(one_particle(kind, params, start, integrator=integrator), every=500)
    assert abs(distance(x[-1, 0]) - R) < 1e-12 and np.abs(v[-1, 0]).max() < 1e-12


def test_particle_on_a_tilted_box_face_slides_like_on_an_incline():
    theta, kf = 25.0, 0.5
    turn = rot_z(theta)
    normal, downhill = turn @ [0, 1, 0], turn @ [-1, 0, 0]
    centre, half = np.array([0.2, 0.1, 0.0]), np.array([2.0, 0.3, 0.5])
    start = centre + turn @ [1.0, half[1] + R, 0.0]  # on the top face, its centre R above it
    box = dict(center=list(centre), half_extents=list(half), axis=[0, 0, 1], angle=theta)
    t, x, v, _ = run(one_particle("box", box, start, steps=3000, friction=kf), every=10)
    # gravity along the slope g sinθ, friction −k_f (m g cosθ) v: v(t) = V (1 − e^{−k t})
    k = kf * G * math.cos(math.radians(theta))
    speed = G * math.sin(math.radians(theta)) / k * (1 - np.exp(-k * t))
    np.testing.assert_allclose(v[1:, 0] @ downhill, speed[1:], rtol=1e-3)  # symplectic Euler: ~k h/2
    np.testing.assert_allclose((x[:, 0] - centre) @ normal, half[1] + R, atol=1e-12)  # stays on the face
    assert np.abs(v[:, 0] @ normal).max() < 1e-12


@pytest.mark.parametrize("kind", ["sphere", "box"])
def test_restitution_keeps_tangential_velocity_and_scales_the_normal_one(kind):
    # no gravity: the velocity before the bounce is exactly v0
    kr, v0 = 0.6, np.array([0.0, -3.0, 0.0])
    if kind == "sphere":
        params, start = dict(center=[0, 0, 0], radius=1.0), [0.5, 2.0, 0.3]
        normal_at = lambda p: p / np.linalg.norm(p)  # noqa: E731
    else:  # over the box's +x top edge, within R of it: the normal points from the edge
        params, start = dict(center=[0, 0, 0], half_extents=[0.5, 0.5, 0.5]), [0.52, 2.0, 0.1]
        normal_at = lambda p: (p - np.clip(p, -0.5, 0.5)) / np.linalg.norm(p - np.clip(p, -0.5, 0.5))  # noqa: E731
    t, x, v, _ = run(one_particle(kind, params, start, v0, steps=6000, gravity=False, restitution=kr), every=1)
    changed = np.nonzero(np.abs(v[:, 0] - v0).max(axis=1) > 0)[0]
    assert len(changed) and np.all(changed == np.arange(changed[0], len(t)))  # one bounce, then it flies off
    after, n = v[changed[0], 0], normal_at(x[changed[0], 0])
    assert abs(n[0]) > 0.1  # an oblique hit
    assert after @ n == pytest.approx(-kr * (v0 @ n), abs=1e-12)
    np.testing.assert_allclose(after - (after @ n) * n, v0 - (v0 @ n) * n, atol=1e-12)


def apexes(y):
    inner = (y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])
    return y[1:-1][inner]


@pytest.mark.parametrize("kind", ["sphere", "box"])
def test_bounces_on_top_follow_the_plane_formulas(kind):
    e, fall, h = 0.8, 1.0, 1e-4
    params = dict(center=[0, -1, 0], radius=1.0) if kind == "sphere" else dict(center=[0, -1, 0],
                                                                              half_extents=[1, 1, 1])
    t, x, v, _ = run(one_particle(kind, params, [0, R + fall, 0], dt=h, steps=30000, restitution=e, epsilon=1e-5))
    y, vy = x[:, 0, 1], v[:, 0, 1]
    np.testing.assert_allclose(apexes(y)[:3], R + fall * e ** (2 * np.arange(1, 4)), rtol=3e-3)
    bounce = np.nonzero((vy[1:] > 0) & (vy[:-1] < 0))[0] + 1
    # at the bounce step the response turns the integrated impact speed |v_prev − g h| into k_r times it
    np.testing.assert_allclose(vy[bounce], -e * (vy[bounce - 1] - G * h), atol=1e-12)
    # and the first impact speed is the free fall's √(2 g fall) within two steps of gravity
    assert abs(vy[bounce[0]] - e * math.sqrt(2 * G * fall)) <= e * 2 * G * h


@pytest.mark.parametrize("kind", ["sphere", "box"])
def test_friction_on_top_decays_like_on_the_plane(kind):
    kf, v0, big = 0.5, 1.5, 1e4
    if kind == "sphere":  # a big sphere: over the ≤ 0.24 m slid, its slope adds ≤ g (s/R) t ≈ 7e-5 m/s
        params = dict(center=[0, -big, 0], radius=big)
    else:
        params = dict(center=[0, -0.5, 0], half_extents=[2, 0.5, 2])
    t, x, v, _ = run(one_particle(kind, params, [0, R, 0], [v0, 0, 0], steps=3000, friction=kf), every=10)
    n = x[:, 0] - params["center"] if kind == "sphere" else np.tile([0.0, 1.0, 0.0], (len(t), 1))
    n /= np.linalg.norm(n, axis=1)[:, None]
    tangential = np.linalg.norm(v[:, 0] - (v[:, 0] * n).sum(1)[:, None] * n, axis=1)
    # contact cancels N·f = −m g; friction −k_f (−N·f) v_T ⇒ |v_T|(t) = v0 e^{−k_f g t}
    np.testing.assert_allclose(tangential, v0 * np.exp(-kf * G * t), rtol=2e-3)
    if kind == "box":
        assert np.all(x[:, 0, 1] == R) and np.all(v[:, 0, 1] == 0.0)  # slides on the face, never sinks


def test_particle_inside_a_box_is_pushed_out_through_the_nearest_face():
    centre, half = np.array([1.0, 2.0, 3.0]), np.array([0.5, 0.4, 0.3])
    # nearest face +z (0.05 away; +x 0.4, −y 0.35): out along +z to R beyond it
    t, x, v, _ = run(one_particle("box", dict(center=list(centre), half_extents=list(half)), centre + [0.1, -0.05, 0.25],
                                  dt=1e-3, steps=5, gravity=False), every=1)
    np.testing.assert_allclose(x[1:, 0], np.tile(centre + [0.1, -0.05, 0.3 + R], (5, 1)), atol=1e-12)
    assert np.all(v[:, 0] == 0.0)


def test_particle_inside_a_turned_box_is_pushed_out_along_the_turned_face_normal():
    centre, half, axis, angle = np.array([0.0, 1.0, 0.0]), np.array([0.5, 0.4, 0.3]), [1.0, 1.0, 0.0], 40.0
    turn = quaternion_matrix(axis, angle)
    inside = np.array([-0.45, 0.1, 0.0])  # local: nearest face −x (0.05 away)
    box = dict(center=list(centre), half_extents=list(half), axis=axis, angle=angle)
    t, x, v, _ = run(one_particle("box", box, centre + turn @ inside, dt=1e-3, steps=3, gravity=False), every=1)
    np.testing.assert_allclose(x[-1, 0], centre + turn @ [-0.5 - R, 0.1, 0.0], atol=1e-12)


BAD = {
    "negative sphere radius": ("sphere", dict(radius=-1.0), ("colliders", 0, "radius"), "greater than 0"),
    "zero sphere radius": ("sphere", dict(radius=0.0), ("colliders", 0, "radius"), "greater than 0"),
    "missing sphere radius": ("sphere", dict(), ("colliders", 0, "radius"), "required"),
    "inside as text": ("sphere", dict(radius=1.0, inside="yes"), ("colliders", 0, "inside"), "boolean"),
    "zero half extent": ("box", dict(half_extents=[1.0, 0.0, 1.0]), ("colliders", 0, "half_extents"), "> 0"),
    "negative half extent": ("box", dict(half_extents=[1.0, 1.0, -2.0]), ("colliders", 0, "half_extents"), "> 0"),
    "short half extents": ("box", dict(half_extents=[1.0, 1.0]), ("colliders", 0, "half_extents"), "3-vector"),
    "zero axis": ("box", dict(half_extents=[1, 1, 1], axis=[0, 0, 0]), ("colliders", 0, "axis"), "zero vector"),
    "unknown key": ("box", dict(half_extents=[1, 1, 1], rotation=[0, 0, 0]), ("colliders", 0, "rotation"),
                    "unknown key"),
    "restitution above 1": ("box", dict(half_extents=[1, 1, 1], restitution=1.5), ("colliders", 0, "restitution"),
                            "less than or equal to 1"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_collider_parameters_are_one_line_scene_errors(case):
    kind, params, path, words = BAD[case]
    scene = Scene.create(dt=1e-3, steps=1)
    with pytest.raises(SceneError) as err:
        scene.add_collider(kind, **params)
    assert err.value.path == path and words in err.value.message and "\n" not in str(err.value)


def test_bad_collider_in_a_scene_file_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('[simulation]\ndt = 1e-3\n\n[[colliders]]\ntype = "sphere"\nradius = -0.5\n')
    assert main(["run", str(path), "--quiet"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "colliders.0.radius" in lines[0]


# --- drawing, framing, the trajectory's record --------------------------------------------------

SPHERE_SCENE = """
[simulation]
dt = 0.01
steps = 4

[[particles]]
position = [[1.2, 1.0, 0.0]]
color = [1.0, 0.1, 0.1]
radius = 0.1

[[colliders]]
type = "sphere"
center = [-0.3, 0.2, 0.0]
radius = 0.5

[render]
width = 96
height = 64
renderer = "software"
background = [0.0, 0.0, 0.0]
camera = { position = [0.0, 0.5, 5.0], lookat = [0.0, 0.5, 0.0] }

[output]
every = 2
"""


def collider_coloured(pixel) -> bool:
    """A lit pixel of COLLIDER_COLOR: a shade s·colour, s in (0, 1]."""
    c = np.asarray(COLLIDER_COLOR) * 255
    s = pixel.astype(float) @ c / (c @ c)
    return 0.2 < s <= 1.01 and np.abs(pixel - s * c).max() <= 3


@pytest.mark.parametrize("source", ["run", "render .npz", "render .h5"])
def test_sphere_collider_is_drawn_where_it_projects(tmp_path, source):
    scene = tmp_path / "s.toml"
    scene.write_text(SPHERE_SCENE)
    frames = tmp_path / "frames"
    if source == "run":
        assert main(["run", str(scene), "--frames", str(frames), "--quiet"]) == 0
    else:
        dump = tmp_path / ("t" + source.split()[-1])
        assert main(["run", str(scene), "--dump", str(dump), "--quiet"]) == 0
        assert main(["render", str(dump), "--frames", str(frames), "--quiet"]) == 0
    image = iio.imread(sorted(frames.glob("*.png"))[0])
    look = look_for_simulation(Simulation(load_scene(scene)))
    cx, cy = look.camera.project([-0.3, 0.2, 0.0], 96, 64)[0][0]
    ex = look.camera.project([0.2, 0.2, 0.0], 96, 64)[0][0, 0]  # the sphere's right edge
    r_px = ex - cx
    inner = [(int(cy + dy), int(cx + dx)) for dx in (-0.5 * r_px, 0, 0.5 * r_px) for dy in (-0.5 * r_px, 0, 0.5 * r_px)]
    assert all(collider_coloured(image[p]) for p in inner)
    assert (image[int(cy), int(cx + 1.4 * r_px)] == 0).all()  # beside it: background
    assert not collider_coloured(image[0, 0])


def sphere_under(points, radius):
    scene = Scene.create(dt=1e-3, steps=1)
    scene.add_particles(position=points)
    scene.add_collider("sphere", center=[0, -radius, 0], radius=radius)
    return scene


def test_auto_camera_sees_the_sphere_a_cloth_falls_on_but_not_a_planet():
    cloth = [[x, 1.0, z] for x in (-1, 0, 1) for z in (-1, 0, 1)]
    spec = RenderSpec()
    plain = camera_for(spec, np.array(cloth, float), [])
    small = Simulation(sphere_under(cloth, 0.5))
    cam = look_for_simulation(small).camera
    bottom, _ = cam.project([0, -1.0, 0], spec.width, spec.height)  # the sphere's lowest point
    assert 0 <= bottom[0, 1] <= spec.height
    assert np.linalg.norm(np.subtract(cam.position, cam.lookat)) > np.linalg.norm(np.subtract(plain.position, plain.lookat))
    planet = look_for_simulation(Simulation(sphere_under(cloth, 1000.0))).camera
    floor = camera_for(spec, np.array(cloth, float), [0.0])  # a floor at the planet's top, y = 0
    assert planet == floor  # only the part nearest the particles is framed: like the floor under them
    # and a tilted plane (unbounded) is drawn as a square around its point, but does not move the camera
    tilted = Scene.create(dt=1e-3, steps=1)
    tilted.add_particles(position=cloth)
    tilted.add_collider("plane", point=[0, 0, -2], normal=[0, 1, 1])
    look = look_for_simulation(Simulation(tilted))
    assert look.camera == plain and len(look.colliders) == 1
    vertices, triangles = look.colliders[0]
    assert triangles.shape == (2, 3) and np.allclose((vertices - [0, 0, -2]) @ [0, 1, 1], 0)


@pytest.mark.parametrize("suffix", [".npz", ".h5"])
def test_trajectory_keeps_the_colliders(tmp_path, suffix):
    scene = Scene.create(dt=1e-3, steps=3)
    scene.add_particles(position=[[0, 1, 0]])
    scene.add_collider("plane", normal=[0, 2, 0], restitution=0.3)
    scene.add_collider("sphere", center=[1, 0, 0], radius=0.25, inside=True, friction=0.1)
    scene.add_collider("box", center=[0, 0, 1], half_extents=[1, 2, 3], axis=[1, 1, 0], angle=30.0)
    path = Simulation(scene).run(every=1).save(tmp_path / ("t" + suffix))
    with read_trajectory(path) as data:
        header = data.header()
        look = look_for_trajectory(data, {})
    expected = scene.typed_params("colliders")
    stored = [(entry["type"], COLLIDERS[entry["type"]].Params.model_validate(
        {k: v for k, v in entry.items() if k != "type"})) for entry in header.colliders]
    assert stored == [(c.type_name, p) for c, p in expected]
    assert header.colliders[1]["inside"] is True and header.colliders[2]["angle"] == 30.0
    shapes = header.collider_shapes  # what is drawn and framed, stored at build time: no collider classes to read it
    assert shapes[0].floor == 0.0 and shapes[0].surface(1.0) is None and shapes[0].extent is None
    sphere, box = (cls.surface(p, 1.0) for cls, p in expected[1:])
    for shape, (vertices, triangles) in zip(shapes[1:], (sphere, box)):
        got = shape.surface(5.0)  # closed shapes do not grow with the particles' reach
        np.testing.assert_array_equal(got[0], vertices)
        np.testing.assert_array_equal(got[1], triangles)
    np.testing.assert_allclose(shapes[1].extent, [[0.75, -0.25, -0.25], [1.25, 0.25, 0.25]])
    assert len(look.colliders) == 2  # the sphere and the box; the floor is the ground
    assert look.ground == [0.0]


def test_old_trajectory_without_colliders_still_renders(tmp_path):
    scene = Scene.create(dt=1e-3, steps=3)
    scene.add_particles(position=[[0, 1, 0]])
    traj = Simulation(scene).run(every=1)
    del traj.static["colliders"]
    path = traj.save(tmp_path / "old.npz")
    with read_trajectory(path) as data:
        assert "colliders" not in data.static and look_for_trajectory(data, {}).colliders == []


@pytest.mark.parametrize("text, words", [("not json", "colliders is not a JSON list"),
                                         ('{"type": "box"}', "colliders is not a JSON list"),
                                         ('[{"radius": 1}]', "each with a type")])
def test_unreadable_colliders_entry_is_refused(tmp_path, text, words):
    scene = Scene.create(dt=1e-3, steps=1)
    scene.add_particles(position=[[0, 1, 0]])
    traj = Simulation(scene).run(every=1)
    traj.static["colliders"] = text
    with pytest.raises(ValueError, match=words):
        traj.save(tmp_path / "t.npz")


def test_a_stored_collider_shape_that_cannot_be_read_is_refused_naming_it(tmp_path):
    scene = Scene.create(dt=1e-3, steps=1)
    scene.add_particles(position=[[0, 1, 0]])
    scene.add_collider("sphere", radius=0.5)
    traj = Simulation(scene).run(every=1)
    traj.static["collider_shapes"] = json.dumps([{"floor": None, "vertices": [[0, 0]], "triangles": []}])
    path = traj.save(tmp_path / "t.npz")
    with read_trajectory(path) as data, pytest.raises(TrajectoryError) as err:
        data.header()
    assert err.value.path[:3] == ("collider_shapes", 0, "vertices") and err.value.file == str(path)


def test_a_tilted_plane_grows_with_the_particles_reach_as_its_class_draws_it():
    from taichi_particles.engine.build import collider_shape

    cls = COLLIDERS["plane"]
    params = cls.Params(point=[0, 0, -2], normal=[0, 1, 1])
    shape = collider_shape(cls, params)
    for reach in (1.0, 3.5):
        vertices, triangles = cls.surface(params, reach)
        got = shape.surface(reach)
        np.testing.assert_allclose(got[0], vertices, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(got[1], triangles)


def test_surfaces_face_their_free_side():
    def normals(vertices, triangles):
        a, b, c = (vertices[triangles[:, k]] for k in range(3))
        return np.cross(b - a, c - a), (a + b + c) / 3

    cases = [("sphere", dict(center=[1, 2, 3], radius=0.5), lambda m: m - [1, 2, 3]),
             ("sphere", dict(center=[1, 2, 3], radius=0.5, inside=True), lambda m: [1, 2, 3] - m),
             ("box", dict(center=[1, 2, 3], half_extents=[0.1, 0.2, 0.3], axis=[1, 2, 3], angle=70), lambda m: m - [1, 2, 3]),
             ("plane", dict(point=[0, 0, -2], normal=[0, 1, 1]), lambda m: np.tile([0, 1, 1], (len(m), 1)))]
    for kind, params, free in cases:
        cls = COLLIDERS[kind]
        p = cls.Params.model_validate(params)
        vertices, triangles = cls.surface(p, 1.0)
        n, middle = normals(vertices, triangles)
        assert np.all(np.einsum("ij,ij->i", n, free(middle)) > 0), kind
    sphere_vertices, _ = COLLIDERS["sphere"].surface(COLLIDERS["sphere"].Params(center=[1, 2, 3], radius=0.5), 1.0)
    np.testing.assert_allclose(np.linalg.norm(sphere_vertices - [1, 2, 3], axis=1), 0.5, rtol=1e-12)
    box = COLLIDERS["box"].Params(center=[1, 2, 3], half_extents=[0.1, 0.2, 0.3], axis=[1, 2, 3], angle=70)
    local = (COLLIDERS["box"].surface(box, 1.0)[0] - [1, 2, 3]) @ quaternion_matrix([1, 2, 3], 70)  # Rᵀ (v − c)
    np.testing.assert_allclose(np.abs(local), np.tile([0.1, 0.2, 0.3], (8, 1)), atol=1e-12)


CONTAINER_SCENE = """
[simulation]
dt = 0.01
steps = 2

[[particles]]
position = [[0.0, 0.0, 0.0]]
color = [1.0, 0.1, 0.1]
radius = 0.3

[[colliders]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.5
inside = true

[[colliders]]
type = "plane"
point = [0.0, 0.0, 2.0]
normal = [0.0, 0.0, -1.0]

[render]
width = 96
height = 64
renderer = "software"
background = [0.0, 0.0, 0.0]
ground = false
camera = { position = [0.0, 0.0, 6.0], lookat = [0.0, 0.0, 0.0] }
"""


def test_container_and_wall_do_not_hide_the_particles_inside(tmp_path):
    scene = tmp_path / "c.toml"
    scene.write_text(CONTAINER_SCENE)
    assert main(["run", str(scene), "--frames", str(tmp_path / "f"), "--quiet"]) == 0
    image = iio.imread(sorted((tmp_path / "f").glob("*.png"))[0])
    assert image[32, 48, 0] > 150 and image[32, 48, 1] < 60  # the red particle in the middle, seen through both
    camera = look_for_simulation(Simulation(load_scene(scene))).camera
    x, y = camera.project([1.2, 0.0, 0.0], 96, 64)[0][0]  # inside the container's outline, beside the ball
    assert collider_coloured(image[int(y), int(x)])  # the container's far wall
