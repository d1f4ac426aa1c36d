"""Small scene builders shared by the tests."""
import numpy as np

from taichi_particles import Scene, Simulation

INTEGRATORS = ["explicit_euler", "symplectic_euler", "midpoint", "rk4", "verlet"]
PARALLEL_COUNT = 50_000
"""particles of a gravity-only scene that take the parallel path (system.serial_is_cheaper
picks it from ~21,000 on)"""


def run(scene: Scene, every: int = 1):
    """Simulate and return (t (F,), x (F, N, 3), v (F, N, 3), sim)."""
    sim = Simulation(scene)
    traj = sim.run(every=every)
    return np.asarray(traj.t), traj.x, traj.v, sim


def oscillator(integrator: str, dt: float, periods: float = 1.0, k: float = 4.0, m: float = 1.0,
               precision: str = "f64") -> Scene:
    """A particle on a zero-rest-length spring to a pinned anchor: ω = √(k/m)."""
    omega = np.sqrt(k / m)
    steps = int(round(periods * 2 * np.pi / omega / dt))
    scene = Scene.create(dt=dt, steps=steps, integrator=integrator, precision=precision)
    scene.add_particles(position=[[0, 0, 0], [1, 0, 0]], velocity=[[0, 0, 0], [0, 0.5, 0]], mass=[m, m], pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=k, rest_length=0.0)
    return scene


def oscillator_error(t, x, v, k: float = 4.0, m: float = 1.0) -> float:
    """Maximum over the trajectory of the phase-space error ‖(Δx, Δv/ω)‖."""
    omega = np.sqrt(k / m)
    x0, v0 = np.array([1.0, 0, 0]), np.array([0, 0.5, 0])
    c, s = np.cos(omega * t)[:, None], np.sin(omega * t)[:, None]
    x_exact = x0 * c + v0 / omega * s
    v_exact = -x0 * omega * s + v0 * c
    dx, dv = x[:, 1] - x_exact, (v[:, 1] - v_exact) / omega
    return float(np.max(np.sqrt((dx**2).sum(1) + (dv**2).sum(1))))


def convergence_order(dts, errors) -> float:
    """Least-squares slope of log(error) against log(dt)."""
    return float(np.polyfit(np.log(dts), np.log(errors), 1)[0])
