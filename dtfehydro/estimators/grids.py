"""DTFE fields on regular grids, as the public DTFE code computes them (Cautun & van de Weygaert 2011,
arXiv:1105.0370; docs/grids.md).

Inside each Delaunay simplex every field is the linear interpolation of its vertex values (paper Eq. 5),
so its gradient is constant there and exact for linear fields:

* :func:`grid_geometry`: the cells of a region (default the periodic box, or the particles' bounding box);
* :func:`dtfe_grid`: density, velocity, the velocity gradient and from it divergence, vorticity and shear,
  and named scalars, at the cell centres or averaged over each cell by Monte Carlo sampling;
* :func:`velocity_derivatives`: divergence, vorticity and shear of a velocity gradient tensor.
"""
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..mesh.simplices import simplex_gradients
from ..mesh.tessellation import delaunay
from ..validation import check_field, check_particles
from .dtfe import PointLocator, dtfe_density

#: Fields of :func:`dtfe_grid`.
FIELDS = ("density", "velocity", "velocity_gradient", "divergence", "vorticity", "shear")
#: The fields computed from the velocity gradient.
GRADIENT_FIELDS = ("velocity_gradient", "divergence", "vorticity", "shear")
#: Monte Carlo samples per cell when averaging (the C++ code's default for averaging in grid cells).
DEFAULT_SAMPLES = 20


@dataclass(frozen=True)
class GridGeometry:
    """A regular grid of ``dims`` cells over [left, right); fields are indexed [i, j, k] along x, y, z."""

    left: np.ndarray
    right: np.ndarray
    dims: tuple

    @property
    def cell(self):
        """Cell sides (D,)."""
        return (self.right - self.left) / np.asarray(self.dims)

    def points(self):
        """Cell centres (P, D), in C order of the cell indices."""
        axes = [self.left[k] + (np.arange(n) + 0.5) * self.cell[k] for k, n in enumerate(self.dims)]
        return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)


def grid_geometry(dim, n, box=None, region=None, positions=None):
    """The grid of ``n`` cells per axis (an int or one per axis) over ``region``.

    ``region``: (x0, x1, y0, y1[, z0, z1]) or a (D, 2) array; default the periodic box, or for an open
    set the bounding box of ``positions``. In a periodic box the region must lie inside [0, box].
    """
    dims = np.broadcast_to(np.asarray(n), (dim,)) if np.ndim(n) == 0 else np.asarray(n)
    if dims.shape != (dim,) or not np.issubdtype(dims.dtype, np.integer) or np.any(dims < 1):
        raise ValueError(f"grid size n must be an integer >= 1 or {dim} of them, got {np.asarray(n).tolist()}")
    if region is None:
        if box is None:
            if positions is None:
                raise ValueError("an open set needs a region (or the positions to bound)")
            lo, hi = positions.min(axis=0), positions.max(axis=0)
        else:
            lo, hi = np.zeros(dim), np.asarray(box, dtype=np.float64)
    else:
        r = np.asarray(region, dtype=np.float64).reshape(-1)
        if r.size != 2 * dim or not np.all(np.isfinite(r)):
            raise ValueError(f"region needs {2 * dim} finite numbers x0 x1 y0 y1{' z0 z1' if dim == 3 else ''}, "
                             f"got {np.asarray(region).tolist()}")
        lo, hi = r[0::2].copy(), r[1::2].copy()
    if np.any(hi <= lo):
        raise ValueError(f"region is empty: right edges {hi.tolist()} must exceed left edges {lo.tolist()}")
    if box is not None and (np.any(lo < 0.0) or np.any(hi > box)):
        raise ValueError(f"region [{lo.tolist()}, {hi.tolist()}] lies outside the periodic box [0, {list(box)}]")
    return GridGeometry(lo.astype(np.float64), hi.astype(np.float64), tuple(int(k) for k in dims))


def check_fields(fields, allowed, have_velocities):
    """The requested fields as a tuple, each known and, for velocity fields, with velocities given."""
    fields = (fields,) if isinstance(fields, str) else tuple(fields)
    unknown = [f for f in fields if f not in allowed]
    if unknown:
        raise ValueError(f"unknown field(s) {', '.join(map(repr, unknown))}; choose from {', '.join(allowed)}")
    if not have_velocities and any(f != "density" for f in fields):
        raise ValueError(f"fields {', '.join(f for f in fields if f != 'density')} need velocities")
    return fields


def check_scalars(scalars, n, reserved=FIELDS):
    """Named per-particle scalars {name: (N,) float64}."""
    out = {}
    for name, val in (scalars or {}).items():
        if not isinstance(name, str) or not name or name in reserved:
            raise ValueError(f"scalar name {name!r} must be a non-empty string other than {', '.join(reserved)}")
        v = check_field(val, n, f"scalar {name!r}")
        if v.shape != (n,):
            raise ValueError(f"scalar {name!r} must have shape ({n},), got {v.shape}")
        out[name] = v
    return out


def check_velocities(velocities, n, dim):
    """Velocities (N, D) float64."""
    v = check_field(velocities, n, "velocities")
    if v.shape != (n, dim):
        raise ValueError(f"velocities must have shape ({n}, {dim}) to match the positions, got {v.shape}")
    return v


def velocity_derivatives(grad, which=("divergence", "vorticity", "shear")):
    """Divergence θ = tr G, vorticity (curl v: 3 components in 3D, ∂v_y/∂x − ∂v_x/∂y in 2D) and the
    traceless symmetric shear σ_ij = ½(∂_j v_i + ∂_i v_j) − δ_ij θ/D of gradients
    G[..., i, j] = ∂v_i/∂x_j; ``which`` of them, as a dict."""
    d = grad.shape[-1]
    out = {}
    theta = np.trace(grad, axis1=-2, axis2=-1)
    if "divergence" in which:
        out["divergence"] = theta
    if "vorticity" in which and d == 3:
        out["vorticity"] = np.stack([grad[..., 2, 1] - grad[..., 1, 2], grad[..., 0, 2] - grad[..., 2, 0],
                                     grad[..., 1, 0] - grad[..., 0, 1]], axis=-1)
    elif "vorticity" in which:
        out["vorticity"] = grad[..., 1, 0] - grad[..., 0, 1]
    if "shear" in which:
        out["shear"] = 0.5 * (grad + np.swapaxes(grad, -1, -2)) - np.eye(d) * (theta / d)[..., None, None]
    return out


@njit(cache=True, parallel=True)
def _accumulate(simplex, bary, mesh, values, sgrad, vsum, gsum, count, first):
    """Add (``first``: store) the Eq. 5 interpolants of ``values`` (at the mesh points, (P_mesh, C)) and the
    simplex gradients ``sgrad`` (M, G, D) at the located points to the per-point sums; count the points
    inside the hull."""
    npts, k = bary.shape
    nc = values.shape[1]
    for p in prange(npts):
        s = simplex[p]
        if first:
            count[p] = 0
            if s < 0:
                vsum[p] = 0.0
                gsum[p] = 0.0
        if s < 0:
            continue
        count[p] += 1
        for c in range(nc):
            acc = 0.0
            for a in range(k):
                acc += bary[p, a] * values[mesh[s, a], c]
            vsum[p, c] = acc if first else vsum[p, c] + acc
        for g in range(sgrad.shape[1]):
            for j in range(sgrad.shape[2]):
                gsum[p, g, j] = sgrad[s, g, j] if first else gsum[p, g, j] + sgrad[s, g, j]


@njit(cache=True, parallel=True)
def _finish(vsum, gsum, count):
    """In place: the sums become means over the samples inside the hull, NaN where there was none."""
    for p in prange(count.shape[0]):
        if count[p] == 1:
            continue
        q = np.nan if count[p] == 0 else float(count[p])
        for c in range(vsum.shape[1]):
            vsum[p, c] = np.nan if count[p] == 0 else vsum[p, c] / q
        for g in range(gsum.shape[1]):
            for j in range(gsum.shape[2]):
                gsum[p, g, j] = np.nan if count[p] == 0 else gsum[p, g, j] / q


class _Sampler:
    """Evaluates the interpolated values and velocity gradients at points, summed over repeated calls."""

    def __init__(self, tess, values, grad_columns, npts):
        self.loc = PointLocator(tess)
        self.values = np.ascontiguousarray(values[self.loc.orig])  # at the mesh points (ghosts: their particle)
        d = tess.dim
        if grad_columns is None:
            self.sgrad = np.zeros((1, 0, d))
        else:
            self.sgrad = simplex_gradients(self.loc.points, self.loc.mesh,
                                           np.ascontiguousarray(self.values[:, grad_columns]))
        self.vsum = np.empty((npts, self.values.shape[1]))
        self.gsum = np.empty((npts, self.sgrad.shape[1], d))
        self.count = np.zeros(npts, dtype=np.int64)
        self.calls = 0

    def add(self, points, start):
        simplex, bary = self.loc(points, start)
        _accumulate(simplex, bary, self.loc.mesh, self.values, self.sgrad, self.vsum, self.gsum, self.count,
                    self.calls == 0)
        self.calls += 1

    def means(self):
        """(values (P, C), gradients (P, G, D)): the means over the samples inside the hull, NaN if none."""
        _finish(self.vsum, self.gsum, self.count)
        return self.vsum, self.gsum


def _centre_starts(loc, geom, spacing):
    """Walk starts for the cell centres: the simplex of a parent centre about one particle spacing away
    (located from a k-d tree start), or the parent's k-d tree start if it is outside the hull."""
    centres = geom.points()
    step = np.maximum(1, np.floor(spacing / geom.cell)).astype(np.int64)
    if np.all(step == 1):
        return centres, loc.starts(centres)
    parent = [np.arange(n) // c for n, c in zip(geom.dims, step)]  # the parent of each cell, per axis
    top = [np.minimum(np.arange(k[-1] + 1) * c + c // 2, n - 1) for k, n, c in zip(parent, geom.dims, step)]
    flat = np.ravel_multi_index(np.meshgrid(*top, indexing="ij"), geom.dims).ravel()
    near = loc.starts(centres[flat])
    found, _ = loc(centres[flat], near)
    start = np.where(found >= 0, found, near).reshape([len(t) for t in top])
    return centres, start[np.ix_(*parent)].ravel()


def _sample(sampler, geom, box, spacing, average, samples, seed):
    """Cell-centre values, or the mean over ``samples`` uniform random points per cell (seeded)."""
    if average and int(samples) < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")
    centres, starts = _centre_starts(sampler.loc, geom, spacing)
    if not average:
        sampler.add(centres, starts)
        return sampler.means()
    found, _ = sampler.loc(centres, starts)  # each cell's samples start their walks in its centre's simplex
    starts = np.where(found >= 0, found, starts)
    rng = np.random.default_rng(seed)
    for _ in range(int(samples)):
        pts = centres + (rng.random(centres.shape) - 0.5) * geom.cell
        if box is not None:
            pts = np.mod(pts, box)
        sampler.add(pts, starts)
    return sampler.means()


def dtfe_grid(positions, masses, box=None, n=64, *, velocities=None, scalars=None, region=None,
              fields=("density",), average=False, samples=DEFAULT_SAMPLES, seed=0, tess=None, density=None):
    """DTFE fields on a regular grid: the Eq. 5 interpolation inside the Delaunay simplices (Cautun & van de
    Weygaert 2011), at the cell centres or averaged over each cell.

    Parameters
    ----------
    positions : array_like (N, D)
        Particle positions, D = 2 or 3.
    masses : array_like (N,) or float
        Particle masses.
    box : float or array_like (D,), optional
        Periodic box side(s); None for an open set (points outside the convex hull get NaN).
    n : int or sequence of D ints
        Cells per axis.
    velocities : array_like (N, D), optional
        Needed for every field but the density.
    scalars : dict, optional
        name -> per-particle values (N,), interpolated linearly; returned under their names.
    region : sequence of 2D floats, optional
        (x0, x1, y0, y1[, z0, z1]): the gridded region (default the box, or the particles' bounding box).
    fields : sequence of str
        Any of :data:`FIELDS`: ``density`` (D+1) m_i / W_i interpolated; ``velocity`` (..., D);
        ``velocity_gradient`` (..., D, D) with [i, j] = ∂v_i/∂x_j; ``divergence``; ``vorticity`` curl v
        (..., 3) in 3D, ∂v_y/∂x − ∂v_x/∂y in 2D; ``shear`` the traceless symmetric tensor
        σ_ij = ½(∂_j v_i + ∂_i v_j) − δ_ij θ/D (..., D, D).
    average : bool
        Average every field over each cell with ``samples`` uniform random points per cell drawn from
        ``np.random.default_rng(seed)`` (deterministic; samples outside the hull are left out, NaN if all are).
    samples, seed : int
        Monte Carlo points per cell and the seed, for ``average``.
    tess, density : optional
        The tessellation and the DTFE densities at the particles (any per-particle field to grid), if known.

    Returns
    -------
    dict
        name -> array of shape ``dims`` (+ component axes), float64.
    """
    x, m, b = check_particles(positions, masses, box)
    npart, d = x.shape
    if d not in (2, 3):
        raise ValueError(f"grids need 2D or 3D particles, got {d}D")
    geom = grid_geometry(d, n, b, region, x)
    fields = check_fields(fields, FIELDS, velocities is not None)
    scal = check_scalars(scalars, npart)
    if tess is None:
        tess = delaunay(x, b, check=False)
    columns = []
    if "density" in fields:
        columns.append(dtfe_density(x, m, b, tess=tess) if density is None
                       else check_field(density, npart, "density"))
    velocity_at = len(columns)
    if any(f != "density" for f in fields):
        columns.extend(check_velocities(velocities, npart, d).T)
    scalars_at = len(columns)
    columns.extend(scal.values())
    values = np.stack(columns, axis=1) if columns else np.zeros((npart, 0))
    need_grad = any(f in GRADIENT_FIELDS for f in fields)
    grad_cols = np.arange(velocity_at, velocity_at + d) if need_grad else None
    sampler = _Sampler(tess, values, grad_cols, int(np.prod(geom.dims)))
    volume = np.prod(b) if b is not None else np.prod(np.ptp(x, axis=0))
    vals, grads = _sample(sampler, geom, b, (volume / npart) ** (1.0 / d), average, samples, seed)
    return _assemble(fields, scal, vals, grads, geom.dims, velocity_at, scalars_at)


def _assemble(fields, scalars, vals, grads, dims, velocity_at, scalars_at):
    """The named fields from the interpolated columns (P, C) and the velocity gradients (P, D, D)."""
    d = len(dims)
    out = {}
    if "density" in fields:
        out["density"] = vals[:, 0].reshape(dims)
    if "velocity" in fields:
        out["velocity"] = vals[:, velocity_at:velocity_at + d].reshape(dims + (d,))
    if grads.shape[1]:
        g = grads.reshape(dims + (d, d))
        derived = velocity_derivatives(g, fields)
        for name in fields:
            if name == "velocity_gradient":
                out[name] = g
            elif name in derived:
                out[name] = derived[name]
    for k, name in enumerate(scalars):
        out[name] = vals[:, scalars_at + k].reshape(dims)
    return out
