"""bench flock's table and its arithmetic (the timing itself is not tested)."""
from taichi_particles.tools.bench.flock import extra_steps, markdown, scene_text


def test_scene_is_one_agent_per_cubic_metre_in_a_periodic_cube(tmp_path):
    from taichi_particles import load_scene

    path = tmp_path / "f.toml"
    path.write_text(scene_text(8000, 5))
    scene = load_scene(path)
    box = scene.simulation.box
    assert scene.flock[0].count == 8000 and all(box.periodic)
    assert abs((box.hi[0] - box.lo[0]) ** 3 - 8000) < 1e-6 and scene.simulation.step_count() == 5


def test_long_runs_hold_seconds_of_work():
    assert extra_steps(1000, 100) == 2000 and extra_steps(100_000, 100) == 100 and extra_steps(10_000, 100) == 300


def test_markdown_states_each_goal_met_or_not():
    rows = [{"agents": 1000, "steps": "110 − 10", "run_ms_per_step": 1.0, "step_ms_per_step": 1.0, "steps_per_s": 1000.0,
             "ns_per_agent_step": 1000.0, "neighbours": "n"},
            {"agents": 100_000, "steps": "110 − 10", "run_ms_per_step": 50.0, "step_ms_per_step": 50.0,
             "steps_per_s": 20.0, "ns_per_agent_step": 500.0, "neighbours": "n"}]
    text = markdown(rows, "")
    assert "20.0 steps/s (not met)" in text and "2.00× (not met)" in text
