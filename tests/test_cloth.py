"""Cloth builder: spring counts and geometry; ω_max estimates against a dense eigen-solve."""
import numpy as np
import pytest

from taichi_particles import Scene, Simulation
from taichi_particles.engine.stability import omega_max
from taichi_particles.scene.builders import add_cloth, cloth_grid


@pytest.mark.parametrize("nx,ny", [(2, 2), (3, 5), (10, 7)])
@pytest.mark.parametrize("shear,bend", [(True, True), (False, True), (True, False), (False, False)])
def test_spring_counts(nx, ny, shear, bend):
    c = cloth_grid(nx, ny, 0.1, ks=10.0, shear=shear, bend=bend)
    expected = {"structural": (nx - 1) * ny + nx * (ny - 1),
                "shear": 2 * (nx - 1) * (ny - 1) if shear else 0,
                "bend": (max(nx - 2, 0) * ny + nx * max(ny - 2, 0)) if bend else 0}
    assert c["counts"] == expected
    assert len(c["pairs"]) == sum(expected.values()) == len(c["ks"]) == len(c["rest"])
    assert len({tuple(sorted(p)) for p in c["pairs"].tolist()}) == len(c["pairs"])  # no duplicates


def test_rest_lengths_and_layout():
    s = 0.25
    c = cloth_grid(4, 3, s, ks=1.0, origin=(1.0, 2.0, 3.0))
    rest = {"structural": s, "shear": s * np.sqrt(2), "bend": 2 * s}
    for k, name in enumerate(("structural", "shear", "bend")):
        np.testing.assert_allclose(c["rest"][c["kind"] == k], rest[name], rtol=1e-15)
    np.testing.assert_allclose(c["positions"][0], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(c["positions"][4 * 3 - 1], [1.0 + 3 * s, 2.0 - 2 * s, 3.0])  # bottom right
    assert c["pinned"] == [0, 3]
    assert cloth_grid(4, 3, s, 1.0, pinned="top_edge")["pinned"] == [0, 1, 2, 3]
    assert cloth_grid(4, 3, s, 1.0, pinned="none")["pinned"] == []
    assert cloth_grid(4, 3, s, 1.0, pinned=[5, 5, 7])["pinned"] == [5, 7]


def test_add_cloth_offsets_indices_and_hangs_at_rest():
    scene = Scene.create(dt=1e-3, steps=200, precision="f64")
    scene.add_particles(position=[[5.0, 5.0, 5.0]])
    cloth = add_cloth(scene, nx=5, ny=4, spacing=0.1, ks=200.0, kd=0.1, mass=0.02, pinned="top_edge")
    assert cloth["offset"] == 1 and scene.particle_count == 21
    assert scene.springs[0].pairs[0] == tuple(int(k) + 1 for k in cloth["pairs"][0])
    sim = Simulation(scene)
    traj = sim.run()  # no gravity, at rest length: nothing moves
    np.testing.assert_allclose(traj.x[-1, 1:], cloth["positions"], atol=1e-14)


def dense_omega_max(c) -> float:
    """√λ_max of M⁻¹K built densely from the spring formula (an independent path)."""
    x, m = c["positions"], c["mass"]
    n = len(x)
    K = np.zeros((3 * n, 3 * n))
    for (a, b), k in zip(c["pairs"], c["ks"]):
        d = (x[a] - x[b]) / np.linalg.norm(x[a] - x[b])
        block = k * np.outer(d, d)
        for p, q, sign in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
            K[3 * p:3 * p + 3, 3 * q:3 * q + 3] += sign * block
    free = np.repeat(~np.isin(np.arange(n), c["pinned"]), 3)
    s = 1 / np.sqrt(np.repeat(m, 3))[free]
    sym = K[np.ix_(free, free)] * s[:, None] * s[None, :]
    return float(np.sqrt(np.linalg.eigvalsh(sym).max()))


def scene_of(c) -> Scene:
    scene = Scene.create(dt=1e-3, steps=1)
    scene.add_particles(position=c["positions"].tolist(), mass=c["mass"].tolist(), pinned=c["pinned"])
    scene.add_springs(pairs=c["pairs"].tolist(), ks=c["ks"].tolist())
    return scene


def test_power_estimate_matches_dense_eigenvalue_and_gershgorin_bounds_it():
    rng = np.random.default_rng(1)
    c = cloth_grid(7, 6, 0.1, ks=50.0, mass=rng.uniform(0.01, 0.05, 42), pinned="top_corners")
    c["ks"] = c["ks"] * rng.uniform(0.5, 2.0, len(c["ks"]))
    power, bound = omega_max(scene_of(c))
    exact = dense_omega_max(c)
    assert power == pytest.approx(exact, rel=1e-4)
    assert power <= exact * (1 + 1e-9) <= bound


def test_large_cloth_omega_max_near_3_12_sqrt_k_over_m():
    k, m = 100.0, 0.01
    scene = Scene.create(dt=1e-3, steps=1)
    add_cloth(scene, nx=32, ny=32, spacing=1 / 31, ks=k, mass=m)
    power, bound = omega_max(scene)
    unit = np.sqrt(k / m)
    assert power <= bound
    # 3.173 on this 32 × 32 cloth; the infinite lattice's band top is 3.182, Gershgorin gives 4 exactly
    assert power / unit == pytest.approx(3.12, rel=0.03)
    assert bound / unit == pytest.approx(4.0, rel=1e-12)


def test_no_springs_gives_zero():
    scene = Scene.create(dt=1e-3, steps=1)
    scene.add_particles(position=[[0, 0, 0]])
    assert omega_max(scene) == (0.0, 0.0)


def test_pins_by_grid_cell_are_the_flat_indices():
    """pinned = [[i, j], ...] (grid cells) pins the same particles as the indices j·nx + i; a cell
    outside the grid is one line naming it."""
    from taichi_particles import Scene, build
    from taichi_particles.errors import SceneError

    def pins(pinned):
        scene = Scene.create(dt=1e-3, steps=1)
        scene.add_cloth(resolution=[5, 4], spacing=0.1, plane="xz", pinned=pinned)
        return np.flatnonzero(build(scene).initial["pinned"])

    assert list(pins([[0, 0], [4, 0], [2, 3]])) == [0, 4, 17] == list(pins([0, 4, 17]))
    assert list(pins("top_corners")) == [0, 4]
    with pytest.raises(SceneError, match=r"cloth.0.pinned.*cell \[5, 0\] is outside the 5 × 4 grid"):
        pins([[5, 0]])
