"""Spatial forces on the neighbour search: Lennard-Jones in open space and periodic boxes.

Checked against closed forms (the dimer's period, an fcc crystal's neighbour distance), an
independent numpy implementation (forces by minimum image over every pair), and the
engine's own all-pairs path (the grid must give the same forces)."""
import math

import numpy as np
import pytest

from taichi_particles import Scene, Simulation, build
from taichi_particles.cli import main
from taichi_particles.engine.energy import EnergyMeter
from taichi_particles.errors import SceneError
from taichi_particles.scene.lattice import kinetic_temperature
from taichi_particles.engine.observables import radial_distribution

DENSITY = 0.8442  # LAMMPS in.lj
A = (4 / DENSITY) ** (1 / 3)  # fcc cell edge at that density [σ]


def lj_forces(x, box, eps=1.0, sigma=1.0, rc=2.5, shift="none"):
    """Every pair, by minimum image in a box of edges `box` (None: open space), in numpy."""
    d = x[:, None, :] - x[None, :, :]
    if box is not None:
        wrap = np.isfinite(box)
        d[..., wrap] -= box[wrap] * np.round(d[..., wrap] / box[wrap])
    r2 = (d * d).sum(-1)
    np.fill_diagonal(r2, np.inf)
    s6 = (sigma * sigma / r2) ** 3
    scale = 24 * eps * (2 * s6 * s6 - s6) / r2
    if shift == "force":
        c6 = (sigma / rc) ** 6
        scale -= 24 * eps * (2 * c6 * c6 - c6) / rc / np.sqrt(r2)
    scale[r2 >= rc * rc] = 0.0
    return (scale[:, :, None] * d).sum(1)


def crystal(cells=3, temperature=1.44, method="grid", precision="f64", integrator="verlet", shift="none",
            dt=0.005, seed=0, periodic=(True, True, True)):
    L = A * cells
    scene = Scene.create(dt=dt, steps=10, integrator=integrator, precision=precision, seed=seed,
                         box=dict(lo=[0, 0, 0], hi=[L, L, L], periodic=list(periodic)),
                         neighbours=dict(method=method))
    scene.add_particles(lattice=dict(type="fcc", cells=[cells] * 3, density=DENSITY), temperature=temperature)
    scene.add_force("lennard_jones", shift=shift)
    return scene


def one_kick(scene, x):
    """The forces at positions x, read from one symplectic-Euler step from rest: v = h f / m."""
    scene = scene.copied(update={"simulation": scene.simulation.model_copy(update={"integrator": "symplectic_euler"})})
    sim = Simulation(scene)
    sim.state.x.from_numpy(x)
    sim.state.v.from_numpy(np.zeros_like(x))
    sim.step(1)
    return sim.velocities() / scene.simulation.dt


def test_a_lattice_at_a_temperature_is_exact():
    model = build(crystal(cells=3, temperature=1.44))
    x, v, m = model.initial["x"], model.initial["v"], model.initial["mass"]
    assert x.shape == (108, 3)
    assert kinetic_temperature(m, v) == pytest.approx(1.44, rel=1e-12)
    assert np.abs((m[:, None] * v).sum(0)).max() < 1e-12
    same = build(crystal(cells=3, temperature=1.44)).initial["v"]
    assert np.array_equal(v, same)  # from the seed
    assert not np.array_equal(v, build(crystal(cells=3, seed=1)).initial["v"])


def test_the_first_rdf_peak_of_fcc_is_at_a_over_root_two():
    scene = crystal(cells=4, temperature=0.0)
    x = build(scene).initial["x"]
    r, g = radial_distribution(x, np.full(3, 4 * A), bins=200, r_max=2.0)
    assert r[np.argmax(g)] == pytest.approx(A / math.sqrt(2), abs=2.0 / 200)


@pytest.mark.parametrize("periodic", [(True, True, True), (True, False, True)])
def test_the_grid_gives_the_forces_of_every_pair(periodic):
    scene = crystal(cells=4, periodic=periodic)
    rng = np.random.default_rng(3)
    x = build(scene).initial["x"] + rng.normal(0, 0.05, (256, 3))
    box = np.full(3, 4 * A)
    reference = lj_forces(x, np.where(periodic, box, np.inf))
    grid = one_kick(scene, x)
    pairs = one_kick(crystal(cells=4, periodic=periodic, method="all_pairs"), x)
    scale = np.abs(reference).max()
    assert np.abs(grid - reference).max() < 1e-12 * scale
    assert np.abs(pairs - reference).max() < 1e-12 * scale


def test_open_space_uses_hashed_cells_and_agrees_with_numpy():
    rng = np.random.default_rng(5)
    x = rng.uniform(-4, 4, (300, 3))
    scene = Scene.create(dt=1e-4, steps=1, integrator="symplectic_euler", precision="f64")
    scene.add_particles(position=x.tolist())
    scene.add_force("lennard_jones", sigma=0.9, epsilon=0.5, cutoff=2.0)
    forces = one_kick(scene, x)
    reference = lj_forces(x, None, eps=0.5, sigma=0.9, rc=2.0)
    assert np.abs(forces - reference).max() < 1e-12 * np.abs(reference).max()


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_minimum_image_across_each_face(axis):
    L = 6.0
    x = np.full((2, 3), 3.0)
    x[0, axis], x[1, axis] = 0.2, L - 0.9  # 1.1 apart through the face, 4.9 inside the box
    scene = Scene.create(dt=1e-4, steps=1, precision="f64", box=dict(lo=[0, 0, 0], hi=[L, L, L]))
    scene.add_particles(position=x.tolist())
    scene.add_force("lennard_jones")
    f = one_kick(scene, x)
    r = 1.1
    magnitude = 24 * (2 * r**-12 - r**-6) / r  # F(r) of LJ with ε = σ = 1, along the pair
    expected = np.zeros(3)
    expected[axis] = magnitude  # particle 0 is pushed away from 1's image below it: towards +axis
    assert np.allclose(f[0], expected, rtol=1e-12, atol=0)
    assert np.allclose(f[1], -expected, rtol=1e-12, atol=0)


def test_a_dimer_oscillates_at_the_small_amplitude_period():
    r0 = 2 ** (1 / 6)
    scene = Scene.create(dt=1e-4, duration=3.0, integrator="verlet", precision="f64")
    scene.add_particles(position=[[0, 0, 0], [r0 * 1.001, 0, 0]])
    scene.add_force("lennard_jones")
    sim = Simulation(scene)
    frames = sim.step(30000, every=1)
    separation = np.array([f["x"][1, 0] - f["x"][0, 0] for _, f in frames]) - r0
    crossings = np.flatnonzero((separation[:-1] > 0) & (separation[1:] <= 0))
    t = (crossings + separation[crossings] / (separation[crossings] - separation[crossings + 1])) * 1e-4
    period = np.diff(t).mean()
    # U''(r0) = 57.146 ε/σ² (36·2^{2/3}), μ = m/2: T = 2π √(μ / U'')
    assert period == pytest.approx(2 * math.pi * math.sqrt(0.5 / (36 * 2 ** (2 / 3))), rel=1e-3)
    assert period == pytest.approx(0.5877, abs=1e-4)


def test_momentum_is_conserved_to_round_off():
    sim = Simulation(crystal(cells=3, temperature=2.0))
    p0 = sim.velocities().sum(0)
    sim.step(500)
    assert np.abs(sim.velocities().sum(0) - p0).max() < 1e-11


def excursion(dt: float, duration: float = 50.0):
    """The largest |E(t) − E(0)| per atom [ε] of 108 atoms of LJ liquid (a T = 1.44 fcc start,
    melting) with the force-shifted cutoff, NVE, over `duration` [τ]; and the simulation."""
    sim = Simulation(crystal(cells=3, shift="force", dt=dt))
    meter = EnergyMeter(sim)
    totals = []
    for _ in range(100):
        meter.measure()
        totals.append(meter.totals.to_numpy().sum())
        sim.step(int(round(duration / dt)) // 100)
    return np.abs(np.array(totals) - totals[0]).max() / 108, sim, meter


def test_nve_with_the_force_shift_keeps_its_energy():
    """10,000 steps of dt = 0.005: the total energy stays within 1e-3 ε per atom of its start
    (measured: 6.0e-4, the same on the all-pairs path), and that error is velocity Verlet's,
    second order: half the step gives at least 3× less (measured: 4.7×)."""
    coarse, sim, meter = excursion(0.005)
    fine, _, _ = excursion(0.0025)
    assert coarse < 1e-3
    assert coarse / fine > 3
    # the same as the numpy potential at the end
    x = sim.positions()
    d = x[:, None] - x[None]
    d -= 3 * A * np.round(d / (3 * A))
    r = np.sqrt((d * d).sum(-1))[np.triu_indices(108, 1)]
    r = r[r < 2.5]
    u = 4 * (r**-12 - r**-6) - 4 * (2.5**-12 - 2.5**-6) + (r - 2.5) * 24 * (2 * 2.5**-12 - 2.5**-6) / 2.5
    meter.measure()
    assert meter.totals.to_numpy()[1] == pytest.approx(u.sum(), rel=1e-12)


def test_forces_once_per_step_gives_the_same_run_bit_for_bit():
    """Velocity Verlet reuses the end-of-step forces when every force reads positions alone; a
    drag of 0 (a velocity-dependent force that adds nothing) turns that off: same bits."""
    rng = np.random.default_rng(2)
    x = (np.mgrid[0:4, 0:4, 0:4].reshape(3, -1).T * 1.15 + rng.normal(0, 0.02, (64, 3))).tolist()

    def run(extra):
        scene = Scene.create(dt=0.002, steps=300, integrator="verlet", precision="f64")
        scene.add_particles(position=x)
        scene.add_force("lennard_jones")
        if extra:
            scene.add_force("drag", kd=0.0)
        sim = Simulation(scene)
        sim.run()
        return sim, sim.positions()

    fsal, x_fsal = run(False)
    plain, x_plain = run(True)
    assert fsal.integrator.fsal and not plain.integrator.fsal
    assert np.array_equal(x_fsal, x_plain)


def test_the_wrapped_positions_stay_in_the_box_and_count_images():
    scene = crystal(cells=3, temperature=3.0)
    sim = Simulation(scene)
    sim.step(400)
    x = sim.positions()
    L = 3 * A
    assert x.min() >= 0 and x.max() <= L
    image = sim.state.values("image")
    assert np.abs(image).sum() > 0 and np.array_equal(image, np.round(image))  # some atoms crossed a face at T = 3
    grid = sim.parts.before_forces[0]
    assert 0 < grid.builds[None] < 400 and grid.overflowing() == 0


def test_grid_and_all_pairs_runs_agree_in_float32():
    a = Simulation(crystal(cells=3, precision="f32"))
    b = Simulation(crystal(cells=3, precision="f32", method="all_pairs"))
    a.step(200)
    b.step(200)
    assert np.abs(a.positions() - b.positions()).max() < 1e-3


def test_energies_of_a_recorded_run_match_the_running_meter(tmp_path):
    from taichi_particles.engine.energy import trajectory_energies
    from taichi_particles.io.trajectory_read import read_trajectory

    sim = Simulation(crystal(cells=3, shift="energy"))
    path = tmp_path / "lj.npz"
    sim.record(path, steps=20, every=10)
    meter = EnergyMeter(sim)
    meter.measure()
    energies = trajectory_energies(read_trajectory(path), str(path))
    assert energies.potentials["lennard_jones"][-1] == pytest.approx(meter.totals.to_numpy()[1], rel=1e-6)


BAD = [
    (dict(epsilon=-1.0), "forces.0.epsilon"),
    (dict(sigma=0.0), "forces.0.sigma"),
    (dict(cutoff=0.5), "below sigma"),
    (dict(cutoff=4.0), "more than half the periodic box"),
]


@pytest.mark.parametrize("params, fragment", BAD)
def test_bad_parameters_are_one_scene_error(params, fragment):
    scene = Scene.create(dt=1e-3, box=dict(lo=[0, 0, 0], hi=[6, 6, 6]))
    scene.add_particles(position=[[1, 1, 1], [2, 1, 1]])
    with pytest.raises(SceneError) as err:
        scene.add_force("lennard_jones", **params)
        build(scene)
    assert fragment in str(err.value)


LATTICE_SCENE = """
[simulation]
dt = 0.005
steps = 5
box = { lo = [0, 0, 0], hi = [5, 5, 5] }

[[particles]]
lattice = { type = "fcc", cells = [4, 3, 3], density = 0.8442 }

[[forces]]
type = "lennard_jones"
"""


@pytest.mark.parametrize("text, fragment", [
    (LATTICE_SCENE, "particles.0.lattice: does not fit the box"),
    (LATTICE_SCENE.replace("density = 0.8442", "density = 0.8442, spacing = 1"), "either density or spacing"),
    (LATTICE_SCENE.replace('"fcc"', '"hcp"'), "particles.0.lattice.type"),
    (LATTICE_SCENE.replace("hi = [5, 5, 5]", "hi = [5, 0, 5]"), "simulation.box"),
])
def test_bad_md_input_is_one_line_and_exit_2(text, fragment, tmp_path, capsys):
    path = tmp_path / "md.toml"
    path.write_text(text)
    assert main(["run", str(path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and str(path) in lines[0], lines


def md_temperature(sim) -> float:
    return kinetic_temperature(np.ones(sim.state.n), sim.velocities())


def test_rescale_holds_the_temperature_exactly():
    scene = crystal(cells=3, temperature=1.0)
    scene.thermostats = [dict(type="rescale", temperature=0.5)]
    scene = Scene.model_validate(scene.model_dump())
    sim = Simulation(scene)
    sim.step(50)
    assert md_temperature(sim) == pytest.approx(0.5, rel=1e-12)
    assert sim.integrator.fsal  # velocities alone change: the forces are still evaluated once


def test_berendsen_relaxes_with_its_time_constant():
    """Free particles (no force): T − T₀ decays as e^{−t/τ} exactly per substep, (1 − h/τ)^k."""
    scene = Scene.create(dt=0.01, steps=100, precision="f64", seed=4)
    scene.add_particles(count=200, box=[[0, 0, 0], [1, 1, 1]], temperature=2.0)
    scene.thermostats = [dict(type="berendsen", temperature=1.0, tau=0.5)]
    sim = Simulation(Scene.model_validate(scene.model_dump()))
    sim.step(100)
    assert md_temperature(sim) - 1.0 == pytest.approx((1 - 0.01 / 0.5) ** 100, rel=1e-9)


def test_langevin_mean_temperature_is_its_target():
    """An LJ liquid under Langevin at T₀ = 1.2 (τ = 0.1): the mean of Σ m v² / (3N k_B) over
    100 τ after equilibration is within 1 % of T₀ (its standard error here: about 0.2 %)."""
    scene = crystal(cells=3, temperature=0.3, shift="force", dt=0.005)
    scene.thermostats = [dict(type="langevin", temperature=1.2, tau=0.1)]
    sim = Simulation(Scene.model_validate(scene.model_dump()))
    sim.step(1000)
    samples = []
    for _ in range(2000):
        sim.step(10)
        v = sim.velocities()
        samples.append((v * v).sum() / (3 * len(v)))
    assert np.mean(samples) == pytest.approx(1.2, rel=0.01)


def test_md_plots_from_a_recorded_run(tmp_path, capsys):
    """temperature equals Σ m v² / (k_B (3N − 3)) of each frame; g(r) of the first frame peaks at
    a/√2; the msd of particles drifting at constant velocity through a periodic box is (v t)²."""
    import csv

    scene = crystal(cells=3, temperature=1.44)
    scene.output.trajectory = str(tmp_path / "lj.npz")
    scene.output.every = 20
    Simulation(scene).record(scene.output.trajectory, steps=100, every=20)
    assert main(["plot", scene.output.trajectory, "temperature", "--out", str(tmp_path / "T.png"), "--quiet"]) == 0
    rows = np.loadtxt(tmp_path / "T.csv", delimiter=",", skiprows=1)
    assert rows[0, 1] == pytest.approx(1.44, rel=1e-5)  # (float32 velocities)
    assert main(["plot", scene.output.trajectory, "rdf", "--out", str(tmp_path / "g.png"), "--quiet"]) == 0
    g = np.loadtxt(tmp_path / "g.csv", delimiter=",", skiprows=1)
    assert g[np.argmax(g[:, 1]), 0] == pytest.approx(A / math.sqrt(2), abs=0.03)

    drift = Scene.create(dt=0.01, steps=300, precision="f64", box=dict(lo=[0, 0, 0], hi=[1, 1, 1]))
    drift.add_particles(position=[[0.5, 0.5, 0.5], [0.2, 0.7, 0.1]], velocity=[1.0, -0.5, 2.0])
    path = tmp_path / "drift.npz"
    Simulation(drift).record(path, steps=300, every=30)
    assert main(["plot", str(path), "msd", "--out", str(tmp_path / "msd.png"), "--quiet"]) == 0
    msd = np.loadtxt(tmp_path / "msd.csv", delimiter=",", skiprows=1)
    assert np.allclose(msd[:, 1], 5.25 * msd[:, 0] ** 2, rtol=1e-9, atol=1e-12)  # |v|² = 1 + 0.25 + 4


def test_md_plots_refuse_a_run_without_a_box(tmp_path, capsys):
    scene = Scene.create(dt=0.01, steps=10)
    scene.add_particles(position=[[0, 0, 0]])
    path = tmp_path / "open.npz"
    Simulation(scene).record(path, steps=10, every=5)
    assert main(["plot", str(path), "rdf", "--out", str(tmp_path / "g.png")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "periodic box" in lines[0] and str(path) in lines[0]


def nacl_madelung(cells: int, rc: float) -> float:
    """M = −2 U r0 / (N k q²) of a rock-salt crystal (sc lattice of spacing r0 = 1, alternating
    charges ±1) under coulomb's damped shifted force in its periodic box."""
    scene = Scene.create(dt=1e-3, steps=1, precision="f64", box=dict(lo=[0, 0, 0], hi=[cells] * 3))
    ijk = np.stack(np.meshgrid(*[np.arange(cells)] * 3, indexing="ij"), -1).transpose(2, 1, 0, 3).reshape(-1, 3)
    q = np.where(ijk.sum(1) % 2 == 0, 1.0, -1.0)
    scene.add_particles(lattice=dict(type="sc", cells=[cells] * 3, spacing=1.0), charge=q.tolist())
    scene.add_force("coulomb", method="dsf", cutoff=rc)
    sim = Simulation(scene)
    meter = EnergyMeter(sim)
    meter.measure()
    assert np.abs(one_kick(scene, sim.positions())).max() < 1e-9  # a perfect crystal: no net force
    return -2 * meter.totals.to_numpy()[1] / len(q)


def test_nacl_madelung_constant_from_the_damped_shifted_force():
    """Rc = 3.9 r0, α = 2.4/Rc in a box of 8³ ions: 1.74595 against 1.747565 (−0.09 %)."""
    assert nacl_madelung(8, 3.9) == pytest.approx(1.747565, rel=2e-3)


def test_coulomb_and_gravitation_over_every_pair_agree_with_numpy():
    rng = np.random.default_rng(7)
    x = rng.normal(0, 1, (60, 3))
    q = rng.choice([-1.0, 2.0], 60)
    m = rng.uniform(0.5, 2.0, 60)
    scene = Scene.create(dt=1e-3, steps=1, integrator="symplectic_euler", precision="f64")
    scene.add_particles(position=x.tolist(), charge=q.tolist(), mass=m.tolist())
    scene.add_force("coulomb", k=2.0, softening=0.05)
    scene.add_force("gravitation", G=3.0, softening=0.1)
    d = x[:, None] - x[None]
    r2 = (d * d).sum(-1)
    coulomb = 2.0 * (q[:, None] * q[None])[..., None] * d / ((r2 + 0.05**2) ** 1.5)[..., None]
    gravity = -3.0 * (m[:, None] * m[None])[..., None] * d / ((r2 + 0.1**2) ** 1.5)[..., None]
    reference = (coulomb + gravity).sum(1)  # (the diagonal's d = 0 adds nothing)
    forces = one_kick(scene, x) * m[:, None]
    assert np.abs(forces - reference).max() < 1e-12 * np.abs(reference).max()


def test_two_ions_in_a_harmonic_trap_settle_at_the_closed_form_distance():
    """Coulomb repulsion k q² / d² balances the trap's pull m ω² d/2 on each: d³ = 2 k q² / (m ω²)."""
    scene = Scene.create(dt=0.01, steps=20000, integrator="verlet", precision="f64")
    scene.add_particles(position=[[-0.3, 0.1, 0.0], [0.4, -0.2, 0.1]], charge=1.5, mass=2.0)
    scene.add_force("coulomb", k=1.0)
    scene.add_force("harmonic_trap", omega=0.8)
    scene.add_force("drag", kd=0.5)
    sim = Simulation(scene)
    sim.run()
    d = np.linalg.norm(sim.positions()[0] - sim.positions()[1])
    assert d == pytest.approx((2 * 1.0 * 1.5**2 / (2.0 * 0.8**2)) ** (1 / 3), rel=1e-9)


def test_rutherford_scattering_angle():
    """A charge shot past a heavy one: θ = 2 atan(k q₁q₂ / (μ v∞² b)), with v∞ and b from the
    start's energy and angular momentum (the start is 1000 b⁻¹... far, not at infinity)."""
    b, r0, kqq = 0.5, 1000.0, 1.0
    heavy = 1e12
    mu = heavy / (1 + heavy)
    scene = Scene.create(dt=0.02, steps=100000, integrator="verlet", precision="f64")
    scene.add_particles(position=[[-r0, b, 0.0], [0.0, 0.0, 0.0]], velocity=[[1.0, 0, 0], [0, 0, 0]],
                        charge=[1.0, 1.0], mass=[1.0, heavy])
    scene.add_force("coulomb", k=kqq)
    sim = Simulation(scene)
    sim.run()
    v = sim.velocities()[0] - sim.velocities()[1]
    r = np.hypot(r0, b)
    v_inf2 = 1.0 + 2 * kqq / (mu * r)  # ½ μ v∞² = ½ μ v0² + k q₁q₂ / r0
    b_inf = b * 1.0 / np.sqrt(v_inf2)  # L = μ b v0 = μ b∞ v∞
    expected = 2 * np.arctan(kqq / (mu * v_inf2 * b_inf))
    measured = np.arctan2(v[1], v[0])
    assert np.linalg.norm(sim.positions()[0]) > 900  # far again
    assert measured == pytest.approx(expected, abs=2e-3)  # (the finite start and end: about 1e-3)


def test_a_plummer_sphere_stays_in_virial_equilibrium():
    """1000 stars (G = M = 1, a = 3π/16, Plummer softening 0.01), ten crossing times (t_cross =
    2√2) at dt = 0.01: the virial ratio 2K/|W| stays within 5 % of 1, and E within 1 %.

    Measured: 3.0–3.4 % at most (seeds 11–13; a thousand stars fluctuate by a few %), E within
    0.1–0.3 %. The softening is kept small against a (0.017 a) because a softened cluster's
    equilibrium is 2K = −Σ r·F, not −W: at softening 0.05 the ratio settles about 1.5 % low and
    touches 0.949."""
    from taichi_particles.scene.clusters import plummer_sphere

    x, v, m = plummer_sphere(1000, rng=np.random.default_rng(11))
    scene = Scene.create(dt=0.01, steps=1, integrator="verlet", precision="f64")
    scene.add_particles(position=x.tolist(), velocity=v.tolist(), mass=m.tolist())
    scene.add_force("gravitation", G=1.0, softening=0.01)
    sim = Simulation(scene)
    meter = EnergyMeter(sim)
    ratios, energies = [], []
    for _ in range(30):
        meter.measure()
        kinetic, potential = meter.totals.to_numpy()[:2]
        ratios.append(2 * kinetic / abs(potential))
        energies.append(kinetic + potential)
        sim.step(95)
    assert np.abs(np.array(ratios) - 1).max() < 0.05
    assert np.abs(np.array(energies) / energies[0] - 1).max() < 0.01


def test_the_pressure_of_in_lj_at_step_0_is_lammps_press(tmp_path):
    """in.lj's fcc lattice (5³ cells, density 0.8442) at exactly T = 1.44: P = (Σ m|v|² + W)/(3V)
    from the pair virial W gives LAMMPS's step-0 `Press` −5.0221006 (LAMMPS 22 Jul 2025, the
    same 500 atoms: the lattice's virial does not depend on the random velocities)."""
    scene = crystal(cells=5, temperature=1.44, shift="none")
    path = tmp_path / "lj.npz"
    Simulation(scene).record(path, steps=1, every=1)
    assert main(["plot", str(path), "pressure", "--out", str(tmp_path / "p.png"), "--quiet"]) == 0
    rows = np.loadtxt(tmp_path / "p.csv", delimiter=",", skiprows=1)
    assert rows[0, 1] == pytest.approx(-5.0221006, abs=2e-7)


def test_the_pressure_of_an_ideal_gas_is_n_kt_over_v(tmp_path):
    scene = Scene.create(dt=0.01, steps=5, precision="f64", box=dict(lo=[0, 0, 0], hi=[2.0, 3.0, 4.0]))
    scene.add_particles(count=50, box=[[0, 0, 0], [2, 3, 4]], temperature=1.7, mass=2.0)
    path = tmp_path / "gas.npz"
    Simulation(scene).record(path, steps=5, every=5)
    assert main(["plot", str(path), "pressure", "--out", str(tmp_path / "p.png"), "--quiet"]) == 0
    rows = np.loadtxt(tmp_path / "p.csv", delimiter=",", skiprows=1)
    assert np.allclose(rows[:, 1], 49 * 1.7 / 24.0, rtol=1e-12)  # (N − 1) k_B T / V: 3N − 3 degrees of freedom


def test_batched_worlds_refuse_spatial_forces_and_implicit_euler_says_they_are_explicit():
    from taichi_particles.engine.batch import BatchedSimulation

    with pytest.raises(SceneError, match=r"forces\.0: batched worlds support unary forces and springs; lennard_jones"):
        BatchedSimulation(crystal(cells=3), worlds=2)
    sim = Simulation(crystal(cells=3, integrator="implicit_euler"))
    sim.step(2)
    assert sim.integrator.choice.endswith("explicit (no Jacobian): lennard_jones")


def test_output_unwrapped_records_continuous_paths(tmp_path):
    """Two particles drifting through a periodic box for 300 steps (several faces crossed):
    `unwrapped` is x0 + v t to round-off while x stays in the box; a scene without a box is refused."""
    from taichi_particles.io.trajectory_read import read_trajectory

    scene = Scene.create(dt=0.01, steps=300, precision="f64", box=dict(lo=[0, 0, 0], hi=[1, 1, 1]))
    x0, v = np.array([[0.5, 0.5, 0.5], [0.2, 0.7, 0.1]]), np.array([1.03, -0.45, 2.1])
    scene.add_particles(position=x0.tolist(), velocity=v.tolist())
    scene.output.unwrapped = True
    path = tmp_path / "drift.npz"
    Simulation(scene).record(path, steps=300, every=100)
    data = read_trajectory(path)
    last = data.frame(len(data) - 1)
    assert np.allclose(last["unwrapped"], x0 + v * 3.0, rtol=0, atol=1e-12)
    assert last["x"].min() >= 0 and last["x"].max() < 1
    assert np.allclose(last["x"], np.mod(x0 + v * 3.0, 1.0), atol=1e-12)

    open_space = tmp_path / "open.toml"
    open_space.write_text("[simulation]\ndt = 0.01\nsteps = 1\n[output]\nunwrapped = true\n"
                          "[[particles]]\nposition = [[0, 0, 0]]\n")
    assert main(["run", str(open_space), "--quiet"]) == 2


@pytest.mark.parametrize("precision", ["f32", "f64"])
def test_positions_in_cell_order_change_no_recorded_result_bit_for_bit(tmp_path, precision):
    """A liquid whose slots are in random spatial order (a shuffled lattice), 300 steps with
    several list rebuilds: the force passes reading a cell-ordered copy of the positions
    (`neighbours.sorted`, the default) record the same bits as reading the slots directly."""
    lattice = build(crystal(cells=4)).initial["x"]
    order = np.random.default_rng(5).permutation(len(lattice))
    frames = []
    for sort in (True, False):
        scene = crystal(cells=4, precision=precision)
        scene.particles[0] = type(scene.particles[0]).model_validate(
            dict(position=lattice[order].tolist(), temperature=1.44))
        scene.simulation.neighbours.sorted = sort
        sim = Simulation(scene)
        path = tmp_path / f"{sort}.npz"
        sim.record(path, steps=300, every=100)
        grid = next(part for part in sim.parts.every if part.type_name == "neighbours")
        assert grid.builds[None] >= 5  # the lists (and the cell order) were rebuilt along the way
        frames.append(np.load(path))
    for key in ("x", "v", "image"):
        assert np.array_equal(frames[0][key], frames[1][key]), key
