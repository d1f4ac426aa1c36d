"""[[particles]] file: a group's starting state from an .npz or .h5, or from a frame of one of
this project's trajectories (a restart); bad files are one line naming the key."""
import h5py
import numpy as np
import pytest

from taichi_particles import Scene, Simulation, build
from taichi_particles.cli import main


def boxed(**simulation):
    return Scene.create(dt=0.005, steps=10, precision="f64", integrator="verlet",
                        box=dict(lo=[0, 0, 0], hi=[5.0387886] * 3), **simulation)


def test_a_group_takes_every_array_its_file_has(tmp_path):
    rng = np.random.default_rng(2)
    x, v = rng.uniform(0, 4, (7, 3)), rng.normal(0, 1, (7, 3))
    mass, charge = rng.uniform(1, 2, 7), rng.choice([-1.0, 1.0], 7)
    species = np.array(["Na", "Cl", "Na", "Cl", "Na", "Cl", "Na"])
    np.savez(tmp_path / "init.npz", x=x, v=v, mass=mass, charge=charge, species=species)
    with h5py.File(tmp_path / "init.h5", "w") as f:
        for key, value in dict(x=x, v=v, mass=mass, charge=charge, species=species.astype("S")).items():
            f.create_dataset(key, data=value)
    for name in ("init.npz", "init.h5"):
        scene = boxed()
        scene.add_particles(position=[[4.5, 4.5, 4.5]])  # one before: the file's group starts at slot 1
        scene.add_particles(file=str(tmp_path / name))
        model = build(scene)
        assert model.species_names == ["A", "Cl", "Na"]
        assert np.array_equal(model.initial["x"][1:], x) and np.array_equal(model.initial["v"][1:], v)
        assert np.array_equal(model.initial["mass"][1:], mass) and np.array_equal(model.initial["charge"][1:], charge)
        names = np.array(model.species_names)[model.initial["species"].astype(int)]
        assert names.tolist() == ["A"] + species.tolist()


def test_the_group_keeps_what_it_sets_itself(tmp_path):
    np.savez(tmp_path / "init.npz", x=np.ones((3, 3)), v=np.ones((3, 3)), mass=np.full(3, 5.0))
    scene = boxed()
    scene.add_particles(file=str(tmp_path / "init.npz"), mass=2.0, temperature=1.0)
    model = build(scene)
    assert np.all(model.initial["mass"] == 2.0)
    assert not np.allclose(model.initial["v"], 1.0)  # thermal velocities, not the file's


def test_a_run_restarts_from_another_runs_last_frame(tmp_path):
    """20 steps, then 10 from the recording's last frame = 30 steps at once (a two-species
    Lennard-Jones liquid: positions, velocities, masses and species come back)."""
    def liquid():
        scene = boxed()
        scene.add_particles(lattice=dict(type="fcc", cells=[3, 3, 3], density=0.8442), temperature=1.44,
                            species={"A": 0.75, "B": 0.25}, mass=1.0)
        scene.add_force("lennard_jones", shift="force", species={"A": dict(epsilon=1.0, sigma=1.0),
                                                                 "B": dict(epsilon=0.6, sigma=0.9)})
        return scene

    first = Simulation(liquid())
    path = tmp_path / "first.npz"
    first.record(path, steps=20, every=10)
    straight = Simulation(liquid())
    straight.step(30)

    restart = boxed()
    restart.add_particles(file=str(path))
    restart.add_force("lennard_jones", shift="force", species={"A": dict(epsilon=1.0, sigma=1.0),
                                                               "B": dict(epsilon=0.6, sigma=0.9)})
    model = build(restart)
    assert np.array_equal(model.initial["species"], build(liquid()).initial["species"])
    again = Simulation(restart)
    again.step(10)
    assert np.abs(again.positions() - straight.positions()).max() < 1e-12
    assert np.abs(again.velocities() - straight.velocities()).max() < 1e-12

    early = boxed()
    early.add_particles(file=str(path), frame=1)  # frames 0 (t = 0), 1 (step 10), 2 (step 20)
    ten = Simulation(liquid())
    ten.step(10)
    assert np.abs(build(early).initial["x"] - ten.positions()).max() < 1e-12


@pytest.mark.parametrize("arrays, extra, message", [
    (None, "", "no such file"),
    ("not arrays", "", "is not a readable .npz file"),
    (dict(x=np.ones((4, 2))), "", "x has shape (4, 2)"),
    (dict(x=np.ones((4, 3)), v=np.full((4, 3), np.nan)), "", "v has shape (4, 3) (float64); expected (4, 3) finite"),
    (dict(x=np.ones((4, 3)), mass=np.zeros(4)), "", "mass must be > 0"),
    (dict(x=np.ones((2, 4, 3))), "frame = 5", "frame: 5 is outside the trajectory's 2 frames"),
    (dict(x=np.ones((4, 3))), "frame = 0", "holds one state"),
    (dict(v=np.ones((4, 3))), "", "has no array 'x'"),
])
def test_a_bad_file_is_one_line_naming_the_key(tmp_path, capsys, arrays, extra, message):
    if isinstance(arrays, str):
        (tmp_path / "init.npz").write_text(arrays)
    elif arrays is not None:
        np.savez(tmp_path / "init.npz", **arrays)
    scene = tmp_path / "scene.toml"
    scene.write_text(f'[simulation]\ndt = 0.01\nsteps = 2\n\n[[particles]]\nfile = "init.npz"\n{extra}\n')
    assert main(["run", str(scene), "--quiet"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and str(scene) in lines[0] and "particles.0" in lines[0] and message in lines[0], lines


def test_positions_outside_a_periodic_box_start_wrapped_with_their_images(tmp_path):
    """An unwrapped state (a diffusion run's) starts inside the box, its images counted, so
    x + image · L is the file's positions and the forces see the nearest images."""
    x = np.array([[-0.5, 2.0, 11.0], [4.0, -7.3, 2.5]])
    np.savez(tmp_path / "unwrapped.npz", x=x)
    scene = boxed()
    scene.add_particles(file=str(tmp_path / "unwrapped.npz"))
    model = build(scene)
    L = 5.0387886
    assert model.initial["x"].min() >= 0 and model.initial["x"].max() < L
    assert np.allclose(model.initial["x"] + model.initial["image"] * L, x, atol=1e-12)
    assert model.initial["image"].tolist() == [[-1, 0, 2], [0, -2, 0]]
