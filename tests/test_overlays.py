"""Overlays ([render] trails, color_by, hud, vectors): pixels where the recorded positions,
the colormap and the projected velocity say, with one small software renderer."""
import imageio.v3 as iio
import matplotlib
import numpy as np
import pytest

from taichi_particles import Trajectory
from taichi_particles.cli import main
from taichi_particles.render import Camera, SoftwareRenderer
from taichi_particles.render.draw import draw_frame
from taichi_particles.render.look import Look
from taichi_particles.render.overlays import ARROW_COLOR, HUD_COLOR, LEGEND_MARGIN, Overlays, round_length, scale_bar
from taichi_particles.scene.schema import RenderSpec, validated

W, H = 160, 120
CAM = dict(position=[0.0, 1.0, 6.0], lookat=[0.0, 1.0, 0.0], fov=45.0)
G = np.array([0.0, -9.81, 0.0])


@pytest.fixture(scope="module")
def sr():
    return SoftwareRenderer(W, H)


def make(n, color=(1.0, 1.0, 1.0), radius=0.03, **render):
    spec = validated(RenderSpec, dict(width=W, height=H, background=[0, 0, 0], ground=False, camera=CAM, **render))
    cam = Camera(position=tuple(CAM["position"]), lookat=tuple(CAM["lookat"]), fov=CAM["fov"])
    look = Look(spec, cam, np.tile(np.float32(color), (n, 1)), np.full(n, radius, np.float32),
                np.zeros((0, 2), np.int64), [], mass=np.full(n, 2.0))
    return look, Overlays(spec, n, look.mass)


def frame(x, v, **more):
    x = np.asarray(x, np.float64).reshape(-1, 3)
    return {"x": x, "v": np.asarray(v, np.float64).reshape(-1, 3), "alive": np.ones(len(x), bool), **more}


def draw(sr, look, ov, f, t=0.0):
    img = draw_frame(sr, look, f, overlays=ov, t=t)
    ov.advance()
    return img


def pixel(look, p):
    xy, _ = look.camera.project(np.asarray(p, np.float64), W, H)
    return np.floor(xy[0]).astype(int)


def near(img, xy, r=1):
    """The brightest pixel (sum of channels) within r px of xy = (column, row)."""
    c, row = xy
    patch = img[max(row - r, 0):row + r + 1, max(c - r, 0):c + r + 1].reshape(-1, 3).astype(int)
    return patch[patch.sum(axis=1).argmax()]


def projectile(k):
    """A ball thrown at (3, 4) m/s from (−1.5, 0.3, 0): x(t), v(t) at t = 0.1 k [s]."""
    t = 0.1 * k
    v0 = np.array([3.0, 4.0, 0.0])
    return np.array([-1.5, 0.3, 0.0]) + v0 * t + 0.5 * G * t * t, v0 + G * t


def test_a_trail_passes_through_the_recorded_positions_and_fades(sr):
    look, ov = make(1, trails=8)
    for k in range(7):
        x, v = projectile(k)
        img = draw(sr, look, ov, frame(x, v), 0.1 * k)
    bright = []
    for k in range(6):  # the midpoints of the 6 recorded segments (the straight lines between frames)
        mid = 0.5 * (projectile(k)[0] + projectile(k + 1)[0])
        value = near(img, pixel(look, mid)).sum()
        bright.append(value)
        assert value > 60, (k, value)
    end = pixel(look, projectile(0)[0])  # the trail's oldest end: the first frame's position
    assert near(img, end).sum() > 30
    assert bright[-1] > bright[0]  # newer segments are brighter: c = bg + (1 − (j − 1)/N)(colour − bg)
    # the newest segment (j = 1) is the particle's own colour, white; the oldest (j = 6): fade 1 − 5/8
    assert near(img, pixel(look, 0.5 * (projectile(5)[0] + projectile(6)[0])), 0).min() >= 250
    above = pixel(look, projectile(3)[0] + [0.0, 0.4, 0.0])
    assert near(img, above, 2).sum() == 0  # nothing drawn off the path


def test_a_trail_breaks_where_the_slot_was_reborn(sr):
    look, ov = make(1, trails=8)
    pos = [np.array([-1.5 + 0.5 * k, 1.0, 0.0]) for k in range(6)]
    ages = [0.0, 0.1, 0.2, 0.0, 0.1, 0.2]  # reborn between frames 2 and 3
    for k in range(6):
        img = draw(sr, look, ov, frame(pos[k], [5.0, 0.0, 0.0], age=np.array([ages[k]])))
    drawn = [near(img, pixel(look, 0.5 * (pos[k] + pos[k + 1]))).sum() for k in range(5)]
    assert drawn[3] > 60 and drawn[4] > 60  # after the rebirth
    assert drawn[0] == drawn[1] == drawn[2] == 0  # across and before the rebirth: no line


def test_color_by_speed_gives_the_fastest_the_top_colour_and_the_slowest_the_bottom(sr):
    xs = [[-1.2, 1.0, 0.0], [0.0, 1.0, 0.0], [1.2, 1.0, 0.0]]
    vs = [[0.5, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, -4.0]]  # speeds 0.5, 2, 4 m/s
    look, ov = make(3, radius=0.2, color_by="speed")
    f = frame(xs, vs)
    cmap = matplotlib.colormaps["viridis"]
    colors = ov.colors(f, look.color, f["alive"])
    assert ov.range == (0.5, 4.0)  # automatic: the first frame's [min, max]
    assert np.allclose(colors[2], cmap(1.0)[:3]) and np.allclose(colors[0], cmap(0.0)[:3])
    assert np.allclose(colors[1], cmap((2.0 - 0.5) / 3.5)[:3])
    img = draw(sr, look, Overlays(look.spec, 3), f)
    for i, want in ((0, cmap(0.0)[:3]), (2, cmap(1.0)[:3])):  # the lit ball: colour × one shade factor
        got = near(img, pixel(look, xs[i]), 0).astype(float)
        assert got.sum() > 60
        assert np.dot(got, want) / np.linalg.norm(got) / np.linalg.norm(want) > 0.998


def test_an_automatic_range_is_fixed_after_the_first_frames_and_a_given_one_is_kept(sr):
    from taichi_particles.render.overlays import AUTO_FRAMES

    look, ov = make(2, color_by="height")
    for k in range(AUTO_FRAMES):
        ov.colors(frame([[0, 1.0 + 0.1 * k, 0], [0, 0.5, 0]], np.zeros((2, 3))), look.color, np.ones(2, bool))
    assert ov.range == pytest.approx((0.5, 1.0 + 0.1 * (AUTO_FRAMES - 1)))
    colors = ov.colors(frame([[0, 9.0, 0], [0, -3.0, 0]], np.zeros((2, 3))), look.color, np.ones(2, bool))
    assert ov.range == pytest.approx((0.5, 1.0 + 0.1 * (AUTO_FRAMES - 1)))  # fixed: clipped to the ends
    cmap = matplotlib.colormaps["viridis"]
    assert np.allclose(colors, [cmap(1.0)[:3], cmap(0.0)[:3]])
    look, ov = make(1, color_by="temperature", color_range=[300.0, 1300.0], colormap="inferno")
    c = ov.colors(frame([0, 1, 0], [0, 0, 0], temperature=np.array([800.0])), look.color, np.ones(1, bool))
    assert np.allclose(c[0], matplotlib.colormaps["inferno"](0.5)[:3])


def test_the_legend_bar_shows_the_colormap_top_to_bottom(sr):
    look, ov = make(2, color_by="speed", colormap="magma")
    img = draw(sr, look, ov, frame([[-1, 1, 0], [1, 1, 0]], [[1, 0, 0], [3, 0, 0]]))
    x0, y0, x1, y1 = ov.legend_box(W, H)
    bar = img[y0:y1, x0:x1].astype(int)
    s = 1.0 - np.arange(y1 - y0) / (y1 - y0 - 1)
    want = np.rint(matplotlib.colormaps["magma"](s)[:, :3] * 255).astype(int)
    assert np.array_equal(bar, np.repeat(want[:, None], x1 - x0, axis=1))
    assert x1 == W - LEGEND_MARGIN
    plain = draw_frame(sr, look, frame([[-1, 1, 0], [1, 1, 0]], [[1, 0, 0], [3, 0, 0]]))
    assert (img[:y0 - 1, x0 - 40:] != plain[:y0 - 1, x0 - 40:]).any()  # the quantity's label above it
    assert (img[y0:y0 + 12, x0 - 30:x0 - 2] != plain[y0:y0 + 12, x0 - 30:x0 - 2]).any()  # "4" (the top)


def test_the_hud_shows_the_time_and_a_round_scale_bar(sr):
    look, ov = make(1, hud=True)
    f = frame([0, 1, 0], [0, 0, 0])
    a, b, c = (draw(sr, look, ov, f, t) for t in (0.5, 1.25, 0.5))
    corner = np.s_[:H // 4, :W // 2]
    assert (a[corner] != b[corner]).any() and np.array_equal(a[corner], c[corner])  # "t = 0.50 s" ≠ "t = 1.25 s"
    assert np.array_equal(a[H // 4:], b[H // 4:])  # the rest does not change with t
    length, px = scale_bar(look.camera, W, H)
    d, f_px = 6.0, (H / 2) / np.tan(np.radians(22.5))
    assert px == pytest.approx(length * f_px / d)  # one metre at the look-at distance spans f/d px
    assert length == round_length(0.2 * W * d / f_px) == 1.0  # 1.93 m → 1 m
    assert round_length(0.0734) == pytest.approx(0.05) and round_length(230.0) == pytest.approx(200.0)
    rows = [r for r in range(H // 2, H) if (a[r] == HUD_COLOR).all(axis=1).sum() > 10]
    assert rows, "no scale bar"
    run = (a[rows[0]] == HUD_COLOR).all(axis=1)
    assert abs(int(run.sum()) - px) <= 1 and run[LEGEND_MARGIN] and not run[:LEGEND_MARGIN].any()
    look_off, ov_off = make(1)
    assert not ov_off.active and np.array_equal(draw_frame(sr, look_off, f), ov_off.draw_image(draw_frame(sr, look_off, f), look.camera, 1.0))


def on_arrow(img, look, start, end):
    """Fraction of points 30–70% along start → end whose pixel (±1) has the arrow's colour."""
    hits = 0
    for s in np.linspace(0.3, 0.7, 9):
        got = near(img, pixel(look, start + s * (end - start)))
        hits += np.abs(got - np.rint(np.multiply(ARROW_COLOR["velocity"], 255))).max() <= 3
    return hits / 9


def test_a_velocity_arrow_lies_along_the_projected_velocity(sr):
    look, ov = make(2, vectors={"particles": [1], "scale": 0.5})
    x = np.array([[-1.0, 0.5, 0.0], [0.0, 0.5, 0.0]])
    v = np.array([[0.0, 3.0, 0.0], [2.0, 1.5, 0.0]])
    img = draw(sr, look, ov, frame(x, v))
    assert on_arrow(img, look, x[1], x[1] + 0.5 * v[1]) == 1.0
    assert on_arrow(img, look, x[0], x[0] + 0.5 * v[0]) == 0.0  # particle 0 was not chosen
    assert on_arrow(img, look, x[1], x[1] + 0.5 * v[1] * [1, -1, 1]) == 0.0


def test_a_force_arrow_is_m_dv_over_dt_between_frames(sr):
    look, ov = make(1, vectors={"particles": [0], "quantity": "force", "scale": 0.05})
    xs = []
    for k in range(2):  # falling freely: f = m Δv / Δt = m g = 2 kg × 9.81 m/s² = 19.6 N downwards
        x, v = projectile(k)
        xs.append(x)
        img = draw(sr, look, ov, frame(x, v), 0.1 * k)
    start, end = xs[1], xs[1] + 0.05 * 2.0 * G  # 0.98 m long, straight down
    hits = 0
    for s in np.linspace(0.3, 0.7, 9):
        got = near(img, pixel(look, start + s * (end - start)))
        hits += np.abs(got - np.rint(np.multiply(ARROW_COLOR["force"], 255))).max() <= 3
    assert hits == 9


def write_trajectory(path, **render):
    spec = validated(RenderSpec, dict(width=W, height=H, background=[0, 0, 0], ground=False, camera=CAM,
                                      renderer="software", fps=10, **render))
    static = {"color": np.ones((1, 3), np.float32), "radius": np.full(1, 0.05, np.float32),
              "springs": np.zeros((0, 2), np.int64), "ground": np.zeros(0), "render": spec.model_dump_json()}
    traj = Trajectory(static)
    for k in range(4):
        x, v = projectile(k)
        traj.add(0.1 * k, {"x": x[None], "v": v[None], "alive": np.ones(1, bool)})
    return traj.save(path)


def test_render_traj_draws_trails_colours_legend_and_hud(tmp_path):
    path = write_trajectory(tmp_path / "throw.npz", trails=5, color_by="speed", hud=True,
                            vectors={"particles": [0]})
    out = tmp_path / "frames"
    assert main(["render", str(path), "--frames", str(out), "--quiet"]) == 0
    imgs = [iio.imread(p) for p in sorted(out.glob("*.png"))]
    assert len(imgs) == 4
    corner = np.s_[:H // 4, :W // 2]
    assert all((imgs[k][corner] != imgs[k + 1][corner]).any() for k in range(3))  # t = 0.00, 0.10, ... s
    top = np.rint(np.multiply(matplotlib.colormaps["viridis"](1.0)[:3], 255))
    x0, y0, x1, _ = Overlays(validated(RenderSpec, {"color_by": "speed"}), 1).legend_box(W, H)
    assert np.array_equal(imgs[0][y0, x0], top)


def test_bad_vectors_are_one_line_errors_naming_the_key(tmp_path, capsys):
    for vectors, key in (({"particles": [3]}, "render.vectors.particles"),
                         ({"particles": [0], "quantity": "force"}, "render.vectors.quantity")):
        path = write_trajectory(tmp_path / "t.npz", vectors=vectors)
        assert main(["render", str(path), "--frames", str(tmp_path / "f"), "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and key in err[0], err


def test_bench_trails_times_full_rings():
    from taichi_particles.tools.bench.render_timing import bench_trails

    rows = bench_trails(sizes=(200,), width=64, height=48, repeats=2, trails=4)
    assert [(r["n"], r["drawn"], r["frames"], r["status"]) for r in rows] == [(200, "opaque + trails 4", 2, "ok")]


def test_the_readme_example_is_a_valid_render_table():
    from pathlib import Path

    import tomllib

    readme = (Path(__file__).parent.parent / "docs" / "guide" / "rendering.md").read_text()  # moved from the README
    section = readme.split("## Showing the physics", 1)[1]
    table = tomllib.loads(section.split("```toml\n", 1)[1].split("```", 1)[0])["render"]
    spec = validated(RenderSpec, table)
    assert (spec.trails, spec.color_by, spec.color_range, spec.hud) == (30, "speed", (0.0, 12.0), True)
    assert spec.vectors.particles == [0, 5] and spec.vectors.scale == 0.1


def test_run_out_draws_the_overlays_at_the_frames_simulated_time(tmp_path):
    scene = tmp_path / "throw.toml"
    scene.write_text("[simulation]\ndt = 0.01\nduration = 0.3\n\n[[particles]]\nposition = [[0.0, 1.0, 0.0]]\n"
                     "velocity = [[2.0, 3.0, 0.0]]\nradius = 0.05\n\n[[forces]]\ntype = \"gravity\"\n\n"
                     f"[render]\nwidth = {W}\nheight = {H}\nfps = 10\nground = false\nrenderer = \"software\"\n"
                     "trails = 3\ncolor_by = \"height\"\nhud = true\n")
    out = tmp_path / "frames"
    assert main(["run", str(scene), "--frames", str(out), "--quiet"]) == 0
    imgs = [iio.imread(p) for p in sorted(out.glob("*.png"))]
    assert len(imgs) == 4  # t = 0, 0.1, 0.2, 0.3 s
    corner = np.s_[:H // 4, :W // 2]
    assert all((imgs[k][corner] != imgs[k + 1][corner]).any() for k in range(3))
    x0, y0, x1, y1 = Overlays(validated(RenderSpec, {"color_by": "height"}), 1).legend_box(W, H)
    assert np.array_equal(imgs[-1][y1 - 1, x0], np.rint(np.multiply(matplotlib.colormaps["viridis"](0.0)[:3], 255)))
