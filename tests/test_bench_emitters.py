"""bench emitters at a tiny size: the result's structure, the steady population it reports
against rate × mean lifespan, births per step against rate · dt, and the scene files the
whole-command timing writes (no timings are checked)."""
import statistics

import pytest

from taichi_particles import load_scene
from taichi_particles.tools.bench import emitters

CAPACITY = 2_000


@pytest.fixture(scope="module")
def result():
    return emitters.measure(CAPACITY, steps=5, repeats=3)


def test_rate_and_settling_follow_from_capacity():
    rate = emitters.rate_for(CAPACITY)
    assert rate * statistics.mean(emitters.LIFESPAN) == CAPACITY / 2  # 50% occupancy
    assert emitters.rate_for(1_000_000) == 250_000.0  # the 1M-slot pool
    # settled once the first generation is dead (2 · 2.5 s) and the rate could have filled
    # the pool (2000 / 500 = 4 s): 5 s / (1/60 s) = 300 steps, + 1
    assert emitters.settle_steps(CAPACITY) == 301


def test_steady_population_is_rate_times_mean_lifespan(result):
    expected = emitters.rate_for(CAPACITY) * statistics.mean(emitters.LIFESPAN)
    assert result["expected_population"] == expected == 1000
    assert result["population"] == pytest.approx(expected, rel=0.03)
    # emitted = ⌊rate·t⌋ exactly, so over the timed steps births differ from rate·dt per step by < 1 in all
    timed = result["repeats"] * result["steps"]
    assert abs(result["births_per_step"] - emitters.rate_for(CAPACITY) * emitters.DT) < 1 / timed
    assert result["dropped"] == 0  # half the pool is always free


def test_result_has_every_timing_and_ratio(result):
    names = {"emitter", "baseline", "emitter_tunable", "baseline_tunable", "pool", "aging", "fields", "curves",
             "plan", "plan_birth"}
    assert set(result["ms"]) == names and set(result["first_s"]) == names
    assert all(v > 0 for v in result["ms"].values())
    assert set(result["ratio"]) == {"frozen", "tunable"}
    assert set(result["vs_baseline"]) == {"pool", "aging", "fields", "curves", "emitter"}
    assert result["vs_baseline"]["emitter"] == result["ratio"]["frozen"]  # the same median of neighbouring ratios
    assert 0 < result["plan_share"]
    table = emitters.table(result)
    assert "| emitter, frozen (`run`) | 2,000 | " in table and "| core baseline, tunable | 1,000 | 1,000 | 0 |" in table
    assert len(emitters.profile_table(result).splitlines()) == 2 + 1 + len(emitters.ROWS) + 2  # header, baseline, rows, passes


@pytest.mark.parametrize("which", ["emitter", "baseline"])
def test_the_commands_scene_file_is_the_bench_scene(tmp_path, which):
    scene = emitters.emitter_scene(CAPACITY) if which == "emitter" else emitters.core_scene(1000)
    path = tmp_path / "scene.toml"
    path.write_text(emitters.scene_toml(scene))
    loaded = load_scene(str(path)).model_dump(exclude_none=True)
    expected = scene.model_dump(exclude_none=True)
    for key in ("emitters", "particles", "forces"):
        assert loaded[key] == expected[key]
    assert loaded["simulation"]["dt"] == expected["simulation"]["dt"] == 1 / 60
