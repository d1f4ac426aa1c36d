"""The step as passes: an n-ary force from outside the package, dead slots, and
runs that copy nothing off the device unless an output asks."""
import numpy as np
import pytest
import taichi as ti
from helpers import PARALLEL_COUNT

from taichi_particles import (
    Integrator,
    NaryForce,
    ParamsModel,
    Part,
    Scene,
    Simulation,
    UnaryForce,
    register_force,
    register_integrator,
)
from taichi_particles.engine.plan import RunPlan, execute
from taichi_particles.engine.system import ParticleSystem


@register_force("test_pull_to_centre")
class PullToCentre(NaryForce):
    """f_i = −k m_i (x_i − x_c), x_c = Σ m x / Σ m over the living particles: a spring
    of every particle to the centre of mass. Σ f = 0, so momentum is conserved, and
    each particle oscillates about the (fixed) centre with ω = √k."""

    class Params(ParamsModel):
        k: float = 1.0

    def __init__(self, params, real, arena):
        super().__init__(params, real, arena)
        self.moment = arena.vector(3, real)  # Σ m x [kg·m]
        self.total = arena.scalar(real)  # Σ m [kg]

    @ti.func
    def accumulate(self, state):
        self.moment[None] = ti.Vector.zero(state.real, 3)
        self.total[None] = 0
        for i in range(state.n):
            if state.is_alive(i):
                m = state.get("mass", i)
                self.moment[None] += m * state.x[i]
                self.total[None] += m
        for i in range(state.n):
            if state.is_alive(i):
                centre = self.moment[None] / self.total[None]
                state.f[i] += -self.k[None] * state.get("mass", i) * (state.x[i] - centre)


def pull_scene(n: int, k: float, steps: int, dt: float = 1e-3) -> tuple[Scene, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    x0 = rng.uniform(-1, 1, (n, 3))
    v0 = rng.uniform(-1, 1, (n, 3))
    v0 -= v0.mean(axis=0)  # zero momentum: the centre stays put
    scene = Scene.create(dt=dt, steps=steps, integrator="rk4", precision="f64")
    scene.add_particles(position=x0.tolist(), velocity=v0.tolist(), mass=2.0)
    scene.add_force("test_pull_to_centre", k=k)
    return scene, x0, v0


@pytest.mark.parametrize("n", [8, PARALLEL_COUNT], ids=["serial", "parallel"])
def test_nary_force_from_outside_runs_in_both_paths(n):
    k, steps = 4.0, 500
    scene, x0, v0 = pull_scene(n, k, steps)
    sim = Simulation(scene)
    assert sim.system.serial == (n == 8)
    traj = sim.run(every=100)
    omega, centre = np.sqrt(k), x0.mean(axis=0)
    t = np.asarray(traj.t)[:, None, None]
    exact = centre + (x0 - centre) * np.cos(omega * t) + v0 / omega * np.sin(omega * t)
    assert np.abs(traj.x - exact).max() < 1e-9  # rk4 at ω·dt = 2e-3
    momentum = traj.v.sum(axis=1)
    assert np.abs(momentum).max() < 1e-11 * n


def test_springs_are_an_nary_force_with_a_jacobian():
    # apply_jacobian against central finite differences of the accumulated force
    scene = Scene.create(dt=1e-3, steps=1, precision="f64")
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 1, (6, 3))
    scene.add_particles(position=x.tolist(), velocity=rng.uniform(-1, 1, (6, 3)).tolist())
    pairs = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [0, 5], [1, 4]]
    scene.add_springs(pairs=pairs, ks=[50.0 + 10 * i for i in range(7)], kd=0.7, rest_length=0.3)
    sim = Simulation(scene)
    springs, state = sim.springs, sim.state
    u = rng.standard_normal((6, 3))
    u_field = ti.Vector.field(3, ti.f64, 6)
    out = ti.Vector.field(3, ti.f64, 6)
    u_field.from_numpy(u)

    @ti.kernel
    def forces():
        springs.accumulate(state)

    @ti.kernel
    def jacobian(a: ti.f64, b: ti.f64):
        springs.apply_jacobian(state, u_field, out, a, b)

    def f_at(x_new, v_new):
        state.x.from_numpy(x_new)
        state.v.from_numpy(v_new)
        state.f.fill(0)
        forces()
        return state.f.to_numpy()

    x0, v0 = state.x.to_numpy(), state.v.to_numpy()
    eps = 1e-6
    for a, b, dx, dv in ((0.0, 1.0, 0 * u, u), (1.0, 0.0, u, 0 * u)):  # ∂f/∂v first: kd is zeroed after
        fd = (f_at(x0 + eps * dx, v0 + eps * dv) - f_at(x0 - eps * dx, v0 - eps * dv)) / (2 * eps)
        if a:  # the damping term's x-dependence is left out by design: compare with kd = 0
            springs.kd.fill(0)
            fd = (f_at(x0 + eps * dx, v0) - f_at(x0 - eps * dx, v0)) / (2 * eps)
        out.fill(0)
        state.x.from_numpy(x0)
        jacobian(a, b)
        assert np.abs(out.to_numpy() - fd).max() < 1e-6 * np.abs(fd).max()


def test_dead_slot_is_untouched_by_every_pass():
    def scene_with(link: bool) -> Scene:
        scene = Scene.create(dt=1e-3, steps=300, precision="f64")
        scene.add_particles(position=[[0, 1, 0], [0.5, 1, 0]], velocity=[0.2, 0, 0], lifespan=10.0)
        scene.add_particles(position=[[1, 1, 0]], velocity=[0, 3, 0], alive=False)  # slot 2: dead from the start
        scene.add_particles(position=[[2, 1, 0]])
        scene.add_force("gravity")
        scene.add_force("drag", kd=0.1)
        scene.add_force("test_pull_to_centre", k=1.0)
        scene.add_collider("plane", point=[0, 0.9, 0], normal=[0, 1, 0])
        scene.add_springs(pairs=[[0, 1]] + ([[2, 3]] if link else []), ks=100.0)
        return scene

    traj = Simulation(scene_with(True)).run(every=10)
    assert not traj.stacked("alive")[:, 2].any()
    assert np.all(traj.x[:, 2] == [1, 1, 0]) and np.all(traj.v[:, 2] == [0, 3, 0])  # bit for bit
    # a spring to a dead slot is inactive: particle 3 moves exactly as without it
    unlinked = Simulation(scene_with(False)).run(every=10)
    assert np.array_equal(traj.x, unlinked.x)
    assert traj.x[-1, 3, 1] < 1.0  # and it did move


@pytest.mark.parametrize("n", [10, PARALLEL_COUNT], ids=["serial", "parallel"])
def test_a_run_with_no_output_copies_nothing(monkeypatch, n):
    calls = []
    for name in ("snapshot", "read_history"):
        original = getattr(ParticleSystem, name)
        monkeypatch.setattr(ParticleSystem, name,
                            lambda self, *a, _o=original, _n=name: calls.append(_n) or _o(self, *a))
    scene = Scene.create(dt=1e-3, steps=250)
    scene.add_particles(count=n, box=[[0, 0, 0], [1, 1, 1]])
    scene.add_force("gravity")
    sim = Simulation(scene, tunable=False)
    progress = []
    execute(sim, RunPlan(250), on_progress=progress.append)
    assert calls == [] and sim.step_count == 250 and progress[-1] == 250
    # and a plan that asks for frames takes exactly those
    frames = []
    execute(sim, RunPlan(100, record_every=50), on_frame=lambda k, f, r, m: frames.append(k))
    assert frames == [250, 300, 350] and calls


def test_frozen_run_matches_the_tunable_one():
    scene = Scene.create(dt=1e-3, steps=400, precision="f64")
    scene.add_particles(count=50, box=[[0, 0.5, 0], [1, 2, 1]], velocity=[0.3, 0, 0])
    scene.add_force("gravity", g=[0, -9.81, 0.5])
    scene.add_force("drag", kd=0.2)
    scene.add_collider("plane", point=[0, 0, 0], normal=[0, 1, 0], restitution=0.6, friction=0.3)
    tunable = Simulation(scene).run(every=100)
    frozen_sim = Simulation(scene, tunable=False)
    frozen = frozen_sim.run(every=100)
    assert np.abs(tunable.x - frozen.x).max() < 1e-9  # same math; the compiler may fold constants
    with pytest.raises(ValueError, match="tunable=False"):
        frozen_sim.set_param("forces.1.kd", 0.1)


@ti.data_oriented
class BirthAtStep(Part):
    """A pre-step pass: slot k (dead at the start) is born at step k, at rest at
    `height`, and drawn red: the shape an emitter plugs in with."""

    writes = ("alive", "color")

    def __init__(self, height: float):
        self.height = height

    @ti.func
    def pre_step(self, system, step, h):
        s = system.state
        for i in range(s.n):
            if i == step and s.alive[i] == 0:
                s.alive[i] = ti.cast(1, ti.i8)
                s.x[i] = ti.Vector([0.0, self.height, 0.0], dt=s.real)
                s.v[i] = ti.Vector.zero(s.real, 3)
                s.color[i] = ti.Vector([1.0, 0.0, 0.0])


def test_dead_slots_are_born_by_a_pre_step_pass_and_recorded():
    g, dt, steps, height = 9.81, 0.01, 6, 2.0
    scene = Scene.create(dt=dt, steps=steps, precision="f64")
    scene.add_particles(count=4, box=[[5, 5, 5], [6, 6, 6]], alive=False)
    scene.add_force("gravity", g=[0, -g, 0])
    sim = Simulation(scene, passes=[BirthAtStep(height)])
    traj = sim.run(every=1)
    alive = traj.stacked("alive")
    for k in range(4):  # born at step k: dead in frames 0..k, alive from frame k+1
        assert not alive[: k + 1, k].any() and alive[k + 1:, k].all()
        n = steps - k  # symplectic Euler steps taken since birth: y = y0 − g h² n(n+1)/2
        assert traj.x[-1, k, 1] == pytest.approx(height - g * dt * dt * n * (n + 1) / 2, abs=1e-12)
    color = traj.stacked("color")  # a pass writes colour, so every frame records it
    assert color.shape == (steps + 1, 4, 3)
    assert np.all(color[-1] == [1, 0, 0]) and np.all(color[0] == color[0, 0]) and color[0, 0, 1] > 0


@register_integrator("test_global_euler")
class GlobalPassEuler(Integrator):
    """Explicit Euler written as global passes launched from Python (`fused = False`),
    the shape an implicit solver takes: forces for everyone, then the update."""

    fused = False
    scratch = ("dv",)

    @ti.kernel
    def derivatives(self, system: ti.template()):
        system.accumulate_forces()
        for i in range(system.state.n):
            dx, dv = system.derivative(i, system.state.x[i], system.state.v[i])
            system.clear_force(i)
            self.dv[i] = dv

    @ti.kernel
    def update(self, system: ti.template(), step: ti.i64, h: ti.f64, check: ti.template()):
        s, hh = system.state, system.step_length(h)  # h in the scene's precision (f32 or f64)
        for i in range(s.n):
            x, v = s.x[i] + hh * s.v[i], s.v[i] + hh * self.dv[i]
            s.x[i], s.v[i] = system.after_step(i, x, v, hh, step, check)

    def step(self, system, step, h, check):
        self.derivatives(system)
        self.update(system, step, h, check)


def test_an_unfused_integrator_owns_its_step():
    def scene(integrator):
        s = Scene.create(dt=1e-3, steps=200, integrator=integrator, precision="f64")
        s.add_particles(position=[[0, 1, 0], [1, 1, 0], [2, 1.5, 0]], velocity=[0.3, 0, 0])
        s.add_springs(pairs=[[0, 1], [1, 2]], ks=50.0, kd=0.2)
        s.add_force("gravity")
        s.add_collider("plane", point=[0, 0.9, 0])
        return s

    ours = Simulation(scene("test_global_euler"))
    assert not ours.system.serial  # global passes: one launch per pass, never a serial batch
    a, b = ours.run(every=50), Simulation(scene("explicit_euler")).run(every=50)
    assert np.abs(a.x - b.x).max() < 1e-12 and np.abs(a.x[-1] - a.x[0]).max() > 0.01


def test_frames_in_flight_stay_within_the_budget():
    # a chunk's frames are held until it returns: bounded, so a long recorded run keeps flat memory
    from taichi_particles.engine.plan import FRAMES_IN_FLIGHT_BYTES

    scene = Scene.create(dt=1e-3, steps=10)
    scene.add_particles(count=PARALLEL_COUNT * 10, box=[[0, 0, 0], [1, 1, 1]])
    sim = Simulation(scene)
    for every in (1, 3, 50):
        chunk = RunPlan(1000, record_every=every).chunk(sim.system)
        assert chunk % every == 0 and (chunk // every) * sim.state.frame_bytes() <= max(FRAMES_IN_FLIGHT_BYTES, sim.state.frame_bytes())
    assert RunPlan(1000).chunk(sim.system) == 100  # no frames: one chunk per watchdog interval


@register_force("test_velocity_bomb")
class VelocityBomb(UnaryForce):
    """f = 1e30 m v once the particle is moving: v overflows to inf a step before x does
    (explicit Euler moves x with the old v)."""

    class Params(ParamsModel):
        pass

    @ti.func
    def force(self, i, x, v, m):
        return 1e30 * m * v


def test_watchdog_catches_a_bad_velocity_before_the_position():
    scene = Scene.create(dt=0.1, steps=20, integrator="explicit_euler")
    scene.add_particles(position=[[0, 0, 0]], velocity=[1, 0, 0])
    scene.add_force("test_velocity_bomb")
    sim = Simulation(scene)
    with pytest.raises(Exception) as caught:
        sim.run(every=1)
    err = caught.value
    assert "not finite" in str(err) and "velocity" in str(err)
    good = err.trajectory
    # v = (1e29)^k overflows float32 at step 2, while x is still finite: the watchdog
    # stops there, and every kept frame is finite in x and in v
    assert err.step == 2 and len(good) == 2
    assert np.isfinite(good.x).all() and np.isfinite(good.v).all()
