"""The README's Sod tube: L1 levels, convergence, conservation (docs/shocktube.md)."""
import numpy as np

from dtfehydro.analysis.shocktube import l1_error
from dtfehydro.config import load_config
from dtfehydro.io.snapshot import read_snapshot
from dtfehydro.io.statistics import read_statistics
from dtfehydro.simulation.driver import Simulation


def _sod_run(tmp_path, n):
    cfg = load_config("configs/sod_1d.yaml", [f"InitialConditions:parameters:n:{n}", "Analysis:sod_compare:false"])
    sim = Simulation(cfg, output_dir=str(tmp_path / f"sod{n}"), progress=False)
    snap = read_snapshot(sim.run()[-1])
    x = snap.positions[:, 0]
    half = x < 1.0
    stats = read_statistics(tmp_path / f"sod{n}" / "statistics.txt")
    return l1_error(x[half], snap.density[half], snap.time, gamma=1.4), stats, snap


def test_sod_1d_regression(tmp_path):
    """Sod 1D: L1 below the first-order Godunov value at N = 400 and 800 (docs/shocktube.md §3), rate >= N^-0.6,
    momentum and energy conserved over the whole run, ending exactly at t = 0.2."""
    l1_400, stats, _ = _sod_run(tmp_path, 400)
    l1_800, stats, snap = _sod_run(tmp_path, 800)
    assert snap.time == 0.2
    assert l1_800 <= 0.0017 and l1_800 < 0.00451  # measured 0.001646 (the paper's scheme: 0.00166)
    assert l1_400 < 0.00722
    assert np.log(l1_400 / l1_800) / np.log(2.0) >= 0.6
    assert np.abs(stats["momentum_x"]).max() < 1e-14
    assert np.abs(stats["total_energy"] / stats["total_energy"][0] - 1.0).max() < 1e-13
    # post-shock plateau within 2% of the exact 0.26557 (docs/shocktube.md §2)
    x = snap.positions[:, 0]
    plateau = (x > 0.72) & (x < 0.82)
    assert abs(np.median(snap.density[plateau]) / 0.26557 - 1.0) < 0.02
