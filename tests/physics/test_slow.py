"""Longer physics regressions (run with ``python -m pytest -m slow``; a few minutes on 2 cores)."""
import numpy as np
import pytest

from dtfehydro.analysis.exact import compare_exact
from dtfehydro.analysis.shocktube import compare_runs
from dtfehydro.config import load_config
from dtfehydro.io.snapshot import read_snapshot
from dtfehydro.simulation.driver import Simulation


pytestmark = pytest.mark.slow


def _sod(tmp_path, config, scheme, extra=()):
    overrides = [f"Hydro:scheme:{scheme}", "Analysis:sod_compare:false", "Restarts:enable:false", *extra]
    run_dir = tmp_path / f"{scheme}_{len(extra)}_{abs(hash(tuple(extra)))}"
    Simulation(load_config(config, overrides), output_dir=str(run_dir), progress=False).run()
    return compare_runs([str(run_dir)], out=str(run_dir / "sod.png"))["runs"][0]


def test_sod_1d_convergence(tmp_path):
    """DTFE Sod 1D: L1 at N = 200 ... 1600 falls at least as N^-0.6 and stays below the first-order
    Godunov values of docs/shocktube.md §3 from N = 400 on (0.00722, 0.00451 at 400, 800)."""
    ns = [200, 400, 800, 1600]
    l1 = [_sod(tmp_path, "configs/sod_1d.yaml", "dtfe", [f"InitialConditions:parameters:n:{n}"])["l1"]["density"]
          for n in ns]
    rate = -np.polyfit(np.log(ns), np.log(l1), 1)[0]
    assert rate >= 0.6 and l1[1] < 0.00722 and l1[2] < 0.00451 and l1[3] < 0.0012


def test_sod_3d_small(tmp_path):
    """A 3D Sod tube of ~11,500 particles in both schemes: x-binned density L1 regression levels."""
    small = ["InitialConditions:parameters:glass_n:128", "InitialConditions:parameters:glass_file:"]
    dtfe = _sod(tmp_path, "configs/sod_3d.yaml", "dtfe", small)
    sph = _sod(tmp_path, "configs/sod_3d.yaml", "sph", small)
    # measured (docs/noise.md §8): DTFE 0.0147 per particle, 0.0142 binned; SPH 0.0128, 0.0123
    assert dtfe["n"] > 5000 and dtfe["l1"]["density"] < 0.025 and dtfe["l1_binned"] < 0.021
    assert sph["l1"]["density"] < 0.016 and sph["l1_binned"] < 0.016
    snap = read_snapshot(dtfe["file"])
    assert snap.time == 0.2 and np.all(np.isfinite(snap.density))


def _gresho(tmp_path, scheme, bulk=0.0, n=32, extra=()):
    run_dir = tmp_path / f"gresho_{scheme}_{bulk:g}_{n}_{len(extra)}"
    overrides = [f"Hydro:scheme:{scheme}", "Restarts:enable:false", f"InitialConditions:parameters:n:{n}",
                 f"InitialConditions:parameters:bulk_velocity:{bulk}", "Snapshots:delta_time:1.0", *extra]
    Simulation(load_config("configs/gresho_2d.yaml", overrides), output_dir=str(run_dir), progress=False).run()
    return compare_exact([str(run_dir)])["runs"][0]


def test_gresho_2d_dtfe_beats_sph(tmp_path):
    """Gresho vortex, 32 x 36 lattice, t = 1 (docs/multid.md §2): the DTFE default at most half SPH's L1(v_phi)
    and below AREPO's threshold at this N (0.0378); the same to round-off when carried by a bulk flow v = 3."""
    dtfe, sph = _gresho(tmp_path, "dtfe"), _gresho(tmp_path, "sph")
    moving = _gresho(tmp_path, "dtfe", 3.0)
    assert dtfe["l1_vphi"] < min(0.5 * sph["l1_vphi"], dtfe["arepo_threshold"])
    assert moving["l1_vphi"] == pytest.approx(dtfe["l1_vphi"], rel=1e-9)


def _quiet(tmp_path, extra=()):
    run_dir = tmp_path / f"quiet_{len(extra)}"
    overrides = ["Restarts:enable:false", "InitialConditions:parameters:n:8000",
                 f"InitialConditions:parameters:glass_file:{tmp_path / 'glass_3d_8000.hdf5'}", *extra]
    Simulation(load_config("configs/quiet_glass_3d.yaml", overrides), output_dir=str(run_dir), progress=False).run()
    return compare_exact([str(run_dir)])["runs"][0]


def test_residual_viscosity_damps_the_velocity_noise_of_a_glass(tmp_path):
    """docs/noise.md §7, §10: an 8,000-particle glass at uniform u, t = 2: the default rms Mach number ends at
    7.5e-4, without the residual viscosity at 1.44e-3 (in the Gresho vortex, where it once removed most of the
    error, the Voronoi target of §10 left it little noise to remove), so the bound is 0.7x."""
    default = _quiet(tmp_path)
    without = _quiet(tmp_path, ["Hydro:residual_viscosity:0"])
    assert default["rms_mach"][-1] < 0.7 * without["rms_mach"][-1]
    assert default["density_scatter"][-1] < default["density_scatter"][0]
