"""Benchmark of the DTFE grids (``dtfehydro bench grid``): density, velocity and velocity gradient on an
ngrid^3 grid from random periodic 3D particles, against the particle-density pipeline in the same run."""
import numpy as np
from numba import get_num_threads

from ..estimators.dtfe import dtfe_density
from ..estimators.grids import dtfe_grid
from ..mesh.tessellation import delaunay
from ..timing import StageTimer

_FIELDS = ("density", "velocity", "velocity_gradient")


def bench_grid(n=64000, ngrid=128, seed=0, samples=0):
    """Wall times of ``dtfe_density`` and of ``dtfe_grid`` (density + velocity + gradients) at n random
    periodic points in the unit cube, end to end and split into the tessellation and the grid stage (point
    location walks, Eq. 5 values, simplex gradients);
    ``samples`` > 0 also times cell averages with that many samples per cell."""
    rng = np.random.default_rng(seed)
    x = rng.random((n, 3))
    m = np.full(n, 1.0 / n)
    v = rng.standard_normal((n, 3))
    warm = rng.random((400, 3))
    dtfe_grid(warm, 1.0 / 400, 1.0, 4, velocities=rng.standard_normal((400, 3)), fields=_FIELDS,
              average=True, samples=1)  # compile the numba kernels outside the timings
    t = StageTimer()
    rho = t("dtfe_density: particle densities", dtfe_density, x, m, 1.0)
    grid = t(f"dtfe_grid {ngrid}^3, end to end", dtfe_grid, x, m, 1.0, ngrid,
             velocities=v, fields=_FIELDS)
    tess = t("  triangulation", delaunay, x, 1.0)
    t("  point-location mesh", tess.location_mesh)
    rho_t = t("  densities from W_i", dtfe_density, x, m, 1.0, tess=tess)
    grid_t = t("  grid stage", dtfe_grid, x, m, 1.0, ngrid, velocities=v,
               fields=_FIELDS, tess=tess, density=rho_t)
    if samples:
        t(f"  grid stage, {samples}-sample averages", dtfe_grid, x, m, 1.0, ngrid, velocities=v,
          fields=_FIELDS, tess=tess, density=rho_t, average=True, samples=samples)
    s = t.stages
    end_to_end = s[f"dtfe_grid {ngrid}^3, end to end"]
    particle = s["dtfe_density: particle densities"]
    return {"n": n, "ngrid": ngrid, "stages": dict(s), "summary": {
        "numba threads": get_num_threads(),
        "grid end to end / particle densities": round(end_to_end / particle, 2),
        "grid points per second (grid stage)": round(ngrid**3 / s["  grid stage"]),
        "grid equal with a given tessellation": bool(all(np.array_equal(grid[k], grid_t[k]) for k in grid)),
        "particle densities equal": bool(np.array_equal(rho, rho_t)),
        "grid mean density (box mean 1)": float(np.mean(grid["density"])),
        "NaN cells": int(np.isnan(grid["density"]).sum())}}
