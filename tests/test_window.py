"""The interactive window: refuses cleanly without a display, runs under Xvfb, camera math."""
import shutil
import subprocess
import sys

import numpy as np
import pytest

from taichi_particles import Scene, Simulation
from taichi_particles.app.window import Orbit, slider_label, slider_range
from taichi_particles.cli import main
from taichi_particles.render import Camera, vulkan_available

SCENE = """
[simulation]
dt = 1e-3
steps = 100
[[particles]]
position = [[0, 1, 0], [0.5, 1, 0]]
[[forces]]
type = "gravity"
[[colliders]]
type = "plane"
[render]
width = 160
height = 120
"""


def test_show_without_display_is_one_line_and_status_2(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    assert main(["run", str(path), "--show"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "needs a display" in lines[0] and str(path) in lines[0]


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run not installed (Debian package xvfb)")
def test_window_runs_under_xvfb(tmp_path):
    if not vulkan_available():
        pytest.skip("no Vulkan (Debian packages mesa-vulkan-drivers, libvulkan1)")
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    cmd = ["xvfb-run", "-a", sys.executable, "-m", "taichi_particles", "run", str(path), "--show", "--show-frames", "5"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "showed 5 frames, 165 steps" in result.stdout  # round(1 / (30 fps · 1 ms)) = 33 steps a frame


def test_orbit_round_trips_and_keeps_distance():
    camera = Camera(position=(1.0, 2.0, 3.0), lookat=(0.5, 0.5, 0.0))
    orbit = Orbit(camera)
    np.testing.assert_allclose(orbit.camera().position, camera.position, atol=1e-12)
    orbit.drag(0.25, -0.1)
    moved = orbit.camera()
    assert np.linalg.norm(np.subtract(moved.position, moved.lookat)) == pytest.approx(orbit.distance)
    assert orbit.azimuth == pytest.approx(Orbit(camera).azimuth - 45.0)
    orbit.zoom(0.5)
    assert np.linalg.norm(np.subtract(orbit.camera().position, camera.lookat)) == pytest.approx(orbit.distance)


def test_sliders_use_declared_limits():
    scene = Scene.create(dt=1e-3, steps=1)
    scene.add_particles(position=[[0, 0, 0]])
    scene.add_force("gravity")
    scene.add_collider("plane", restitution=0.3)
    sim = Simulation(scene)
    assert slider_range(sim, "colliders.0.restitution", 0.3) == (0.0, 1.0)
    lo, hi = slider_range(sim, "forces.0.g.1", -9.81)
    assert lo < -9.81 < hi
    assert slider_label(sim, "forces.0.g.1") == "gravity 0 g.y"
