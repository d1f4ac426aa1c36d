"""`taichi-particles check` and the warning `run` prints before an unstable dt."""
from taichi_particles.cli import main

SPRING = """
[simulation]
dt = {dt}
steps = 20
integrator = "symplectic_euler"

[[particles]]
position = [[0, 0, 0], [1, 0, 0]]
pinned = [0]

[[springs]]
pairs = [[0, 1]]
ks = 100.0
"""


def write(tmp_path, dt):
    path = tmp_path / "spring.toml"
    path.write_text(SPRING.format(dt=dt))
    return path


def test_check_reports_omega_and_stable_step(tmp_path, capsys):
    # ω = √(k/m) = 10 rad/s; symplectic Euler is stable for h·ω < 2, i.e. h < 0.2 s
    assert main(["check", str(write(tmp_path, 0.01))]) == 0
    out = capsys.readouterr().out
    assert "ω_max ≈ 10 rad/s" in out and "Largest stable step ≈ 0.2 s" in out and "Verdict: OK" in out


def test_run_warns_before_an_unstable_step(tmp_path, capsys):
    assert main(["run", str(write(tmp_path, 0.25)), "--quiet"]) in (0, 3)
    err = capsys.readouterr().err
    assert "warning:" in err and "exceeds the largest stable step ≈ 0.2 s" in err and "substeps = 2" in err


def test_no_warning_at_a_stable_step(tmp_path, capsys):
    assert main(["run", str(write(tmp_path, 0.15)), "--quiet"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_auto_substeps_run_clean(tmp_path, capsys):
    path = write(tmp_path, 0.25)
    assert main(["run", str(path), "--quiet", "--set", 'simulation.substeps="auto"', "--steps", "2000"]) == 0
    assert "warning" not in capsys.readouterr().err
