"""Cloth, rope and soft-body builders: layouts against closed forms and brute force, the
global index layout, scene files, bad input, the hanging chain's discrete catenary, strain
limiting, and the triangles the trajectory records."""
import itertools
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh

from taichi_particles import Scene, SceneError, Simulation, build, load_scene, load_trajectory
from taichi_particles.scene.builders.cloth import grid_pairs
from taichi_particles.scene.builders.soft_body import lattice_body
from taichi_particles.scene.builders.topology import enclosed_volume, signed_volumes
from taichi_particles.scene.meshes import mesh_parts, mesh_surfaces

REPO = Path(__file__).resolve().parent.parent
ASSETS = REPO / "assets"


def one(key: str, **spec):
    """The built arrays of a scene holding just this one mesh entry."""
    scene = getattr(Scene.create(dt=1e-3), f"add_{key}")(**spec)
    return mesh_parts(scene)[0].arrays


def normals(x: np.ndarray, tris: np.ndarray) -> np.ndarray:
    a, b, c = (x[tris[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


def is_closed_and_consistent(tris: np.ndarray) -> bool:
    """Every directed edge once, and its reverse once: a closed, consistently wound surface."""
    directed = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    unique = {tuple(e) for e in directed.tolist()}
    return len(unique) == len(directed) and all((b, a) in unique for a, b in unique)


# -- cloth ----------------------------------------------------------------------------------
@pytest.mark.parametrize("nx,ny", [(2, 2), (3, 5), (7, 4)])
def test_cloth_counts_per_family(nx, ny):
    springs = {"ks": 10.0, "kd": 0.1}
    c = one("cloth", resolution=[nx, ny], spacing=0.1, stretch=springs, shear=springs, bend=springs)
    counts = np.bincount(c["kind"], minlength=3)
    assert counts.tolist() == [(nx - 1) * ny + nx * (ny - 1), 2 * (nx - 1) * (ny - 1),
                               (nx - 2) * ny + nx * (ny - 2)]
    assert len(c["positions"]) == nx * ny and len(c["triangles"]) == 2 * (nx - 1) * (ny - 1)
    only_stretch = one("cloth", resolution=[nx, ny], spacing=0.1, stretch=springs)
    assert len(only_stretch["pairs"]) == counts[0] and np.all(only_stretch["kind"] == 0)
    assert len(one("cloth", resolution=[nx, ny], spacing=0.1)["pairs"]) == 0  # no family: no springs


@pytest.mark.parametrize("plane,front", [("xy", 2), ("xz", 1)])
def test_cloth_positions_and_front_side(plane, front):
    s, origin = 0.25, (1.0, 2.0, 3.0)
    c = one("cloth", resolution=[4, 3], spacing=s, origin=list(origin), plane=plane, stretch={"ks": 1},
            shear={"ks": 2, "kd": 0.5}, bend={"ks": 3})
    x = c["positions"]
    i, j = 3, 2  # particle j·nx + i
    step = [i * s, -j * s, 0.0] if plane == "xy" else [i * s, 0.0, j * s]
    np.testing.assert_allclose(x[j * 4 + i], np.add(origin, step), rtol=0, atol=1e-15)
    np.testing.assert_allclose(x[0], origin, rtol=0, atol=0)
    rest = {0: s, 1: s * np.sqrt(2), 2: 2 * s}
    for kind, r in rest.items():
        np.testing.assert_allclose(c["rest"][c["kind"] == kind], r, rtol=1e-14)
    assert c["ks"][c["kind"] == 1].tolist() == [2.0] * 12 and set(c["kd"][c["kind"] == 1]) == {0.5}
    n = normals(x, c["triangles"])
    assert np.all(n[:, front] > 0) and np.allclose(np.delete(n, front, axis=1), 0)  # counter-clockwise about +z / +y
    np.testing.assert_allclose(np.linalg.norm(n, axis=1) / 2, s * s / 2, rtol=1e-12)  # the grid's triangles


def test_cloth_pinned_names_and_indices():
    pins = {name: np.nonzero(one("cloth", resolution=[4, 3], spacing=0.1, pinned=name)["pinned"])[0].tolist()
            for name in ("top_corners", "top_edge", "corners", "none")}
    assert pins == {"top_corners": [0, 3], "top_edge": [0, 1, 2, 3], "corners": [0, 3, 8, 11], "none": []}
    assert np.nonzero(one("cloth", resolution=[4, 3], spacing=0.1, pinned=[5, 7])["pinned"])[0].tolist() == [5, 7]


# -- rope -----------------------------------------------------------------------------------
def test_rope_order_springs_and_pins():
    r = one("rope", start=[0, 1, 0], end=[2, 1, 0], segments=4, stretch={"ks": 5}, bend={"ks": 1, "kd": 0.2},
            pinned="both")
    np.testing.assert_allclose(r["positions"][:, 0], [0, 0.5, 1, 1.5, 2], rtol=0, atol=1e-15)
    assert r["pairs"].tolist() == [[0, 1], [1, 2], [2, 3], [3, 4], [0, 2], [1, 3], [2, 4]]
    np.testing.assert_allclose(r["rest"], [0.5] * 4 + [1.0] * 3, rtol=1e-15)
    assert r["pinned"].tolist() == [True, False, False, False, True]
    assert one("rope", start=[0, 0, 0], end=[1, 0, 0], segments=2)["pinned"].tolist() == [True, False, False]
    assert one("rope", start=[0, 0, 0], end=[1, 0, 0], segments=2, pinned="end")["pinned"].tolist() == [False, False, True]


def test_slack_rope_rest_length_and_arc():
    start, end, n, length = np.array([-1.0, 2.0, 0.5]), np.array([1.0, 2.0, 0.5]), 10, 3.0
    r = one("rope", start=start.tolist(), end=end.tolist(), segments=n, length=length, stretch={"ks": 1})
    x = r["positions"]
    np.testing.assert_allclose(r["rest"], length / n, rtol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(np.diff(x, axis=0), axis=1), length / n, rtol=1e-12)  # starts at rest
    np.testing.assert_allclose(x[0], start, atol=1e-14)
    np.testing.assert_allclose(x[-1], end, atol=1e-14)
    assert np.all(x[1:-1, 1] < 2.0) and np.allclose(x[:, 2], 0.5)  # hangs down, in the vertical plane of the chord


# -- soft bodies ----------------------------------------------------------------------------
def test_box_lattice_counts_and_surface():
    a, b, c = 4, 3, 5  # points per axis
    s = 0.1
    body = one("soft_body", shape="box", size=[0.3, 0.2, 0.4], spacing=s, center=[1, 2, 3], stiffness={"ks": 7})
    x = body["positions"]
    assert len(x) == a * b * c
    axis = (a - 1) * b * c + a * (b - 1) * c + a * b * (c - 1)
    faces = 2 * ((a - 1) * (b - 1) * c + (a - 1) * b * (c - 1) + a * (b - 1) * (c - 1))
    assert len(body["pairs"]) == axis + faces + 4 * (a - 1) * (b - 1) * (c - 1)
    np.testing.assert_allclose(x.mean(axis=0), [1, 2, 3], atol=1e-14)
    np.testing.assert_allclose(np.ptp(x, axis=0), [0.3, 0.2, 0.4], rtol=1e-14)
    tris = body["triangles"]
    assert len(tris) == 4 * ((a - 1) * (b - 1) + (b - 1) * (c - 1) + (a - 1) * (c - 1))
    assert is_closed_and_consistent(tris)
    assert enclosed_volume(x, tris) == pytest.approx(0.3 * 0.2 * 0.4, rel=1e-12)  # > 0: wound outward
    assert len(body["tets"]) == 6 * (a - 1) * (b - 1) * (c - 1) and np.all(signed_volumes(x, body["tets"]) > 0)


def test_sphere_lattice_against_brute_force():
    r, s = 0.35, 0.1
    body = lattice_body("sphere", (0.0, 0.0, 0.0), s, radius=r)
    x = body["positions"]
    grid = np.stack(np.meshgrid(*[np.arange(-5, 6)] * 3, indexing="ij"), -1).reshape(-1, 3) * s
    inside = grid[np.linalg.norm(grid, axis=1) <= r + 1e-12]
    assert sorted(map(tuple, np.round(x / s).astype(int).tolist())) == sorted(map(tuple, np.round(inside / s).astype(int).tolist()))
    lattice = np.round(x / s).astype(int)
    chebyshev = np.abs(lattice[:, None, :] - lattice[None, :, :]).max(axis=2)
    assert len(body["pairs"]) == int((chebyshev == 1).sum()) // 2  # the 26-neighbourhood, each pair once
    assert Scene.create(dt=1e-3).add_soft_body(shape="sphere", radius=r, spacing=s, stiffness={"ks": 1}).particle_count == len(x)
    assert is_closed_and_consistent(body["triangles"]) and enclosed_volume(x, body["triangles"]) > 0


@pytest.mark.parametrize("name", ["icosphere", "torus", "blob"])
def test_mesh_soft_body_volume_and_surface(name):
    scale, center = 0.3, np.array([0.0, 1.0, -2.0])
    body = one("soft_body", mesh=f"assets/{name}.obj", scale=scale, center=center.tolist(), stiffness={"ks": 50},
               total_mass=2.0)
    surface = trimesh.load(ASSETS / f"{name}.obj")
    x, tris = body["positions"], body["triangles"]
    assert enclosed_volume(x, tris) == pytest.approx(surface.volume * scale**3, rel=1e-6)
    assert signed_volumes(x, body["tets"]).sum() == pytest.approx(surface.volume * scale**3, rel=1e-6)
    assert is_closed_and_consistent(tris) and len(tris) == len(surface.faces)
    np.testing.assert_allclose((x.min(axis=0) + x.max(axis=0)) / 2, center, atol=1e-6)
    edges = {tuple(sorted(e)) for t in body["tets"].tolist() for e in itertools.combinations(t, 2)}
    assert {tuple(p) for p in body["pairs"].tolist()} == edges
    assert body["mass"].sum() == pytest.approx(2.0, rel=1e-12) and np.all(body["mass"] > 0)


# -- the global index layout -------------------------------------------------------------
def test_global_layout_of_particles_cloth_rope_and_soft_body():
    scene = Scene.create(dt=1e-3)
    scene.add_particles(position=[[0, 5, 0], [1, 5, 0]], mass=2.0)
    scene.add_cloth(resolution=[3, 2], spacing=0.1, origin=[0, 1, 0], stretch={"ks": 10}, mass=0.1, pinned="top_corners",
                    color=[0.2, 0.4, 0.6], back_color=[0.1, 0.1, 0.1], velocity=[0, 0, 1])
    scene.add_rope(start=[0, 0, 0], end=[1, 0, 0], segments=3, stretch={"ks": 20}, mass=0.3, radius=0.05)
    scene.add_soft_body(shape="box", size=[0.1, 0.1, 0.1], spacing=0.1, center=[0, -1, 0], stiffness={"ks": 30}, mass=0.4)
    scene.add_springs(pairs=[[0, 2], [1, 17]], ks=1.0)  # into the cloth and the soft body's last particle
    assert scene.particle_count == 2 + 6 + 4 + 8
    with pytest.raises(SceneError, match=r"springs\.0\.pairs\.0: particle index 20 out of range \(scene has 20"):
        Scene.create(dt=1e-3).add_particles(position=[[0, 0, 0]]).add_rope(start=[0, 0, 0], end=[1, 0, 0], segments=18) \
            .add_springs(pairs=[[0, 20]], ks=1.0)
    parts = mesh_parts(scene)
    assert [(p.key, p.offset) for p in parts] == [("cloth", 2), ("rope", 8), ("soft_body", 12)]
    model = build(scene)
    v = model.initial
    for p in parts:
        np.testing.assert_array_equal(v["x"][p.offset:p.offset + p.particle_count], p.arrays["positions"])
    assert v["mass"].tolist() == [2.0] * 2 + [0.1] * 6 + [0.3] * 4 + [0.4] * 8
    assert np.nonzero(v["pinned"])[0].tolist() == [2, 4, 8]  # cloth corners 0, 2; rope start
    np.testing.assert_array_equal(v["v"][2:8], [[0, 0, 0], [0, 0, 1], [0, 0, 0], [0, 0, 1], [0, 0, 1], [0, 0, 1]])
    assert v["radius"][8:12].tolist() == [0.05] * 4 and np.all(np.isinf(v["lifespan"])) and v["alive"].all()
    np.testing.assert_allclose(v["color"][2:8], [[0.2, 0.4, 0.6]] * 6)
    springs = model.springs
    assert springs["pairs"][:2].tolist() == [[0, 2], [1, 17]]
    cloth_pairs = grid_pairs(3, 2)["structural"] + 2
    np.testing.assert_array_equal(springs["pairs"][2:2 + len(cloth_pairs)], cloth_pairs)
    rope = springs["pairs"][2 + len(cloth_pairs):2 + len(cloth_pairs) + 3]
    assert rope.tolist() == [[8, 9], [9, 10], [10, 11]]
    assert len(springs["pairs"]) == 2 + 7 + 3 + 28 and springs["ks"][-28:].tolist() == [30.0] * 28
    tris, back = mesh_surfaces(parts)
    assert tris.min() == 2 and tris[:4].max() == 7 and tris[4:].min() == 12 and tris.max() == 19
    assert len(tris) == 4 + 12 and back.dtype == np.float32
    np.testing.assert_allclose(back[:4], [[0.1, 0.1, 0.1]] * 4)
    np.testing.assert_allclose(back[4:], [np.multiply(0.6, scene.soft_body[0].color)] * 12, rtol=1e-6)


# -- scene files --------------------------------------------------------------------------
SCENE_TOML = """
[simulation]
dt = 1e-3
steps = 3

[[particles]]
position = [[0, 3, 0]]

[[cloth]]
resolution = [5, 4]
spacing = 0.05
origin = [-0.1, 1.0, 0.0]
plane = "xz"
mass = 0.01
stretch = { ks = 200.0, kd = 0.1 }
shear = { ks = 50.0 }
pinned = "corners"
max_stretch = 1.1

[[rope]]
start = [0, 2, 0]
end = [1, 2, 0]
segments = 8
length = 1.2
pinned = "both"
stretch = { ks = 300.0, kd = 0.2 }

[[soft_body]]
mesh = "blob_here.obj"
scale = 0.1
center = [0, 0.5, 0]
stiffness = { ks = 100.0, kd = 0.1 }
total_mass = 0.5

[[soft_body]]
shape = "sphere"
radius = 0.2
spacing = 0.1
stiffness = { ks = 100.0 }

[[springs]]
pairs = [[0, 1]]
ks = 1.0
"""


def test_scene_file_round_trip_matches_the_python_builder(tmp_path, monkeypatch):
    shutil.copy(ASSETS / "blob.obj", tmp_path / "blob_here.obj")  # a mesh beside the scene file
    path = tmp_path / "scene.toml"
    path.write_text(SCENE_TOML)
    monkeypatch.chdir(REPO / "tests")  # neither the scene's folder nor the repository root
    loaded = load_scene(path)
    assert loaded.soft_body[0].mesh == str((tmp_path / "blob_here.obj").resolve())
    built = Scene.create(dt=1e-3, steps=3).add_particles(position=[[0, 3, 0]])
    built.add_cloth(resolution=[5, 4], spacing=0.05, origin=[-0.1, 1.0, 0.0], plane="xz", mass=0.01,
                    stretch={"ks": 200.0, "kd": 0.1}, shear={"ks": 50.0}, pinned="corners", max_stretch=1.1)
    built.add_rope(start=[0, 2, 0], end=[1, 2, 0], segments=8, length=1.2, pinned="both", stretch={"ks": 300.0, "kd": 0.2})
    built.add_soft_body(mesh=str((tmp_path / "blob_here.obj").resolve()), scale=0.1, center=[0, 0.5, 0],
                        stiffness={"ks": 100.0, "kd": 0.1}, total_mass=0.5)
    built.add_soft_body(shape="sphere", radius=0.2, spacing=0.1, stiffness={"ks": 100.0})
    built.add_springs(pairs=[[0, 1]], ks=1.0)
    assert loaded.model_dump() == built.model_dump()
    blob_count = len(mesh_parts(loaded)[2].arrays["positions"])
    count = loaded.particle_count
    assert count == 1 + 20 + 9 + blob_count + 33
    (tmp_path / "blob_here.obj").unlink()  # a repository path works from anywhere
    path.write_text(SCENE_TOML.replace("blob_here.obj", "assets/blob.obj"))
    assert load_scene(path).particle_count == count


@pytest.mark.parametrize("entry,where,message", [
    ("[[cloth]]\nresolution = [1, 4]\nspacing = 0.1", "cloth.0.resolution", "at least 2"),
    ("[[cloth]]\nresolution = [3, 3]\nspacing = 0", "cloth.0.spacing", "greater than 0"),
    ("[[cloth]]\nresolution = [3, 3]\nspacing = 0.1\nplane = \"yz\"", "cloth.0.plane", "'xy' or 'xz'"),
    ("[[cloth]]\nresolution = [3, 3]\nspacing = 0.1\npinned = \"top\"", "cloth.0.pinned", "'top_corners', 'top_edge'"),
    ("[[cloth]]\nresolution = [3, 3]\nspacing = 0.1\npinned = [9]", "cloth.0.pinned", "index 9 out of range"),
    ("[[cloth]]\nresolution = [3, 3]\nspacing = 0.1\nmax_stretch = 1.0", "cloth.0.max_stretch", "greater than 1"),
    ("[[cloth]]\nresolution = [3, 3]\nspacing = 0.1\nstretch = { ks = -1 }", "cloth.0.stretch.ks", "greater than or equal to 0"),
    ("[[cloth]]\nresolution = [3, 3]\nspacing = 0.1\ncolour = [1, 0, 0]", "cloth.0.colour", "unknown key"),
    ("[[cloth]]\nresolution = [3, 3]\nspacing = 0.1\nback_color = [2, 0, 0]", "cloth.0.back_color", "in [0, 1]"),
    ("[[cloth]]\nresolution = [50000, 50000]\nspacing = 0.1", "cloth.0.resolution", "more than 2**31 - 1"),
    ("[[cloth]]\nresolution = [3, 3]\nspacing = 1e5", "cloth.0.origin", "position_limit"),
    ("[[rope]]\nstart = [0, 0, 0]\nend = [0, 0, 0]\nsegments = 3", "rope.0.end", "must differ from start"),
    ("[[rope]]\nstart = [0, 0, 0]\nend = [1, 0, 0]\nsegments = 0", "rope.0.segments", "greater than or equal to 1"),
    ("[[rope]]\nstart = [0, 0, 0]\nend = [1, 0, 0]\nsegments = 3\npinned = \"middle\"", "rope.0.pinned", "'start'"),
    ("[[rope]]\nstart = [0, 0, 0]\nend = [1, 0]\nsegments = 3", "rope.0.end", "3-vector"),
    ("[[soft_body]]\nstiffness = { ks = 1 }", "soft_body.0", "give either shape"),
    ("[[soft_body]]\nshape = \"box\"\nspacing = 0.1\nstiffness = { ks = 1 }", "soft_body.0.size", "required for shape"),
    ("[[soft_body]]\nshape = \"box\"\nsize = [1, 1, 1]\nradius = 1\nspacing = 0.1\nstiffness = { ks = 1 }",
     "soft_body.0.radius", "not used by"),
    ("[[soft_body]]\nshape = \"box\"\nsize = [1, 1, 1]\nspacing = 0.1", "soft_body.0.stiffness", "required key"),
    ("[[soft_body]]\nshape = \"sphere\"\nradius = 0.1\nspacing = 0.1\nstiffness = { ks = 1 }", "soft_body.0.radius", "√3"),
    ("[[soft_body]]\nshape = \"sphere\"\nradius = 1\nspacing = 0.1\nmass = 1\ntotal_mass = 2\nstiffness = { ks = 1 }",
     "soft_body.0.total_mass", "not both"),
    ("[[soft_body]]\nshape = \"sphere\"\nradius = 100\nspacing = 0.01\nstiffness = { ks = 1 }", "soft_body.0.spacing",
     "more than 2**31 - 1"),
    ("[[soft_body]]\nmesh = \"assets/no_such.obj\"\nstiffness = { ks = 1 }", "soft_body.0.mesh", "no such file"),
    ("[[soft_body]]\nmesh = \"open.obj\"\nstiffness = { ks = 1 }", "soft_body.0.mesh", "not a closed surface"),
    ("[[soft_body]]\nmesh = \"assets/torus.obj\"\nstiffness = { ks = 1 }\npinned = [100000]", "soft_body.0.pinned",
     "out of range"),
])
def test_bad_mesh_entries_name_their_key(tmp_path, entry, where, message):
    (tmp_path / "open.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    path = tmp_path / "bad.toml"
    path.write_text(f"[simulation]\ndt = 1e-3\n\n{entry}\n")
    with pytest.raises(SceneError) as caught:
        load_scene(path)
    err = caught.value
    assert err.where() == where and message in err.message and "\n" not in str(err)


# -- physics ----------------------------------------------------------------------------------
def discrete_catenary(n: int, m: float, g: float, ks: float, rest: float, span: float):
    """H [N] and tan θ_i of a lumped-mass chain of n elastic segments (k_s, rest length r)
    between two pinned points at equal height `span` apart: tan θ_i = (i − (n−1)/2)·m g / H,
    tension T_i = H / cos θ_i, length r + T_i/k_s, and Σ L_i cos θ_i = span fixes H (bisection)."""
    i = np.arange(n)

    def width(h):
        tan = (i - (n - 1) / 2) * m * g / h
        cos = 1 / np.sqrt(1 + tan**2)
        return ((rest + h / cos / ks) * cos).sum() - span

    lo, hi = 1e-6, 1e6  # width grows with H
    for _ in range(200):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if width(mid) < 0 else (lo, mid)
    h = np.sqrt(lo * hi)
    return h, (i - (n - 1) / 2) * m * g / h


def test_hanging_chain_rests_on_the_discrete_catenary():
    n, m, g, ks, length, span = 20, 0.05, 9.81, 1e4, 2.4, 2.0
    scene = Scene.create(dt=5e-4, precision="f64")
    scene.add_rope(start=[-span / 2, 0, 0], end=[span / 2, 0, 0], segments=n, length=length, mass=m,
                   stretch={"ks": ks, "kd": 0.5}, pinned="both")
    scene.add_force("gravity", g=[0, -g, 0])
    scene.add_force("drag", kd=0.1)
    sim = Simulation(scene)
    for _ in range(40):
        sim.step(2000)
        if np.abs(sim.velocities()).max() < 1e-10:
            break
    assert np.abs(sim.velocities()).max() < 1e-10  # at rest
    x = sim.positions()
    d = np.diff(x, axis=0)
    h_expected, tan_expected = discrete_catenary(n, m, g, ks, length / n, span)
    lengths = np.linalg.norm(d, axis=1)
    h_measured = ks * (lengths - length / n) * d[:, 0] / lengths  # horizontal tension in each spring
    np.testing.assert_allclose(h_measured, h_expected, rtol=1e-6)
    np.testing.assert_allclose(d[:, 1] / d[:, 0], tan_expected, rtol=1e-3)
    assert (lengths.max() / (length / n) - 1) < 0.01  # stiff: stretch below 1 %
    assert np.abs(x[:, 2]).max() == 0 and x[n // 2, 1] < -0.5  # it sags, in its plane


def hanging_cloth(max_stretch=None, steps=3000, pinned="top_edge"):
    scene = Scene.create(dt=2e-3, steps=steps, precision="f64")
    scene.add_force("gravity", g=[0, -9.81, 0])
    scene.add_force("drag", kd=0.02)
    springs = {"ks": 20.0, "kd": 0.05}
    spec = dict(resolution=[10, 10], spacing=0.1, mass=0.01, stretch=springs, shear=springs, pinned=pinned)
    if max_stretch is not None:
        spec["max_stretch"] = max_stretch
    return scene.add_cloth(**spec)


def max_strain(x: np.ndarray, nx=10, ny=10, spacing=0.1) -> float:
    families = grid_pairs(nx, ny)
    pairs = np.concatenate([families["structural"], families["shear"]])
    rest = np.where(np.arange(len(pairs)) < len(families["structural"]), spacing, spacing * np.sqrt(2))
    return float((np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) / rest).max())


def test_strain_limiting_keeps_a_soft_cloth_within_its_limit():
    free = Simulation(hanging_cloth()).run(every=3000)
    assert max_strain(free.x[-1]) > 1.25  # sags well beyond 10 % without the limit
    limited = Simulation(hanging_cloth(1.1)).run(every=3000)
    assert np.abs(limited.v[-1]).max() < 1e-3  # at rest
    assert 1.099 < max_strain(limited.x[-1]) <= 1.1 + 2e-3  # measured 1.1010 (8 Jacobi iterations per step)
    assert np.all(limited.x[-1][:10] == limited.x[0][:10])  # pinned particles stay put


def test_strain_limiting_corrects_velocities_and_is_deterministic():
    # symplectic Euler: x' = x + h v'. The limit's Δx comes with v += Δx/h, so x_{k+1} − x_k = h v_{k+1}
    # holds to round-off at every step, also at the steps where the limit moves particles
    h = 2e-3
    runs = []
    for _ in range(2):
        sim = Simulation(hanging_cloth(1.1))
        frames = sim.run(steps=200, every=1)
        runs.append(frames.x)
        x, v = frames.x, frames.v
        np.testing.assert_allclose(x[1:] - x[:-1], h * v[1:], rtol=0, atol=1e-15)
        assert max_strain(x[-1]) <= 1.1 + 2e-3
    assert np.array_equal(runs[0], runs[1])


def test_strain_limiting_is_the_same_in_the_parallel_and_the_serial_path(monkeypatch):
    from taichi_particles.engine import system

    def run():
        scene = Scene.create(dt=2e-3, steps=60, precision="f64")
        scene.add_force("gravity", g=[0, -9.81, 0])
        springs = {"ks": 20.0, "kd": 0.05}
        scene.add_cloth(resolution=[64, 64], spacing=0.1, mass=0.01, stretch=springs, shear=springs,
                        pinned="top_edge", max_stretch=1.1)
        sim = Simulation(scene)
        return sim.system.serial, sim.run(every=60).x[-1]

    monkeypatch.setitem(system.SERIAL_BELOW, "cpu", -float("inf"))  # force each path
    parallel, x_parallel = run()
    monkeypatch.setitem(system.SERIAL_BELOW, "cpu", float("inf"))
    serial, x_serial = run()
    assert (parallel, serial) == (False, True)
    assert np.array_equal(x_parallel, x_serial)  # a gather per particle: no race, no order dependence
    assert max_strain(x_parallel, 64, 64) <= 1.1 + 0.02


# -- the trajectory records the topology --------------------------------------------------------
@pytest.mark.parametrize("suffix", ["npz", "h5"])
def test_trajectory_holds_triangles_and_back_colours(tmp_path, suffix):
    scene = Scene.create(dt=1e-3, steps=4)
    scene.add_cloth(resolution=[3, 3], spacing=0.1, stretch={"ks": 10}, color=[0.9, 0.5, 0.1], back_color=[0.2, 0.3, 0.4])
    scene.add_rope(start=[0, 1, 0], end=[1, 1, 0], segments=2, stretch={"ks": 10})
    scene.add_soft_body(shape="box", size=[0.1, 0.1, 0.1], spacing=0.1, center=[0, -1, 0], stiffness={"ks": 10})
    sim = Simulation(scene)
    assert sim.record(tmp_path / f"traj.{suffix}", every=2) == 3  # frames at steps 0, 2, 4
    data = load_trajectory(tmp_path / f"traj.{suffix}")
    tris, back = data["triangles"], data["back_color"]
    assert tris.shape == (8 + 12, 3) and tris.dtype == np.int64 and back.shape == (20, 3) and back.dtype == np.float32
    assert tris[:8].max() == 8 and tris[8:].min() == 12 and tris.max() == 19  # cloth 0-8, rope 9-11, box 12-19
    np.testing.assert_allclose(back[:8], [[0.2, 0.3, 0.4]] * 8, rtol=1e-7)
    np.testing.assert_allclose(back[8:], [[0.21, 0.42, 0.27]] * 12, rtol=1e-6)  # 0.6 × the default green
    x0 = data["x"][0]
    assert np.all(normals(x0, tris[:8])[:, 2] > 0)
    assert enclosed_volume(x0.astype(np.float64), tris[8:]) == pytest.approx(1e-3, rel=1e-5)


def test_rope_only_trajectory_has_no_triangles():
    scene = Scene.create(dt=1e-3, steps=2).add_rope(start=[0, 0, 0], end=[1, 0, 0], segments=2, stretch={"ks": 1})
    static = Simulation(scene).run().static
    assert "triangles" not in static and "back_color" not in static
    assert static["springs"].tolist() == [[0, 1], [1, 2]]


# -- the guide's page (docs/guide/cloth.md, moved from the README) ---------------------------
def test_readme_mesh_examples_load(tmp_path):
    readme = (REPO / "docs" / "guide" / "cloth.md").read_text()
    section = readme.split("# Cloth, ropes and soft bodies", 1)[1].split("\n## ", 1)[0]
    toml = re.search(r"```toml\n(.*?)```", section, re.S).group(1)
    path = tmp_path / "meshes.toml"
    path.write_text(toml)
    scene = load_scene(path)
    assert (len(scene.cloth), len(scene.rope), len(scene.soft_body)) == (1, 1, 2)
    assert scene.particle_count == sum(p.particle_count for p in mesh_parts(scene))
