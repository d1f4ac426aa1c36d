"""The molecular-dynamics and N-body demos (issue 23, point 7) run headless at their small size,
write a video, and their physics holds."""
import importlib.util
import math
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

DEMOS = Path(__file__).resolve().parent.parent / "demos"


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"md_demo_{name}", DEMOS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def check_video(path, frames: int, shape=(180, 320, 3)):
    video = iio.imread(path)
    assert video.shape[1:] == shape and len(video) == frames
    assert video[-1].std() > 5  # a picture, not a blank frame
    return video


def test_lj_liquid_freezes_and_its_rdf_sharpens_and_splits(tmp_path):
    from taichi_particles import Scene, Simulation

    module = load("lj_freezing")
    out = tmp_path / "lj.mp4"
    result = module.film_freezing(out, small=True, renderer="software", quiet=True)
    check_video(out, module.SMALL["frames"] + 1)
    r, first, last, a = result["r"], result["g_first"], result["g_last"], result["a"]
    assert result["crystalline"][0] < 0.05 and result["crystalline"][-1] > 0.5  # liquid at first, crystal at the end
    assert result["temperature"][-1] == pytest.approx(module.SMALL["hold"], rel=0.15)  # the thermostat's hold
    assert last.max() > 1.15 * first.max()  # a sharper, higher first peak (3.0 → 3.7)
    assert abs(r[np.argmax(last)] - a / math.sqrt(2)) < 0.08  # at fcc's nearest-neighbour distance a/√2
    assert len(module.second_peaks(r, first)) == 1  # the liquid's one broad second peak
    # the frozen structure, quenched to T = 0.05 (thermal motion blurs a 256-atom crystal's outer shells)
    L = result["L"]
    scene = Scene.create(dt=module.DT, steps=1000, box=dict(lo=[0, 0, 0], hi=[L, L, L]))
    scene.add_particles(position=np.mod(result["x"], L).tolist())
    scene.add_force("lennard_jones", cutoff=2.5, shift="force")
    scene.thermostats = [dict(type="berendsen", temperature=0.05, tau=0.2)]
    sim = Simulation(Scene.model_validate(scene.model_dump()))
    sim.run()
    pairs = module.neighbour_pairs(sim.positions(), L, module.R_MAX)
    r, quenched = module.rdf(pairs[3], len(result["x"]), L)
    split = module.second_peaks(r, quenched)
    assert len(split) >= 2 and abs(split[0] - a) < 0.1  # split: fcc's shells at a and a√(3/2)
    assert quenched.max() > 1.5 * first.max()


def test_lj_demo_refuses_a_bad_output_in_one_line(tmp_path, capsys):
    module = load("lj_freezing")
    (tmp_path / "file").write_text("")
    assert module.main(["--small", "--quiet", "--out", str(tmp_path / "file" / "v.mp4")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: lj_freezing.py")


def test_ions_in_a_trap_settle_into_a_shelled_coulomb_crystal(tmp_path):
    from taichi_particles import Simulation, load_trajectory

    module = load("coulomb_crystal")
    out, dump = tmp_path / "ions.mp4", tmp_path / "ions.npz"
    result = module.film_crystal(out, small=True, renderer="software", dump=dump, quiet=True)
    check_video(out, module.SMALL["frames"] + 1)
    recorded = load_trajectory(dump)["x"]  # --dump: one frame per video frame
    assert len(recorded) == module.SMALL["frames"] + 1 and np.allclose(recorded[-1], result["x"])
    energy = np.array(result["energy"])
    assert np.all(np.diff(energy) <= 1e-9 * abs(energy[0]))  # the drag only takes energy out
    assert energy[-1] < 0.6 * energy[0] and 0.5 * (result["v"] ** 2).sum() < 0.05  # nearly at rest
    # let it settle fully (strong drag, a live parameter) and check the forces balance on every ion
    sim = Simulation(module.build(small=True))
    sim.state.x.from_numpy(result["x"])
    sim.state.v.from_numpy(np.zeros_like(result["x"]))
    sim.set_param("forces.2.kd", 0.5)
    sim.step(4000)  # (the last 1e-3 creeps: the cloud slides slowly down a very flat valley of its energy)
    x = sim.positions()
    trap = module.M * module.OMEGA**2 * np.linalg.norm(x, axis=1)
    assert np.abs(np.linalg.norm(module.net_forces(x), axis=1) / trap).max() < 1e-2  # measured 1.2e-3
    r = np.linalg.norm(x, axis=1)  # from the trap's centre
    shells = module.shells(r)
    assert len(shells) >= 2 and sum(len(s) for s in shells) == module.SMALL["ions"]
    assert shells[-1].min() - shells[-2].max() > 0.45  # an empty gap between the shells
    R = module.cloud_radius(module.SMALL["ions"])
    assert 0.7 * R < shells[-1].mean() < R  # the outer shell lies inside the cold cloud's radius


def test_rutherford_angles_match_the_formula(tmp_path):
    module = load("rutherford")
    out = tmp_path / "rutherford.mp4"
    result = module.film_scattering(out, small=True, renderer="software", quiet=True)
    video = iio.imread(out)
    assert video.shape[1:] == (180, 320, 3) and len(video) > 50 and video[-1].std() > 3
    assert len(result["b"]) == 3
    assert np.degrees(np.abs(result["measured"] - result["expected"])).max() < 0.05  # [degrees]
    bare = 2 * np.arctan(1.0 / result["b"])  # 2 atan(k q₁q₂ / (μ v∞² b)) with v∞ = 1, b: the start's
    assert np.degrees(np.abs(result["measured"] - bare)).max() < 1.0
    assert np.all(np.diff(result["measured"]) < 0)  # closer passes scatter further


def test_plummer_cluster_stays_in_virial_equilibrium(tmp_path):
    module = load("plummer_cluster")
    out = tmp_path / "plummer.mp4"
    result = module.film_cluster(out, small=True, renderer="software", quiet=True)
    check_video(out, len(result["t"]))
    ratio, energy = np.array(result["ratio"]), np.array(result["energy"])
    assert result["t"][-1] == pytest.approx(2 * module.T_CROSS, rel=0.02)
    assert np.abs(ratio - 1).max() < 0.05
    assert np.abs(energy / energy[0] - 1).max() < 0.01
    assert energy[0] == pytest.approx(-0.25, rel=0.1)  # N-body units: E = −1/4 (−0.267 for these 1,000 stars)


def test_galaxy_collision_follows_the_parabola_and_throws_out_tails(tmp_path):
    module = load("galaxy_collision")
    out = tmp_path / "galaxies.mp4"
    result = module.film_collision(out, small=True, renderer="software", quiet=True)
    check_video(out, len(result["t"]))
    gap = np.linalg.norm(result["cores"][:, 1] - result["cores"][:, 0], axis=1)
    assert gap[0] == pytest.approx(module.START, rel=1e-5)
    assert gap.min() == pytest.approx(module.PERICENTRE, rel=0.05)  # the two-body pericentre q
    n = result["stars"]
    x = result["x"]
    prograde = np.linalg.norm(x[2:2 + n] - x[0], axis=1)
    assert (prograde > 2 * module.DISC[1]).mean() > 0.1  # a tenth of the prograde disc torn out into tails
    assert np.isfinite(x).all()
