"""Implicit Euler asks each n-ary force what it offers (parts.Part.offers) and says, once, in the
run summary, which formulation and preconditioner it chose and why: springs give 3×3 blocks;
a force that gives only a Jacobian makes the whole solve use the "walk" products, and says so;
a force without a Jacobian stays explicit."""
import taichi as ti

from taichi_particles import NaryForce, ParamsModel, Scene, Simulation, register_force
from taichi_particles.cli import main


@register_force("test_tether_with_jacobian")
class Tether(NaryForce):
    """f_i = −k x_i, an n-ary force (a pass of its own) with a Jacobian ∂f/∂x = −k I and no blocks."""

    class Params(ParamsModel):
        k: float = 1.0

    @ti.func
    def accumulate(self, state):
        for i in range(state.n):
            if state.is_alive(i):
                state.f[i] += -self.k[None] * state.x[i]

    @ti.func
    def apply_jacobian(self, state, u: ti.template(), out: ti.template(), a, b):
        for i in range(state.n):
            if state.is_alive(i):
                out[i] += -a * self.k[None] * u[i]

    @ti.func
    def jacobian_diagonal(self, state, out: ti.template(), a, b):
        for i in range(state.n):
            if state.is_alive(i):
                out[i] += -a * self.k[None] * ti.Vector.one(state.real, 3)


@register_force("test_explicit_pull")
class Pull(NaryForce):
    """f_i = (0, −c, 0): an n-ary force without a Jacobian (implicit Euler takes it explicitly)."""

    class Params(ParamsModel):
        c: float = 1.0

    @ti.func
    def accumulate(self, state):
        for i in range(state.n):
            if state.is_alive(i):
                state.f[i] += ti.Vector([0.0, -self.c[None], 0.0], dt=state.real)


def cloth(n: int = 4) -> Scene:
    scene = Scene.create(dt=1 / 60, steps=2, integrator="implicit_euler", precision="f64")
    scene.add_cloth(resolution=[n, n], spacing=0.1, stretch={"ks": 1000.0, "kd": 1.0}, pinned="top_corners", mass=0.01)
    scene.add_force("gravity")
    return scene


def test_springs_give_blocks_and_the_choice_says_so():
    sim = Simulation(cloth())
    assert sim.integrator.formulation == "blocks" and sim.system.serial
    assert sim.integrator.choice.startswith("3×3 blocks of the springs precomputed once per step")
    assert "CG preconditioner gauss-seidel (auto: the step runs serially)" in sim.integrator.choice
    sim.step(2)
    assert "implicit Euler: 3×3 blocks" in sim.integrator.summary() and "iterations per step" in sim.integrator.summary()


def test_a_force_with_a_jacobian_but_no_blocks_makes_the_solve_walk_and_says_why():
    scene = cloth()
    scene.add_force("test_tether_with_jacobian", k=50.0)
    scene.add_force("test_explicit_pull", c=0.1)
    sim = Simulation(scene)
    assert sim.integrator.formulation == "walk" and sim.integrator.preconditioner == "jacobi"
    choice = sim.integrator.choice
    assert "because test_tether_with_jacobian gives a Jacobian but no 3×3 blocks" in choice
    assert "CG preconditioner jacobi (the walk has no blocks to sweep with)" in choice
    assert choice.endswith("explicit (no Jacobian): test_explicit_pull")


def test_the_walk_solves_a_jacobian_force_implicitly():
    """One particle on f = −k x (the tether alone): backward Euler's one Newton step is exact,
    (m + h² k) Δv = h (−k x0 − h k v0)."""
    m, k, h, x0, v0 = 0.3, 40.0, 0.05, 0.7, -0.2
    scene = Scene.create(dt=h, steps=1, integrator="implicit_euler", precision="f64", cg_tolerance=1e-14)
    scene.add_particles(position=[[x0, 0, 0]], velocity=[[v0, 0, 0]], mass=m)
    scene.add_force("test_tether_with_jacobian", k=k)
    sim = Simulation(scene)
    sim.step(1)
    dv = h * (-k * x0 - h * k * v0) / (m + h * h * k)
    assert abs(sim.velocities()[0, 0] - (v0 + dv)) < 1e-12
    assert abs(sim.positions()[0, 0] - (x0 + h * (v0 + dv))) < 1e-12


def test_the_run_summary_says_it_once(tmp_path, capsys):
    path = tmp_path / "cloth.toml"
    path.write_text('''[simulation]
dt = 0.016666666666666666
steps = 3
integrator = "implicit_euler"

[[cloth]]
resolution = [4, 4]
spacing = 0.1
stretch = { ks = 1000.0, kd = 1.0 }
pinned = "top_corners"
mass = 0.01

[[forces]]
type = "gravity"
''')
    assert main(["run", str(path)]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if "implicit Euler:" in line]
    assert len(lines) == 1 and "formulation \"blocks\"" in lines[0] and "CG preconditioner gauss-seidel" in lines[0]
