"""Flocks: boids on the neighbour grid (engine/flocks/boids.py).

The steering force is checked against an independent numpy implementation of the rules (every
pair by minimum image) on both the grid and the all-pairs path; the behaviour against what
the rules are for: alignment orders a flock from random headings (φ = |Σ v| / Σ |v| > 0.9) and
without it the flock stays disordered (φ < 0.3); separation keeps agents apart; avoidance steers
around a collider before contact; agents on the ground keep y exactly; runs repeat bit for bit."""
import math

import numpy as np
import pytest

from taichi_particles import Scene, Simulation
from taichi_particles.cli import main
from taichi_particles.engine.flocks import order_parameter
from taichi_particles.errors import SceneError


def limit(f, cap):
    """Rows of f (n, 3) capped at |f| ≤ cap (n,) or a scalar."""
    size = np.linalg.norm(f, axis=1)
    cap = np.broadcast_to(np.asarray(cap, dtype=np.float64), size.shape)
    scale = np.where(size > cap, cap / np.where(size > 0, size, 1.0), 1.0)
    return f * scale[:, None]


def toward(direction, v, m, max_speed, tau, cap):
    """limit(m (u − v) / τ) with u = max_speed · direction / |direction| (0 where direction is 0)."""
    size = np.linalg.norm(direction, axis=1)
    u = direction * (max_speed / np.where(size > 0, size, 1.0))[:, None]
    return np.where((size > 0)[:, None], limit(m * (u - v) / tau, cap), 0.0)


def steering(x, v, spec, box, sphere=None, radius=0.05, m=1.0):
    """The flock's force on each agent (n, 3) [N], over every pair in numpy (box: edges, periodic)."""
    cap, tau, vmax = spec["max_force"], spec["response_time"], spec["max_speed"]
    d = x[:, None, :] - x[None, :, :]
    d -= box * np.round(d / box)
    r = np.linalg.norm(d, axis=2)
    np.fill_diagonal(r, np.inf)
    sep, ali, coh = spec["separation"], spec["alignment"], spec["cohesion"]
    near = r < sep["radius"]
    push = np.where(near[..., None], d * (1 / np.where(near, r, 1.0) - 1 / sep["radius"])[..., None], 0.0).sum(1)
    urgent = limit(push * sep["weight"] * cap, cap)
    speed = np.linalg.norm(v, axis=1)
    cos_half = math.cos(math.radians(spec["view_angle"]) / 2)
    visible = np.einsum("ijc,ic->ij", -d, v) >= cos_half * r * speed[:, None]
    seen_a = visible & (r < ali["radius"])
    heading = seen_a.astype(float) @ v
    rest = ali["weight"] * toward(heading, v, m, vmax, tau, cap)
    seen_c = visible & (r < coh["radius"])
    count = seen_c.sum(1)
    centre = np.where(seen_c[..., None], -d, 0.0).sum(1) / np.maximum(count, 1)[:, None]
    rest += np.where((count > 0)[:, None], limit(centre * coh["weight"] * cap / coh["radius"], cap), 0.0)
    if sphere is not None:  # avoid: along the surface and away, when closer than the distance and closing in
        centre_s, big_r = np.asarray(sphere[0]), sphere[1]
        delta = x - centre_s
        dist = np.linalg.norm(delta, axis=1)
        n = delta / dist[:, None]
        gap = dist - big_r - radius
        closing = np.einsum("ic,ic->i", n, v)
        s = np.clip(1 - gap / spec["avoid"]["distance"], 0, 1)
        along = v - closing[:, None] * n
        t = np.where((np.linalg.norm(along, axis=1) > 0)[:, None],
                     along / np.maximum(np.linalg.norm(along, axis=1), 1e-300)[:, None], n)
        wants = (1 - s)[:, None] * t + s[:, None] * n
        active = (gap < spec["avoid"]["distance"]) & (closing < 0)
        urgent += np.where(active[:, None], spec["avoid"]["weight"] * toward(wants, v, m, vmax, tau, cap), 0.0)
    goal = spec.get("goal")
    if goal is not None:
        rest += goal["weight"] * toward(np.asarray(goal["point"]) - x, v, m, vmax, tau, cap)
    urgent = limit(urgent, cap)
    return urgent + limit(rest, cap - np.linalg.norm(urgent, axis=1))


FLOCK = dict(separation={"weight": 3.0, "radius": 0.5}, alignment={"weight": 1.0, "radius": 1.2},
             cohesion={"weight": 0.8, "radius": 1.0}, view_angle=270.0, max_speed=3.0, max_force=10.0,
             response_time=0.5, avoid={"weight": 3.0, "distance": 1.0})


@pytest.mark.parametrize("method", ["grid", "all_pairs"])
def test_steering_matches_every_pair_in_numpy(method):
    """One symplectic Euler step from a random start: v1 = v0 + h F / m with F the numpy rules'
    (float64, to 1e-9 relative), in a periodic box (neighbours through the faces), with a goal
    and a sphere to steer around."""
    L, h = 5.0, 1e-3
    spec = dict(FLOCK, goal={"point": [1.0, 2.0, 3.0], "weight": 0.5})
    scene = Scene.create(dt=h, steps=1, precision="f64", box={"lo": [0, 0, 0], "hi": [L, L, L]},
                         neighbours={"method": method})
    scene.add_flock(count=250, box=[[0, 0, 0], [L, L, L]], speed=[0.5, 2.0], **spec)
    scene.add_collider("sphere", center=[2.5, 2.5, 2.5], radius=0.6)
    sim = Simulation(scene)
    x0, v0 = sim.positions().copy(), sim.velocities().copy()
    sim.step(1)
    f = steering(x0, v0, spec, L, sphere=([2.5, 2.5, 2.5], 0.6))
    expected = v0 + h * f
    outside = np.linalg.norm(x0 - 2.5, axis=1) > 0.6 + 0.05 + 0.01  # no contact response this step
    assert outside.sum() > 200
    got = sim.velocities()
    assert np.abs(f).max() > 1.0  # the rules act
    # 1e-9: Taichi's fast_math (its default) may round the normalisations' square roots and
    # divisions differently from numpy (seen: ~1e-10 relative on 4 % of entries); a wrong rule
    # or a missed neighbour differs at 1e-3 or more
    np.testing.assert_allclose(got[outside], expected[outside], rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def flock_run(alignment: float, seconds: float = 20.0, count: int = 400, seed: int = 0):
    L = (count / 1.0) ** (1 / 3)  # one agent per m³
    scene = Scene.create(dt=1 / 30, duration=seconds, seed=seed, box={"lo": [0, 0, 0], "hi": [L, L, L]})
    scene.add_flock(count=count, box=[[0, 0, 0], [L, L, L]], speed=[1.0, 2.0], max_speed=2.0, min_speed=0.5,
                    alignment={"weight": alignment, "radius": 1.5})
    return Simulation(scene).run(every=30), L


def test_alignment_orders_a_flock_and_separation_keeps_it_apart():
    """From random headings (φ ≈ 0.05) alignment brings φ above 0.9; after settling no two agents
    are closer than half the separation radius (0.25 m)."""
    traj, L = flock_run(alignment=1.0)
    phi = [order_parameter(v) for v in traj.v]
    assert phi[0] < 0.15
    assert min(phi[-5:]) > 0.9, phi
    from scipy.spatial import cKDTree
    for x in traj.x[10:]:  # after 10 s
        nearest, _ = cKDTree(x, boxsize=L).query(x, k=2)
        assert nearest[:, 1].min() > 0.25


def test_without_alignment_the_flock_stays_disordered():
    traj, _ = flock_run(alignment=0.0)
    phi = [order_parameter(v) for v in traj.v]
    assert max(phi) < 0.3, phi


def around_sphere(avoid: float):
    """Agents flying at a sphere towards a goal behind it: the closest any comes to its surface [m]."""
    scene = Scene.create(dt=1 / 60, duration=6.0)
    scene.add_flock(count=200, box=[[-1.5, -1.5, -6], [1.5, 1.5, -4]], speed=[2.0, 2.0], max_speed=2.0, min_speed=1.0,
                    goal={"point": [0, 0, 6], "weight": 1.0}, avoid={"weight": avoid, "distance": 1.5},
                    radius=0.05)
    scene.add_collider("sphere", center=[0, 0, 0], radius=1.0, restitution=0.0)
    traj = Simulation(scene).run(every=2)
    gap = np.linalg.norm(traj.x, axis=2) - 1.0 - 0.05
    return gap.min(), traj


def test_agents_steer_around_a_collider_before_contact():
    """With avoidance every agent passes the sphere without touching it (gap > 5 cm); without, some
    reach its surface (and the collision response keeps them out); both get past it."""
    gap_on, traj = around_sphere(avoid=3.0)
    gap_off, _ = around_sphere(avoid=0.0)
    assert gap_on > 0.05
    assert -1e-4 < gap_off < 0.01
    assert (traj.x[-1][:, 2] > 1.0).mean() > 0.9


def test_crowd_on_the_ground_keeps_y_exactly():
    """plane = "xz": every recorded y equals the box's lower y bit for bit, gravity and all."""
    scene = Scene.create(dt=1 / 30, duration=3.0)
    scene.add_flock(count=300, box=[[-5, 0.25, -5], [5, 0.25, 5]], speed=[0.5, 1.5], plane="xz", max_speed=1.5,
                    goal={"point": [10, 3, 0], "weight": 1.0})
    scene.add_force("gravity", g=[0, -9.81, 0])
    traj = Simulation(scene).run(every=5)
    assert np.all(traj.x[:, :, 1] == np.float32(0.25))
    assert np.all(traj.v[:, :, 1] == 0.0)
    assert np.ptp(traj.x[:, :, 0]) > 1.0  # they do move


def test_two_runs_are_the_same_bit_for_bit():
    a, _ = flock_run(alignment=1.0, seconds=1.0, count=200, seed=3)
    b, _ = flock_run(alignment=1.0, seconds=1.0, count=200, seed=3)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)


def test_flock_slots_come_before_the_emitters():
    scene = Scene.create(dt=1e-2, steps=1)
    scene.add_particles(position=[[0, 0, 0]])
    scene.add_flock(count=5, box=[[0, 0, 0], [1, 1, 1]])
    scene.add_emitter(capacity=10, rate=10.0)
    from taichi_particles import build
    model = build(scene)
    assert model.n == 16 and model.emitter_offsets == [6]
    assert model.header.flocks[0].offset == 1 and model.header.flocks[0].count == 5
    assert model.initial["alive"][:6].all() and not model.initial["alive"][6:].any()


@pytest.mark.parametrize("key, value, words", [
    ("view_angle", 400.0, "outside [0, 360]"),
    ("count", 0, "greater than or equal to 1"),
    ("min_speed", 5.0, "above max_speed"),
])
def test_bad_flock_is_one_line(tmp_path, capsys, key, value, words):
    path = tmp_path / "flock.toml"
    table = {"count": 3, "box": "[[0, 0, 0], [1, 1, 1]]", key: value}
    path.write_text("[simulation]\ndt = 0.01\nsteps = 2\n\n[[flock]]\n" + "".join(f"{k} = {v}\n" for k, v in table.items()))
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "flock" in err and words in err, err


def test_batched_worlds_refuse_flocks():
    scene = Scene.create(dt=1e-2, steps=1)
    scene.add_flock(count=5, box=[[0, 0, 0], [1, 1, 1]])
    from taichi_particles.engine.batch import check_batchable
    with pytest.raises(SceneError, match="flock"):
        check_batchable(scene)


def test_flock_pillars_demo_birds_fly_on_and_stay_out_of_the_pillars(tmp_path):
    from test_demos import run_small

    module, traj = run_small("flock_pillars", tmp_path)
    x = traj["x"]
    for px, pz in module.PILLARS:  # each pillar a box of half-width 0.5 m: no bird centre inside it
        inside = (np.abs(x[..., 0] - px) < 0.5) & (np.abs(x[..., 2] - pz) < 0.5) & (x[..., 1] < 10)
        assert not inside.any()
    assert np.median(x[-1, :, 0] - x[0, :, 0]) > 0.5  # they turn to the goal along +x (1 s, random headings at first)
    assert (x[..., 1] > 0).all()  # above the ground


def test_crowds_crossing_demo_walkers_keep_the_ground_and_head_for_their_goals(tmp_path):
    from test_demos import run_small

    module, traj = run_small("crowds_crossing", tmp_path)
    x, n = traj["x"], len(traj["x"][0]) // 2
    assert np.all(x[..., 1] == np.float32(module.WALKER["radius"]))
    assert x[-1, :n, 0].mean() > x[0, :n, 0].mean() + 0.5  # red east
    assert x[-1, n:, 2].mean() < x[0, n:, 2].mean() - 0.5  # blue north (−z)


def test_fish_school_demo_opens_a_hole_around_the_moving_predator(tmp_path):
    from test_demos import run_small

    module, traj = run_small("fish_school", tmp_path)
    x, t = traj["x"], traj["t"]
    assert np.isfinite(x).all()
    for k in range(1, len(t)):  # the sphere moved to predator_at(time) at the frame before
        inside = np.linalg.norm(x[k] - module.predator_at(float(t[k - 1])), axis=1) < module.PREDATOR
        assert inside.sum() <= 0.01 * len(x[k])
    lo, hi = np.array([-8, 1, -6]) - 1.0, np.array([8, 7, 6]) + 1.0  # the soft walls turn them back
    assert ((x[-1] > lo) & (x[-1] < hi)).all()


def test_a_flock_too_big_for_memory_is_refused_before_anything_is_built(tmp_path, capsys):
    path = tmp_path / "huge.toml"
    path.write_text("[simulation]\ndt = 0.03\nsteps = 1\n\n[[flock]]\ncount = 500000000\nbox = [[0, 0, 0], [100, 100, 100]]\n")
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "flock.0.count" in err and "GiB" in err, err


def test_neighbour_lists_too_big_for_memory_are_refused(monkeypatch):
    from taichi_particles import build
    from taichi_particles.engine import neighbours

    scene = Scene.create(dt=1e-2, steps=1)
    scene.add_flock(count=1000, box=[[0, 0, 0], [10, 10, 10]])
    monkeypatch.setattr(neighbours, "available_memory", lambda: 2**20)  # 1 MiB free
    with pytest.raises(SceneError, match="neighbour lists of 1,000 particles") as err:
        build(scene)
    assert err.value.path[:2] == ("flock", 0)
