"""Species and per-pair Lennard-Jones: Lorentz–Berthelot mixing, a pair's own values, each
pair's own cutoff and shift, checked against numpy over every pair (minimum image); the
Kob–Andersen scene file against its published parameters; bad tables are one line."""
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

import taichi_particles
from taichi_particles import Scene, Simulation, build
from taichi_particles.cli import main
from taichi_particles.engine.energy import EnergyMeter
from taichi_particles.errors import SceneError
from taichi_particles.scene.loader import load_scene

KOB_ANDERSEN = Path(taichi_particles.__file__).parent / "scenes" / "kob_andersen.toml"


def mixture_reference(x, kind, box, eps, sigma, rc, shift):
    """Forces (n, 3) and the total energy of LJ with per-pair tables eps, sigma, rc (S, S)
    indexed by kind (n,), every pair by minimum image in a periodic box of edge `box`, in numpy."""
    d = x[:, None, :] - x[None, :, :]
    d -= box * np.round(d / box)
    r2 = (d * d).sum(-1)
    np.fill_diagonal(r2, np.inf)
    e, s, c = (t[kind[:, None], kind[None, :]] for t in (eps, sigma, rc))
    def u_of(r2):
        s6 = (s * s / r2) ** 3
        return 4 * e * (s6 * s6 - s6)
    def f_of(r2):  # |f| / r
        s6 = (s * s / r2) ** 3
        return 24 * e * (2 * s6 * s6 - s6) / r2
    scale, u = f_of(r2), u_of(r2)
    if shift != "none":
        u = u - u_of(c * c)
    if shift == "force":
        fc = f_of(c * c) * c
        scale = scale - fc / np.sqrt(r2)
        u = u + (np.sqrt(r2) - c) * fc
    inside = r2 < c * c
    scale, u = np.where(inside, scale, 0.0), np.where(inside, u, 0.0)
    return (scale[:, :, None] * d).sum(1), 0.5 * u.sum()


def three_species(shift):
    """256 atoms of three species on a jittered fcc lattice in a periodic box, the table's
    species A, B given, C the entry's defaults, the pair B-C its own values and cutoff."""
    cells, a = 4, 1.65
    scene = Scene.create(dt=1e-3, steps=1, precision="f64", integrator="symplectic_euler", seed=3,
                         box=dict(lo=[0, 0, 0], hi=[cells * a] * 3))
    scene.add_particles(lattice=dict(type="fcc", cells=[cells] * 3, spacing=a),
                        species={"A": 0.5, "B": 0.3, "C": 0.2}, temperature=0.0)
    scene.add_force("lennard_jones", epsilon=0.7, sigma=1.05, shift=shift,
                    species={"A": {"epsilon": 1.0, "sigma": 1.0}, "B": {"epsilon": 0.4, "sigma": 0.9}},
                    pairs={"C-B": {"epsilon": 2.0, "sigma": 0.95, "cutoff": 2.0}})
    eps_of, sigma_of = {"A": 1.0, "B": 0.4, "C": 0.7}, {"A": 1.0, "B": 0.9, "C": 1.05}
    names = ["A", "B", "C"]
    eps, sigma = np.zeros((3, 3)), np.zeros((3, 3))
    for (i, p), (j, q) in itertools.product(enumerate(names), repeat=2):
        eps[i, j] = math.sqrt(eps_of[p] * eps_of[q])
        sigma[i, j] = (sigma_of[p] + sigma_of[q]) / 2
    eps[1, 2] = eps[2, 1] = 2.0
    sigma[1, 2] = sigma[2, 1] = 0.95
    rc = 2.5 * sigma
    rc[1, 2] = rc[2, 1] = 2.0
    return scene, (eps, sigma, rc), cells * a


@pytest.mark.parametrize("shift", ["none", "energy", "force"])
def test_a_mixture_gives_numpys_forces_and_energy(shift):
    scene, (eps, sigma, rc), L = three_species(shift)
    model = build(scene)
    assert model.species_names == ["A", "B", "C"]
    kind = model.initial["species"].astype(int)
    assert np.bincount(kind).tolist() == [128, 77, 51]  # 0.5, 0.3, 0.2 of 256, largest remainders
    x = model.initial["x"] + np.random.default_rng(0).normal(0, 0.08, (256, 3))
    forces, energy = mixture_reference(x, kind, L, eps, sigma, rc, shift)
    sim = Simulation(scene)
    sim.state.x.from_numpy(x)
    meter = EnergyMeter(sim)
    meter.measure()
    assert meter.totals.to_numpy()[1] == pytest.approx(energy, rel=1e-12)
    sim.step(1)
    measured = sim.velocities() / scene.simulation.dt  # from rest, m = 1: v = h f
    assert np.abs(measured - forces).max() < 1e-11 * np.abs(forces).max()


def test_species_fractions_are_exact_counts_shuffled_by_the_seed():
    first = build(three_species("none")[0]).initial["species"]
    again = build(three_species("none")[0]).initial["species"]
    assert np.array_equal(first, again)
    other = three_species("none")[0]
    other.simulation.seed = 4
    shuffled = build(other).initial["species"]
    assert not np.array_equal(first, shuffled) and np.array_equal(np.sort(first), np.sort(shuffled))


def test_the_kob_andersen_scene_has_the_published_parameters():
    """Forces of the scene file's first state against numpy with Kob & Andersen's table."""
    scene = load_scene(KOB_ANDERSEN)
    scene.simulation.precision = "f64"
    model = build(scene)
    kind = model.initial["species"].astype(int)
    assert model.species_names == ["A", "B"] and np.bincount(kind).tolist() == [800, 200]
    eps = np.array([[1.0, 1.5], [1.5, 0.5]])
    sigma = np.array([[1.0, 0.8], [0.8, 0.88]])
    L = scene.simulation.box.size[0]
    assert L == pytest.approx(10 * (1 / 1.2) ** (1 / 3), rel=1e-7)  # number density 1.2
    x = model.initial["x"] + np.random.default_rng(1).normal(0, 0.05, (1000, 3))
    forces, _ = mixture_reference(x, kind, L, eps, sigma, 2.5 * sigma, "force")
    scene.simulation.integrator = "symplectic_euler"
    scene.thermostats = []
    scene.particles[0].temperature = 0.0
    sim = Simulation(scene)
    sim.state.x.from_numpy(x)
    sim.step(1)
    measured = sim.velocities() / scene.simulation.dt
    assert np.abs(measured - forces).max() < 1e-11 * np.abs(forces).max()


@pytest.mark.parametrize("table, message", [
    ('pairs = { "A-C" = { epsilon = 1.0 } }', "names species 'C', which no [[particles]] group has"),
    ('pairs = { "A-B" = { epsilon = 1.0 }, "B-A" = { sigma = 1.0 } }', "are the same pair"),
    ('pairs = { "AB" = { epsilon = 1.0 } }', 'joined by "-"'),
    ('species = { A = { epsilon = -1.0, sigma = 1.0 } }', "greater than 0"),
    ('pairs = { "A-B" = { sigma = 1.0, cutoff = 0.5 } }', "below sigma"),
])
def test_a_bad_table_is_one_line_naming_it(tmp_path, capsys, table, message):
    text = KOB_ANDERSEN.read_text()
    start = text.index('species = { A = { epsilon')
    end = text.index("\n", text.index("pairs = {")) + 1
    path = tmp_path / "bad.toml"
    path.write_text(text[:start] + table + "\n" + text[end:])
    assert main(["run", str(path), "--steps", "1", "--quiet"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and "forces" in lines[0] and message in lines[0], lines


@pytest.mark.parametrize("species, message", [
    ('{ A = 0.5, B = 0.4 }', "add up to 1"),
    ('["A", "B"]', "2 names for 1000 particles"),
    ('"A-1"', "is not a name"),
])
def test_a_bad_species_is_one_line(tmp_path, capsys, species, message):
    path = tmp_path / "bad.toml"
    path.write_text(KOB_ANDERSEN.read_text().replace("species = { A = 0.8, B = 0.2 }", f"species = {species}"))
    assert main(["run", str(path), "--steps", "1", "--quiet"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "particles" in lines[0] and "species" in lines[0] and message in lines[0], lines


def test_a_mixture_refuses_tuning_its_tables():
    scene, _, _ = three_species("none")
    sim = Simulation(scene)
    with pytest.raises(ValueError, match="fixed for the run"):
        sim.set_param("forces.0.epsilon", 2.0)


def test_the_energy_of_a_recorded_mixture_matches_the_running_meter(tmp_path):
    """The header keeps the species and their names: the recording's energies remake the tables."""
    from taichi_particles.engine.energy import trajectory_energies
    from taichi_particles.io.trajectory_read import read_trajectory

    scene, _, _ = three_species("force")
    scene.simulation.integrator = "verlet"
    scene.particles[0].temperature = 0.5
    path = tmp_path / "mixture.npz"
    sim = Simulation(scene)
    sim.record(path, steps=20, every=10)
    meter = EnergyMeter(sim)
    meter.measure()
    energies = trajectory_energies(read_trajectory(path), str(path))
    assert energies.potentials["lennard_jones"][-1] == pytest.approx(meter.totals.to_numpy()[1], rel=1e-12)


def test_a_colour_per_species():
    scene = load_scene(KOB_ANDERSEN)
    model = build(scene)
    kind = model.initial["species"].astype(int)
    expected = np.array([[0.93, 0.62, 0.25], [0.3, 0.55, 0.95]])[kind]
    assert np.array_equal(model.initial["color"], expected)
    with pytest.raises(SceneError, match="no colour for species B"):
        Scene.create(dt=0.01, steps=1).add_particles(position=[[0, 0, 0], [1, 0, 0]], species=["A", "B"],
                                                     color={"A": [1, 0, 0]})
