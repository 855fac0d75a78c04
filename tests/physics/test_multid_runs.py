"""Tiny multi-D runs through the command line, checked with ``dtfehydro compare-exact`` (docs/multid.md §2, §3):
the Gresho vortex (AREPO's L1 of v_phi, Galilean invariance), the Sedov blast (shock radius, energy) and
compare-exact on several runs and on a directory that is not a run.

The bounds are the values measured at these resolutions with a margin of ~1.5; they are regression levels of
under-resolved runs, not convergence statements."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate

from dtfehydro.ics.sedov_solution import sedov_profile, shock_radius
from dtfehydro.cli import main
from dtfehydro.io.statistics import read_statistics


CONFIGS = Path(__file__).resolve().parents[2] / "configs"


# Gresho 2D, 16 x 18 lattice (288 particles), to t = 0.2 (a sixth of a turn at r = 0.2).
GRESHO = ["InitialConditions:parameters:n:16", "TimeIntegration:time_end:0.2", "Snapshots:delta_time:0.2"]


def _run(config, out_dir, params):
    args = ["run", str(CONFIGS / config), "--output-dir", str(out_dir)]
    for p in params:
        args += ["-P", p]
    assert main(args) == 0
    return out_dir


def _compare_json(capsys, *dirs):
    capsys.readouterr()
    assert main(["compare-exact", *map(str, dirs), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def gresho_runs(tmp_path_factory):
    """The same Gresho run at rest and carried by a bulk flow v_x = 1 (a fifth of the box by t = 0.2, the
    particles crossing the periodic boundary)."""
    root = tmp_path_factory.mktemp("gresho")
    return {bulk: _run("gresho_2d.yaml", root / f"bulk{bulk:g}",
                       GRESHO + [f"InitialConditions:parameters:bulk_velocity:{bulk}"]) for bulk in (0.0, 1.0)}


def test_gresho_2d_l1_vphi_and_galilean_invariance(gresho_runs, capsys):
    """DTFE, N = 288, t = 0.2: L1(v_phi) = 0.0141 measured (bound 0.022; SPH gives 0.129, DTFE with
    viscosity_C1 = 4 gives 0.028, VPH 0.036; without the residual viscosity 0.0125: at three spacings between
    the kinks of v_phi its friction smooths the profile, docs/noise.md §7). With a bulk flow v_x = 1 the error is the same to round-off
    (measured relative difference 2e-15), the kinetic energy is raised by exactly M v^2/2, the momentum is M v,
    and both runs conserve energy to round-off."""
    static = _compare_json(capsys, gresho_runs[0.0])["runs"][0]
    moving = _compare_json(capsys, gresho_runs[1.0])["runs"][0]
    assert static["time"] == moving["time"] == 0.2
    assert 0.0 < static["l1_vphi"] < 0.022
    assert static["arepo_threshold"] == pytest.approx(0.03 * (np.sqrt(288) / 40) ** -1.4)
    assert moving["l1_vphi"] == pytest.approx(static["l1_vphi"], rel=1e-8)
    assert moving["l1_vphi_particles"] == pytest.approx(static["l1_vphi_particles"], rel=1e-8)
    st0 = read_statistics(gresho_runs[0.0] / "statistics.txt")
    st1 = read_statistics(gresho_runs[1.0] / "statistics.txt")
    assert len(st0["time"]) == len(st1["time"])
    assert np.allclose(st1["kinetic_energy"], st0["kinetic_energy"] + 0.5, rtol=0, atol=1e-12)
    assert np.allclose(st1["momentum_x"], 1.0, rtol=0, atol=1e-13) and np.abs(st0["momentum_x"]).max() < 1e-13
    for st in (st0, st1):
        assert np.abs(st["total_energy"] / st["total_energy"][0] - 1.0).max() < 1e-12


def _sedov_kinetic_fraction(gamma):
    """E_kin / E of the 3D similarity solution (0.2828 for gamma = 5/3)."""
    R = float(shock_radius(1.0, 1.0, 1.0, gamma, 3))

    def e_kin(r):
        p = sedov_profile(np.array([r]), 1.0, 1.0, 1.0, gamma, 3)
        return float(0.5 * p.rho[0] * p.v[0] ** 2) * 4.0 * np.pi * r * r

    return integrate.quad(e_kin, 0.0, R, points=[0.9 * R, 0.99 * R], limit=200)[0]


def test_sedov_3d_shock_radius_and_energy(tmp_path, capsys):
    """2 x 2 x 2 tiles of a 512-particle glass (4,096 particles, R = 5.6 mean spacings at t = 0.05): shock radius
    +3.7 % measured (bound 6.5 %; SPH +13 %; +2.7 % with the narrower flip-offset bound [-0.5, 1] of
    docs/noise.md §6, which is worse at 64k), L1 of the shell-mean density 0.23 (bound 0.3; SPH 0.41); energy and
    momentum conserved to round-off; the kinetic share of the energy
    0.2744 against the self-similar 0.2828 (-2.9 %, bound 4.5 %; without the residual viscosity -1.2 %, SPH
    -1.1 %; at 64,000 particles its friction moves the share by -0.8 %, docs/noise.md §7)."""
    glass = tmp_path / "glass_3d_512.hdf5"
    run = _run("sedov_3d.yaml", tmp_path / "sedov",
               ["InitialConditions:parameters:glass_n:512", f"InitialConditions:parameters:glass_file:{glass}",
                "InitialConditions:parameters:tiles:2", "TimeIntegration:time_end:0.05", "Snapshots:delta_time:0.05"])
    assert glass.exists()  # the relaxed glass is saved for the next run
    r = _compare_json(capsys, run)["runs"][0]
    assert r["time"] == 0.05 and r["shock_radius_exact"] == pytest.approx(0.3474, abs=1e-4)  # configs/sedov_3d.yaml
    assert abs(r["shock_radius_error"]) < 0.065
    assert r["l1_density_profile"] < 0.3
    st = read_statistics(run / "statistics.txt")
    E = st["total_energy"]
    # E = 1 plus the ambient P0 / (gamma - 1) = 1.5e-6 of the 4,096 - 15 particles not injected
    assert E[0] == pytest.approx(1.0 + 1.5e-6 * (1.0 - 15.0 / 4096.0), rel=1e-14)
    assert np.abs(E / E[0] - 1.0).max() < 1e-12
    for axis in "xyz":
        assert np.abs(st[f"momentum_{axis}"]).max() < 1e-13
    f_kin = st["kinetic_energy"][-1] / E[-1]
    assert f_kin == pytest.approx(_sedov_kinetic_fraction(5.0 / 3.0), rel=0.045)


def test_compare_exact_several_runs_and_bad_directory(gresho_runs, tmp_path, capsys):
    """compare-exact on two runs: one JSON listing both, one PNG overlaying them next to the first run; a
    directory that is not a run: exit code 2 and a one-line error, no traceback."""
    dirs = [gresho_runs[0.0], gresho_runs[1.0]]
    for d in dirs:
        (d / "exact_compare.png").unlink(missing_ok=True)
    res = _compare_json(capsys, *dirs)
    assert res["problem"] == "gresho"
    assert [r["run"] for r in res["runs"]] == [str(d) for d in dirs]
    assert [r["label"] for r in res["runs"]] == ["dtfe bulk0", "dtfe bulk1"]
    assert res["plot"] == str(dirs[0] / "exact_compare.png")
    assert (dirs[0] / "exact_compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (dirs[1] / "exact_compare.png").exists()
    assert res["runs"][1]["l1_vphi"] == pytest.approx(res["runs"][0]["l1_vphi"], rel=1e-8)
    # --out and --label
    out = tmp_path / "both.png"
    capsys.readouterr()
    assert main(["compare-exact", *map(str, dirs), "--out", str(out), "--label", "rest", "--label", "moving"]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[0].startswith("rest: t = 0.2, L1(v_phi) 0.01") and text[1].startswith("moving: ")
    assert text[-1] == f"plot: {out}" and out.stat().st_size > 0
    # not a run directory
    empty = tmp_path / "not_a_run"
    empty.mkdir()
    proc = subprocess.run([sys.executable, "-m", "dtfehydro.cli", "compare-exact", str(empty), "--json"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [f"dtfehydro: error: {empty}: not a run directory (no used_parameters.yml)"]
