"""``compare-exact``: any test run (or several, overlaid) against its exact or reference answer.

The problem is the run's initial-condition generator, read from its ``used_parameters.yml``
(docs/multid.md): Sod tubes (the exact Riemann solution, :mod:`dtfehydro.analysis.shocktube`), the Gresho
vortex, the Sedov blast, the Kelvin-Helmholtz instability and the quiet glass (``uniform`` at uniform
specific energy). Returns the errors as a JSON-ready dict and writes one PNG.
"""
import glob
import os

import numpy as np
import yaml

from ..io.snapshot import read_snapshot
from .exact_figures import plot_gresho, plot_kelvin_helmholtz, plot_quiet, plot_sedov
from .gresho import gresho_errors
from .kelvin_helmholtz import kh_history
from .quiet import quiet_history
from .sedov import sedov_errors
from .shocktube import compare_runs


def _run_info(path):
    """(problem, label, snapshot files sorted by time) of a run directory."""
    cfg_path = os.path.join(path, "used_parameters.yml")
    if not os.path.isfile(cfg_path):
        raise ValueError(f"{path}: not a run directory (no used_parameters.yml)")
    with open(cfg_path) as fh:
        cfg = yaml.safe_load(fh)
    ic = cfg.get("InitialConditions", {})
    problem = ic.get("generator")
    if problem == "uniform" and ic.get("parameters", {}).get("thermal") == "specific_energy":
        problem = "quiet"
    sub = os.path.join(path, cfg.get("Snapshots", {}).get("subdir", "."))
    files = [f for f in glob.glob(os.path.join(sub, "*_[0-9][0-9][0-9][0-9].hdf5"))]
    if not files:
        raise ValueError(f"{path}: no snapshots")
    snaps = sorted((read_snapshot(f) for f in files), key=lambda s: s.time)
    hydro = cfg.get("Hydro", {})
    label = f"{hydro.get('scheme', '?')} {os.path.basename(os.path.normpath(path))}"
    return problem, label, snaps


def _strip(result):
    """The JSON part of a result (no arrays meant for the figures)."""
    return {k: v for k, v in result.items() if k not in ("profile", "scatter")}


def compare_exact(paths, out=None, labels=None):
    """Compare every run in ``paths`` with its exact answer; all runs must be the same problem.

    Parameters
    ----------
    paths : list of str
        Run directories.
    out : str, optional
        The PNG (default ``<first run>/exact_compare.png``).
    labels : list of str, optional
        Legend labels (default: scheme and run directory).

    Returns
    -------
    dict
        ``{"problem", "runs": [{"label", "run", ...errors}], "plot"}``.
    """
    infos = [_run_info(p) for p in paths]
    problems = {i[0] for i in infos}
    if len(problems) != 1:
        raise ValueError(f"the runs are different problems ({', '.join(map(str, sorted(problems, key=str)))})")
    problem = problems.pop()
    out = out or os.path.join(paths[0], "exact_compare.png")
    names = [labels[k] if labels and k < len(labels) else info[1] for k, info in enumerate(infos)]
    if problem in ("sod_1d", "sod_3d"):
        res = compare_runs(paths, out=out, labels=names)
        return {"problem": problem, "runs": res["runs"], "plot": res["plot"]}
    handlers = {"gresho": (lambda snaps: gresho_errors(snaps[-1]), plot_gresho),
                "sedov": (lambda snaps: sedov_errors(snaps[-1]), plot_sedov),
                "kelvin_helmholtz": (lambda snaps: {**kh_history(snaps), "snapshots": snaps}, plot_kelvin_helmholtz),
                "quiet": (quiet_history, plot_quiet)}
    if problem not in handlers:
        raise ValueError(f"no exact answer for problem {problem!r} (runs of {', '.join(sorted(handlers))}, "
                         f"sod_1d, sod_3d)")
    measure, plot = handlers[problem]
    results = [{"label": name, "run": path, **measure(info[2])} for name, path, info in zip(names, paths, infos)]
    plot(results, out)
    return {"problem": problem, "runs": [_strip({k: v for k, v in r.items() if k != "snapshots"}) for r in results],
            "plot": out}


def summary_lines(result):
    """The errors of :func:`compare_exact` as text lines, one per run."""
    lines = []
    for r in result["runs"]:
        if result["problem"] in ("sod_1d", "sod_3d"):
            extra = f", x-binned {r['l1_binned']:.5f}" if "l1_binned" in r else ""
            lines.append(f"{r['label']}: t = {r['time']:.4g}, N = {r['n']}, L1 density {r['l1']['density']:.5f}"
                         f"{extra}, velocity {r['l1']['velocity']:.5f}, pressure {r['l1']['pressure']:.5f}")
        elif result["problem"] == "gresho":
            thr = f" (AREPO threshold {r['arepo_threshold']:.4f})" if r["arepo_threshold"] else ""
            lines.append(f"{r['label']}: t = {r['time']:.4g}, L1(v_phi) {r['l1_vphi']:.5f}{thr}, per particle "
                         f"{r['l1_vphi_particles']:.5f}, density scatter {r['density_scatter']:.4f}")
        elif result["problem"] == "sedov":
            lines.append(f"{r['label']}: t = {r['time']:.4g}, shock radius {r['shock_radius']:.4f} (exact "
                         f"{r['shock_radius_exact']:.4f}, {100 * r['shock_radius_error']:+.2f} %), L1 density profile "
                         f"{r['l1_density_profile']:.4f}, peak density {r['peak_density']:.3f} "
                         f"(exact {r['peak_density_exact']:.3f})")
        elif result["problem"] == "kelvin_helmholtz":
            t, a = np.asarray(r["times"]), np.asarray(r["amplitude"])
            at = {f"{k:g}": float(np.interp(k * r["tau_kh"], t, a)) for k in (1, 2) if k * r["tau_kh"] <= t[-1]}
            lines.append(f"{r['label']}: growth rate {r['growth_rate']:.3f} over t = {r['growth_window'][0]:.3g}-"
                         f"{r['growth_window'][1]:.3g} (linear theory {r['linear_rate']:.3f}, ratio "
                         f"{r['rate_ratio'] if r['rate_ratio'] is None else round(r['rate_ratio'], 3)}); amplitude at "
                         + ", ".join(f"{k} tau_KH: {v:.4f}" for k, v in at.items()))
        else:
            lines.append(f"{r['label']}: density scatter {r['density_scatter'][0]:.4f} -> {r['density_scatter'][-1]:.4f}"
                         f" (max {max(r['density_scatter']):.4f}), rms Mach {r['rms_mach'][1] if len(r['rms_mach']) > 1 else 0:.2e}"
                         f" -> {r['rms_mach'][-1]:.2e} (max {max(r['rms_mach']):.2e}), t = {r['times'][-1]:.3g}")
    lines.append(f"plot: {result['plot']}")
    return lines
