"""The paper's DTFE-versus-SPH comparison report on snapshots (dtfehydro.analysis.comparison)."""
import json
import os

import numpy as np
import pytest

from dtfehydro.analysis.comparison import compare_snapshot
from dtfehydro.ics.synthetic import make_synthetic
from dtfehydro.io.snapshot import Snapshot, write_snapshot


# ------------------------------------------------------------------------------------ compare_snapshot
def test_compare_snapshot_synthetic(tmp_path):
    snap = make_synthetic(4000, dim=3, seed=0)
    path = tmp_path / "synth.hdf5"
    write_snapshot(path, snap)
    out = tmp_path / "cmp"
    s = compare_snapshot(path, out, npix=64)
    for name in ("fig1_density_maps.png", "fig2_sectors.png", "fig3_truth.png", "sectors.json", "sectors.csv",
                 "truth.json", "truth.csv", "summary.json"):
        assert os.path.getsize(out / name) > 0, name
    for key in ("n", "dim", "box", "mean_density", "sectors", "truth", "files", "timings", "slice", "ratio"):
        assert key in s
    assert s["n"] == 4000 and s["dim"] == 3
    assert s["mean_density"] == pytest.approx(1.0)
    assert sum(r["count"] for r in s["sectors"]) == 4000
    assert {"tessellation", "dtfe_density", "sph_density", "dtfe_slice", "sph_slice", "total"} <= set(s["timings"])
    assert len(s["truth"]["by_sector"]) == 4 and len(s["truth"]["by_structure"]) == 5
    assert json.loads((out / "sectors.json").read_text())[0]["sector"] == 1
    assert json.loads((out / "summary.json").read_text())["n"] == 4000


def test_compare_snapshot_uniform_points(tmp_path):
    """Uniform random points: no structure, so almost nothing reaches rho_SPH > 10 <rho>; ratio ~ 1."""
    n = 4000
    x = np.random.default_rng(3).random((n, 3)) * 2.0
    path = tmp_path / "uniform.hdf5"
    write_snapshot(path, Snapshot.from_arrays(positions=x, masses=1.0 / n, box=2.0))
    s = compare_snapshot(path, tmp_path / "u", npix=32)
    counts = {r["sector"]: r["count"] for r in s["sectors"]}
    assert counts[1] + counts[2] + counts[3] == n and counts[4] == 0
    assert 0.8 < s["ratio"]["median"] < 1.25
    assert 0.0 <= s["ratio"]["factor_5_fraction"] < 0.01       # Poisson noise rarely differs by 5x
    assert s["truth"] is None and "fig3" not in s["files"]
    assert not (tmp_path / "u" / "truth.json").exists()


def test_compare_snapshot_2d(tmp_path):
    snap = make_synthetic(3000, dim=2, seed=1)
    path = tmp_path / "s2.hdf5"
    write_snapshot(path, snap)
    s = compare_snapshot(path, tmp_path / "c2", npix=48)
    assert s["dim"] == 2 and s["slice"]["slice_width"] is None
    assert os.path.exists(s["files"]["fig3"])
