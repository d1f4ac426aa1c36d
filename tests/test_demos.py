"""Every script in demos/ runs headless at its small size, writes a video, and its physics holds."""
import importlib.util
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from taichi_particles.trajectory import load_trajectory

DEMOS = Path(__file__).resolve().parent.parent / "demos"


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"demo_{name}", DEMOS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_small(name: str, tmp_path):
    module = load(name)
    out, dump = tmp_path / f"{name}.mp4", tmp_path / f"{name}.npz"
    status = module.main(["--small", "--quiet", "--out", str(out), "--dump", str(dump)]) if hasattr(module, "main") \
        else None
    assert status == 0
    video = iio.imread(out)
    assert video.ndim == 4 and len(video) >= 10 and video.shape[1:] == (180, 320, 3)
    assert video[-1].std() > 5  # a picture, not a blank frame
    return module, load_trajectory(dump)


def test_every_demo_is_tested():
    scripts = sorted(p.stem for p in DEMOS.glob("*.py"))
    assert scripts == sorted(["cloth_over_sphere", "curtain", "flag_in_wind", "rope_bridge", "soft_body_drop"])


def test_cloth_over_sphere_rests_on_the_sphere_not_inside_it(tmp_path):
    module, traj = run_small("cloth_over_sphere", tmp_path)
    x = traj["x"][-1]
    distance = np.linalg.norm(x - [0.0, 0.6, 0.0], axis=1)
    assert distance.min() > 0.6  # no cloth particle inside the ball (their radius keeps them out)
    assert x[:, 1].max() < 1.3 - 0.1  # and the cloth has fallen onto it


def test_flag_stays_on_its_pole_and_the_wind_lifts_it(tmp_path):
    module, traj = run_small("flag_in_wind", tmp_path)
    nx, ny = module.NX_SMALL, module.NY_SMALL
    x = traj["x"][:, module.POLE:]  # the flag's particles come after the pole's [[particles]] group
    edge = [j * nx for j in range(ny)]
    assert np.array_equal(x[-1, edge], x[0, edge])  # the pinned edge never moves
    assert np.isfinite(x).all()
    assert x[-1, :, 0].max() > 0.75  # blown out from the pole (the flag is 1.5 m long), not hanging down


def test_soft_body_lands_on_the_floor_and_keeps_its_volume_roughly(tmp_path):
    module, traj = run_small("soft_body_drop", tmp_path)
    x = traj["x"]
    assert np.isfinite(x).all()
    assert x[-1, :, 1].min() >= -1e-3  # nothing under the floor
    extent0, extent1 = np.ptp(x[0], axis=0), np.ptp(x[-1], axis=0)
    assert np.all(extent1 > 0.5 * extent0) and np.all(extent1 < 2.0 * extent0)  # squashed, not collapsed or exploded


def test_rope_bridge_hangs_between_its_pinned_posts(tmp_path):
    module, traj = run_small("rope_bridge", tmp_path)
    x = traj["x"]
    assert np.isfinite(x).all()
    assert x[-1, 0, 1] < x[0, 0, 1]  # the lantern has gone down with the deck
    assert x[-1, :, 1].max() <= module.ROPE_Y + 1e-6  # nothing rises above the posts


def test_curtain_top_edge_stays_pinned_and_it_billows(tmp_path):
    module, traj = run_small("curtain", tmp_path)
    x = traj["x"]
    top = np.flatnonzero(np.isclose(x[0, :, 1], 2.0))
    assert len(top) == 10 and np.array_equal(x[-1, top], x[0, top])
    assert x[-1, :, 2].min() < -0.1  # the breeze has pushed the curtain back


def test_a_demo_says_one_line_and_exits_2_for_a_bad_output(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    status = load("rope_bridge").main(["--small", "--quiet", "--out", str(tmp_path / "file" / "v.mp4")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("error: rope_bridge.py")
