"""Drawing emitter particles: blend modes, opacity, dead slots and streaks, in both renderers
(GGUI where a Vulkan is usable), from synthetic Looks and frames, and the emitter table of
a trajectory file.

Closed forms (render/_trans_layer.py): a transparent particle of radius r [m] at depth z [m]
projects to ρ = r f / z px; at a pixel d px from its centre its weight is w = α (1 − d²/ρ²).
Additive: the pixel gains rgb·w, so overlapping particles add.  Alpha over black:
rgb·w for one layer, and never more than rgb for any number of layers.
"""
import json

import numpy as np
import pytest

from taichi_particles import Trajectory
from taichi_particles.errors import TrajectoryError
from taichi_particles.io.header import EmitterLook
from taichi_particles.render import Camera, SoftwareRenderer, make_renderer, probe_info, vulkan_available
from taichi_particles.render.draw import draw_frame
from taichi_particles.render.look import Look, look_for_trajectory
from taichi_particles.scene.schema import RenderSpec, validated

W, H = 160, 90
EYE = dict(position=[0.0, 0.0, 3.0], lookat=[0.0, 0.0, 0.0], fov=45.0)
CAM = Camera(position=(0.0, 0.0, 3.0), lookat=(0.0, 0.0, 0.0), fov=45.0)
FIRE = np.array([0.9, 0.5, 0.2], np.float32)
N = 8  # slot 0: a plain (group) particle; slots 1..7: one emitter


@pytest.fixture(scope="module")
def software():
    return SoftwareRenderer(W, H)


@pytest.fixture(scope="module")
def ggui():
    if not vulkan_available():
        pytest.skip(f"GGUI offscreen rendering unavailable: {probe_info()['reason']}")
    r, _ = make_renderer("ggui", W, H)
    yield r
    r.close()


@pytest.fixture(params=["software", "ggui"])
def renderer(request):
    return request.getfixturevalue(request.param)


def look(blend="additive", streak=0.0, offset=1, capacity=N - 1):
    spec = validated(RenderSpec, dict(width=W, height=H, background=[0, 0, 0], ground=False, camera=EYE))
    color = np.tile(FIRE, (N, 1))
    color[0] = (0.2, 0.9, 0.3)
    radius = np.full(N, 0.1, np.float32)
    emitters = [EmitterLook(offset=offset, capacity=capacity, blend=blend, streak=streak)]
    return Look(spec, CAM, color, radius, np.zeros((0, 2), np.int64), [], emitters=emitters)


def frame(x, alive, opacity=0.35, v=None):
    """Slot 0 (plain) stays far off screen; slots 1.. at x (k, 3), the rest dead."""
    pos = np.full((N, 3), [0.0, 50.0, 0.0])
    pos[1:1 + len(x)] = x
    live = np.zeros(N, bool)
    live[0] = True
    live[1:1 + len(alive)] = alive
    vel = np.zeros((N, 3)) if v is None else np.asarray(v, float)
    return {"x": pos, "v": vel, "alive": live, "opacity": np.full(N, opacity, np.float32)}


def centre_px(p, r=0.1):
    """Pixel (row, col) holding the projection of p, and d²/ρ² of that pixel's centre."""
    (px, py), = CAM.project([p], W, H)[0]
    col, row = int(px), int(py)
    rho = CAM.pixel_radius(r, 3.0 - p[2], H)
    return row, col, ((col + 0.5 - px) ** 2 + (row + 0.5 - py) ** 2) / rho ** 2


def test_additive_particles_add_up_where_they_overlap(renderer):
    p, q = np.array([0.0, 0.0, 0.0]), np.array([0.12, 0.0, 0.0])  # 0.12 m apart, radii 0.1 m
    both = draw_frame(renderer, look(), frame([p, q], [True, True])).astype(int)
    first = draw_frame(renderer, look(), frame([p, q], [True, False])).astype(int)
    second = draw_frame(renderer, look(), frame([p, q], [False, True])).astype(int)
    assert np.abs(both - (first + second)).max() <= 1  # adds (±1: each picture rounds to 8 bits)
    row, col, d2 = centre_px((p + q) / 2)
    assert both[row, col, 0] > first[row, col, 0] + 20 and both[row, col, 0] > second[row, col, 0] + 20
    row, col, d2 = centre_px(p)  # a single particle: 255 rgb α (1 − d²/ρ²)
    assert np.allclose(first[row, col], 255 * FIRE * 0.35 * (1 - d2), atol=1.0)
    twice = draw_frame(renderer, look(), frame([p, p], [True, True])).astype(int)
    assert np.allclose(twice[row, col], 2 * 255 * FIRE * 0.35 * (1 - d2), atol=1.5)


def test_alpha_particles_never_exceed_their_colour(renderer):
    p = np.array([0.0, 0.0, 0.0])
    row, col, d2 = centre_px(p)
    one = draw_frame(renderer, look("alpha"), frame([p], [True], opacity=0.6))
    assert np.allclose(one[row, col], 255 * FIRE * 0.6 * (1 - d2), atol=1.0)  # a·colour over black
    rng = np.random.default_rng(4)
    crowd = rng.normal(0.0, 0.05, (N - 1, 3))  # seven puffs on top of one another
    many = draw_frame(renderer, look("alpha"), frame(crowd, [True] * (N - 1), opacity=0.9)).astype(int)
    assert (many <= np.ceil(255 * FIRE) + 1).all()
    assert many[row, col, 0] > 255 * 0.9 * FIRE[0] * 0.8  # and it is dense where they pile up


def test_dead_slots_are_not_drawn(software):
    p, dead = np.array([-0.4, 0.0, 0.0]), np.array([0.4, 0.0, 0.0])
    img = draw_frame(software, look(), frame([p, dead], [True, False], opacity=1.0))
    row, col, _ = centre_px(dead)
    assert (img[row - 5:row + 6, col - 5:col + 6] == 0).all()
    row, col, d2 = centre_px(p)
    assert np.allclose(img[row, col], 255 * FIRE * (1 - d2), atol=1.0)
    empty = draw_frame(software, look(), frame([p, dead], [False, False]))
    assert not empty.any()  # every emitter slot dead, the plain particle off screen: black


def test_a_streak_covers_x_minus_v_streak_to_x_and_not_beyond(renderer):
    head, v, streak, r = np.array([0.6, 0.0, 0.0]), np.array([8.0, 0.0, 0.0]), 0.1, 0.1
    tail = head - v * streak  # (−0.2, 0, 0)
    f = frame([head], [True], opacity=0.5, v=np.tile(v, (N, 1)))
    img = draw_frame(renderer, look(streak=streak), f).astype(int)
    (xa, ya), (xb, _) = CAM.project([tail, head], W, H)[0]
    rho = CAM.pixel_radius(r, 3.0, H)
    row = int(ya)
    dy2 = (row + 0.5 - ya) ** 2 / rho ** 2
    inside = np.arange(int(np.ceil(xa)), int(xb))  # columns whose centres lie between the ends
    expect = 255 * FIRE[0] * 0.5 * (1 - dy2)  # along the streak, the weight depends on the distance only
    assert np.allclose(img[row, inside, 0], expect, atol=1.0)
    lit = np.nonzero(img.max(axis=2) > 0)
    assert lit[1].min() >= xa - rho - 1 and lit[1].max() <= xb + rho  # round caps, nothing beyond
    assert lit[0].min() >= ya - rho - 1 and lit[0].max() <= ya + rho
    # a streak of zero length (v = 0) is the disc of the same particle
    still = draw_frame(renderer, look(streak=streak), frame([head], [True], opacity=0.5)).astype(int)
    disc = draw_frame(renderer, look(streak=0.0), frame([head], [True], opacity=0.5)).astype(int)
    assert disc.any() and np.abs(still - disc).max() <= 1


def test_opaque_geometry_hides_additive_particles_behind_it(renderer):
    wall = np.array([[-3, -3, 0.5], [0, -3, 0.5], [0, 3, 0.5], [-3, 3, 0.5]])  # left half, in front
    tris = [[0, 1, 2], [0, 2, 3]]
    behind, seen = [-0.3, 0.0, 0.0], [0.3, 0.0, 0.0]
    images = []
    for x in ([], [behind, seen]):
        renderer.begin_frame(CAM, background=(0, 0, 0))
        renderer.mesh(wall, tris, color=(0.2, 0.2, 0.8))
        if x:
            renderer.particles(x, FIRE, 0.1, blend="additive", alpha=1.0)
        images.append(renderer.end_frame().astype(int))
    wall_only, with_fire = images
    row, col, _ = centre_px(np.array(behind))
    assert (with_fire[row - 3:row + 4, col - 3:col + 4] == wall_only[row - 3:row + 4, col - 3:col + 4]).all()
    row, col, d2 = centre_px(np.array(seen))
    assert np.allclose(with_fire[row, col], 255 * FIRE * (1 - d2), atol=1.0)


def test_plain_particles_stay_opaque_balls_and_emitter_slots_are_not(software):
    lk = look(blend="alpha")
    assert lk.shown.tolist() == [True] + [False] * (N - 1)
    f = frame([[0.0, 0.0, 0.0]], [True], opacity=0.0)  # a fully transparent emitter particle
    f["x"][0] = [0.5, 0.0, 0.0]  # the plain particle on screen: lit, green
    img = draw_frame(software, lk, f)
    row, col, _ = centre_px(np.array([0.5, 0.0, 0.0]))
    assert img[row, col, 1] > 150 and img[row, col, 0] < 100
    row, col, _ = centre_px(np.array([0.0, 0.0, 0.0]))
    assert not img[row, col].any()


def write(tmp_path, table, name="t.npz"):
    """A two-particle trajectory file whose static data holds `table` as its emitters entry."""
    spec = validated(RenderSpec, dict(width=W, height=H, background=[0, 0, 0], ground=False, camera=EYE))
    static = {"color": np.tile(FIRE, (2, 1)), "radius": np.full(2, 0.1, np.float32),
              "springs": np.zeros((0, 2), np.int64), "ground": np.zeros(0), "render": spec.model_dump_json(),
              "emitters": table if isinstance(table, str) else json.dumps(table)}
    traj = Trajectory(static)
    x = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
    traj.add(0.0, {"x": x, "v": np.zeros_like(x), "alive": np.array([True, False]),
                   "opacity": np.array([0.35, 0.35], np.float32)})
    return traj.save(tmp_path / name)


def test_an_emitter_table_in_a_file_is_read_and_drawn(tmp_path, software):
    from taichi_particles import read_trajectory

    path = write(tmp_path, [{"offset": 0, "capacity": 2, "blend": "additive", "streak": 0.0}])
    with read_trajectory(path) as data:
        lk = look_for_trajectory(data, {}, str(path))
        img = draw_frame(software, lk, data.frame(0))
    assert lk.emitters == [EmitterLook(offset=0, capacity=2, blend="additive", streak=0.0)]
    row, col, d2 = centre_px(np.array([0.0, 0.0, 0.0]))
    assert np.allclose(img[row, col], 255 * FIRE * 0.35 * (1 - d2), atol=1.0)
    row, col, _ = centre_px(np.array([0.5, 0.0, 0.0]))  # slot 1 is dead
    assert not img[row, col].any()


GOOD = {"offset": 0, "capacity": 2, "blend": "alpha", "streak": 0.0}


@pytest.mark.parametrize("table, where", [
    ("[{", "emitters"),
    ({"offset": 0}, "emitters"),
    (["alpha"], "emitters.0"),
    ([{**GOOD, "blend": "glow"}], "emitters.0.blend"),
    ([{**GOOD, "streak": -0.1}], "emitters.0.streak"),
    ([{**GOOD, "offset": "0"}], "emitters.0.offset"),
    ([{k: v for k, v in GOOD.items() if k != "capacity"}], "emitters.0.capacity"),
    ([{**GOOD, "colour": [1, 0, 0]}], "emitters.0.colour"),
    ([{**GOOD, "capacity": 3}], "emitters.0.capacity"),
    ([{**GOOD, "capacity": 1}, {**GOOD, "capacity": 1}], "emitters.1.offset"),
])
def test_a_malformed_emitter_table_in_a_file_is_a_scene_error(tmp_path, table, where):
    from taichi_particles import read_trajectory

    path = write(tmp_path, table)
    with read_trajectory(path) as data, pytest.raises(TrajectoryError) as err:
        look_for_trajectory(data, {}, str(path))
    assert str(err.value).startswith(f"{path}: {where}: ") and "\n" not in str(err.value)


def test_render_refuses_a_malformed_emitter_table_in_one_line(tmp_path, capsys):
    from taichi_particles.cli import main

    path = write(tmp_path, [{**GOOD, "blend": "glow"}], "bad.npz")
    assert main(["render", str(path), "--frames", str(tmp_path / "f"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "emitters.0.blend" in err[0] and "bad.npz" in err[0]


def test_streaks_validate_their_inputs(software):
    software.begin_frame(CAM)
    with pytest.raises(ValueError, match="blend"):
        software.streaks([[0, 0, 0]], [[1, 0, 0]], blend="glow")
    with pytest.raises(ValueError, match="end must have 1 rows"):
        software.streaks([[0, 0, 0]], [[1, 0, 0], [2, 0, 0]])
    software.end_frame()
