"""Compare particle shock-tube snapshots with the exact Riemann solution (docs/shocktube.md).

:func:`l1_errors`, :func:`l1_error`, :func:`binned_profile` and :func:`plot_sod` work on arrays;
:func:`compare_runs` reads the last snapshot of each run and puts them together.
"""
from __future__ import annotations

import glob
import os
from os import PathLike

import numpy as np

from ..ics.sod import SOD_LEFT, SOD_RIGHT
from ..io.snapshot import read_snapshot
from ..schemes.eos import IdealGas
from .riemann import exact_profile

__all__ = ["DEFAULT_REGION", "FIELDS", "l1_error", "l1_errors", "binned_profile", "plot_sod", "compare_runs"]

DEFAULT_REGION = (0.1, 0.9)
FIELDS = ("density", "velocity", "pressure", "internal_energy")


def _region_mask(x: np.ndarray, region: tuple[float, float] | None) -> np.ndarray:
    mask = np.ones(x.shape, dtype=bool) if region is None else (x > region[0]) & (x < region[1])
    if not mask.any():
        raise ValueError(f"no particles inside region {region}")
    return mask


def l1_errors(x, rho, u, p, eint, t: float, *, x0: float = 0.5, left=SOD_LEFT, right=SOD_RIGHT,
              gamma: float = 1.4, region: tuple[float, float] | None = DEFAULT_REGION) -> dict[str, float]:
    """L1 = (1/N) sum_i |q_i - q_exact(x_i)| over particles with region[0] < x_i < region[1].

    The per-particle definition of docs/shocktube.md §3, for q in density, velocity, pressure and specific
    internal energy. ``region=None`` uses all particles.
    """
    x = np.asarray(x, dtype=np.float64)
    mask = _region_mask(x, region)
    exact = exact_profile(x[mask], t, x0=x0, left=left, right=right, gamma=gamma)
    values = dict(zip(FIELDS, (rho, u, p, eint)))
    return {k: float(np.mean(np.abs(np.asarray(values[k], dtype=np.float64)[mask] - exact[k]))) for k in FIELDS}


def l1_error(x, rho, t: float, *, x0: float = 0.5, left=SOD_LEFT, right=SOD_RIGHT, gamma: float = 1.4,
             region: tuple[float, float] | None = DEFAULT_REGION) -> float:
    """Density L1 = (1/N) sum_i |rho_i - rho_exact(x_i)| over region[0] < x_i < region[1] (docs/shocktube.md §3)."""
    x = np.asarray(x, dtype=np.float64)
    mask = _region_mask(x, region)
    exact = exact_profile(x[mask], t, x0=x0, left=left, right=right, gamma=gamma)["density"]
    return float(np.mean(np.abs(np.asarray(rho, dtype=np.float64)[mask] - exact)))


def binned_profile(x, values, bins: int | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``values`` in x-bins: (bin centres, means), NaN for empty bins.

    ``bins`` is a number of equal bins over [min x, max x] or an array of edges; as in np.histogram the
    last bin includes its right edge and points outside the edges are ignored.
    """
    x = np.asarray(x, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    edges = (np.linspace(x.min(), x.max(), int(bins) + 1) if np.ndim(bins) == 0
             else np.asarray(bins, dtype=np.float64))
    nbin = edges.size - 1
    idx = np.searchsorted(edges, x, side="right") - 1
    idx[x == edges[-1]] = nbin - 1
    inside = (idx >= 0) & (idx < nbin)
    counts = np.bincount(idx[inside], minlength=nbin)
    sums = np.bincount(idx[inside], weights=values[inside], minlength=nbin)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(counts > 0, sums / counts, np.nan)
    return 0.5 * (edges[:-1] + edges[1:]), mean


def plot_sod(runs: list[dict], t: float, path: str | PathLike, *, x0: float = 0.5, left=SOD_LEFT,
             right=SOD_RIGHT, gamma: float = 1.4, region: tuple[float, float] | None = None,
             title: str | None = None) -> None:
    """Save a 2x2 PNG (dpi 150) of density, velocity, pressure, internal energy vs x.

    Exact solution: solid black line on 2000 points spanning the data (or [0, 1] without runs). Each
    run ``{"label", "x", "density", "velocity", "pressure", "internal_energy"}`` is drawn as small
    markers; its legend entry gives the density L1 over ``region`` (None: DEFAULT_REGION).
    """
    from matplotlib.figure import Figure

    l1_region = DEFAULT_REGION if region is None else region
    if runs:
        xmin = min(float(np.min(r["x"])) for r in runs)
        xmax = max(float(np.max(r["x"])) for r in runs)
    else:
        xmin, xmax = 0.0, 1.0
    xf = np.linspace(xmin, xmax, 2000)
    exact = exact_profile(xf, t, x0=x0, left=left, right=right, gamma=gamma)

    fig = Figure(figsize=(10.0, 8.0))
    axes = fig.subplots(2, 2, sharex=True).ravel()
    ylabels = {"density": r"$\rho$", "velocity": r"$v_x$", "pressure": r"$P$",
               "internal_energy": r"$u$ (specific)"}
    for ax, key in zip(axes, FIELDS):
        ax.plot(xf, exact[key], "-", color="k", lw=1.2, label="exact", zorder=3)
        ax.set_ylabel(ylabels[key])
    for i, run in enumerate(runs):
        l1 = l1_error(run["x"], run["density"], t, x0=x0, left=left, right=right, gamma=gamma,
                      region=l1_region)
        for ax, key in zip(axes, FIELDS):
            ax.plot(run["x"], run[key], ".", ms=2.0, color=f"C{i % 10}", alpha=0.7, zorder=2,
                    label=f"{run['label']} (L1$_\\rho$ = {l1:.3e})")
    for ax in axes[2:]:
        ax.set_xlabel("x")
    axes[0].legend(fontsize=8, markerscale=4)
    fig.suptitle(title if title is not None else f"Sod shock tube, t = {t:g}, $\\gamma$ = {gamma:.4g}")
    fig.tight_layout()
    fig.savefig(path, dpi=150)


def _last_snapshot(path):
    """A snapshot file, or the latest snapshot (largest time) in a run directory."""
    if os.path.isfile(path):
        return path, read_snapshot(path)
    files = [f for pattern in ("*_[0-9][0-9][0-9][0-9].hdf5", "*_[0-9][0-9][0-9][0-9].0.hdf5")  # one file, a set
             for f in glob.glob(os.path.join(path, "**", pattern), recursive=True)
             if os.sep + "restart" + os.sep not in f]
    if not files:
        raise ValueError(f"{path}: no snapshot files (*_NNNN.hdf5) found")
    snaps = [(f, read_snapshot(f)) for f in sorted(files)]
    return max(snaps, key=lambda fs: fs[1].time)


def _tube(snap):
    """The compared window of a tube: [0, 1] in 1D (the mirrored half), x0 -/+ 0.5 in 2D and 3D (between the
    periodic box's two interfaces), with the default region 0.1 inside it."""
    x0 = float(snap.attrs.get("x0", 0.5))
    lo = 0.0 if snap.dim == 1 else x0 - 0.5
    return x0, lo, lo + 1.0


def compare_runs(paths, out=None, labels=None, bins=200, region=None):
    """Compare the last snapshot of each run (or snapshot file) with the exact Sod solution.

    Uses the tube [0, 1] of the mirrored 1D set-up, or x0 -/+ 0.5 of a 2D/3D box. 1D: every particle.
    2D/3D: the per-particle L1 and, as ``l1_binned``, the L1 of the density averaged in ``bins`` x-bins over
    the tube. ``region`` (default: the tube without 0.1 at either end) limits both. Writes the overlay plot
    and returns a JSON-ready dict.
    """
    runs, results = [], []
    gamma = x0 = t = None
    for k, path in enumerate(paths):
        f, snap = _last_snapshot(path)
        if snap.density is None:
            raise ValueError(f"{f}: the snapshot holds no densities")
        g, (xz, lo, hi) = snap.gamma, _tube(snap)
        if gamma is not None and (abs(g - gamma) > 1e-12 or abs(snap.time - t) > 1e-9 or xz != x0):
            raise ValueError(f"{f}: gamma, time or x0 differ from the first run; cannot overlay")
        gamma, x0, t = g, xz, snap.time
        reg = (lo + 0.1, hi - 0.1) if region is None else tuple(region)
        x = snap.positions[:, 0]
        half = (x >= lo) & (x < hi)
        rho = snap.density[half]
        pres = snap.extra.get("Pressure", IdealGas(g).pressure(snap.density, snap.internal_energy))[half]
        fields = {"x": x[half], "density": rho, "velocity": snap.velocities[half, 0], "pressure": pres,
                  "internal_energy": snap.internal_energy[half]}
        label = labels[k] if labels and k < len(labels) else f"{snap.attrs.get('scheme', 'run')} N={half.sum()}"
        res = {"label": label, "file": f, "time": t, "n": int(half.sum()), "dim": snap.dim,
               "l1": l1_errors(fields["x"], rho, fields["velocity"], pres, fields["internal_energy"], t,
                               x0=x0, gamma=g, region=reg)}
        if snap.dim > 1:
            edges = np.linspace(lo, hi, bins + 1)
            centres, mean = binned_profile(fields["x"], rho, edges)
            inside = (centres > reg[0]) & (centres < reg[1]) & np.isfinite(mean)
            exact = exact_profile(centres[inside], t, x0=x0, gamma=g)["density"]
            res["l1_binned"] = float(np.mean(np.abs(mean[inside] - exact)))
            res["bins"] = bins
        runs.append({"label": label, **{k2: fields[k2] for k2 in ("x",) + FIELDS}})
        results.append(res)
    first = paths[0] if os.path.isdir(paths[0]) else os.path.dirname(os.path.abspath(paths[0]))
    out = out or os.path.join(first, "sod_compare.png")
    plot_sod(runs, t, out, x0=x0, gamma=gamma, region=reg, title=f"Sod shock tube, t = {t:.4g}, gamma = {gamma:.4g}")
    return {"time": t, "gamma": gamma, "region": list(reg), "runs": results, "plot": out}
