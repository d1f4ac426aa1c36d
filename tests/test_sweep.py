"""Parameter sweeps (taichi-particles sweep): manifest rows, metrics against a direct run and
a closed form, compile counts, blow-ups, bad grids, --jobs and Ray giving the same manifest."""
import signal

import imageio.v3 as iio
import numpy as np
import pytest

import taichi_particles
from taichi_particles import Simulation, load_scene
from taichi_particles.cli import main
from taichi_particles.engine.energy import EnergyMeter
from taichi_particles.io import Interrupted
from taichi_particles.tools.sweep import manifest, metrics, run_sweep

DT, STEPS, EVERY, G = 2e-3, 60, 10, 9.81
SCENE = f"""
[simulation]
dt = {DT}
steps = {STEPS}
integrator = "symplectic_euler"
seed = 5

[[particles]]
position = [[0, 0.2, 0], [0.3, 0.1, 0], [-0.3, 0.08, 0], [0, 0.3, 0.2]]
velocity = [[0.2, 1.0, 0], [0, -2.0, 0], [0, -1.5, 0], [0.1, 1.0, 0]]
radius = 0.05

[[forces]]
type = "gravity"
g = [0, -{G}, 0]

[[forces]]
type = "drag"
kd = 0.1

[[colliders]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
restitution = 0.7
"""
GRID = ["forces.1.kd=0,0.1,0.5", "colliders.0.restitution=0.3,0.9"]
TILE = (64, 48)


def sweep(scene, out, grid=GRID, **options):
    options.setdefault("tile", TILE)
    return run_sweep(scene, grid, out, every=EVERY, **options)


def comparable(rows):
    """Manifest rows without the wall time (the only column allowed to differ)."""
    return [{k: v for k, v in row.items() if k != manifest.WALL} for row in rows]


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "tiny.toml"
    path.write_text(SCENE)
    return path


@pytest.fixture(scope="module")
def six(scene, tmp_path_factory):
    """The 6-combination tunable-only sweep, serial (the reference the other executors match)."""
    return sweep(scene, tmp_path_factory.mktemp("six"))


@pytest.fixture(scope="module")
def direct(scene):
    """One Simulation of the scene, for runs done directly (reset + set_param)."""
    return Simulation(load_scene(scene))


def direct_metrics(sim, params: dict) -> dict:
    """The metrics of a run done by hand: Simulation + set_param, frames every EVERY steps."""
    sim.reset()
    for path, value in params.items():
        sim.set_param(path, value)
    traj = sim.run(steps=STEPS, every=EVERY)
    y, speed = traj.x[:, :, 1].astype(np.float64), np.linalg.norm(traj.v.astype(np.float64), axis=2)
    last = {"x": traj.x[-1], "v": traj.v[-1], "alive": np.ones(sim.state.n, bool)}
    energy = EnergyMeter(sim).frame(last).sum()
    return {"max_height": repr(float(y.max())), "final_energy": repr(float(energy)),
            "final_speed": repr(float(speed[-1].mean())), "max_speed": repr(float(speed.max())),
            "final_alive": str(sim.state.n)}  # a count: a whole number


def test_manifest_has_a_row_per_combination(six):
    rows = manifest.read(six.files[0])
    assert list(rows[0]) == ["forces.1.kd", "colliders.0.restitution", "seed", "version", "backend", "status",
                             *metrics.METRICS, "wall_s"]
    assert [(r["forces.1.kd"], r["colliders.0.restitution"]) for r in rows] == [
        ("0", "0.3"), ("0", "0.9"), ("0.1", "0.3"), ("0.1", "0.9"), ("0.5", "0.3"), ("0.5", "0.9")]
    assert {(r["seed"], r["version"], r["backend"], r["status"]) for r in rows} == {
        ("5", taichi_particles.__version__, "cpu", "ok")}
    assert comparable(rows) == comparable(six.rows)
    # the sheet: frames at steps 0, 17, 34, 51 (1 / (30 fps · 2 ms) = 17 steps) and 60; 3 × 2 tiles of 64 × 48 + gaps of 4
    video = iio.imread(six.files[1])
    assert video.shape == (5, 2 * 48 + 3 * 4, 3 * 64 + 4 * 4, 3)
    assert six.files[2].name == "max_height_vs_forces.1.kd.png" and iio.imread(six.files[2]).shape[2] in (3, 4)


def test_metrics_equal_the_direct_run_and_the_closed_form(six, direct):
    for row in six.rows[::3] + six.rows[3:4]:
        params = {"forces.1.kd": float(row["forces.1.kd"]), "colliders.0.restitution": float(row["colliders.0.restitution"])}
        assert {name: row[name] for name in metrics.METRICS} == direct_metrics(direct, params)
    # kd = 0: particle 3 flies freely; symplectic Euler gives y_n = y0 + n h v0 − g h² n(n+1)/2,
    # highest at a frame n = 0, 10, ..., 60 (the apex is near n = v0 / (g h) ≈ 51)
    n = np.arange(0, STEPS + 1, EVERY)
    closed = (0.3 + n * DT * 1.0 - G * DT**2 * n * (n + 1) / 2).max()
    assert float(six.rows[0]["max_height"]) == pytest.approx(closed, rel=2e-6)
    assert float(six.rows[4]["max_height"]) < float(six.rows[0]["max_height"])  # drag lowers the apex


def test_tunable_sweep_compiles_as_much_as_one_run(six, scene, tmp_path):
    single = sweep(scene, tmp_path / "one", grid=["forces.1.kd=0.1"], tile=None)
    again = sweep(scene, tmp_path / "again", tile=None)  # six's grid
    assert single.stats.compiles > 0 and single.stats.simulations == 1
    assert again.stats.compiles == single.stats.compiles and again.stats.simulations == 1
    structural = sweep(scene, tmp_path / "dt", grid=["simulation.dt=2e-3,1e-3", "colliders.0.restitution=0.3,0.9"],
                       tile=None)
    assert structural.stats.simulations == 2 and structural.stats.compiles > single.stats.compiles
    # the dt = 2 ms group (its own Simulation, built from the overridden scene) equals six's kd = 0.1 rows
    same = [{k: v for k, v in r.items() if k != "simulation.dt"} for r in comparable(structural.rows[:2])]
    assert same == [{k: v for k, v in r.items() if k != "forces.1.kd"} for r in comparable(six.rows[2:4])]


def test_a_blown_up_run_is_recorded_and_the_sweep_goes_on(scene, tmp_path, direct, capsys):
    out = tmp_path / "blow"
    status = main(["sweep", str(scene), "--grid", "forces.0.g=[0,1e9,0],[0,-9.81,0]", "--steps", str(STEPS),
                   "--every", str(EVERY), "--tile", "64x48", "--out", str(out)])
    assert status == 0
    rows = manifest.read(out / "sweep.csv")
    assert [r["status"] for r in rows] == ["blew_up", "ok"]
    assert all(rows[0][name] == "" for name in metrics.METRICS)
    assert {name: rows[1][name] for name in metrics.METRICS} == direct_metrics(direct, {"forces.0.g": [0, -G, 0], "forces.1.kd": 0.1,
                                                                               "colliders.0.restitution": 0.7})
    err = capsys.readouterr().err
    assert "combination 0 (g=[0, 1000000000.0, 0]): numerical blow-up" in err
    assert (out / "sheet.mp4").is_file()


@pytest.mark.parametrize("grid, line", [
    ("forces.7.kd=0,1", "--grid forces.7.kd: no list item 7 (the list has 2 items)"),
    ("forces.1.kdd=0,1", "--grid forces.1.kdd: unknown key (valid keys: air_velocity, kd)"),
    ("colliders.0.restitution=0.5,x", "--grid colliders.0.restitution: expected a valid number, got the string 'x'"),
    ("forces.1.kd", "--grid forces.1.kd: expected PATH=V1,V2,..., e.g. --grid forces.1.kd=0,0.1,0.5"),
])
def test_bad_grid_paths_exit_2_with_one_line(scene, tmp_path, capsys, grid, line):
    assert main(["sweep", str(scene), "--grid", grid, "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {scene}: {line}")
    assert not (tmp_path / "bad").exists()


def test_an_unreachable_ray_address_is_one_line_at_once(scene, tmp_path, capsys):
    import socket

    with socket.socket() as probe:  # a port nobody listens on: bound, never listening
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
        assert main(["sweep", str(scene), "--grid", "forces.1.kd=0,1", "--out", str(tmp_path / "r"),
                     "--ray", f"127.0.0.1:{port}", "--no-sheet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {scene}: --ray: cannot reach the Ray cluster at 127.0.0.1:{port}")


def test_interrupted_sweep_writes_the_rows_done(scene, tmp_path, monkeypatch):
    calls = []

    def stop_on_second(run):
        """Ctrl-C during the second run."""
        calls.append(1)
        if len(calls) == 2:
            raise Interrupted(signal.SIGINT)
        return 1.0

    monkeypatch.setitem(metrics.METRICS, "stop", metrics.Metric("stop", "", stop_on_second, ""))
    result = sweep(scene, tmp_path, metric_names=["max_height", "stop"], tile=None)
    assert result.status == 130
    rows = manifest.read(tmp_path / "sweep.csv")
    assert [(r["forces.1.kd"], r["colliders.0.restitution"], r["stop"]) for r in rows] == [("0", "0.3", "1.0")]


def test_jobs_2_manifest_equals_the_serial_one(six, scene, tmp_path):
    parallel = sweep(scene, tmp_path, jobs=2, tile=None)
    assert comparable(manifest.read(tmp_path / "sweep.csv")) == comparable(six.rows)
    assert parallel.stats.simulations in (1, 2) and parallel.stats.ok == 6


def test_ray_manifest_equals_the_local_one(six, scene, tmp_path):
    import ray  # the test extra installs it (pyproject)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = sweep(scene, tmp_path, ray_address="auto")
    finally:
        ray.shutdown()
    assert comparable(manifest.read(tmp_path / "sweep.csv")) == comparable(six.rows)
    assert remote.stats.ok == 6 and (tmp_path / "sheet.mp4").is_file()


EMITTER_SCENE = """
[simulation]
dt = 0.01
steps = 40
seed = 3

[[emitters]]
capacity = 1000
rate = 500.0
position = [0.0, 0.0, 0.0]
speed = [0.2, 0.6]
lifespan = [5.0, 6.0]

[[forces]]
type = "drag"
kd = 0.1
"""


def test_the_default_plot_shows_a_metric_that_suits_the_scene_and_counts_are_whole(tmp_path):
    path = tmp_path / "emitter.toml"
    path.write_text(EMITTER_SCENE)
    # 40 steps of 10 ms at 200, 500 and 2000 particles/s living 5 s or more (none dies): 80, 200 and 800 alive
    result = run_sweep(path, ["emitters.0.rate=200,500,2000"], tmp_path / "out", tile=None)
    assert result.files[-1].name == "final_alive_vs_emitters.0.rate.png"  # not max_height: emitters make particles
    rows = manifest.read(result.files[0])
    assert [r["final_alive"] for r in rows] == ["80", "200", "800"]  # a count, not 800.0
    assert "." in rows[0]["final_speed"]  # the other metrics keep their repr


def test_the_plot_metric_is_one_that_differs_between_the_runs(scene):
    from types import SimpleNamespace

    gravity = load_scene(scene)
    assert metrics.plot_order(gravity)[:2] == ["max_height", "final_energy"]  # falls and bounces
    assert metrics.plot_order(load_scene(scene, ["emitters=[{ capacity = 10, rate = 10.0 }]"]))[0] == "final_alive"
    assert metrics.plot_order(taichi_particles.Scene.create(dt=1e-3))[:2] == ["final_energy", "final_speed"]
    assert sorted(metrics.plot_order(gravity)) == sorted(metrics.METRICS)

    def runs(*energies):  # dropped from rest: the highest point is the start, whatever the sweep changes
        return {i: SimpleNamespace(status="ok", metrics={"max_height": 2.0, "final_energy": e, "final_speed": 1.0})
                for i, e in enumerate(energies)}

    names = list(metrics.METRICS)
    assert metrics.plot_metric(metrics.plot_order(gravity), names, runs(1.0, 3.0)) == "final_energy"
    # none differs beyond rounding: the scene's first
    assert metrics.plot_metric(metrics.plot_order(gravity), names, runs(1.0, 1.0 + 1e-15)) == "max_height"
    assert metrics.plot_metric(["final_alive"], ["max_height"], runs(1.0)) == "max_height"  # only what was measured
