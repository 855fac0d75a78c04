"""The comparison methods of the DTFE grids (Cautun & van de Weygaert 2011 compare DTFE with them;
docs/grids.md): NGP, CIC and TSC mass assignment and SPH kernel interpolation on the same grids.

* :func:`assign_grid`: mass per cell with the NGP, CIC or TSC shape (Hockney & Eastwood 1981) divided by
  the cell volume, and the mass-weighted velocity and scalars; periodic boxes wrap the clouds, so the
  assigned mass equals the total mass to round-off.
* :func:`sph_grid`: the SPH density sum_j m_j W(x - x_j, h_j) at the cell centres (HK89 smoothing lengths,
  :mod:`dtfehydro.estimators.sph`), the mass-weighted velocity and the SPH interpolants of scalars.

Each cell gathers from the particles binned around it, in a fixed order: the result does not depend on the
number of threads.
"""
import math

import numpy as np
from numba import njit, prange

from ..validation import check_particles
from .grids import check_fields, check_scalars, check_velocities, grid_geometry
from .sph import sph_density, sph_field

#: Mass-assignment schemes: (name, cells a particle reaches on each side of its bin).
SCHEMES = {"ngp": (0, 0), "cic": (-1, 0), "tsc": (-1, 1)}
#: Fields the comparison methods provide.
FIELDS = ("density", "velocity")
_KIND = {"ngp": 0, "cic": 1, "tsc": 2}


@njit(cache=True, inline="always")
def _shape(kind, d):
    """The 1D assignment weight of a particle at distance d (in cells) from a cell centre."""
    a = abs(d)
    if kind == 0:
        return 1.0 if -0.5 <= d < 0.5 else 0.0
    if kind == 1:
        return 1.0 - a if a < 1.0 else 0.0
    if a < 0.5:
        return 0.75 - a * a
    return 0.5 * (1.5 - a) ** 2 if a < 1.5 else 0.0


@njit(cache=True, inline="always")
def _weight(kind, u, i, n, wrap, flat):
    """Weight of a particle at cell coordinate u for cell i along one axis (all periodic images if wrap)."""
    if flat:
        return 1.0
    d = u - i
    if not wrap:
        return _shape(kind, d)
    d -= n * math.floor(d / n + 0.5)
    w = 0.0
    for q in range(-2, 3):
        w += _shape(kind, d + q * n)
    return w


@njit(cache=True, parallel=True)
def _gather(u, weights, order, start, bins, nbin, ncell, wrap, flat, kind, out):
    """out[cell, c] = sum over the particles binned next to the cell of W(u - cell) weights[p, c]."""
    n0, n1, n2 = ncell[0], ncell[1], ncell[2]
    nc = weights.shape[1]
    for cell in prange(n0 * n1 * n2):
        i0 = cell // (n1 * n2)
        i1 = (cell // n2) % n1
        i2 = cell % n2
        for a0 in range(bins.shape[2]):
            b0 = bins[0, i0, a0]
            if b0 < 0:
                continue
            for a1 in range(bins.shape[2]):
                b1 = bins[1, i1, a1]
                if b1 < 0:
                    continue
                for a2 in range(bins.shape[2]):
                    b2 = bins[2, i2, a2]
                    if b2 < 0:
                        continue
                    key = (b0 * nbin[1] + b1) * nbin[2] + b2
                    for q in range(start[key], start[key + 1]):
                        p = order[q]
                        w = (_weight(kind, u[p, 0], i0, n0, wrap[0], flat[0])
                             * _weight(kind, u[p, 1], i1, n1, wrap[1], flat[1])
                             * _weight(kind, u[p, 2], i2, n2, wrap[2], flat[2]))
                        if w != 0.0:
                            for c in range(nc):
                                out[cell, c] += w * weights[p, c]


def _axis_bins(n, wrap, reach):
    """(bins (n, 3) of the particle bins each cell gathers from, -1 padded; number of bins on the axis)."""
    lo, hi = reach
    table = np.full((n, 3), -1, dtype=np.int64)
    width = hi - lo + 1
    if wrap and n <= width:  # every bin is next to every cell: gather from each once
        table[:, :n] = np.arange(n)
    elif wrap:
        table[:, :width] = np.mod(np.arange(n)[:, None] + np.arange(lo, hi + 1), n)
    else:  # bins -1 .. n (particles up to one cell outside the region) are stored as 0 .. n + 1
        table[:, :width] = np.arange(n)[:, None] + np.arange(lo, hi + 1) + 1
    return table, (n if wrap else n + 2)


def _cell_coordinates(x, weights, box, geom):
    """Particle coordinates in cells (cell centres at integers) with the weights of each; the periodic
    axes that the region spans wrap, along the other periodic axes the images within reach are added."""
    d = x.shape[1]
    wrap = np.zeros(d, dtype=np.bool_) if box is None else (geom.left == 0.0) & (geom.right == box)
    for k in range(d):
        if box is not None and not wrap[k]:
            shifts = np.array([-1.0, 0.0, 1.0]) * box[k]
            x = np.concatenate([x + np.eye(d)[k] * s for s in shifts])
            weights = np.concatenate([weights] * 3)
            near = (x[:, k] > geom.left[k] - 2.0 * geom.cell[k]) & (x[:, k] < geom.right[k] + 2.0 * geom.cell[k])
            x, weights = x[near], weights[near]
    u = (x - geom.left) / geom.cell - 0.5
    return np.where(wrap, np.mod(u, geom.dims), u), weights, wrap


def _assign(x, box, geom, scheme, weights):
    """sum over particles of the scheme's cell weights times ``weights`` (N, C), per cell (P, C)."""
    lo, hi = SCHEMES[scheme]
    u, weights, wrap = _cell_coordinates(x, weights, box, geom)
    d = x.shape[1]
    npart = len(u)
    u3, ncell, wrap3, flat = np.zeros((npart, 3)), np.ones(3, dtype=np.int64), np.zeros(3, bool), np.ones(3, bool)
    u3[:, :d], ncell[:d], wrap3[:d], flat[:d] = u, geom.dims, wrap, False
    bins = np.full((3, int(ncell.max()), 3), -1, dtype=np.int64)
    nbin = np.ones(3, dtype=np.int64)
    key = np.zeros(npart, dtype=np.int64)
    keep = np.ones(npart, dtype=bool)
    for k in range(3):
        if flat[k]:
            bins[k, 0, 0] = 0
            continue
        table, nbin[k] = _axis_bins(int(ncell[k]), bool(wrap3[k]), (lo, hi))
        bins[k, :ncell[k]] = table
        b = np.floor(u3[:, k] + (0.0 if scheme == "cic" else 0.5)).astype(np.int64)
        b = np.mod(b, ncell[k]) if wrap3[k] else b + 1
        keep &= (b >= 0) & (b < nbin[k])
        key = key * nbin[k] + np.clip(b, 0, nbin[k] - 1)
    key = np.where(keep, key, -1)
    order = np.argsort(key, kind="stable")
    order = order[key[order] >= 0]
    start = np.zeros(int(np.prod(nbin)) + 1, dtype=np.int64)
    np.cumsum(np.bincount(key[order], minlength=start.size - 1), out=start[1:])
    out = np.zeros((int(np.prod(ncell)), weights.shape[1]))
    _gather(u3, np.ascontiguousarray(weights), order, start, bins, nbin, ncell, wrap3, flat, _KIND[scheme], out)
    return out


def assign_grid(positions, masses, box=None, n=64, *, velocities=None, scalars=None, region=None,
                fields=("density",), scheme="cic"):
    """Density (assigned mass / cell volume), mass-weighted velocity and scalars on a grid.

    Parameters
    ----------
    positions, masses, box, n, velocities, region, fields
        As for :func:`~dtfehydro.estimators.grids.dtfe_grid` (fields: ``density``, ``velocity``).
    scalars : dict, optional
        name -> per-particle values, assigned mass-weighted like the velocity.
    scheme : str
        ``ngp``, ``cic`` or ``tsc``.

    Returns
    -------
    dict
        name -> array of shape ``dims`` (velocity: + (D,)); cells without mass get NaN velocity and scalars.
    """
    if scheme not in SCHEMES:
        raise ValueError(f"unknown assignment scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
    x, m, b = check_particles(positions, masses, box, duplicates=False)
    npart, d = x.shape
    geom = grid_geometry(d, n, b, region, x)
    fields = check_fields(fields, FIELDS, velocities is not None)
    scal = check_scalars(scalars, npart)
    cols = [m]
    if "velocity" in fields:
        cols.extend(m * check_velocities(velocities, npart, d).T)
    cols.extend(m * v for v in scal.values())
    sums = _assign(x, b, geom, scheme, np.stack(cols, axis=1))
    mass = sums[:, 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        means = np.where(mass[:, None] > 0, sums[:, 1:] / mass[:, None], np.nan)
    return _named(fields, scal, mass / float(np.prod(geom.cell)), means, geom.dims)


def _named(fields, scalars, density, means, dims):
    """The result dict of the comparison methods from the density and the mean columns (velocity, scalars)."""
    d = len(dims)
    out = {"density": density.reshape(dims)} if "density" in fields else {}
    k = 0
    if "velocity" in fields:
        out["velocity"] = means[:, :d].reshape(dims + (d,))
        k = d
    for j, name in enumerate(scalars):
        out[name] = means[:, k + j].reshape(dims)
    return out


def sph_grid(positions, masses, box=None, n=64, *, velocities=None, scalars=None, region=None,
             fields=("density",), n_neighbours=None):
    """SPH fields at the cell centres: density sum_j m_j W(x - x_j, h_j), the mass-weighted velocity
    sum_j m_j v_j W / sum_j m_j W, and the SPH interpolants sum_j (m_j/rho_j) A_j W of scalars.

    Parameters as for :func:`assign_grid`; ``n_neighbours`` sets h (default 40/14 in 3D/2D). Points that no
    kernel reaches get density 0 and NaN velocity.
    """
    x, m, b = check_particles(positions, masses, box)
    npart, d = x.shape
    geom = grid_geometry(d, n, b, region, x)
    fields = check_fields(fields, FIELDS, velocities is not None)
    scal = check_scalars(scalars, npart)
    rho, h = sph_density(x, m, b, n_neighbours=n_neighbours)
    pts = geom.points()
    dens = sph_field(x, m, rho, h, pts, b)
    cols = []
    if "velocity" in fields:
        v = check_velocities(velocities, npart, d)
        with np.errstate(invalid="ignore", divide="ignore"):
            cols.extend(sph_field(x, m, rho, h, pts, b, quantity=v[:, k] * rho) / dens for k in range(d))
    cols.extend(sph_field(x, m, rho, h, pts, b, quantity=a) for a in scal.values())
    means = np.stack(cols, axis=1) if cols else np.zeros((len(pts), 0))
    return _named(fields, scal, dens, means, geom.dims)
