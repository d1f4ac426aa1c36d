"""Every script in demos/ runs headless at its small size, writes a video, and its physics holds."""
import importlib.util
import json
import math
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from taichi_particles import load_trajectory

DEMOS = Path(__file__).resolve().parent.parent / "demos"


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"demo_{name}", DEMOS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_small(name: str, tmp_path):
    module = load(name)
    out, dump = tmp_path / f"{name}.mp4", tmp_path / f"{name}.npz"
    status = module.main(["--small", "--quiet", "--out", str(out), "--dump", str(dump)]) if hasattr(module, "main") \
        else None
    assert status == 0
    video = iio.imread(out)
    assert video.ndim == 4 and len(video) >= 10 and video.shape[1:] == (180, 320, 3)
    assert video[-1].std() > 5  # a picture, not a blank frame
    return module, load_trajectory(dump)


def test_every_demo_is_tested():
    scripts = sorted(p.stem for p in DEMOS.glob("*.py"))
    assert scripts == sorted(["campfire", "cloth_over_sphere", "curtain", "flag_in_wind", "fountain", "grinder_sparks",
                              "rope_bridge", "smoke_crosswind", "soft_body_drop", "projectile_crosswind", "bounce_heights",
                              "spring_chain", "double_pendulum", "kepler_integrators",
                              # tests/test_md_demos.py:
                              "lj_freezing", "coulomb_crystal", "rutherford", "plummer_cluster", "galaxy_collision",
                              # tests/test_flocks.py:
                              "flock_pillars", "crowds_crossing", "fish_school",
                              # tests/test_fluids.py:
                              "dam_break", "pour_glass", "fountain_pool"])


def test_cloth_over_sphere_rests_on_the_sphere_not_inside_it(tmp_path):
    module, traj = run_small("cloth_over_sphere", tmp_path)
    x = traj["x"][-1]
    distance = np.linalg.norm(x - [0.0, 0.6, 0.0], axis=1)
    assert distance.min() > 0.6  # no cloth particle inside the ball (their radius keeps them out)
    assert x[:, 1].max() < 1.3 - 0.1  # and the cloth has fallen onto it


def test_flag_stays_on_its_pole_and_the_wind_lifts_it(tmp_path):
    module, traj = run_small("flag_in_wind", tmp_path)
    nx, ny = module.NX_SMALL, module.NY_SMALL
    x = traj["x"]  # the flag's particles (the pole is a box collider)
    edge = [j * nx for j in range(ny)]
    assert np.array_equal(x[-1, edge], x[0, edge])  # the pinned edge never moves
    assert np.isfinite(x).all()
    assert x[-1, :, 0].max() > 0.75  # blown out from the pole (the flag is 1.5 m long), not hanging down
    c, h = -module.POLE_HALF - 0.015, module.POLE_HALF
    inside = (np.abs(x[..., 0] - c) < h) & (np.abs(x[..., 2]) < h) & (x[..., 1] < module.POLE_TOP)
    assert not inside.any()  # no particle inside the pole (a box collider)


def test_soft_body_lands_on_the_floor_and_keeps_its_volume_roughly(tmp_path):
    module, traj = run_small("soft_body_drop", tmp_path)
    x = traj["x"]
    assert np.isfinite(x).all()
    assert x[-1, :, 1].min() >= -1e-3  # nothing under the floor
    extent0, extent1 = np.ptp(x[0], axis=0), np.ptp(x[-1], axis=0)
    assert np.all(extent1 > 0.5 * extent0) and np.all(extent1 < 2.0 * extent0)  # squashed, not collapsed or exploded


def test_rope_bridge_hangs_between_its_pinned_posts(tmp_path):
    module, traj = run_small("rope_bridge", tmp_path)
    x = traj["x"]
    assert np.isfinite(x).all()
    assert x[-1, 0, 1] < x[0, 0, 1]  # the lantern has gone down with the deck
    assert x[-1, :, 1].max() <= module.ROPE_Y + 1e-6  # nothing rises above the posts


def test_curtain_top_edge_stays_pinned_and_it_billows(tmp_path):
    module, traj = run_small("curtain", tmp_path)
    x = traj["x"]
    top = np.flatnonzero(np.isclose(x[0, :, 1], 2.0))
    assert len(top) == 10 and np.array_equal(x[-1, top], x[0, top])
    assert x[-1, :, 2].min() < -0.1  # the breeze has pushed the curtain back


def emitter_slots(traj, k: int) -> slice:
    """The global slots of emitter k (the trajectory's emitter table)."""
    entry = json.loads(str(traj["emitters"]))[k]
    return slice(entry["offset"], entry["offset"] + entry["capacity"])


def upward_bounces_per_life(traj, slots: slice) -> np.ndarray:
    """For every life of every slot (a new life where a slot comes alive or its age drops),
    how often v_y turned from < 0 to > 0 from one recorded step to the next while it lived.
    Gravity only lowers v_y, so each turn is a collision (at most one per hit)."""
    alive, age, vy = traj["alive"][:, slots], traj["age"][:, slots], traj["v"][:, slots, 1]
    first = np.ones((1, alive.shape[1]), bool)
    born = alive & np.concatenate([first, ~alive[:-1] | (age[1:] < age[:-1])])
    turned = alive[1:] & alive[:-1] & ~born[1:] & (vy[:-1] < 0) & (vy[1:] > 0)
    life = np.cumsum(born, axis=0)[1:] + (np.arange(alive.shape[1]) * len(alive))[None, :]  # a global life id
    return np.bincount(life[turned], minlength=life.max() + 1)


def test_fountain_rises_to_v_squared_over_2g_and_drops_die_on_the_second_hit(tmp_path):
    module, traj = run_small("fountain", tmp_path)
    jet = emitter_slots(traj, 0)
    y, alive = traj["x"][:, jet, 1], traj["alive"][:, jet]
    assert traj["x"].shape[0] == 289  # every step recorded (1.2 s at 1/240 s)
    v_top, h = max(module.JET_SPEED), 1 / 240
    # the highest drop: h = v²/(2g) above the nozzle, less v·h/2 for symplectic Euler's step
    rise = v_top ** 2 / (2 * module.G) - v_top * h / 2
    top = y[alive].max() - module.NOZZLE[1]
    assert rise * 0.97 < top <= rise + 1e-3  # 1.069 m; the fastest drops leave up to 6° off vertical
    assert (y[alive] >= 0).all()  # nothing alive below the floor
    bounces = upward_bounces_per_life(traj, jet)
    assert bounces.max() == 1 and (bounces == 1).sum() > 100  # drops splash once and die on the second hit


def test_campfire_flames_rise_and_cool_as_t0_exp_minus_cooling_age(tmp_path):
    module, traj = run_small("campfire", tmp_path)
    fire = emitter_slots(traj, module.FIRE)
    x, alive = traj["x"][:, fire], traj["alive"][:, fire]
    heights = [x[k][alive[k], 1].mean() for k in range(10, len(alive), 10)]
    assert np.all(np.diff(heights) > 0)  # the flames climb while the fire builds up
    last = alive[-1]
    age, temperature = traj["age"][-1, fire][last], traj["temperature"][-1, fire][last]
    y = x[-1][last, 1]
    assert y[age > 0.5].mean() > y[age < 0.1].mean() + 0.4  # older flames are higher (buoyancy)
    scene = module.build(small=True)
    spec, h = scene.emitters[module.FIRE], scene.simulation.dt
    t0 = temperature / np.exp(-spec.cooling * age)  # T = T0 exp(−cooling·age) with T0 in the start range
    lo, hi = spec.temperature
    assert t0.min() >= lo * (1 - 1e-5) and t0.max() <= hi * (1 + 1e-5)  # (f32 temperatures and ages)
    assert t0.max() > hi - 20 and t0.min() < lo + 20  # the whole range is drawn
    embers = emitter_slots(traj, module.EMBERS)
    assert traj["alive"][-1, embers].sum() > 10 and (traj["v"][-1, embers, 1][traj["alive"][-1, embers]] > 0).mean() > 0.7


def test_grinder_sparks_bounce_with_restitution_and_die_on_the_third_hit(tmp_path):
    module, traj = run_small("grinder_sparks", tmp_path)
    sparks = emitter_slots(traj, 0)
    y, vy, alive = traj["x"][:, sparks, 1], traj["v"][:, sparks, 1], traj["alive"][:, sparks]
    assert (y[alive] >= 0).all()  # no living spark under the floor
    assert ((y < 0.05) & (vy > 0) & alive).sum() > 100  # sparks leaving the floor upwards: bounces
    bounces = upward_bounces_per_life(traj, sparks)
    assert bounces.max() == module.KILL_AFTER - 1 and (bounces == 2).sum() > 50  # alive after 2 hits, never after 3
    h = 1 / 240  # v_N' = −e v_N, v_N the velocity after the step's gravity kick (drag: 0.4/s, 0.2 % per step)
    turn = alive[1:] & alive[:-1] & (vy[:-1] < 0) & (vy[1:] > 0)
    ratio = vy[1:][turn] / -(vy[:-1][turn] - 9.81 * h)
    assert np.median(ratio) == pytest.approx(module.RESTITUTION, rel=5e-3)


def test_smoke_drifts_downwind_and_turns_with_the_vortex(tmp_path):
    from taichi_particles import Simulation

    module, traj = run_small("smoke_crosswind", tmp_path)
    smoke = emitter_slots(traj, 0)
    x, alive = traj["x"][:, smoke], traj["alive"][:, smoke]
    mean_x = np.array([x[k][alive[k], 0].mean() for k in range(20, len(alive), 20)])
    assert np.all(np.diff(mean_x) > 0) and mean_x[-1] > 1.0  # downwind, towards +x
    assert (x[alive, 1] > 2.0 - 1e-6).all()  # it rises from the chimney's top and never sinks under it

    def swirl(x, v, live):
        """mean angular momentum per kg about the vortex axis, (r⊥ × (v − v̄))·â [m²/s], of the living slots"""
        c, a = np.array(module.VORTEX["center"]), np.array(module.VORTEX["axis"])
        r = x[live] - c
        return float(np.mean(np.cross(r - np.outer(r @ a, a), v[live] - v[live].mean(axis=0)) @ a))

    # the same scene without the vortex (a live parameter, no recompile) is the reference
    scene = module.build(small=True)
    sim = Simulation(scene)
    sim.set_param("forces.2.strength", 0.0)
    sim.step(len(traj["t"]) - 1)
    calm = swirl(sim.state.values("x")[smoke], sim.state.values("v")[smoke], sim.state.values("alive")[smoke])
    windy = swirl(x[-1], traj["v"][-1, smoke], alive[-1])
    assert np.sign(windy - calm) == np.sign(module.VORTEX["strength"]) and abs(windy - calm) > 0.1


def test_campfire_scene_file_is_bundled_and_runs(tmp_path):
    from taichi_particles.app.demos import bundled_scenes
    from taichi_particles.cli import main

    assert "campfire" in bundled_scenes()
    out = tmp_path / "campfire.gif"
    assert main(["run", str(DEMOS.parent / "taichi_particles" / "scenes" / "campfire.toml"), "--out", str(out),
                 "--quiet", "--renderer", "software", "--set", "simulation.duration=0.1",
                 "--set", "render.width=160", "--set", "render.height=90"]) == 0
    assert iio.imread(out).shape[1:3] == (90, 160)


def test_a_demo_says_one_line_and_exits_2_for_a_bad_output(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    status = load("rope_bridge").main(["--small", "--quiet", "--out", str(tmp_path / "file" / "v.mp4")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("error: rope_bridge.py")


# -- the gallery's physics demos (issue 11) ---------------------------------------------------

def test_projectile_in_a_crosswind_follows_linear_drag_in_a_wind(tmp_path):
    module, traj = run_small("projectile_crosswind", tmp_path)
    t, x = np.asarray(traj["t"]), traj["x"]
    g, u, x0, v0 = (np.array(c) for c in (module.G, module.WIND, module.X0, module.V0))
    landed_z = []
    for k, m in enumerate(module.MASSES):
        tau = m / module.KD  # τ = m/k; v∞ = u + g τ; x(t) = x0 + v∞ t + τ (v0 − v∞)(1 − e^{−t/τ})
        v_inf = u + g * tau
        exact = x0 + v_inf * t[:, None] + tau * (v0 - v_inf) * (1 - np.exp(-t / tau))[:, None]
        flying = np.cumprod(exact[:, 1] > module.RADIUS).astype(bool)  # until the closed form reaches the floor
        assert flying.sum() > 200  # ≥ 0.83 s of flight at 240 steps/s
        assert np.abs(x[flying, k] - exact[flying]).max() < 2e-5  # [m]: RK4 in float32 (3e-6 m here)
        landed_z.append(x[flying, k][-1, 2])
    assert landed_z[0] > 2.0 > landed_z[1] > 1.0 > 0.5 > landed_z[2] > 0.1  # the lightest drifts most downwind


def test_bounce_heights_shrink_by_e_squared_per_bounce(tmp_path):
    module, traj = run_small("bounce_heights", tmp_path)
    bottom, vy = traj["x"][:, :, 1] - module.RADIUS, traj["v"][:, :, 1]
    assert (bottom > -1e-6).all()  # never through the floor
    checked = 0
    for k, e in enumerate(module.RESTITUTION):
        tops = np.flatnonzero((vy[:-1, k] > 0) & (vy[1:, k] <= 0))  # v_y turns from up to down: a peak
        peaks = np.array([bottom[0, k]] + [bottom[j:j + 2, k].max() for j in tops])
        assert peaks[0] == pytest.approx(module.DROP, abs=1e-6)
        big = peaks[1:] > 0.1  # [m]: lower bounces last a few steps of 1 ms, too few to resolve e² to 1 %
        ratios = (peaks[1:] / peaks[:-1])[big]
        assert len(ratios) >= 1 and ratios == pytest.approx(np.full(len(ratios), e * e), rel=0.01)  # h_{n+1}/h_n = e²
        checked += len(ratios)
    assert checked == 5  # 0.9: 1 bounce in 2.2 s; 0.7: 2; 0.5: 2 over 10 cm


def test_spring_chain_runs_as_a_demo_and_hangs_at_its_static_stretch(tmp_path):
    from taichi_particles import Simulation
    from taichi_particles.cli import main

    out, dump = tmp_path / "chain.mp4", tmp_path / "chain.npz"
    assert main(["demo", "spring_chain", "--small", "--quiet", "--out", str(out), "--dump", str(dump)]) == 0
    assert iio.imread(out).shape[1:] == (180, 320, 3)
    x = load_trajectory(dump)["x"]
    assert np.array_equal(x[-1, 0], x[0, 0]) and x[-1, 1:, 1].min() < x[0, 1:, 1].min()  # pinned hook; it swings down
    module = load("spring_chain")
    sim = Simulation(module.build(small=True, release=0.0))  # hanging straight down, unstretched
    sim.set_param("forces.1.kd", 1.2)  # strong air drag (12 /s per kg): it settles in a few seconds
    sim.step(5000)
    n, m, g, ks, rest = module.N, module.MASS, module.G, module.KS, module.REST
    stretch = (n - np.arange(1, n + 1) + 1) * m * g / ks  # Δ_j = (N − j + 1) m g / k_s: 98 … 16 mm
    expected = module.TOP[1] - np.cumsum(rest + stretch)
    assert np.abs(sim.positions()[1:, 1] - expected).max() < 1e-4  # [m] (1.3e-5 here)


def test_double_pendulums_1e9_apart_diverge_exponentially(tmp_path):
    module, traj = run_small("double_pendulum", tmp_path)
    t, delta = np.asarray(traj["t"]), module.separation(traj["x"])
    assert traj["x"].dtype == np.float64
    assert delta[0] == pytest.approx(module.DELTA0, rel=1e-6)
    assert delta.max() >= 1e-3  # from 1e-9 m to a millimetre and more within 7.5 s
    growing = t < t[np.argmax(delta >= 1e-3)]  # before it saturates
    slope = np.polyfit(t[growing], np.log(np.maximum(delta[growing], 1e-12)), 1)[0]
    assert slope > 0.5  # λ [1/s], fitted to log δ(t)


def test_kepler_integrators_rank_by_energy_drift_as_theory_says(tmp_path):
    from taichi_particles import Simulation
    from taichi_particles.engine.energy import EnergyMeter

    module = load("kepler_integrators")
    out = tmp_path / "kepler.mp4"
    result = module.film_orbits(out, small=True, renderer="software", quiet=True)
    video = iio.imread(out)
    assert video.shape[1:] == (192, 332, 3) and len(video) == module.FRAMES_PER_ORBIT // 2 + 1  # 2 × 2 tiles of 160 × 90
    drift = {name: row["drift"][0] for name, row in result.items()}  # (E − E0)/|E0| after one orbit
    assert drift["explicit_euler"] > 0.2  # energy grows: it spirals out (+40 %)
    assert result["symplectic_euler"]["worst"] < 0.08 and abs(drift["symplectic_euler"]) < 0.03  # bounded (−1.5 %, at worst 5 % at perihelion)
    assert abs(drift["verlet"]) < 1e-4 and abs(drift["rk4"]) < 1e-5
    assert result["verlet"]["return"] < 0.05 and result["rk4"]["return"] < 1e-3  # [m] back at the start after T
    sim = Simulation(module.build("rk4", small=True))  # central_gravity's potential, as the energy plots use it
    kinetic, potential = EnergyMeter(sim).frame(sim.snapshot())
    r, v = module.START[0], module.V_PERIHELION
    assert kinetic == pytest.approx(0.5 * v * v, rel=1e-6) and potential == pytest.approx(-module.GM / r, rel=1e-6)


def test_demo_list_names_every_demo_and_a_bad_name_is_one_line(tmp_path, capsys, monkeypatch):
    from taichi_particles.app import demos as bundled
    from taichi_particles.app.gallery import pick
    from taichi_particles.cli import main

    assert main(["demo", "--list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = [line.split()[0] for line in lines]
    scripts = sorted(p.stem for p in DEMOS.glob("*.py"))
    assert names == sorted(set(scripts) | {"bouncing_balls", "campfire", "kob_andersen", "lj_benchmark"})  # one line each, scenes and scripts
    assert any(line.startswith("spring_chain") and "A chain of six masses on springs" in line for line in lines)
    assert main(["demo", "no_such_demo"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown demo 'no_such_demo'" in err[0] and "kepler_integrators" in err[0]
    assert main(["demo", "spring_chain", "--set", "forces.0.g=[0, 0, 0]"]) == 2  # --set is for scene files
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    monkeypatch.setattr(bundled, "demos_folder", lambda: tmp_path / "no_demos")  # a non-editable install
    assert main(["demo", "spring_chain"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no demos/ folder" in err[0] and "bouncing_balls" in err[0]
    assert main(["demo", "--list"]) == 0
    assert [line.split()[0] for line in capsys.readouterr().out.strip().splitlines()[:2]] == ["bouncing_balls", "campfire"]
    frames = [tmp_path / f"frame_{k:05d}.png" for k in range(11)]
    assert pick(frames, 0.3) == frames[3] and pick(frames, 1.0) == frames[10]  # the gallery's still
