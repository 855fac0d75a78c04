"""Fields of a snapshot on a regular grid (``dtfehydro grid``; docs/grids.md): DTFE (Cautun & van de Weygaert
2011) or one of the comparison methods, written with units and geometry (:mod:`dtfehydro.io.grid_file`) and
optionally drawn as slices (:mod:`dtfehydro.analysis.grid_figures`)."""
import os

import numpy as np

from ..estimators.assignment import assign_grid, sph_grid
from ..estimators.grids import DEFAULT_SAMPLES, FIELDS, GRADIENT_FIELDS, dtfe_grid, grid_geometry
from ..io.grid_file import write_grid
from ..io.snapshot import EXTRA_SCALINGS, read_snapshot

__all__ = ["METHODS", "SCALINGS", "grid_fields", "grid_snapshot"]

#: Gridding methods: DTFE and the comparison methods.
METHODS = ("dtfe", "sph", "cic", "tsc", "ngp")
#: (length, mass, velocity) exponents of the unit of each field (the density in 2D: length^-2).
SCALINGS = {"density": (-3, 1, 0), "velocity": (0, 0, 1), **{name: (-1, 0, 1) for name in GRADIENT_FIELDS}}
DESCRIPTIONS = {
    "density": "mass density",
    "velocity": "velocity (last axis: x, y, z component)",
    "velocity_gradient": "velocity gradient tensor, [..., i, j] = d v_i / d x_j",
    "divergence": "velocity divergence d v_i / d x_i",
    "vorticity": "vorticity curl v (3D: last axis x, y, z component; 2D: d v_y/d x - d v_x/d y)",
    "shear": "traceless symmetric shear tensor (d_j v_i + d_i v_j)/2 - delta_ij div v / D",
}


def _scalar_of(snap, name):
    """(per-particle values, unit exponents) of a snapshot array named like its /PartType0 dataset."""
    if name == "InternalEnergy":
        return snap.internal_energy, (0, 0, 2)
    arr = snap.extra.get(name)
    if arr is None or np.shape(arr) != (len(snap),):
        have = ["InternalEnergy"] + [k for k, v in snap.extra.items() if np.shape(v) == (len(snap),)]
        raise ValueError(f"no per-particle scalar {name!r} in the snapshot; it has {', '.join(have)}")
    scaling = EXTRA_SCALINGS.get(name) or next((s for k, s in EXTRA_SCALINGS.items() if name.endswith(k)), (0, 0, 0))
    return np.asarray(arr, dtype=np.float64), scaling


def grid_fields(snap, n, fields=("density",), method="dtfe", *, region=None, average=False,
                samples=DEFAULT_SAMPLES, seed=0, scalars=()):
    """(fields {name: array}, geometry, unit exponents {name: scaling}) of a snapshot on a grid.

    ``method``: one of :data:`METHODS`; the comparison methods grid ``density`` and ``velocity`` (and
    scalars) only, and only DTFE averages over cells. ``scalars``: names of per-particle arrays of the snapshot.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    fields = tuple(fields)
    unknown = [f for f in fields if f not in FIELDS]
    if unknown:
        raise ValueError(f"unknown field(s) {', '.join(map(repr, unknown))}; choose from {', '.join(FIELDS)}")
    if method != "dtfe" and set(fields) - {"density", "velocity"}:
        raise ValueError(f"method {method} grids density and velocity only; "
                         f"{', '.join(f for f in fields if f not in ('density', 'velocity'))} need --method dtfe")
    if method != "dtfe" and average:
        raise ValueError(f"cell averaging (--average) is for the DTFE method; {method} is a cell estimate already")
    geom = grid_geometry(snap.dim, n, snap.box, region, snap.positions)
    scal, scalings = {}, {}
    for name in scalars:
        scal[name], scalings[name] = _scalar_of(snap, name)
    common = dict(velocities=snap.velocities, scalars=scal, region=region, fields=fields)
    x, m, box = snap.positions, snap.masses, snap.box
    if method == "dtfe":
        out = dtfe_grid(x, m, box, geom.dims, average=average, samples=samples, seed=seed, **common)
    elif method == "sph":
        out = sph_grid(x, m, box, geom.dims, **common)
    else:
        out = assign_grid(x, m, box, geom.dims, scheme=method, **common)
    units = {k: SCALINGS[k] for k in out if k in SCALINGS}
    if "density" in units:
        units["density"] = (-snap.dim, 1, 0)  # mass per area in 2D
    return out, geom, {**units, **scalings}


def grid_snapshot(snapshot, out=None, n=64, fields=("density",), method="dtfe", *, region=None, average=False,
                  samples=DEFAULT_SAMPLES, seed=0, scalars=(), png=False, slice_axis=2, slice_index=None):
    """Grid a snapshot file, write ``out`` (default SNAPSHOT_grid.hdf5) and, with ``png``, slice pictures
    next to it. Returns a summary: the file, geometry, per-field statistics and the pictures."""
    snap = read_snapshot(snapshot)
    out = out or os.path.splitext(os.fspath(snapshot))[0] + "_grid.hdf5"
    grids, geom, scalings = grid_fields(snap, n, fields, method, region=region, average=average, samples=samples,
                                        seed=seed, scalars=scalars)
    attrs = {"Method": method, "GridPoints": "cell averages" if average else "cell centres",
             "Samples": np.int64(samples if average else 0), "Seed": np.int64(seed if average else -1),
             "Time": np.float64(snap.time), "Source": os.path.abspath(os.fspath(snapshot))}
    write_grid(out, grids, scalings, geom.left, geom.right, geom.dims, snap.units, periodic=snap.periodic,
               box=snap.box, attrs=attrs, descriptions=DESCRIPTIONS)
    pictures = []
    if png:
        from .grid_figures import plot_grid_slices

        pictures = plot_grid_slices(grids, geom, scalings, snap.units, os.path.splitext(out)[0], axis=slice_axis,
                                    index=slice_index, title=f"{os.path.basename(os.fspath(snapshot))}, {method}"
                                    + (f", cell averages of {samples} samples" if average else ""))
    stats = {}
    for name, a in grids.items():
        finite = a[np.isfinite(a)]
        stats[name] = {"shape": list(a.shape), "nan cells": int(np.isnan(a).reshape(geom.dims + (-1,)).any(-1).sum()),
                       "min": float(finite.min()) if finite.size else None,
                       "mean": float(finite.mean()) if finite.size else None,
                       "max": float(finite.max()) if finite.size else None}
    return {"file": out, "dims": list(geom.dims), "left": geom.left.tolist(), "right": geom.right.tolist(),
            "method": method, "average": bool(average), "fields": stats, "pictures": pictures}
