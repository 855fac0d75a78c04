"""SPH density estimates: adaptive smoothing lengths and the Hernquist & Katz (1989) density.

This is the SPH comparison mode of Pelupessy, Schaap & van de Weygaert (2003, A&A 403, 389):
the density is paper Eq. 2, the HK89 symmetrised sum (docs/sph.md §2)::

    rho_i = sum_j m_j * 0.5 * [ W(r_ij, h_i) + W(r_ij, h_j) ]        (self term j = i included)

with the M4 kernel of :mod:`dtfehydro.estimators.kernels` in the Monaghan convention (support radius 2h) and
h_i set so that a fixed number of particles (counting i itself) lies inside 2 h_i.

Periodic boxes use the minimum-image convention; every pair is counted once, at its minimum-image distance.
The neighbour lists come from the cell-list search of :mod:`~dtfehydro.estimators.neighbours`, which
returns exactly the lists and distances of a ``scipy.spatial.cKDTree(boxsize=...)`` k-NN query.
:func:`sph_gather_density` is the gather (non-symmetrised) density in pynbody's convention.
"""

import math

import numpy as np
from numba import njit, prange
from scipy.spatial import cKDTree

from ..validation import check_particles
from .kernels import m4_w, neighbour_number
from .neighbours import knn

__all__ = ["smoothing_lengths", "sph_density", "hk89_density", "hk89_sums", "sph_gather_density", "sph_field"]


# --------------------------------------------------------------------------------------------
# input handling
# --------------------------------------------------------------------------------------------
def _n_neighbours(n_neighbours, dim, npart):
    """:func:`~dtfehydro.estimators.kernels.neighbour_number`, checked against the particle count."""
    n = neighbour_number(dim, n_neighbours)
    if npart < n + 1:
        raise ValueError(
            f"need at least n_neighbours + 1 = {n + 1} particles to set h, got {npart}")
    return n


def _knn_smoothing(pos, box, n):
    """k-NN query with k = n + 1 (:func:`~dtfehydro.estimators.neighbours.knn`, the same lists and distances as
    a cKDTree query); returns h, distances and indices of the n inner neighbours."""
    dist, idx = knn(pos, box, n + 1)
    # column 0 is the particle itself (distance 0); columns n-1 and n are the n-th and (n+1)-th.
    support = 0.5 * (dist[:, n - 1] + dist[:, n])
    _check_support(support, box)
    return 0.5 * support, dist[:, :n], idx[:, :n]


# --------------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------------
def smoothing_lengths(positions, box=None, n_neighbours=None):
    """Smoothing lengths h_i (Monaghan h, support 2h) with exactly N_s particles inside 2 h_i.

    N_s = ``n_neighbours`` (default :data:`~dtfehydro.estimators.kernels.DEFAULT_NEIGHBOURS`) counts
    particle i itself.
    2 h_i is the midpoint between the distances to the N_s-th and (N_s+1)-th nearest particle
    (self = 1st), from a single k-NN query (:func:`~dtfehydro.estimators.neighbours.knn`: the lists and
    distances of a ``cKDTree`` query, ``boxsize=box`` for periodic boxes).

    This is the fixed point of the HK89 / TreeSPH update h <- h/2 [1 + (N_s/N_i)^(1/D)], N_i the
    count inside 2h: the iteration stops exactly when N_i = N_s, i.e. for any 2h in
    (d_{N_s}, d_{N_s+1}]; we take the midpoint of that interval, reached in one query.  The count
    is exact whenever d_{N_s} < d_{N_s+1} (always, for generic positions; on a perfect lattice a
    tie puts the tied shell exactly at r = 2h, where W = 0).

    ``box``: None (open) or the periodic box, scalar or length-D; positions must lie in [0, box).
    Returns ``(h, tree)``: float64 array (N,) and the ``cKDTree`` built on the positions.
    """
    pos, _, box = check_particles(positions, None, box)
    n = _n_neighbours(n_neighbours, pos.shape[1], pos.shape[0])
    h, _, _ = _knn_smoothing(pos, box, n)
    return h, cKDTree(pos, boxsize=box)


def sph_density(positions, masses, box=None, n_neighbours=None):
    """Hernquist & Katz (1989) symmetrised SPH density, paper Eq. 2.

    rho_i = sum_j m_j * 0.5 [W(r_ij, h_i) + W(r_ij, h_j)], self term included, M4 kernel, h_i from
    :func:`smoothing_lengths`.  Computed exactly from the k-NN lists: for every i and every j in
    kNN(i) (= all j with r_ij < 2 h_i, i itself included) we add 0.5 m_j W(r_ij, h_i) to rho_i
    ("gather") and 0.5 m_i W(r_ij, h_i) to rho_j ("scatter").  Since W(r, h) = 0 for r >= 2h, this
    is the full symmetric sum over all pairs with r_ij < 2 max(h_i, h_j).

    Parameters
    ----------
    positions : array_like (N, D)
        Particle positions, D = 1, 2 or 3.
    masses : array_like (N,) or float
        Particle masses (a scalar is broadcast).
    box : float or array_like (D,), optional
        Periodic box side(s); None for an open set.
    n_neighbours : int, optional
        N_s, the particles inside 2 h_i counting i itself (default 40/14/5 in 3D/2D/1D; docs/sph.md §3).

    Returns
    -------
    rho : ndarray (N,)
        The densities.
    h : ndarray (N,)
        Smoothing lengths in the Monaghan convention (support 2h).
    """
    pos, m, box = check_particles(positions, masses, box)
    rho, h, _ = hk89_density(pos, m, box, _n_neighbours(n_neighbours, pos.shape[1], pos.shape[0]))
    return rho, h


def hk89_density(pos, m, box, n):
    """:func:`sph_density` on validated arrays with n neighbours; also returns the k-NN lists (N, n)
    (row i: the particles within 2 h_i, i first), which the SPH hydro scheme builds its pairs from."""
    h, dist, idx = _knn_smoothing(pos, box, n)
    return hk89_sums(dist, idx, h, m, pos.shape[1]), h, idx


def hk89_sums(dist, idx, h, m, dim):
    """HK89 densities 0.5 (sum_j m_j W(r_ij, h_i) + sum_j m_j W(r_ij, h_j)) (N,) from the k-NN lists: distances
    and indices (N, n) of the n inner neighbours of every particle (i first), h (N,), masses (N,). An index
    < 0 (a particle that a rank of a distributed run does not hold) adds to no sum."""
    on_i, on_j = pair_weights(dist, idx, h, m, m, dim)        # m_j W(r_ij, h_i) and m_i W(r_ij, h_i), (N, n)
    gather = on_i.sum(axis=1)
    flat = idx.ravel()
    held = flat >= 0
    scatter = np.bincount(flat[held], weights=on_j.ravel()[held], minlength=len(h))
    return 0.5 * (gather + scatter)


@njit(cache=True, parallel=True)
def pair_weights(dist, idx, h, m, m_row, dim):
    """m_j W(r_ij, h_i) and m_i W(r_ij, h_i) for every k-NN entry of rows i (m: masses of the indexed particles,
    m_row: of the rows; the same products as the numpy ``m4_kernel(dist, h[:, None]) * m[idx]``, bitwise),
    parallel over rows."""
    n, k = dist.shape
    on_i = np.empty((n, k))
    on_j = np.empty((n, k))
    for i in prange(n):
        for t in range(k):
            w = m4_w(dist[i, t], h[i], dim)
            on_i[i, t] = w * m[idx[i, t]]
            on_j[i, t] = w * m_row[i]
    return on_i, on_j


def sph_gather_density(positions, masses, box=None, n_neighbours=None):
    """Gather SPH density in the convention of pynbody's ``rho`` (and of Gasoline / TIPSY ``smooth``).

    h_i is half the distance to the N-th nearest particle, i itself being the first (pynbody:
    ``smooth = 0.5 sqrt(max r^2 of the N nearest)``, N = ``config['sph']['smooth-particles']``), so the
    support 2 h_i reaches exactly the N-th neighbour, and

        rho_i = sum_j m_j W(r_ij, h_i)        (j = i included, every j with r_ij < 2 h_i)

    with the M4 kernel of :mod:`~dtfehydro.estimators.kernels` (in 3D pynbody's ``CubicSplineKernel``,
    1/(pi h^3) times the same polynomial).  Not symmetrised: this is not paper Eq. 2 (:func:`sph_density`),
    whose h also differs (2h midway between the N-th and (N+1)-th distances).

    Parameters and returns as :func:`sph_density`; ``n_neighbours`` = N counts i itself.
    """
    pos, m, box = check_particles(positions, masses, box)
    npart, dim = pos.shape
    n = neighbour_number(dim, n_neighbours)
    if npart < n:
        raise ValueError(f"need at least n_neighbours = {n} particles to set h, got {npart}")
    dist, idx = knn(pos, box, n)
    support = dist[:, n - 1]
    _check_support(support, box)
    h = 0.5 * support
    return pair_weights(dist, idx, h, m, m, dim)[0].sum(axis=1), h


def _check_support(support, box):
    """The one-line errors for a kernel support 2h beyond half the periodic box or of zero length."""
    if box is not None and np.any(support > 0.5 * np.min(box)):
        raise ValueError(
            "kernel support 2h exceeds half the periodic box "
            f"(max 2h = {support.max():.4g}, min(box)/2 = {0.5 * np.min(box):.4g}); "
            "use more particles or fewer neighbours")
    if np.any(support <= 0.0):
        raise ValueError("zero smoothing length: more than n_neighbours coincident particles")


def sph_field(positions, masses, rho, h, points, box=None, *, quantity=None):
    """SPH estimate at arbitrary points x (slice maps, paper Fig. 1), scatter interpretation.

    Default: the density rho(x) = sum_j m_j W(|x - x_j|, h_j).  With ``quantity`` = A_j (N,) it
    returns the interpolant A(x) = sum_j (m_j / rho_j) A_j W(|x - x_j|, h_j) (this is where ``rho``
    is used; for the density it is only shape-checked).

    In a periodic ``box`` points are wrapped into the box and distances use the minimum image. Exact (no
    truncation beyond the kernel support); implemented as a particle loop over a cell list of the points,
    so cost ~ sum_j (number of points within 2 h_j).

    Parameters
    ----------
    positions : array_like (N, D)
        Particle positions.
    masses : array_like (N,) or float
        Particle masses.
    rho : array_like (N,)
        Densities at the particles (used for ``quantity``).
    h : array_like (N,)
        Smoothing lengths (Monaghan convention), e.g. from :func:`sph_density`.
    points : array_like (..., D)
        Where to evaluate (for D = 1 also plain coordinates of any shape).
    box : float or array_like (D,), optional
        Periodic box side(s); None for an open set.
    quantity : array_like (N,), optional
        A_j to interpolate instead of the density.

    Returns
    -------
    ndarray
        The estimate, with the leading shape of ``points``.
    """
    pos, m, box = check_particles(positions, masses, box)
    weight, h = _field_weights(m, rho, h, quantity)
    pts, out_shape = _field_points(points, pos.shape[1], box)
    if pts.shape[0] == 0:
        return np.zeros(out_shape)
    x3, p3, periodic, box3, origin, extent = _padded_to_3d(pos, pts, box)
    cs, ncell, cell_start, order = _cell_list(p3, origin, extent, h, pos.shape[1])
    out = np.zeros(p3.shape[0])
    _scatter_field(x3, weight, h, p3, pos.shape[1], periodic, box3, origin, cs, ncell,
                   cell_start, order, out)
    return out.reshape(out_shape)


def _field_weights(m, rho, h, quantity):
    """Checked (weight m_j or m_j A_j / rho_j, h) of :func:`sph_field`."""
    npart = len(m)
    h = np.asarray(h, dtype=np.float64)
    rho = np.asarray(rho, dtype=np.float64)
    if h.shape != (npart,) or not np.all(np.isfinite(h)) or not np.all(h > 0.0):
        raise ValueError(f"h must be a finite, positive array of shape ({npart},)")
    if rho.shape != (npart,) or not np.all(np.isfinite(rho)) or not np.all(rho > 0.0):
        raise ValueError(f"rho must be a finite, positive array of shape ({npart},)")
    if quantity is None:
        return m, h
    a = np.asarray(quantity, dtype=np.float64)
    if a.shape != (npart,) or not np.all(np.isfinite(a)):
        raise ValueError(f"quantity must be a finite array of shape ({npart},)")
    return m / rho * a, h


def _field_points(points, dim, box):
    """The evaluation points as (P, D), wrapped into a periodic box, and the shape of the result."""
    pts = np.asarray(points, dtype=np.float64)
    if dim == 1 and (pts.ndim == 0 or pts.shape[-1] != 1):
        pts = pts[..., None]
    if pts.ndim < 1 or pts.shape[-1] != dim:
        raise ValueError(f"points must have shape (..., {dim}), got {np.shape(points)}")
    out_shape = pts.shape[:-1]
    pts = pts.reshape(-1, dim)
    if not np.all(np.isfinite(pts)):
        raise ValueError("points contain NaN or inf")
    if box is not None and pts.shape[0]:
        pts = np.mod(pts, box)
    return pts, out_shape


def _padded_to_3d(pos, pts, box):
    """Particles and points padded to 3 dimensions (extra dims: coordinate 0, one cell, not periodic), with
    the periodic flags, box, origin and extent of the point cells."""
    npart, dim = pos.shape
    p3 = np.zeros((pts.shape[0], 3))
    p3[:, :dim] = pts
    x3 = np.zeros((npart, 3))
    x3[:, :dim] = pos
    periodic = np.zeros(3, dtype=np.bool_)
    box3 = np.ones(3)
    origin = np.zeros(3)
    extent = np.zeros(3)
    if box is not None:
        periodic[:dim] = True
        box3[:dim] = box
        extent[:dim] = box
    else:
        origin[:dim] = pts.min(axis=0)
        extent[:dim] = pts.max(axis=0) - origin[:dim]
    return x3, p3, periodic, box3, origin, extent


def _cell_list(p3, origin, extent, h, dim):
    """Cell list of the points, cell size ~ the median kernel support, at most ~4M cells: (cell sizes,
    cells per axis, start of each cell in ``order``, the points sorted by cell)."""
    target = 2.0 * float(np.median(h))
    ncell = np.ones(3, dtype=np.int64)
    ncell[:dim] = np.maximum(1, np.floor(extent[:dim] / target)).astype(np.int64)
    max_cells = 1 << 22
    while np.prod(ncell) > max_cells:
        ncell = np.maximum(1, ncell // 2)
    cs = np.where(extent > 0.0, extent / ncell, target)   # flat dims (e.g. a slice): one cell
    cidx = np.floor((p3 - origin) / cs).astype(np.int64)
    cidx = np.clip(cidx, 0, ncell - 1)
    flat = (cidx[:, 0] * ncell[1] + cidx[:, 1]) * ncell[2] + cidx[:, 2]
    order = np.argsort(flat, kind="stable").astype(np.int64)
    cell_start = np.zeros(int(np.prod(ncell)) + 1, dtype=np.int64)
    np.cumsum(np.bincount(flat, minlength=cell_start.size - 1), out=cell_start[1:])
    return cs, ncell, cell_start, order


@njit(cache=True)
def _cell_range(x, s, origin, cs, n, periodic):
    """Cell index range [lo, hi] (unwrapped if periodic) covering [x - s, x + s]."""
    lo = int(math.floor((x - s - origin) / cs))
    hi = int(math.floor((x + s - origin) / cs))
    if periodic:
        if hi - lo + 1 >= n:
            lo = 0
            hi = n - 1
    else:
        if lo < 0:
            lo = 0
        if hi > n - 1:
            hi = n - 1
    return lo, hi


@njit(cache=True)
def _scatter_field(x, weight, h, pts, dim, periodic, box, origin, cs, ncell,
                   cell_start, order, out):
    """out[p] += weight_j W(|pts_p - x_j|, h_j) for all points within 2 h_j of particle j."""
    for j in range(x.shape[0]):
        s = 2.0 * h[j]
        s2 = s * s
        lo0, hi0 = _cell_range(x[j, 0], s, origin[0], cs[0], ncell[0], periodic[0])
        lo1, hi1 = _cell_range(x[j, 1], s, origin[1], cs[1], ncell[1], periodic[1])
        lo2, hi2 = _cell_range(x[j, 2], s, origin[2], cs[2], ncell[2], periodic[2])
        for c0 in range(lo0, hi0 + 1):
            cc0 = c0 % ncell[0]
            for c1 in range(lo1, hi1 + 1):
                cc1 = c1 % ncell[1]
                for c2 in range(lo2, hi2 + 1):
                    c = (cc0 * ncell[1] + cc1) * ncell[2] + (c2 % ncell[2])
                    for k in range(cell_start[c], cell_start[c + 1]):
                        p = order[k]
                        r2 = 0.0
                        for d in range(3):
                            dx = pts[p, d] - x[j, d]
                            if periodic[d]:
                                dx -= box[d] * math.floor(dx / box[d] + 0.5)
                            r2 += dx * dx
                        if r2 < s2:
                            out[p] += weight[j] * m4_w(math.sqrt(r2), h[j], dim)
