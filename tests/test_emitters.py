"""Emitters: exact emission counts, lifespans, pools and their overflow policies, determinism,
shapes, over-life curves, collision rules and live tuning (issue 9)."""
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import taichi_particles.engine.system as system
from taichi_particles import ParameterError, Scene, SceneError, SceneWarning, Simulation, load_scene
from taichi_particles.engine.emitters.curves import curve_numpy
from taichi_particles.engine.emitters.emitter import PoolOverflow

DT = 0.01


def emitter_scene(steps=100, precision="f64", seed=0, gravity=True, **emitter) -> Scene:
    scene = Scene.create(dt=DT, steps=steps, precision=precision, seed=seed)
    scene.add_emitter(**emitter)
    if gravity:
        scene.add_force("gravity")
    return scene


def test_rate_emits_floor_rate_t_at_every_step_and_bursts_their_count():
    rate, start, stop = 137.3, 0.05, 1.5
    scene = emitter_scene(capacity=1000, rate=rate, start=start, stop=stop, lifespan=0.5)
    scene.add_emitter(capacity=500, bursts=[{"time": 0.305, "count": 50, "cycles": 3, "interval": 0.25},
                                            {"time": 1.0, "count": 7}], lifespan=0.2)
    sim = Simulation(scene)
    for s in range(1, 181):
        sim.step(1)
        t = s * DT
        expected = math.floor(rate * (min(t, stop) - start)) if t > start else 0
        assert sim.emitters[0].counts()["born"] == expected, f"step {s}"
        bursts = 50 * sum(0.305 + c * 0.25 < t for c in range(3)) + 7 * (1.0 < t)
        assert sim.emitters[1].counts()["born"] == bursts, f"step {s}"
    assert sim.emitters[0].counts()["dropped"] == 0 and sim.emitters[1].counts()["dropped"] == 0


def test_no_particle_lives_to_its_lifespan_and_curves_follow_their_stops():
    colors = [[0.0, 1.0, 0.8, 0.2], [0.4, 0.9, 0.2, 0.1], [1.0, 0.1, 0.1, 0.5]]
    sizes = [[0.0, 0.5], [0.5, 1.5], [1.0, 0.2]]
    scene = emitter_scene(steps=150, capacity=400, rate=300, lifespan=[0.3, 0.8], size=0.05, speed=[0.5, 1.0],
                          spread=40, color_over_life=colors, size_over_life=sizes, blend="alpha", opacity=0.8,
                          opacity_over_life=[[0, 1], [1, 0]])
    sim = Simulation(scene)
    traj = sim.run(every=1)
    alive, age = traj.stacked("alive"), traj.stacked("age")
    assert alive[1:].sum(axis=1).min() > 0
    lifespan = sim.state.values("lifespan")
    # lifespans are fixed at birth (no collisions), so the last state's apply to every frame of a slot's current life
    last = alive[-1]
    life = age[-1][last] / lifespan[last]
    assert (life < 1).all() and (life > -1e-12).all()  # born at the step's end: age 0 up to rounding
    assert np.allclose(traj.stacked("color")[-1][last], curve_numpy(colors, life), atol=1e-6)
    assert np.allclose(traj.stacked("radius")[-1][last], 0.05 * curve_numpy(sizes, life)[:, 0], rtol=1e-5)
    assert np.allclose(traj.stacked("opacity")[-1][last], 0.8 * (1 - life), atol=1e-6)
    # in every frame, a slot is alive only while its age is below the longest lifespan drawn
    assert age[alive].max() < 0.8 and age[alive].min() > -1e-12
    # and with one lifespan for all: alive exactly while age < lifespan
    sim = Simulation(emitter_scene(steps=120, capacity=300, rate=200, lifespan=0.37))
    traj = sim.run(every=1)
    alive, age = traj.stacked("alive"), traj.stacked("age")
    assert age[alive].max() < 0.37 and sim.emitters[0].counts()["born"] == 240


def test_steady_population_is_rate_times_mean_lifespan():
    rate, lifespan = 4000.0, (0.5, 1.5)
    sim = Simulation(emitter_scene(steps=300, capacity=8000, rate=rate, lifespan=list(lifespan), speed=0.0, gravity=False))
    traj = sim.run(every=5)
    population = traj.stacked("alive").sum(axis=1)
    settled = population[np.asarray(traj.t) >= 1.6]  # every particle born before 0.1 s is dead by 1.6 s
    assert abs(settled.mean() / (rate * np.mean(lifespan)) - 1) < 0.02


def determinism_scene(seed=1, steps=60):
    scene = Scene.create(dt=DT, steps=steps, precision="f32", seed=seed)
    scene.add_particles(position=[[0, 2, 0]])
    scene.add_emitter(capacity=1500, rate=1500, lifespan=[0.3, 0.9], speed=[1, 3], spread=[10, 45],
                      shape={"type": "sphere", "radius": 0.1}, color=[[1, 0, 0], [0, 0, 1]], mass=[0.5, 2],
                      bursts=[{"time": 0.2, "count": 200}], on_collision=[{"kill_after": 2, "life_loss": 0.1}])
    scene.add_emitter(capacity=300, rate=800, overflow="kill_oldest", lifespan=1.0, speed=2, spread=90)
    scene.add_force("gravity")
    scene.add_force("drag", kd=0.05)
    scene.add_collider("plane", point=[0, -0.2, 0], normal=[0, 1, 0], restitution=0.5)
    return scene


def final_state(sim) -> dict:
    return {k: sim.state.values(k) for k in ("x", "v", "alive", "age", "color", "radius", "lifespan")}


def assert_same(a: dict, b: dict):
    for key in a:
        assert np.array_equal(a[key], b[key]), key


@pytest.mark.filterwarnings(r"ignore:.*the pool of .* slots is full")  # fills its pool on purpose
def test_same_seed_same_bits_whatever_the_path_or_the_split(monkeypatch):
    one = Simulation(determinism_scene())
    one.step(60)
    reference = final_state(one)
    assert reference["alive"].sum() > 100
    one.reset()  # the same kernels, from the start again, in two calls (reset restores the pools too)
    one.step(25)
    one.step(35)
    assert_same(reference, final_state(one))
    monkeypatch.setitem(system.SERIAL_BELOW, "cpu", -math.inf)  # the parallel path, two threads
    parallel = Simulation(determinism_scene())
    assert not parallel.system.serial
    parallel.step(60)
    assert_same(reference, final_state(parallel))
    other = Simulation(determinism_scene(seed=2))
    other.step(60)
    assert not np.array_equal(reference["x"], final_state(other)["x"])


@pytest.mark.filterwarnings(r"ignore:.*the pool of .* slots is full")  # fills its pool on purpose
def test_one_thread_gives_the_same_bits_as_two(tmp_path):
    here = Simulation(determinism_scene())
    script = textwrap.dedent(f"""
        import math, sys, numpy as np
        sys.path.insert(0, {str(__import__('pathlib').Path(__file__).parent)!r})
        from taichi_particles import runtime
        runtime.init("cpu", cpu_max_num_threads=int(sys.argv[1]))
        import taichi_particles.engine.system as system
        system.SERIAL_BELOW["cpu"] = -math.inf
        from test_emitters import determinism_scene, final_state
        from taichi_particles.engine.simulation import Simulation
        sim = Simulation(determinism_scene())
        sim.step(60)
        np.savez(sys.argv[2], **final_state(sim))
        """)
    path = tmp_path / "one.npz"
    subprocess.run([sys.executable, "-c", script, "1", str(path)], check=True, capture_output=True)
    one = dict(np.load(path))
    here.step(60)
    assert_same(one, final_state(here))


@pytest.mark.parametrize("policy", ["drop_new", "kill_oldest"])
def test_overflow_policies_and_their_counts(policy):
    scene = emitter_scene(steps=100, capacity=50, rate=100, lifespan=2.0, speed=0.0, gravity=False, overflow=policy)
    sim = Simulation(scene)
    with pytest.warns(SceneWarning, match="emitters.0: the pool of 50 slots is full at t = 0.51 s") as seen:
        sim.step(60)
        sim.step(40)
    assert len([w for w in seen if issubclass(w.category, SceneWarning)]) == 1  # once, not per chunk
    counts = sim.emitters[0].counts()
    age = sim.state.values("age")
    assert sim.state.values("alive").all()
    if policy == "drop_new":
        assert counts == {"born": 50, "dropped": 50, "first_full": 50}
        assert np.isclose(age.min(), 1.0 - 0.5)  # the first 50, born by 0.5 s, live on
    else:
        assert counts["born"] == 100 and counts["dropped"] == 50  # 50 killed early for the newest
        assert np.isclose(age.max(), 0.49) and abs(age.min()) < 1e-12  # the youngest 50, born at 0.51 ... 1.0 s
    assert any("dropped (pool full)" in line or "killed early" in line for line in sim.emitter_report())


def test_overflow_error_stops_the_run_with_the_good_frames():
    sim = Simulation(emitter_scene(steps=100, capacity=50, rate=100, lifespan=2.0, gravity=False, overflow="error"))
    with pytest.raises(PoolOverflow, match=r"emitters.0: the pool of 50 slots was full at t = 0.51 s") as err:
        sim.run(every=10)
    assert err.value.step == 51 and [round(t, 6) for t in err.value.trajectory.t] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]


def test_a_spark_dies_on_its_third_bounce_and_loses_life_at_each():
    loss, lifespan = 0.25, 100.0
    scene = emitter_scene(steps=400, capacity=1, bursts=[{"time": 0, "count": 1}], lifespan=lifespan, speed=0.0,
                          position=[0, 1, 0], size=0.01, on_collision=[{"kill_after": 3, "life_loss": loss}])
    scene.add_collider("plane", point=[0, 0, 0], normal=[0, 1, 0], restitution=0.9)
    sim = Simulation(scene)
    bounces, previous = 0, 0.0
    while bounces < 3:
        sim.step(1)
        vy = sim.state.values("v")[0, 1]
        alive = bool(sim.state.values("alive")[0])
        if previous < 0 and vy > 0 or not alive:
            bounces += 1
            if bounces < 3:
                assert alive and sim.state.values("lifespan")[0] == pytest.approx(lifespan * (1 - loss) ** bounces)
        previous = vy
        assert sim.step_count < 400
    assert not sim.state.values("alive")[0] and bounces == 3


def test_life_loss_brings_the_death_forward():
    """One bounce off a wall at t ≈ 0.09 s with life_loss 0.4: the lifespan becomes 0.6 s and
    the particle (born at t = 0) dies at the end of the step ending at 0.6 s, not at 1 s (the
    death time, what aging reads, moves with the lifespan)."""
    scene = emitter_scene(steps=100, capacity=1, bursts=[{"time": 0, "count": 1}], lifespan=1.0, speed=1.0, spread=0.0,
                          direction=[1, 0, 0], size=0.01, gravity=False, on_collision=[{"life_loss": 0.4}])
    scene.add_collider("plane", point=[0.1, 0, 0], normal=[-1, 0, 0], restitution=1.0)
    sim = Simulation(scene)
    sim.step(59)
    assert sim.state.values("alive")[0] and sim.state.values("hits")[0] == 1
    assert sim.state.values("lifespan")[0] == pytest.approx(0.6) and sim.state.values("age")[0] == pytest.approx(0.59)
    sim.step(1)
    assert not sim.state.values("alive")[0]


def test_a_moving_emitter_leaves_no_gaps():
    speed, rate = 10.0, 1000.0  # 100 births per 10 ms step, 1 cm apart along the path
    scene = emitter_scene(steps=5, capacity=1000, rate=rate, velocity=[speed, 0, 0], speed=0.0, gravity=False,
                          lifespan=10.0)
    sim = Simulation(scene)
    sim.step(5)
    x = np.sort(sim.state.values("x")[sim.state.values("alive"), 0])
    assert len(x) == 5 * 10 and np.allclose(np.diff(x), speed / rate, atol=1e-9)
    # keyframes: the same path, piecewise
    scene = emitter_scene(steps=5, capacity=1000, rate=rate, keyframes=[[0, 0, 0, 0], [0.05, 0.5, 0, 0]], speed=0.0,
                          gravity=False, lifespan=10.0)
    sim = Simulation(scene)
    sim.step(5)
    x = np.sort(sim.state.values("x")[sim.state.values("alive"), 0])
    assert np.allclose(np.diff(x), speed / rate, atol=1e-9) and x.max() == pytest.approx(0.5)


@pytest.mark.parametrize("shape", [{"type": "point"}, {"type": "sphere", "radius": 0.3, "surface": True},
                                   {"type": "sphere", "radius": 0.3}, {"type": "disk", "radius": 0.3},
                                   {"type": "box", "half_extents": [0.1, 0.2, 0.3]}, {"type": "cone", "angle": 20}])
def test_shapes_place_and_aim_their_particles(shape):
    direction = np.array([1.0, 2.0, 2.0]) / 3
    scene = emitter_scene(steps=1, capacity=4000, bursts=[{"time": 0, "count": 4000}], speed=1.0, spread=0.0,
                          gravity=False, lifespan=10.0, position=[1, 1, 1], direction=list(direction * 3), shape=shape)
    sim = Simulation(scene)
    sim.step(1)
    x, v = sim.state.values("x"), sim.state.values("v")
    offset = x - v * DT - 1.0  # born at t = 0: moved one step since
    r = np.linalg.norm(offset, axis=1)
    kind = shape["type"]
    if kind == "point":
        assert np.allclose(r, 0, atol=1e-12)
    elif kind == "sphere" and shape.get("surface"):
        assert np.allclose(r, 0.3, atol=1e-9)
    elif kind == "sphere":
        assert r.max() <= 0.3 + 1e-9 and abs((r < 0.15).mean() - 1 / 8) < 0.02  # uniform in volume
    elif kind == "disk":
        assert np.allclose(offset @ direction, 0, atol=1e-9) and r.max() <= 0.3 + 1e-9
        assert abs((r < 0.15).mean() - 1 / 4) < 0.03  # uniform in area
    elif kind == "box":
        assert (np.abs(offset) <= np.array([0.1, 0.2, 0.3]) + 1e-9).all() and (np.abs(offset).max(axis=0) > 0.09).all()
    cos = (v @ direction) / np.linalg.norm(v, axis=1)
    angle = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    if kind == "cone":  # uniform in the cone's solid angle: the mean of cos θ is (1 + cos α) / 2
        assert angle.max() <= 20 + 1e-6 and abs(cos.mean() - (1 + math.cos(math.radians(20))) / 2) < 1e-3
    else:
        assert angle.max() < 1e-4


def test_spread_is_a_cone_about_direction():
    scene = emitter_scene(steps=1, capacity=4000, bursts=[{"time": 0, "count": 4000}], speed=2.0, spread=30.0,
                          gravity=False, lifespan=10.0)
    sim = Simulation(scene)
    sim.step(1)
    v = sim.state.values("v")
    cos = v[:, 1] / np.linalg.norm(v, axis=1)
    assert np.allclose(np.linalg.norm(v, axis=1), 2.0)
    assert cos.min() >= math.cos(math.radians(30)) - 1e-9 and abs(cos.mean() - (1 + math.cos(math.radians(30))) / 2) < 1e-3


def test_live_tuning_changes_rate_and_start_values_without_a_new_simulation():
    scene = emitter_scene(steps=200, capacity=2000, rate=100, lifespan=5.0, speed=1.0, gravity=False)
    sim = Simulation(scene)
    kernels = dict(sim.system.step_kernels)
    sim.step(100)
    sim.set_param("emitters.0.rate", 300)
    sim.set_param("emitters.0.speed", [3.0, 3.0])
    sim.step(100)
    assert sim.emitters[0].counts()["born"] == 100 + 300
    speed = np.linalg.norm(sim.state.values("v")[sim.state.values("alive")], axis=1)
    assert np.isclose(speed, 1.0).sum() == 100 and np.isclose(speed, 3.0).sum() == 300
    sim.set_param("emitters.0.speed.1", 4.0)  # one end of a range
    assert sim.emitters[0].params.speed == (3.0, 4.0)
    assert sim.system.step_kernels == kernels
    rows = dict(sim.tunables())
    assert rows["emitters.0.rate"] == 300 and rows["emitters.0.speed.1"] == 4.0
    with pytest.raises(ParameterError, match="emitters.0.capacity: capacity sets the compiled pool"):
        sim.set_param("emitters.0.capacity", 10)
    with pytest.raises(ParameterError, match="emitters.0.speed"):
        sim.set_param("emitters.0.speed", [5.0, 1.0])
    with pytest.raises(ParameterError, match="emitters.0.shape"):
        sim.set_param("emitters.0.shape", {"type": "sphere"})
    sim.reset()
    assert sim.emitters[0].counts()["born"] == 0 and not sim.state.values("alive").any()


def test_temperature_cools_exponentially_and_picks_the_colour():
    ramp = [[500, 0, 0, 0], [1500, 1, 0.5, 0]]
    scene = emitter_scene(steps=50, capacity=100, bursts=[{"time": 0, "count": 100}], lifespan=10.0, gravity=False,
                          temperature=[1000, 1400], cooling=2.0, color_over_temperature=ramp, blend="additive")
    sim = Simulation(scene)
    sim.step(1)
    t0 = sim.state.values("temperature").copy()
    sim.step(49)
    temperature = sim.state.values("temperature")
    assert np.allclose(temperature, t0 * math.exp(-2.0 * 0.49), rtol=1e-12)
    assert np.allclose(sim.snapshot()["color"], curve_numpy(ramp, temperature), atol=1e-6)
    # born inside a step (a rate): T = T0 exp(−cooling·age) with T0 in its range, to rounding
    sim = Simulation(emitter_scene(steps=30, capacity=500, rate=333, lifespan=10.0, gravity=False,
                                   temperature=[1000, 1400], cooling=2.0))
    sim.step(30)
    alive = sim.state.values("alive")
    t0 = sim.state.values("temperature")[alive] * np.exp(2.0 * sim.state.values("age")[alive])
    assert t0.min() >= 1000 * (1 - 1e-12) and t0.max() <= 1400 * (1 + 1e-12) and t0.max() - t0.min() > 300


def test_the_trajectory_records_every_slot_with_alive():
    scene = emitter_scene(steps=20, capacity=30, rate=500, lifespan=0.03, blend="additive", streak=0.02)
    scene.add_particles(position=[[0, 1, 0], [0, 2, 0]])
    traj = Simulation(scene).run(every=5)
    alive = traj.stacked("alive")
    assert alive.shape == (5, 32) and alive[:, :2].all() and not alive[0, 2:].any() and alive[1:, 2:].any()
    import json
    assert json.loads(traj.static["emitters"]) == [{"offset": 2, "capacity": 30, "blend": "additive", "streak": 0.02}]


def test_bad_emitter_input_names_the_key(tmp_path):
    cases = {
        "capacity = 0": "emitters.0.capacity",
        "capacity = 10\nspeed = [3, 1]": "emitters.0.speed: a range [lo, hi] needs lo <= hi",
        "capacity = 10\nshape = { type = \"cube\" }": "emitters.0.shape",
        "capacity = 10\nopacity = 0.5": "emitters.0.blend",
        "capacity = 10\ncolor_over_life = [[0.5, 1, 0, 0], [0.2, 0, 0, 1]]": "emitters.0.color_over_life: stop positions must increase",
        "capacity = 10\non_collision = [{ collider = 3 }]": "emitters.0.on_collision.0.collider: no collider 3",
        "capacity = 10\nrate = \"fast\"": "emitters.0.rate",
    }
    for body, message in cases.items():
        path = tmp_path / "bad.toml"
        path.write_text(f"[simulation]\ndt = 0.01\n\n[[emitters]]\n{body}\n")
        with pytest.raises(SceneError, match=message.replace("[", r"\[").replace("]", r"\]")):
            load_scene(path)


def test_the_window_offers_sliders_for_rate_lifespan_speed_and_spread():
    from taichi_particles.app.window import has_slider, slider_label, slider_range

    scene = emitter_scene(capacity=100, rate=50, lifespan=[1, 2], speed=3.0, spread=[5, 20])
    scene.add_force("turbulence", amplitude=1.0, scale=0.5)
    sim = Simulation(scene)
    paths = [p for p, _ in sim.tunables() if has_slider(sim, p)]
    for wanted in ("emitters.0.rate", "emitters.0.lifespan.0", "emitters.0.lifespan.1", "emitters.0.speed",
                   "emitters.0.spread.1", "forces.1.amplitude"):
        assert wanted in paths
    assert "forces.1.seed" not in paths and "emitters.0.capacity" not in paths and "emitters.0.position.0" not in paths
    assert slider_range(sim, "emitters.0.spread.1", 20.0) == (0.0, 180.0)
    assert slider_range(sim, "emitters.0.rate", 50.0)[0] == 0.0
    assert slider_label(sim, "emitters.0.lifespan.1") == "emitter 0 lifespan.hi"


def test_absurd_pools_and_rates_are_refused_in_one_line(tmp_path):
    from taichi_particles.cli import main

    path = tmp_path / "big.toml"
    path.write_text("[simulation]\ndt = 0.01\n\n[[emitters]]\ncapacity = 2000000000\nrate = 10\n")
    assert main(["run", str(path)]) == 2
    path.write_text("[simulation]\ndt = 0.01\n\n[[emitters]]\ncapacity = 100\nrate = 1e300\n")
    with pytest.raises(SceneError, match="emitters.0.rate"):
        load_scene(path)


def test_the_run_command_reports_what_each_pool_did(tmp_path, capsys):
    from taichi_particles.cli import main

    path = tmp_path / "full.toml"
    path.write_text("[simulation]\ndt = 0.01\nsteps = 100\n\n[[emitters]]\ncapacity = 50\nrate = 100\nlifespan = 2\n")
    assert main(["run", str(path), "--set", "emitters.0.rate=200"]) == 0
    err = capsys.readouterr()
    assert "emitters.0: 50 born, 150 dropped (pool full), 50 of 50 slots alive at the end" in err.out + err.err
    assert (err.out + err.err).count("the pool of 50 slots is full at t = 0.26 s") == 1
    path.write_text(path.read_text() + 'overflow = "error"\n')
    assert main(["run", str(path), "--quiet"]) == 3
    assert "emitters.0: the pool of 50 slots was full at t = 0.51 s" in capsys.readouterr().err


@pytest.mark.filterwarnings(r"ignore:.*the pool of .* slots is full")  # fills its pool on purpose
def test_looks_are_taken_with_the_frames_and_change_no_physics(monkeypatch):
    """Colour and opacity over life are computed when a frame is taken: recording every step
    or every 10th gives the same physics and the same frames at the common steps."""
    def scene():
        s = determinism_scene(steps=40)
        s.emitters[0].color_over_life = [[0, 1, 0, 0], [1, 0, 0, 1]]
        return s
    sim = Simulation(scene())  # one set of kernels: recorded every step, then (after reset) every 10th
    a = sim.run(every=1)
    dense = {key: sim.state.values(key) for key in ("x", "v", "alive", "age")}
    sim.reset()
    b = sim.run(every=10)
    for key in ("x", "v", "alive", "age"):
        assert np.array_equal(dense[key], sim.state.values(key)), key
    alive = b.stacked("alive")  # (a dead slot keeps the look it last had: it is not drawn)
    assert np.array_equal(a.stacked("alive")[::10], alive)
    for key in ("x", "color", "radius"):
        assert np.array_equal(a.stacked(key)[::10][alive], b.stacked(key)[alive]), key
    monkeypatch.setitem(system.SERIAL_BELOW, "cpu", -math.inf)  # the parallel path takes looks in snapshot()
    parallel = Simulation(scene()).run(every=10)
    assert np.array_equal(parallel.stacked("color")[alive], b.stacked("color")[alive])


def test_inherit_velocity_adds_the_emitters_own_velocity():
    scene = emitter_scene(steps=3, capacity=100, rate=1000, velocity=[10, 0, 0], inherit_velocity=0.5, speed=2.0,
                          gravity=False, lifespan=10.0)
    sim = Simulation(scene)
    sim.step(3)
    v = sim.state.values("v")[sim.state.values("alive")]
    assert len(v) == 30 and np.allclose(v, [5.0, 2.0, 0.0], atol=1e-12)


@pytest.mark.filterwarnings(r"ignore:.*the pool of .* slots is full")  # fills its pool on purpose
def test_a_rule_for_one_collider_leaves_the_others_bouncing():
    scene = emitter_scene(steps=200, capacity=200, rate=400, lifespan=10.0, speed=3.0, spread=60, size=0.01,
                          direction=[1, 1, 0], position=[0, 0.5, 0])
    scene.add_collider("plane", point=[0, 0, 0], normal=[0, 1, 0], restitution=0.8)   # floor: bounce
    scene.add_collider("plane", point=[1.0, 0, 0], normal=[-1, 0, 0], restitution=0.8)  # wall: kill on hit
    scene.emitters[0].on_collision = [{"collider": 1, "kill_after": 1}]
    sim = Simulation(scene)
    traj = sim.run(every=1)
    x, v, alive = traj.x, traj.v, traj.stacked("alive")
    assert (x[alive][:, 0] <= 1.0 - 0.01 + 1e-6).all()  # nobody alive past the wall's surface
    died = alive[:-1] & ~alive[1:]
    assert died.sum() > 50 and (x[:-1][died][:, 0] > 0.8).all()  # every death is at the wall
    floor_bounces = (v[:-1, :, 1] < 0) & (v[1:, :, 1] > 0) & alive[1:]
    assert floor_bounces.sum() > 20  # the floor has no rule: particles bounce on it and live on


def test_the_bundled_campfire_offers_an_artists_sliders():
    """`taichi-particles run --show scenes/campfire.toml`: rate, lifespan, speed, spread and buoyancy."""
    from taichi_particles.app.demos import bundled_scene
    from taichi_particles.app.window import has_slider

    sim = Simulation(load_scene(bundled_scene("campfire")))
    paths = {p for p, _ in sim.tunables() if has_slider(sim, p)}
    fire = next(k for k, e in enumerate(sim.scene.emitters) if e.effect == "fire")
    buoyancy = next(k for k, f in enumerate(sim.scene.forces) if f.type == "buoyancy")
    for key in ("rate", "lifespan.0", "lifespan.1", "speed.0", "spread"):
        assert any(p.startswith(f"emitters.{fire}.{key}") for p in paths), key
    assert f"forces.{buoyancy}.beta" in paths
    sim.set_param(f"forces.{buoyancy}.beta", 0.01)
    sim.set_param(f"emitters.{fire}.rate", 123.0)


def test_f32_scenes_sample_in_f32_to_within_rounding_of_f64(monkeypatch):
    # shapes.py computes in the scene's precision; an f32 scene's births then differ from the
    # same births sampled in float64 only by float32 rounding (the random numbers are the same).
    import taichi as ti

    from taichi_particles.engine.emitters.emitter import Emitter

    scene = emitter_scene(steps=1, precision="f32", capacity=2000, bursts=[{"time": 0, "count": 2000}], speed=[1, 3],
                          spread=30.0, lifespan=10.0, direction=[1, 2, 2], shape={"type": "sphere", "radius": 0.3})
    f32 = Simulation(scene)
    f32.step(1)
    in_f32 = Emitter.shape_sample

    @ti.func
    def in_f64(self, birth, real: ti.template()):
        return in_f32(self, birth, ti.f64)

    monkeypatch.setattr(Emitter, "shape_sample", in_f64)
    f64 = Simulation(scene)
    f64.step(1)
    for name, scale in (("x", 1.0), ("v", 3.0)):  # |x| ≲ 1 m, |v| ≤ 3 m/s
        a, b = f32.state.values(name), f64.state.values(name)
        assert 0 < np.abs(a - b).max() < 8 * np.finfo(np.float32).eps * scale


def pool_state(sim, k=0):
    """(alive, free, high) of emitter k's pool: its slots' alive flags, its free set as flags
    (bit s % 64 of word s // 64), its high-water mark."""
    e = sim.emitters[k]
    alive = sim.state.values("alive")[e.offset: e.offset + e.capacity].astype(bool)
    free = np.unpackbits(e.free_bits.to_numpy().view(np.uint8), bitorder="little")[:e.capacity].astype(bool)
    return alive, free, int(e.high[None])


def test_the_living_stay_packed_below_the_high_water_mark():
    """Births take the lowest free slot, else the mark: after every step each living slot is
    below the mark, the free set is exactly the dead slots below it, and a steady fountain
    keeps ≥ 95% of the slots below its mark alive; the step's loops stop at the mark."""
    rate, lifespan = 4000.0, (0.5, 1.5)
    scene = emitter_scene(steps=300, capacity=8000, rate=rate, lifespan=list(lifespan), speed=1.0)
    scene.add_particles(position=[[0, 1, 0], [0, 2, 0]])
    sim = Simulation(scene)
    assert sim.system.bounded and sim.emitters[0].offset == 2
    dense = []
    for s in range(30):
        sim.step(10)
        alive, free, high = pool_state(sim)
        assert not alive[high:].any() and not free[high:].any(), f"step {sim.step_count}"
        assert np.array_equal(free[:high], ~alive[:high]), f"step {sim.step_count}"
        assert high == 0 or alive[:high].any()
        if sim.step_count * DT >= 1.6:  # settled: every particle born before 0.1 s is dead
            dense.append(alive[:high].mean())
    assert min(dense) >= 0.95 and high < 0.6 * 8000  # ~4000 alive of 8000 slots
    sim.set_param("emitters.0.rate", 0.0)  # the fountain stops: the mark comes down with the last deaths
    sim.step(160)
    alive, free, high = pool_state(sim)
    assert high == 0 and not alive.any() and not free.any()


@pytest.mark.filterwarnings(r"ignore:.*the pool of .* slots is full")  # fills its pool on purpose
def test_kill_oldest_and_collision_deaths_keep_the_pool_packed():
    sim = Simulation(determinism_scene(steps=80))
    for _ in range(8):
        sim.step(10)
        for k in (0, 1):
            alive, free, high = pool_state(sim, k)
            assert not alive[high:].any() and np.array_equal(free[:high], ~alive[:high]), (k, sim.step_count)
    assert sim.emitters[1].counts()["dropped"] > 0 and pool_state(sim, 1)[2] == 300  # full: killed at the cursor
    assert (sim.state.values("hits")[sim.emitters[0].offset:] > 0).any()


def big_scene(seed=3, steps=40):
    """Big enough for the parallel path on its own (~24,000 alive, ~400 deaths a step by age
    and some by a collision rule, over both threads)."""
    scene = Scene.create(dt=DT, steps=steps, precision="f32", seed=seed)
    scene.add_emitter(capacity=60_000, rate=40_000, lifespan=[0.3, 0.9], speed=[1, 3], spread=[10, 45],
                      shape={"type": "sphere", "radius": 0.1}, on_collision=[{"kill_after": 1}])
    scene.add_force("gravity")
    scene.add_collider("plane", point=[0, -0.3, 0], normal=[0, 1, 0], restitution=0.5)
    return scene


def test_big_scenes_free_slots_alike_on_one_or_two_threads_and_the_serial_path(tmp_path, monkeypatch):
    """Deaths on the parallel path set their bits in any order; the free set, and so every
    slot a birth takes, is the same: 1 and 2 threads and the serial path give the same bits."""
    two = Simulation(big_scene())
    assert not two.system.serial
    two.step(40)
    reference = final_state(two)
    alive, free, high = pool_state(two)
    assert alive.sum() > 10_000 and np.array_equal(free[:high], ~alive[:high])
    two.reset()
    two.step(15)
    two.step(25)
    assert_same(reference, final_state(two))
    script = textwrap.dedent(f"""
        import sys, numpy as np
        sys.path.insert(0, {str(__import__('pathlib').Path(__file__).parent)!r})
        from taichi_particles import runtime
        runtime.init("cpu", cpu_max_num_threads=1)
        from test_emitters import big_scene, final_state
        from taichi_particles.engine.simulation import Simulation
        sim = Simulation(big_scene())
        assert not sim.system.serial
        sim.step(40)
        np.savez(sys.argv[1], **final_state(sim))
        """)
    path = tmp_path / "one.npz"
    subprocess.run([sys.executable, "-c", script, str(path)], check=True, capture_output=True)
    assert_same(reference, dict(np.load(path)))
    monkeypatch.setitem(system.SERIAL_BELOW, "cpu", math.inf)  # the serial path
    serial = Simulation(big_scene())
    assert serial.system.serial
    serial.step(40)
    assert_same(reference, final_state(serial))


def test_scenes_without_emitters_loop_over_every_slot():
    """No emitter: the step's loops run to state.n, a constant (the kernel is what it was)."""
    scene = Scene.create(dt=DT, steps=10)
    scene.add_particles(position=[[0, 1, 0], [0, 2, 0]])
    scene.add_particles(position=[[0, 3, 0]], alive=False)
    scene.add_force("gravity")
    sim = Simulation(scene)
    assert not sim.system.bounded and sim.system.pools == []
    sim.step(10)
    x = sim.state.values("x")
    assert x[0, 1] < 1 and x[1, 1] < 2 and x[2, 1] == 3


def test_a_frozen_emitter_of_one_mass_leaves_mass_a_constant():
    """tunable=False and one mass: births leave mass and inv_mass alone, the scene's constants
    (as in a core scene); the same bits as the tunable run, which keeps them in fields."""
    frozen, tunable = Simulation(big_scene(steps=20), tunable=False), Simulation(big_scene(steps=20))
    assert frozen.emitters[0].fixed_mass and not frozen.state.is_field("mass") and not frozen.state.is_field("inv_mass")
    assert not tunable.emitters[0].fixed_mass and tunable.state.is_field("mass")
    frozen.step(20)
    tunable.step(20)
    assert_same(final_state(tunable), final_state(frozen))
    assert np.all(tunable.state.values("mass") == 1.0)
    ranged = Simulation(determinism_scene(steps=5), tunable=False)  # a range of masses: drawn at birth
    assert not ranged.emitters[0].fixed_mass and ranged.state.is_field("mass")


@pytest.mark.parametrize("shape, message", [
    ('{ type = "disk", radius = -1 }', "emitters.0.shape.radius: Input should be greater than 0"),
    ('{ type = "disk", rad = 1 }', "emitters.0.shape: unknown key 'rad' for a disk (valid keys: radius, type)"),
    ('{ radius = 1 }', "emitters.0.shape: unknown key 'radius' for a point (valid keys: type)"),
    ('{ type = "ring" }', "emitters.0.shape.type: unknown emitter shape 'ring' (known: box, cone, disk, point, sphere"),
    ('"disk"', 'emitters.0.shape: must be a table { type = "NAME", ... }'),
])
def test_a_bad_shape_is_one_line_naming_the_shape_key(tmp_path, shape, message):
    """Shapes are registered parts (engine/emitters/shapes/): the key and the valid ones are the shape's own."""
    path = tmp_path / "bad.toml"
    path.write_text(f"[simulation]\ndt = 0.01\nsteps = 2\n\n[[emitters]]\ncapacity = 10\nrate = 10\nshape = {shape}\n")
    with pytest.raises(SceneError) as caught:
        load_scene(path)
    assert message in str(caught.value) and "\n" not in str(caught.value)
