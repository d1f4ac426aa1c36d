"""bench nbody: its scene and REBOUND's simulation are the same sphere; the numpy physics behind the check
is right on two bodies; the check agrees and disagrees where it should (against REBOUND when installed);
and `bench nbody --quick` on a tiny size runs end to end and writes its table with N² pairs a step."""
import csv
import math
import sys

import numpy as np
import pytest

from taichi_particles.cli import main as cli_main
from taichi_particles.scene.schema import Scene
from taichi_particles.tools.bench import nbody


def test_scene_is_the_plummer_sphere_with_every_pair_summed():
    data = nbody.scene_dict(64, "f64", 7)
    scene = Scene.model_validate(data)
    x, v, m = nbody.cluster(64)
    assert scene.particle_count == 64 and scene.simulation.steps == 7 and scene.simulation.precision == "f64"
    assert scene.simulation.dt == nbody.DT and scene.simulation.integrator == "verlet"
    (force,) = data["forces"]
    assert force == {"type": "gravitation", "G": nbody.G, "softening": nbody.SOFTENING}
    assert np.array_equal(np.array(scene.particles[0].position), x) and np.array_equal(np.array(scene.particles[0].velocity), v)
    assert scene.particles[0].mass == pytest.approx(1 / 64) and np.all(m == 1 / 64)
    assert np.abs(x.mean(axis=0)).max() < 1e-12  # centre of mass at the origin, at rest
    assert nbody.cluster(64) is nbody.cluster(64)  # one sphere per size for every side


def test_numpy_physics_on_two_bodies():
    x = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0]])  # r = 0.5
    m = np.array([2.0, 3.0])
    v = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 2.0]])
    s3 = (0.25 + nbody.SOFTENING**2) ** 1.5
    a = nbody.accelerations(x, m, chunk=1)
    assert a[0] == pytest.approx(nbody.G * 3.0 * np.array([0.3, 0.4, 0.0]) / s3, rel=1e-14)
    assert a[1] == pytest.approx(-nbody.G * 2.0 * np.array([0.3, 0.4, 0.0]) / s3, rel=1e-14)
    e = nbody.energy(x, v, m, chunk=1)
    assert e == pytest.approx(0.5 * 2 * 1 + 0.5 * 3 * 4 - nbody.G * 6 / math.sqrt(0.25 + nbody.SOFTENING**2), rel=1e-14)


def test_reference_schemes_conserve_energy_and_differ_at_second_order():
    x0, v0, m = nbody.cluster(128)
    e0 = nbody.energy(x0, v0, m)
    kdk, dkd = nbody.reference(128, 10, "kdk"), nbody.reference(128, 10, "dkd")
    for x, v in (kdk, dkd):
        assert abs(nbody.energy(x, v, m) - e0) < 1e-5 * abs(e0)
    gap = nbody.compare(*dkd, *kdk, m, e0)
    assert 0 < gap["x"] < 1e-5 and gap["x"] > nbody.TOLERANCE["REBOUND"]["x"]  # the check must not mix them up


def test_disagreements_name_what_is_off():
    tol = nbody.TOLERANCE["f32"]
    assert nbody.disagreements("f32", {"x": tol["x"] / 2, "v": 0.0, "E": 0.0}) == []
    bad = nbody.disagreements("f32", {"x": tol["x"] * 2, "v": 0.0, "E": float("nan")})
    assert len(bad) == 2 and bad[0].startswith("f32: positions") and bad[1].startswith("f32: energy")


def test_extra_steps_scale_with_pairs():
    assert nbody.extra_steps(2048, 4e9) == 954 and nbody.extra_steps(65536, 4e9) == nbody.MIN_EXTRA
    assert nbody.parse_sizes(None, False) == (2048, 4096, 8192, 16384, 32768, 65536)
    assert nbody.parse_sizes(300, True) == (300,) and len(nbody.parse_sizes(None, True)) <= 2


def test_without_rebound_it_says_so_in_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "rebound", None)  # `import rebound` fails, as when not installed
    reb = nbody.Rebound()
    assert not reb.ok and reb.message == nbody.NOT_INSTALLED


def test_rebound_is_the_same_system_and_agrees_with_its_scheme(tmp_path):
    """REBOUND (when installed) holds the same sphere, G, softening and dt, takes exactly the steps asked,
    and its state after them is the numpy drift-kick-drift leapfrog's to round-off."""
    reb = nbody.Rebound()
    if not reb.ok:
        pytest.skip(reb.message)
    x, v, m = nbody.cluster(128)
    sim = reb.simulation(128)
    assert (sim.G, sim.softening, sim.dt, sim.N) == (nbody.G, nbody.SOFTENING, nbody.DT, 128)
    assert sim.gravity == "basic" and sim.integrator == "leapfrog"
    assert np.array_equal(reb.state(sim)[0], x) and np.array_equal(reb.state(sim)[1], v)
    assert [sim.particles[k].m for k in (0, 127)] == [m[0], m[127]]
    assert reb.advance(sim, 5) > 0 and sim.steps_done == 5
    x5, v5 = reb.state(sim)
    c = nbody.compare(x5, v5, *nbody.reference(128, 5, "dkd"), m, nbody.energy(x, v, m))
    assert nbody.disagreements("REBOUND", c) == [] and c["x"] < 1e-13
    far = nbody.compare(x5, v5, *nbody.reference(128, 5, "kdk"), m, nbody.energy(x, v, m))
    assert nbody.disagreements("REBOUND", far)  # against the other scheme it would not pass


def test_quick_bench_on_a_tiny_size_writes_its_table(tmp_path, capsys):
    """End to end through the command line (256 stars: the timings are noise, the layout and counts are not)."""
    status = cli_main(["bench", "nbody", "--quick", "--particles", "256", "--steps", "20", "--out", str(tmp_path)])
    assert status == 0
    text = (tmp_path / "nbody.md").read_text()
    assert text in capsys.readouterr().out
    assert "| side | precision | cores | N | pairs/step (N²) | steps timed | ms/step | G pairs/s |" in text
    assert "| ours | f32 | " in text and "| 256 | 65,536 | 21 − 1 |" in text
    assert "Goal (issue 23" in text
    with open(tmp_path / "nbody.csv") as fh:
        rows = list(csv.DictReader(fh))
    main = [r for r in rows if r["table"] == "main"]
    ours = [r for r in main if r["side"] == "ours"]
    assert {r["precision"] for r in ours} == {"f32", "f64"} and "1" in {r["cores"] for r in ours}
    for r in main:
        assert int(r["n"]) == 256 and int(r["pairs_per_step"]) == 256 * 256
        if r["G_pairs_per_s"]:  # the figure is N² over the seconds per step, whatever they came to
            assert float(r["G_pairs_per_s"]) == pytest.approx(256**2 / (float(r["ms_per_step"]) / 1e3) / 1e9, rel=1e-9)
    check = [r for r in rows if r["table"] == "check"]
    assert {r["side"] for r in check} >= {"ours f32", "ours f64"} and all(r["verdict"] == "agree" for r in check)
    assert all(int(r["n"]) == nbody.CHECK_N and int(r["steps"]) == nbody.CHECK_STEPS for r in check)
    if nbody.Rebound().ok:  # beside REBOUND: its row, a ratio for ours, and its check agreed
        assert any(r["side"] == "REBOUND" and r["cores"] == "1" for r in main)
        assert all(r["ratio"] for r in ours if float(r["ms_per_step"]) > 0)
        assert "| REBOUND f64 | dkd |" in text and text.count("| agree |") == 3
    else:
        assert "REBOUND: not installed" in text and text.count("| agree |") == 2
