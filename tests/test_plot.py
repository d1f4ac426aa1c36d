"""`taichi-particles plot`: the energy CSV against closed forms (velocity Verlet's bound on a
harmonic oscillator, m g h, symplectic Euler's drift under gravity), positions and speeds
against the trajectory, bad input, and the figure being a real image."""
import imageio.v3 as iio
import numpy as np
import pytest
from helpers import oscillator

from taichi_particles import Scene, Simulation
from taichi_particles.cli import main
from taichi_particles.engine.energy import NO_FORCES

K, M = 4.0, 1.0  # the oscillator's spring [N/m] and mass [kg]: ω = 2 rad/s
H = 0.05  # [s]: ωh = 0.1
G, MASSES = 9.81, (2.0, 0.5)  # the projectiles' gravity [m/s²] and masses [kg]


def read_csv(path):
    """{column: (F,) array} of a plot's CSV."""
    names = path.read_text().splitlines()[0].split(",")
    rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return dict(zip(names, rows.T))


def plot(traj, what, out, *extra):
    return main(["plot", str(traj), what, "--out", str(out), "--quiet", *extra])


def projectile(integrator):
    """Two particles under gravity alone, thrown from 3 m and dropped from 1 m, for 0.6 s."""
    scene = Scene.create(dt=0.01, steps=60, integrator=integrator, precision="f64")
    scene.add_particles(position=[[0, 3, 0], [1, 1, 0]], velocity=[[4, 5, 0], [0, 0, 0]], mass=list(MASSES))
    scene.add_force("gravity", g=[0, -G, 0])
    return scene


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Trajectory files: the oscillator (verlet, .h5) and the projectile (verlet and symplectic Euler, .npz)."""
    folder = tmp_path_factory.mktemp("plot")
    paths = {"spring": folder / "spring.h5"}
    Simulation(oscillator("verlet", H, periods=1.0, k=K, m=M)).run(every=1).save(paths["spring"])
    for integrator in ("verlet", "symplectic_euler"):
        paths[integrator] = folder / f"{integrator}.npz"
        Simulation(projectile(integrator)).run(every=1).save(paths[integrator])
    return paths


def test_spring_with_verlet_keeps_energy_within_its_bound(runs, tmp_path):
    # Velocity Verlet on x'' = −ω²x conserves exactly I = ½v² + ½ω²x²(1 − ε), ε = (ωh)²/4, per
    # component. E = ½v² + ½ω²x² = I + ½εω²x² lies in [I, I/(1 − ε)] (x = 0, and v = 0 where
    # ½ω²x² = I/(1 − ε)), so |E − E₀|/E₀ ≤ ε/(1 − ε) ≈ (ωh)²/4.
    assert plot(runs["spring"], "energy", tmp_path / "e.png") == 0
    e = read_csv(tmp_path / "e.csv")
    assert np.allclose(e["t"], H * np.arange(len(e["t"])), atol=1e-12)
    e0 = 0.5 * M * 0.5**2 + 0.5 * K * 1.0**2  # x₀ = (1, 0, 0) m, v₀ = (0, 0.5, 0) m/s: 2.125 J
    assert e["total"][0] == pytest.approx(e0, rel=1e-12)
    assert np.allclose(e["potential"], e["potential_springs"])  # the pinned end, no gravity
    assert np.allclose(e["total"], e["kinetic"] + e["potential"], rtol=1e-12)
    eps = (np.sqrt(K / M) * H) ** 2 / 4
    drift = np.abs(e["total"] - e0).max() / e0
    assert drift <= eps / (1 - eps) * (1 + 1e-9)
    # not trivially zero: E − I = ½εω²|x|², |x|² = cos²ωt + (0.25 sin ωt)², swings over [0.125ε, 2ε] J: 0.88ε of E₀
    assert (e["total"].max() - e["total"].min()) / e0 > 0.8 * eps


def test_gravity_potential_is_m_g_h(runs, tmp_path):
    assert plot(runs["verlet"], "energy", tmp_path / "e.png") == 0
    assert plot(runs["verlet"], "position", tmp_path / "p.png", "--particles", "0,1") == 0
    e, p = read_csv(tmp_path / "e.csv"), read_csv(tmp_path / "p.csv")
    assert e["potential_gravity"][0] == pytest.approx(G * (MASSES[0] * 3 + MASSES[1] * 1), rel=1e-12)
    mgh = G * (MASSES[0] * p["p0_y"] + MASSES[1] * p["p1_y"])  # U = Σ m g h, h from the positions plot
    assert np.allclose(e["potential_gravity"], mgh, rtol=1e-12, atol=1e-12)
    kinetic = 0.5 * MASSES[0] * (4**2 + 5**2)  # frame 0: ½ m |v₀|², the dropped one at rest
    assert e["kinetic"][0] == pytest.approx(kinetic, rel=1e-12)


def test_projectile_energy_verlet_exact_symplectic_euler_drifts_as_theory(runs, tmp_path):
    # Under constant g velocity Verlet is exact (x += h v + ½h²g, v += h g): ΔE = 0 per step.
    # Symplectic Euler (v += h g, then x += h v): ΔE = m h g·v + ½ m h²g² − m g·h(v + h g)
    # = −½ m h² |g|² per step, so E(t) = E₀ − ½ m |g|² h t exactly.
    assert plot(runs["verlet"], "energy", tmp_path / "v.png") == 0
    v = read_csv(tmp_path / "v.csv")
    assert np.abs(v["total"] - v["total"][0]).max() <= 1e-12 * v["total"][0] * len(v["t"])
    assert plot(runs["symplectic_euler"], "energy", tmp_path / "s.png") == 0
    s = read_csv(tmp_path / "s.csv")
    h = 0.01
    expected = s["total"][0] - 0.5 * sum(MASSES) * G**2 * h * s["t"]
    assert np.allclose(s["total"], expected, rtol=0, atol=1e-10)
    assert s["total"][0] - s["total"][-1] == pytest.approx(0.5 * sum(MASSES) * G**2 * h * 0.6, rel=1e-9)


def test_speed_and_position_are_the_trajectorys(runs, tmp_path):
    from taichi_particles import read_trajectory

    assert plot(runs["symplectic_euler"], "speed", tmp_path / "s.png", "--particles", "1") == 0
    s = read_csv(tmp_path / "s.csv")
    assert list(s) == ["t", "p1_speed"]
    with read_trajectory(runs["symplectic_euler"]) as data:
        assert np.allclose(s["p1_speed"], np.linalg.norm(data.stacked("v")[:, 1], axis=1), rtol=1e-15)
    assert np.allclose(s["p1_speed"], G * s["t"], rtol=1e-12)  # dropped from rest: |v| = g t


def test_figure_is_a_real_png(runs, tmp_path):
    out = tmp_path / "fig.png"
    assert plot(runs["spring"], "position", out) == 0  # default particles: the first few (both)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = iio.imread(out)
    assert image.shape[:2] == (int(7 * 120), int(8 * 120))  # figsize × dpi
    assert image[..., :3].std() > 10  # lines and text on white, not a blank canvas
    assert list(read_csv(tmp_path / "fig.csv"))[1:] == ["p0_x", "p0_y", "p0_z", "p1_x", "p1_y", "p1_z"]


def test_bad_input_is_one_line_exit_2(runs, tmp_path, capsys):
    assert plot(runs["verlet"], "speed", tmp_path / "s.png", "--particles", "0,7") == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--particles" in err and "no particle 7" in err
    traj = Simulation(projectile("verlet")).run(steps=1)
    del traj.static["forces"]  # as a file written before trajectories carried their forces
    old = traj.save(tmp_path / "old.npz")
    assert plot(old, "energy", tmp_path / "e.png") == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.endswith(NO_FORCES)
    assert plot(runs["verlet"], "energy", tmp_path / "e.mp4") == 2
    assert "--out" in capsys.readouterr().err
