"""taichi-particles tune: Optuna's TPE finds the launch speed of a ball for a 2 m peak (closed
form √(2 g h)), a fountain's rate and speed for 2,000 living drops and a 1.5 m peak, and cloth
settings the cloth assignment's checker passes; its outputs are consistent (best.toml reproduces
the best trial); bad input is one line, exit status 2; --jobs 2 and Ray give trials that match
the closed form; Ctrl-C keeps the trials done."""
import math
import signal
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from taichi_particles import Simulation, load_scene
from taichi_particles.cli import main
from taichi_particles.io import Interrupted
from taichi_particles.tools.sweep import manifest, metrics
from taichi_particles.tools.sweep.metrics import RunRecord, known
from taichi_particles.tools.tune import tune

G, PEAK, EVERY = 9.81, 2.0, 10
SPEED = math.sqrt(2 * G * PEAK)  # 6.264 m/s: a ball launched straight up at v rises v² / (2 g)
BALL = f"""
[simulation]
dt = 0.001
duration = 2.2
integrator = "symplectic_euler"
precision = "f64"
seed = 1

[[emitters]]
capacity = 1
bursts = [{{ time = 0.0, count = 1 }}]
position = [0, 0, 0]
speed = 5.0
lifespan = 10.0

[[forces]]
type = "gravity"
g = [0, -{G}, 0]
"""
REPO = Path(__file__).resolve().parents[1]


def rise(v: float) -> pytest.approx:
    """v² / 2g to within the step's error (symplectic Euler: ≤ v·dt) and the frames' sampling
    (the apex is at most EVERY/2 steps from a frame: ½ g (EVERY dt / 2)²)."""
    dt = 1e-3
    return pytest.approx(v * v / (2 * G), abs=v * dt + 0.5 * G * (EVERY * dt / 2) ** 2)


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    path = tmp_path_factory.mktemp("tune") / "ball.toml"
    path.write_text(BALL)
    return path


@pytest.fixture(scope="module")
def ball_tune(ball, tmp_path_factory):
    out = tmp_path_factory.mktemp("ball")
    study = tune(ball, ["emitters.0.speed=1:20"], ["peak_height=2m"], 30, out, every=EVERY, sheet=2, tile=(48, 32))
    return study, out


def measure(scene_path, name: str) -> float:
    """The metric of a run of the scene file, done directly (a fresh Simulation, no set_param)."""
    sim = Simulation(load_scene(scene_path))
    record = RunRecord(sim=sim)
    sim.run(every=EVERY, on_frame=lambda k, frame: record.frames.append(
        (k, {n: np.array(frame[n]) for n in ("x", "v", "alive")})))
    return known()[name].function(record)


def test_tune_finds_the_launch_speed_for_a_2_m_peak(ball_tune):
    study, _ = ball_tune
    assert len(study.trials) <= 30
    assert study.user_attrs["simulations"] == 1  # a tunable: every trial reset() and set_param one Simulation
    assert abs(study.best_trial.params["emitters.0.speed"] - SPEED) / SPEED < 0.01


def test_outputs_are_consistent_and_best_toml_reproduces_the_best_trial(ball_tune):
    study, out = ball_tune
    rows = manifest.read(out / "trials.csv")
    assert [int(r["trial"]) for r in rows] == list(range(len(study.trials)))
    best = rows[study.best_trial.number]
    assert float(best["objective"]) == min(float(r["objective"]) for r in rows if r["status"] == "ok")
    assert float(best["emitters.0.speed"]) == study.best_trial.params["emitters.0.speed"]
    for row in rows:  # every trial against the closed form v² / 2g (to the step and the frame sampling)
        v = float(row["emitters.0.speed"])
        assert float(row["peak_height"]) == rise(v)
    assert load_scene(out / "best.toml").emitters[0].speed == float(best["emitters.0.speed"])
    assert measure(out / "best.toml", "peak_height") == pytest.approx(float(best["peak_height"]), rel=1e-9)
    assert iio.imread(out / "history.png").shape[2] in (3, 4)
    video = iio.imread(out / "sheet.mp4")  # the 2 best trials again: 48 × 32 tiles side by side, gaps of 4 px
    assert video.shape[1:] == (32 + 2 * 4, 2 * 48 + 3 * 4, 3) and len(video) == 1 + 2200 // 33 + 1


def fountain_scene():
    """The fountain demo's small version (one jet, demos/fountain.py build(small=True)), run 2.5 s
    so the drops reach their steady count."""
    sys.path.insert(0, str(REPO / "demos"))
    try:
        import fountain
    finally:
        sys.path.pop(0)
    scene = fountain.build(small=True)
    scene.simulation.duration = 2.5
    return scene


def test_tune_finds_a_fountain_of_2000_drops_with_a_1_5_m_peak(tmp_path):
    study = tune(fountain_scene(), ["emitters.0.rate=500:4000", "emitters.0.speed=2:8"],
                 ["mean_alive=2000", "peak_height=1.5m"], 120, tmp_path, sheet=0, stop_below=0.05,
                 metric_names=["lifetime"])
    found = study.best_trial.user_attrs["metrics"]
    assert found["mean_alive"] == pytest.approx(2000, rel=0.05)
    assert found["peak_height"] == pytest.approx(1.5, rel=0.05)
    rate, speed = (study.best_trial.params[k] for k in ("emitters.0.rate", "emitters.0.speed"))
    assert found["peak_height"] == pytest.approx(speed ** 2 / (2 * G), rel=0.03)  # rise above the nozzle
    # the drops live from the nozzle to their second hit of the floor: mean_alive ≈ rate × lifetime
    assert found["mean_alive"] == pytest.approx(rate * study.best_trial.user_attrs["metrics"]["lifetime"], rel=0.1)


def test_tune_finds_cloth_settings_the_assignment_checker_passes(tmp_path):
    from taichi_particles.tools.grader.cloth_goal import BUDGET, LINE, check_cloth

    study = tune(REPO / "docs/assignments/cloth/my_cloth.toml",
                 ["cloth.0.stretch.ks=2000:5000:log", "simulation.substeps=7:10:int"],
                 [f"lowest>={LINE}m", f"cloth_cost<={BUDGET}"], 12, tmp_path, sheet=0, stop_below=0.0)
    assert study.best_trial.value == 0.0
    report = check_cloth(tmp_path / "best.toml")  # the grader's own run of the written scene
    assert all(check.passed for check in report.checks), report.text()
    rows = manifest.read(tmp_path / "trials.csv")
    measured = {check.name: check.measured for check in report.checks}  # the grader's figures are tune's
    assert float(rows[study.best_trial.number]["cloth_cost"]) == measured["cost"]
    assert float(rows[study.best_trial.number]["lowest"]) == pytest.approx(measured["lowest"], abs=1e-6)
    for row in rows:  # a stiff cloth with too few substeps blows up: pruned, with the watchdog's reason
        assert row["status"] in ("ok", "blew_up")
        assert (row["reason"] != "") == (row["status"] == "blew_up") and (row["objective"] == "") == (row["status"] == "blew_up")
    assert {t.state.name for t in study.trials} <= {"COMPLETE", "PRUNED"}
    # structural paths: a Simulation per distinct (ks, substeps)
    assert study.user_attrs["simulations"] == len({(r["cloth.0.stretch.ks"], r["simulation.substeps"]) for r in rows})


@pytest.mark.parametrize("args, line", [
    (["--param", "emitters.0.speed=1:20", "--goal", "height=2"], "--goal height: unknown metric 'height'"),
    (["--param", "emitters.3.speed=1:20", "--goal", "peak_height=2"], "--param emitters.3.speed: no list item 3"),
    (["--param", "emitters.0.speed=20:1", "--goal", "peak_height=2"], "--param emitters.0.speed: LO must be below HI"),
    (["--param", "emitters.0.speed=1:20", "--goal", "peak_height=2s"],
     "--goal peak_height: peak_height is in m, the target '2s' is in 's'"),
    (["--param", "emitters.0.speed=1:20", "--goal", "peak_height=2", "--trials", "0"],
     "--trials: must be a whole number of at least 1, got 0"),
])
def test_bad_input_is_one_line_and_exit_2(ball, tmp_path, capsys, args, line):
    assert main(["tune", str(ball), *args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and line in err, err


def test_jobs_2_runs_every_trial(ball, tmp_path):
    study = tune(ball, ["emitters.0.speed=1:20"], ["peak_height=2m"], 6, tmp_path, every=EVERY, sheet=0, jobs=2)
    rows = manifest.read(tmp_path / "trials.csv")
    assert len(rows) == len(study.trials) == 6 and {r["status"] for r in rows} == {"ok"}
    for row in rows:
        v = float(row["emitters.0.speed"])
        assert float(row["peak_height"]) == rise(v)


def test_ray_tune_runs_the_same_search(ball, tmp_path):
    import ray  # the test extra installs it (pyproject)

    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)  # a local instance; one CPU: one compile
    try:
        study = tune(ball, ["emitters.0.speed=1:20"], ["peak_height=2m"], 3, tmp_path, every=EVERY, sheet=0,
                     ray_address="auto")
    finally:
        ray.shutdown()
    rows = manifest.read(tmp_path / "trials.csv")
    assert len(rows) == len(study.trials) == 3 and {r["status"] for r in rows} == {"ok"}
    for row, trial in zip(rows, study.trials):
        v = float(row["emitters.0.speed"])
        assert float(row["peak_height"]) == rise(v)
        assert trial.value == pytest.approx(abs(float(row["peak_height"]) - PEAK) / PEAK, rel=1e-12)
    assert load_scene(tmp_path / "best.toml").emitters[0].speed == study.best_trial.params["emitters.0.speed"]


def test_an_interrupted_tune_keeps_the_trials_done(ball, tmp_path, monkeypatch):
    calls = []

    def stop_on_third(run):
        """Ctrl-C during the third trial."""
        calls.append(1)
        if len(calls) == 3:
            raise Interrupted(signal.SIGINT)
        return 1.0

    monkeypatch.setitem(metrics.METRICS, "stop", metrics.Metric("stop", "", stop_on_third, ""))
    study = tune(ball, ["emitters.0.speed=1:20"], ["peak_height=2m"], 10, tmp_path, every=EVERY, sheet=0,
                 metric_names=["stop"])
    assert study.user_attrs["status"] == 130
    rows = manifest.read(tmp_path / "trials.csv")
    assert [r["trial"] for r in rows] == ["0", "1"] and not (tmp_path / "best.toml").exists()


def test_pareto_front_is_the_non_dominated_trials(ball, tmp_path):
    """Two goals in conflict (a peak of at least 2.5 m and at most 1.5 m): the front that
    trials.csv marks equals the non-dominated trials, found here by brute force."""
    study = tune(ball, ["emitters.0.speed=1:20"], ["peak_height>=2.5m", "peak_height<=1.5m"], 12, tmp_path,
                 every=EVERY, sheet=0, pareto=True)
    rows = manifest.read(tmp_path / "trials.csv")
    heights = [float(r["peak_height"]) for r in rows]
    errors = [(max(0.0, 2.5 - h) / 2.5, max(0.0, h - 1.5) / 1.5) for h in heights]
    front = {i for i, a in enumerate(errors)
             if not any(b[0] <= a[0] and b[1] <= a[1] and b != a for b in errors)}
    assert {i for i, r in enumerate(rows) if r["pareto"] == "1"} == front
    assert [v for t in study.trials for v in t.values] == pytest.approx([e for pair in errors for e in pair], rel=1e-9)
    assert (tmp_path / "pareto.png").is_file() and (tmp_path / "best.toml").is_file()


def test_a_trial_that_blows_up_is_pruned_with_its_reason(ball, tmp_path):
    """In 1 s with position_limit = 8 m the watchdog stops every ball that rises above 8 m: the top
    is v² / 2g when the apex comes in time (v ≤ g · 1 s), else v · 1 s − ½ g (1 s)²."""
    T, LIMIT = 1.0, 8.0
    study = tune(ball, ["emitters.0.speed=1:20"], ["peak_height=2m"], 8, tmp_path, every=EVERY, sheet=0,
                 overrides=[f"simulation.position_limit={LIMIT}", f"simulation.duration={T}"])
    rows = manifest.read(tmp_path / "trials.csv")
    for row, trial in zip(rows, study.trials):
        v = float(row["emitters.0.speed"])
        top = v * v / (2 * G) if v <= G * T else v * T - G * T * T / 2
        if abs(top - LIMIT) < 0.05:
            continue  # too close to call to the step
        blew = top > LIMIT
        assert row["status"] == ("blew_up" if blew else "ok") and trial.state.name == ("PRUNED" if blew else "COMPLETE")
        assert (row["reason"] != "") == blew and (row["objective"] == "") == blew
    assert {r["status"] for r in rows} == {"ok", "blew_up"}
