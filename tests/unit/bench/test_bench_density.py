"""bench density: the SPH density against its in-process anchors (timings are reported, never tested)."""
import importlib.util

from dtfehydro.bench import bench_density
from dtfehydro.bench.density import sph_anchors


def test_bench_density_reports_the_sph_anchors():
    result = bench_density(2000, 3, npix=32, repeat=1)
    stages, summary = result["stages"], result["summary"]
    for key in ("SPH neighbour search", "SPH density", "SPH density, 1 numba thread (best of 1)",
                "SPH gather density, pynbody convention (best of 1)",
                "anchor: scipy cKDTree build + k=40 query, all cores (best of 1)"):
        assert stages[key] > 0, key
    assert summary["SPH neighbours N"] == 40 and summary["SPH density / cKDTree k-NN query"] > 0
    assert summary["SPH density bitwise equal on 1 and all threads"]
    if importlib.util.find_spec("pynbody") is None:
        assert summary["pynbody"] == "not importable: anchor skipped"
    else:
        assert stages["anchor: pynbody SPH density, 40 neighbours (best of 1)"] > 0
        assert summary["SPH density / pynbody"] > 0
        assert summary["max |rho_gather / rho_pynbody - 1|"] < 1e-10


def test_sph_anchors_in_2d_skip_pynbody():
    import numpy as np

    x = np.random.default_rng(0).random((1000, 2))
    result = sph_anchors(x, np.full(1000, 1e-3), np.ones(2), repeat=1)
    assert result["summary"]["SPH neighbours N"] == 14
    assert "anchor skipped" in result["summary"]["pynbody"]
    assert "anchor: scipy cKDTree build + k=14 query, all cores (best of 1)" in result["stages"]
