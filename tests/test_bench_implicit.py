"""`bench implicit --quick`: the rows it reports (every preconditioner, the longer step, the sag
error of every row, multigrid's setup time) and its files."""
import csv

from taichi_particles.tools.bench.implicit import bench_implicit, equal_error


def test_quick_bench_reports_every_preconditioner_at_each_step_with_their_sag_errors(tmp_path):
    result = bench_implicit(tmp_path, quick=True)
    rows = result["rows"]
    assert [(r["preconditioner"], r["frames_per_step"]) for r in rows] == [
        (None, 1), ("jacobi", 1), ("gauss_seidel", 1), ("multigrid", 1),
        ("jacobi", 4), ("gauss_seidel", 4), ("multigrid", 4)]
    assert all(r["finite"] and r["ms_per_sim_s"] > 0 for r in rows)
    explicit, implicit = rows[0], rows[1:]
    assert explicit["substeps"] > 100 and all(r["substeps"] == 1 for r in implicit)
    assert [r["h"] for r in implicit] == [1 / 60] * 3 + [4 / 60] * 3
    # the light cloth settles within 1 s under either method: sag errors at float32's resolution
    assert all(r["sag_rel_error"] < 1e-2 for r in rows)
    by = {(r["preconditioner"], r["frames_per_step"]): r["cg_mean"] for r in implicit}
    assert by["gauss_seidel", 1] < by["jacobi", 1] and by["gauss_seidel", 4] < by["jacobi", 4]
    assert by["multigrid", 4] < by["gauss_seidel", 4]
    assert all((r["setup_s"] is not None) == (r["preconditioner"] == "multigrid") for r in rows)
    assert all(r["setup_s"] > 0 for r in rows if r["preconditioner"] == "multigrid")
    (summary,) = equal_error(rows)
    assert summary["best"]["sag_error"] <= explicit["sag_error"] and summary["per_frame"]["frames_per_step"] == 1
    text = result["markdown"]
    assert "| 16 | 0.01 | implicit_euler | gauss_seidel | 1/15 |" in text and "At equal sag error" in text
    assert "Multigrid's hierarchy, built once" in text
    with open(tmp_path / "implicit.csv") as f:
        assert len(list(csv.DictReader(f))) == len(rows)
