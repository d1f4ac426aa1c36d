"""bench md: its port of LAMMPS's in.lj and our lj_benchmark.toml describe the same system; the scene
copies it times are that system resized; the thermo check agrees and disagrees where it should; and
`bench md --quick` on a tiny size runs end to end and writes its table."""
import csv
import math
import sys

import numpy as np
import pytest

from taichi_particles.cli import main as cli_main
from taichi_particles.tools.bench import md


def test_in_lj_port_and_our_scene_describe_the_same_system():
    lmp, ours = md.describe_in_lj(), md.describe_scene(md.SCENE.read_text())
    assert lmp["atoms"] == ours["atoms"] == 32_000
    assert lmp["cells"] == ours["cells"] == (20, 20, 20)
    assert lmp["lattice"] == ours["lattice"] == "fcc"
    assert lmp["density"] == ours["density"] == 0.8442
    assert ours["atoms"] / math.prod(ours["box"]) == pytest.approx(0.8442, rel=1e-6)
    for a, b in zip(lmp["box"], ours["box"]):
        assert a == pytest.approx(33.591924, abs=1e-6) and b == pytest.approx(a, rel=1e-7)
    assert ours["periodic"] == (True, True, True)
    assert lmp["cutoff"] == ours["cutoff"] == 2.5 and lmp["skin"] == ours["skin"] == 0.3
    assert lmp["dt"] == ours["dt"] == 0.005 and lmp["steps"] == ours["steps"] == 100
    assert lmp["temperature"] == ours["temperature"] == 1.44 and lmp["mass"] == ours["mass"] == 1.0
    assert (lmp["epsilon"], lmp["sigma"]) == (ours["epsilon"], ours["sigma"]) == (1.0, 1.0)
    assert lmp["pair_style"] == "lj/cut" and ours["shift"] == "none"  # lj/cut: no shift at rc
    assert lmp["ensemble"] == "nve" and ours["integrator"] == "verlet"


def test_in_lj_scales_with_its_x_variable_as_lammps_does():
    for cells in md.SIZES:
        d = md.describe_in_lj(scale=cells / 20)
        assert d["cells"] == (cells,) * 3 and d["atoms"] == 4 * cells**3
        assert d["box"][0] == pytest.approx(md.box_edge(cells), rel=1e-12)
    assert [4 * c**3 for c in md.SIZES] == [4_000, 32_000, 256_000, 1_000_188]


def test_scene_copies_are_the_same_system_resized():
    copy = md.describe_scene(md.scene_copy(steps=510, precision="f64", cells=40))
    assert (copy["steps"], copy["precision"], copy["atoms"], copy["cells"]) == (510, "f64", 256_000, (40, 40, 40))
    assert copy["box"][0] == pytest.approx(40 * (4 / 0.8442) ** (1 / 3), rel=1e-12)
    base = md.describe_scene(md.SCENE.read_text())
    assert {k: v for k, v in copy.items() if k not in ("steps", "precision", "atoms", "cells", "box")} == \
        {k: v for k, v in base.items() if k not in ("steps", "precision", "atoms", "cells", "box")}
    with pytest.raises(ValueError, match="expected one"):  # a scene whose layout changed is refused
        md.scene_copy(10, text=md.SCENE.read_text().replace("steps = 100", "# steps"))


def test_thermo_of_an_fcc_lattice_matches_lammps_step_0():
    """in.lj's step 0: E_pair = −6.7733681 per atom (LAMMPS's log); our numpy pair sum on the same lattice."""
    a = (4 / 0.8442) ** (1 / 3)
    cells = 8  # far enough for 2.5 σ
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    grid = np.stack(np.meshgrid(*[np.arange(cells)] * 3, indexing="ij"), -1).reshape(-1, 1, 3)
    x = ((grid + basis) * a).reshape(-1, 3)
    v = np.zeros_like(x)
    t = md.thermo_of(x, v, np.ones(len(x)), np.full(3, cells * a))
    assert t["epair"] == pytest.approx(md.REFERENCE[0]["epair"], abs=1e-6) and t["temp"] == 0


def test_verdicts_are_loose_at_step_100_and_tight_at_step_0():
    ref = {0: md.REFERENCE[0], 100: md.REFERENCE[100]}
    near = {0: dict(ref[0]), 100: {**ref[100], "temp": ref[100]["temp"] * 1.08}}
    assert md.verdicts(near, ref) == []
    far = {0: {**ref[0], "etotal": ref[0]["etotal"] * (1 + 1e-3)}, 100: {**ref[100], "temp": ref[100]["temp"] * 1.2}}
    bad = md.verdicts(far, ref)
    assert len(bad) == 2 and bad[0].startswith("E at step 0") and bad[1].startswith("T at step 100")


def test_lammps_log_parsing():
    log = """LAMMPS (22 Jul 2025 - Update 4)
Created orthogonal box = (0 0 0) to (33.591924 33.591924 33.591924)
   Step          Temp          E_pair         E_mol          TotEng         Press
         0   1.44          -6.7733681      0             -4.6134356     -5.0197073
       100   0.7574531     -5.7585055      0             -4.6223613      0.20726105
Loop time of 2.60725 on 1 procs for 100 steps with 32000 atoms
"""
    p = md.parse_log(log)
    assert p["version"] == "22 Jul 2025 - Update 4" and p["box"] == (33.591924,) * 3
    assert (p["loop_s"], p["procs"], p["steps"], p["atoms"]) == (2.60725, 1, 100, 32000)
    assert p["thermo"][100] == {"temp": 0.7574531, "epair": -5.7585055, "etotal": -4.6223613}
    assert p["thermo"][0]["etotal"] == md.REFERENCE[0]["etotal"]


def test_without_lammps_it_says_so_in_one_line(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "lammps", None)  # find_spec("lammps") is None, as when not installed
    lmp = md.Lammps(tmp_path)
    assert not lmp.ok and lmp.message == "LAMMPS: not installed (pip install lammps)"


def test_lammps_port_builds_in_lj_when_lammps_runs(tmp_path):
    """LAMMPS itself (when it runs here) makes the atoms and box the port's description says."""
    lmp = md.Lammps(tmp_path)
    if not lmp.ok:
        pytest.skip(lmp.message)
    log = lmp.run(5)
    d = md.describe_in_lj(scale=5 / 20)
    assert log["atoms"] == d["atoms"] == 500 and log["steps"] == 100
    assert log["box"][0] == pytest.approx(d["box"][0], rel=1e-7)
    assert log["thermo"][0]["temp"] == pytest.approx(1.44)


def test_quick_bench_on_a_tiny_size_writes_its_table(tmp_path, capsys):
    """End to end through the command line (256 atoms: the timings are noise, the layout is not)."""
    status = cli_main(["bench", "md", "--quick", "--dims", "4", "--repeats", "1", "--steps", "20",
                       "--out", str(tmp_path)])
    assert status == 0
    text = (tmp_path / "md.md").read_text()
    assert text in capsys.readouterr().out
    assert "| side | precision | cores | atoms | steps timed | ms/step | M atom-steps/s |" in text
    assert "| cells/axis | atoms | box edge σ |" in text and "| 4 | 256 | 6.7184 |" in text
    assert "| ours f32 | 1.4400 |" in text and "| ours f64 | 1.4400 |" in text
    with open(tmp_path / "md.csv") as fh:
        rows = list(csv.DictReader(fh))
    main = [r for r in rows if r["table"] == "main"]
    ours = {(r["precision"], r["cores"]) for r in main if r["side"] == "ours"}
    assert ("f32", "1") in ours and {p for p, _ in ours} == {"f32", "f64"}
    assert all(r["atoms"] == "256" and r["steps"] == f"{10 + md.extra_steps(4, 20)} − 10" for r in main if r["side"] == "ours")
    assert [r["atoms"] for r in rows if r["table"] == "scaling"] == ["256"]
    if md.Lammps(tmp_path).ok:  # beside LAMMPS: its rows, a ratio for ours on one core, and the check agreed
        assert any(r["side"] == "LAMMPS" and r["cores"] == "1" for r in main)
        assert "| LAMMPS | 1.4400 |" in text and text.count("| agree |") == 2
    else:
        assert "LAMMPS: not installed" in text or "does not run" in text
