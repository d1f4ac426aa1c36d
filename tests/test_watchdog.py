"""The numerical-health watchdog: stop with status 3, name step and particle, keep good frames."""
import numpy as np
import pytest
import taichi as ti
from helpers import PARALLEL_COUNT

from taichi_particles import ParamsModel, Scene, Simulation, SimulationBlowUp, UnaryForce, register_force
from taichi_particles.cli import main

UNSTABLE = """
[simulation]
dt = 0.05
steps = 2000
integrator = "explicit_euler"

[[particles]]
position = [[0, 0, 0], [1, 0, 0]]
pinned = [0]

[[springs]]
pairs = [[0, 1]]
ks = 100.0
rest_length = 0.5

[output]
every = 10
"""


def test_unstable_run_stops_with_status_3_and_keeps_good_frames(tmp_path, capsys):
    scene, out = tmp_path / "s.toml", tmp_path / "t.npz"
    scene.write_text(UNSTABLE)
    assert main(["run", str(scene), "--dump", str(out)]) == 3
    message = capsys.readouterr().err.strip().splitlines()[-1]
    assert "numerical blow-up at step" in message and "particle 1" in message and "smaller dt" in message
    step = int(message.split("at step ")[1].split(":")[0])
    data = np.load(out)
    assert len(data["t"]) == step // 10 + 1  # every good frame up to the blow-up
    assert np.isfinite(data["x"]).all() and np.abs(data["x"]).max() <= 1e5


def test_position_limit_names_exact_step():
    # 1 m per step outwards; the limit of 100 m is crossed by step 101
    scene = Scene.create(dt=1e-3, steps=1000, position_limit=100.0, precision="f64")
    scene.add_particles(position=[[0, 0, 0], [0, 0, 0.5]], velocity=[[0, 0, 0], [1000.0, 0, 0]])
    with pytest.raises(SimulationBlowUp) as info:
        Simulation(scene).run(every=7)
    err = info.value
    assert (err.step, err.particle) == (101, 1)
    assert len(err.trajectory) == 101 // 7 + 1
    assert err.trajectory.x[-1, 1, 0] <= 100.0


@register_force("poison_after")
class PoisonAfter(UnaryForce):
    """Test force: NaN once the particle passes x = at."""

    class Params(ParamsModel):
        at: float = 1.0

    @ti.func
    def force(self, i, x, v, m):
        f = v * 0
        if x[0] > self.at[None]:
            f[0] = ti.math.nan
        return f


@pytest.mark.parametrize("count", [3, PARALLEL_COUNT])  # serial path and parallel path
def test_nan_is_caught_not_propagated_silently(count):
    scene = Scene.create(dt=0.01, steps=500)
    scene.add_particles(position=[[0, 0, 0]] * count, velocity=[[0.0, 0, 0]] * (count - 1) + [[1.0, 0, 0]])
    scene.add_force("poison_after", at=1.0)
    with pytest.raises(SimulationBlowUp, match="not finite") as info:
        Simulation(scene).run(every=10)
    assert info.value.particle == count - 1
    assert 100 <= info.value.step <= 130
    assert np.isfinite(info.value.trajectory.x).all()
