"""Benchmarks (``dtfehydro bench ...``): per-stage wall times and the plain-scipy baseline in one run."""
import time

import numpy as np
from scipy.spatial import Delaunay

from .dtfe import contiguous_volumes, dtfe_slice
from .geometry import simplex_volumes
from .sph import smoothing_lengths, sph_density
from .tessellation import _ghosts, _morton_order, delaunay


class _Timer:
    def __init__(self):
        self.stages = {}

    def __call__(self, name, fn, *args, **kw):
        t0 = time.perf_counter()
        out = fn(*args, **kw)
        self.stages[name] = time.perf_counter() - t0
        return out


def baseline_density(x, box, margin=0.15):
    """The plain-scipy pipeline: ghost copies within 15% of the box, scipy Delaunay, np.add.at."""
    n, d = x.shape
    pts, orig, _ = _ghosts(x, box, margin * box)
    tri = Delaunay(pts)
    simp = tri.simplices
    vol = simplex_volumes(pts[simp])
    inside = np.all((pts[simp] >= 0) & (pts[simp] < box), axis=2)  # count simplices at their real vertices
    W = np.zeros(n)
    np.add.at(W, orig[simp][inside], np.broadcast_to(vol[:, None], simp.shape)[inside])
    return (d + 1) / n / W


def bench_density(n, dim, seed=0, npix=256):
    """Time every stage of the DTFE and SPH density pipelines and the baseline at n random points."""
    rng = np.random.default_rng(seed)
    box = np.ones(dim)
    x = rng.random((n, dim))
    m = np.full(n, 1.0 / n)
    delaunay(rng.random((200, dim)), box)  # compile numba kernels outside the timings
    sph_density(rng.random((200, dim)), 1.0, box)
    t = _Timer()
    spacing = (1.0 / n) ** (1.0 / dim)
    t("ghosts", _ghosts, x, box, np.full(dim, 1.9 * spacing))
    tess = t("triangulation (ghosts + Qhull + verification)", delaunay, x, box)
    vol_w = t("volumes W_i", contiguous_volumes, tess, x)
    rho = t("densities", lambda: (dim + 1) * m / vol_w)
    if dim >= 2:
        t(f"slice interpolation {npix}x{npix}", dtfe_slice, x, m, box, npix=npix, tess=tess, density=rho)
    t("SPH neighbour search", smoothing_lengths, x, box)
    t("SPH density", sph_density, x, m, box)
    pipeline = sum(t.stages[k] for k in ("triangulation (ghosts + Qhull + verification)", "volumes W_i", "densities"))
    base = _Timer()
    rho_b = base("baseline (15% ghosts + scipy Delaunay + np.add.at)", baseline_density, x, box)
    agree = float(np.max(np.abs(rho_b / rho - 1.0)))
    stages = {**t.stages, **base.stages}
    return {"n": n, "dim": dim, "stages": stages, "summary": {
        "DTFE density pipeline [s]": round(pipeline, 3),
        "baseline [s]": round(base.stages["baseline (15% ghosts + scipy Delaunay + np.add.at)"], 3),
        "speed-up vs baseline": round(base.stages["baseline (15% ghosts + scipy Delaunay + np.add.at)"] / pipeline, 2),
        "ghost margin [mean spacings]": round(tess.margin / spacing, 3),
        "points triangulated (with ghosts)": int(len(tess.ext_points)),
        "max |rho/rho_baseline - 1|": agree}}
