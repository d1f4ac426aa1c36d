"""bench cloth: both sides build the same workload, agree on the mean height, and the
command says one line when Warp is missing."""
import sys
from argparse import Namespace

import numpy as np
import pytest

from taichi_particles.scene.builders import cloth_grid
from taichi_particles.tools.bench import cloth


def test_warp_side_springs_are_the_cloth_builders_springs():
    pytest.importorskip("warp")
    from taichi_particles.tools.bench.warp_cloth import grid_springs

    for dim in (3, 7):
        ours = cloth_grid(dim, dim, 0.1, ks=1.0)["pairs"]
        theirs = grid_springs(dim)
        assert len(theirs) == len(ours) == 2 * dim * (dim - 1) + 2 * dim * (dim - 2) + 2 * (dim - 1) ** 2
        assert {tuple(sorted(p)) for p in theirs.tolist()} == {tuple(sorted(p)) for p in ours.tolist()}


def test_agreement_is_to_three_significant_digits():
    assert cloth.agree(-5.8104, -5.8116)  # 2.1e-4 relative
    assert not cloth.agree(-5.810, -5.818)  # 1.4e-3 relative
    assert cloth.agree(-17.5126, -17.5126)


def test_small_run_writes_table_csv_and_plot_and_both_sides_agree(tmp_path, capsys):
    pytest.importorskip("warp")
    args = Namespace(dims="4,6", repeats=2, out=str(tmp_path))
    assert cloth.main(args) == 0
    rows = (tmp_path / "cloth.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("dim,particles,springs")
    for line in rows[1:]:
        r = dict(zip(rows[0].split(","), line.split(",")))
        ours, warp = float(r["ours_height"]), float(r["warp_height"])
        assert abs(ours - warp) <= 1e-4 * abs(warp)  # same workload, float32 on both sides
        dim = int(r["dim"])
        assert ours < -(dim - 1) * 0.05 - 1e-3  # it sagged from its start, mean height −(dim − 1)·0.05 m
    assert "| 4 | 16 |" in (tmp_path / "cloth.md").read_text()
    assert (tmp_path / "cloth.png").read_bytes()[:4] == b"\x89PNG"
    assert "agree to 3 digits" in capsys.readouterr().out


def test_without_warp_it_says_so_in_one_line(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "warp", None)  # import warp now raises ImportError
    assert cloth.main(Namespace(dims="4", repeats=1, out=str(tmp_path))) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'taichi_particles[bench]'" in err[0]
    assert not list(tmp_path.iterdir())


def test_mean_height_is_the_mean_over_particles():
    class Side:
        def reset(self):
            self.frames = 0

        def frame(self, count=1):
            self.frames += count

        def positions(self):
            return np.array([[0, -1.0, 0], [0, -2.0, 0], [0, -3.5, 0]], np.float32) * self.frames / cloth.FPS

    assert cloth.mean_height(Side()) == pytest.approx(-6.5 / 3)


def test_a_grid_too_small_for_bend_springs_is_one_line_and_exit_2(capsys, tmp_path):
    pytest.importorskip("warp")
    from taichi_particles.cli import main

    assert main(["bench", "cloth", "--dims", "2,8", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--dims" in err[0] and "at least 3" in err[0]
