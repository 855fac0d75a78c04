"""The k nearest particles of every particle, on a periodic or open cell list (numba, parallel over particles).

:func:`knn` returns the same neighbour lists and distances as ``scipy.spatial.cKDTree(pos, boxsize=box)
.query(pos, k)`` -- the particle itself included, rows sorted by distance, distances computed with the same
floating-point operations (minimum image per axis, squares summed in axis order, one square root), so they
are bitwise equal.  Exactly tied distances (lattices) are ordered by index: a row holds the k smallest
(r_ij^2, j) in lexicographic order (on the cKDTree path below, ties are in cKDTree's order).  A row depends
only on the positions, never on the number of threads or on the order in which rows are computed.

Method: the particles are binned on a uniform grid with about :data:`PER_CELL` particles per cell and sorted
by cell.  Particle i visits the cells of a stencil reaching :data:`STENCIL` cells, sorted by their least
possible distance from the sub-cell of its cell that holds x_i (:data:`SUBCELLS` per axis); a cell is
skipped when its exact distance from x_i exceeds the current k-th best r^2, and the stencil stops at the
first bound that does.  The k-th distance is certified once it is below the distance to every cell not
visited; when the stencil does not certify it (sparse regions, small grids), whole shells of cells further
out are searched until it is.  A periodic axis visits each cell once (a window of ncell consecutive offsets,
the distance to its far column taken at the nearer image).  The current k-th best starts from a guess, the
previous particle's k-th r^2 times 1.2 (every particle within it is gathered; with at least k of them the
k smallest are exact, else the particle is searched again without a guess), and the k best are placed at
their ranks (branch-free counts).  Strongly clustered sets, where the uniform grid's cells in the clumps
hold tens of times the mean number (:func:`grid_cost` above :data:`MAX_GRID_COST`), go to ``cKDTree``, which
is faster there and gives the same lists.
"""
import math

import numpy as np
from numba import njit, prange
from scipy.spatial import cKDTree

__all__ = ["knn", "grid_cost", "PER_CELL", "STENCIL", "MAX_GRID_COST"]

#: Mean number of particles per cell of the grid.
PER_CELL = 4.0

#: Reach (in cells) of the sorted stencil searched first.
STENCIL = 3

#: Sub-cells per axis: the stencil is sorted for each sub-cell of a particle's cell.
SUBCELLS = 2

#: Largest :func:`grid_cost` for which the grid is used; above it (strong clustering: the grid's cells in the
#: clumps hold tens of times the mean) the cKDTree query is faster.  Measured at 64,000 particles, 41
#: neighbours: the grid takes 0.3-0.7 of the cKDTree time up to a cost of ~35, about the same at ~50-80 and
#: twice as long at ~190.
MAX_GRID_COST = 40.0

_CHUNK = 256          # particles per parallel work item
_BUFFER = 4           # candidate buffer, in units of k
_GUESS = 1.2         # trial k-th r^2 of a particle over its predecessor's (cells are searched in order)
_NO_INDEX = np.iinfo(np.int64).max
_UNKNOWN = np.finfo(np.float64).max     # threshold before k candidates are known (below the inf of a skipped slab)
_R = STENCIL          # offset of the per-axis tables


def knn(pos, box, k, query=None):
    """Distances and indices of the k nearest particles of every particle (or of the ``query`` ones), itself
    included.

    Parameters
    ----------
    pos : ndarray (N, D)
        float64 positions, D = 1, 2 or 3, inside [0, box) when periodic.
    box : None or ndarray (D,)
        Periodic box sides, or None for an open set.
    k : int
        Neighbours per particle, 1 <= k <= N.
    query : ndarray (N,) bool, optional
        The particles whose rows are wanted (default all); the others are searched for as neighbours only.

    Returns
    -------
    dist : ndarray (Q, k) float64
        Distances, ascending along each row (column 0 is the particle itself, at 0), of the Q queried
        particles in index order (Q = N by default); every row is the one of the full query.
    idx : ndarray (Q, k) int64
        The neighbours' indices.
    """
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    n, dim = pos.shape
    if not 1 <= k <= n:
        raise ValueError(f"k must be in [1, N = {n}], got {k}")
    want = np.ones(n, dtype=np.bool_) if query is None else np.ascontiguousarray(query, dtype=np.bool_)
    grid = _Grid(pos, box)
    if grid.cost() > MAX_GRID_COST:
        q = int(np.count_nonzero(want))
        dist, idx = cKDTree(pos, boxsize=box).query(pos[want], k=k, workers=-1)
        return dist.reshape(q, k), idx.reshape(q, k).astype(np.int64, copy=False)
    dist = np.empty((n, k))
    idx = np.empty((n, k), dtype=np.int64)
    off, lb2, sub, in_stencil, reach = _stencil(grid.ncell, grid.cs, grid.slack, grid.periodic, STENCIL)
    _knn_grid(grid.xs, grid.order, grid.cells, grid.cell_start, grid.ncell, grid.cs, grid.origin,
              grid.periodic, grid.box, grid.slack, off, lb2, sub, in_stencil, reach, grid.stencil_bound2(STENCIL),
              k, want, dist, idx)
    return (dist, idx) if query is None else (dist[want], idx[want])


def grid_cost(pos, box):
    """Mean number of particles sharing a grid cell with a particle, over the same for a uniform random set
    (1 for uniform sets, ~ the density contrast for clustered ones): :func:`knn` uses its grid up to
    :data:`MAX_GRID_COST`."""
    return _Grid(np.ascontiguousarray(pos, dtype=np.float64), box).cost()


class _Grid:
    """The particles (padded to 3D) sorted by cell: cells per axis, cell sizes, origin, periodic flags."""

    def __init__(self, pos, box):
        n, dim = pos.shape
        x3 = np.zeros((n, 3))
        x3[:, :dim] = pos
        self.periodic = np.zeros(3, dtype=np.bool_)
        self.box = np.ones(3)
        self.origin = np.zeros(3)
        extent = np.zeros(3)
        if box is not None:
            self.periodic[:dim] = True
            self.box[:dim] = box
            extent[:dim] = box
        else:
            self.origin[:dim] = pos.min(axis=0)
            extent[:dim] = pos.max(axis=0) - self.origin[:dim]
        active = extent > 0.0
        self.ncell = np.ones(3, dtype=np.int64)
        if np.any(active):
            side = (np.prod(extent[active]) * PER_CELL / n) ** (1.0 / np.count_nonzero(active))
            self.ncell[active] = np.maximum(1, np.floor(extent[active] / side)).astype(np.int64)
            while np.prod(self.ncell) > 4 * n + 64:         # very elongated sets
                self.ncell = np.maximum(1, self.ncell // 2)
        self.cs = np.where(active, extent / self.ncell, 1.0)
        # absolute slack on cell distances, far above the rounding of cell edges and of x - edge
        self.slack = 1e-12 * (np.abs(self.origin) + extent + self.cs)
        cells = np.clip(np.floor((x3 - self.origin) / self.cs).astype(np.int64), 0, self.ncell - 1)
        flat = (cells[:, 0] * self.ncell[1] + cells[:, 1]) * self.ncell[2] + cells[:, 2]
        counts = np.bincount(flat, minlength=int(np.prod(self.ncell)))
        self.order = np.argsort(flat, kind="stable").astype(np.int64)
        self.cell_start = np.zeros(counts.size + 1, dtype=np.int64)
        np.cumsum(counts, out=self.cell_start[1:])
        self.xs = np.ascontiguousarray(x3[self.order])
        self.cells = np.ascontiguousarray(cells[self.order])
        self.counts, self.n = counts, n

    def cost(self):
        """sum_c n_c^2 / N over its value n/ncell + 1 for a uniform random (Poisson) set."""
        lam = self.n / self.counts.size
        return float(np.sum(self.counts * self.counts)) / self.n / (lam + 1.0)

    def stencil_bound2(self, reach):
        """Squared lower bound of the distance to any cell outside the stencil."""
        multi = self.ncell > 1
        if not np.any(multi):
            return math.inf
        return float(np.min(np.maximum(reach * self.cs[multi] - self.slack[multi], 0.0)) ** 2)


def _stencil(ncell, cs, slack, periodic, reach):
    """Cell offsets whose least possible distance from the centre cell is below reach * min(cs), sorted, for
    each sub-cell of the centre cell (SUBCELLS per axis), by their least distance from that sub-cell.

    Returns (offsets (B, S, 3), squared bounds (B, S), sub-cells per axis (3,), membership table over
    [-R, R]^3, R per axis); B is the number of sub-cells.
    """
    r = np.where(ncell > 1, reach, 0).astype(np.int64)
    axes = [np.arange(-r[d], r[d] + 1) for d in range(3)]
    off = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    gap = np.where(off == 0, 0.0, np.maximum((np.abs(off) - 1) * cs - slack, 0.0))
    lb2 = np.sum(gap * gap, axis=1)
    multi = ncell > 1
    bound = (reach * np.min(cs[multi])) ** 2 if np.any(multi) else math.inf
    off = off[lb2 < bound]
    table = np.zeros(tuple(2 * r + 1), dtype=np.bool_)
    table[tuple((off + r).T)] = True
    # sub-cells; a periodic axis short enough for its far column to be in the stencil keeps whole cells
    sub = np.where(multi & ~(periodic & (ncell < 2 * reach + 2)), SUBCELLS, 1).astype(np.int64)
    subs = np.stack(np.meshgrid(*[np.arange(m) for m in sub], indexing="ij"), axis=-1).reshape(-1, 3)
    offs = np.empty((len(subs), len(off), 3), dtype=np.int64)
    lbs = np.empty((len(subs), len(off)))
    for b, sc in enumerate(subs):
        lo_u, hi_u = sc * cs / sub, (sc + 1) * cs / sub
        g = np.where(off > 0, off * cs - hi_u, (-off - 1) * cs + lo_u)
        g = np.where(off == 0, 0.0, np.maximum(g - slack, 0.0))
        lb = np.sum(g * g, axis=1)
        srt = np.lexsort((np.abs(off).sum(axis=1), lb))
        offs[b], lbs[b] = off[srt] + _R, lb[srt]
    return offs, lbs, sub, table, r


# --------------------------------------------------------------------------------------------
# compiled search
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _axis_gap(u, o, cs, n, periodic, slack):
    """Least distance along one axis from a point at u in its cell to the cell at offset o."""
    if o == 0:
        return 0.0
    if o > 0:
        g = o * cs - u
        if periodic and 2 * o >= n:                  # the window's far column: its nearer image
            g = min(g, u + (n - o - 1) * cs)
    else:
        g = u + (-o - 1) * cs
    g -= slack
    return g if g > 0.0 else 0.0


@njit(cache=True, inline="always")
def _wrap_cell(c, n):
    """Cell index c in (-n, 2n) folded into [0, n) (open axes never leave it); no integer division."""
    if c < 0:
        return c + n
    if c >= n:
        return c - n
    return c


@njit(cache=True, inline="always")
def _wrap_sq(d, periodic, box):
    """Squared minimum-image separation along one axis, as cKDTree computes it."""
    if periodic:
        half = 0.5 * box
        if d < -half:
            d += box
        elif d > half:
            d -= box
        d = abs(d)
    return d * d


@njit(cache=True, inline="always")
def _less(d1, j1, d2, j2):
    return d1 < d2 or (d1 == d2 and j1 < j2)


@njit(cache=True)
def _select(bd, bj, n, k):
    """Reorder (bd, bj)[:n] so that the k-th smallest (d, j) is at k - 1 and the smaller ones before it."""
    lo, hi, t = 0, n - 1, k - 1
    while lo < hi:
        mid = (lo + hi) >> 1
        if _less(bd[mid], bj[mid], bd[lo], bj[lo]):
            bd[lo], bd[mid] = bd[mid], bd[lo]
            bj[lo], bj[mid] = bj[mid], bj[lo]
        if _less(bd[hi], bj[hi], bd[lo], bj[lo]):
            bd[lo], bd[hi] = bd[hi], bd[lo]
            bj[lo], bj[hi] = bj[hi], bj[lo]
        if _less(bd[hi], bj[hi], bd[mid], bj[mid]):
            bd[mid], bd[hi] = bd[hi], bd[mid]
            bj[mid], bj[hi] = bj[hi], bj[mid]
        pd, pj = bd[mid], bj[mid]
        i, j = lo, hi
        while i <= j:
            while _less(bd[i], bj[i], pd, pj):
                i += 1
            while _less(pd, pj, bd[j], bj[j]):
                j -= 1
            if i <= j:
                bd[i], bd[j] = bd[j], bd[i]
                bj[i], bj[j] = bj[j], bj[i]
                i += 1
                j -= 1
        if t <= j:
            hi = j
        elif t >= i:
            lo = i
        else:
            break


@njit(cache=True, inline="always")
def _cut(bd, bj, st, tt, k):
    """Keep the k smallest of the buffer; the k-th becomes the acceptance threshold (tt[0], st[1])."""
    _select(bd, bj, st[0], k)
    st[0] = k
    tt[0] = bd[k - 1]
    st[1] = bj[k - 1]


@njit(cache=True, inline="always")
def _scan(c, xs, order, cell_start, x0, x1, x2, periodic, box, k, bd, bj, st, tt):
    """Append the particles of cell c below the threshold (the k-th best so far, inf before k are known) to the
    buffer (bd, bj)[:st[0]], cutting it back to k when it is full."""
    p0, p1, p2 = periodic[0], periodic[1], periodic[2]
    b0, b1, b2 = box[0], box[1], box[2]
    cap = bd.shape[0]
    nb = st[0]
    worst = tt[0]
    wj = st[1]
    for p in range(cell_start[c], cell_start[c + 1]):
        r = 0.0
        r += _wrap_sq(x0 - xs[p, 0], p0, b0)
        r += _wrap_sq(x1 - xs[p, 1], p1, b1)
        r += _wrap_sq(x2 - xs[p, 2], p2, b2)
        j = order[p]
        bd[nb] = r
        bj[nb] = j
        nb += 1 if (r < worst) | ((r == worst) & (j < wj)) else 0
        if nb == cap:
            st[0] = nb
            _cut(bd, bj, st, tt, k)
            nb = k
            worst = tt[0]
            wj = st[1]
    st[0] = nb
    if worst == _UNKNOWN and nb >= k:
        _cut(bd, bj, st, tt, k)


@njit(cache=True)
def _visit(o0, o1, o2, q, xs, order, cells, cell_start, ncell, cs, origin, periodic, box, slack, u, k, bd, bj,
           st, tt):
    """Scan the cell at offset (o0, o1, o2) from particle q's cell unless it is farther than the k-th best."""
    g = _axis_gap(u[0], o0, cs[0], ncell[0], periodic[0], slack[0])
    g2 = g * g
    g = _axis_gap(u[1], o1, cs[1], ncell[1], periodic[1], slack[1])
    g2 += g * g
    g = _axis_gap(u[2], o2, cs[2], ncell[2], periodic[2], slack[2])
    g2 += g * g
    if g2 > tt[0]:
        return
    c0 = cells[q, 0] + o0
    c1 = cells[q, 1] + o1
    c2 = cells[q, 2] + o2
    c = (_wrap_cell(c0, ncell[0]) * ncell[1] + _wrap_cell(c1, ncell[1])) * ncell[2] + _wrap_cell(c2, ncell[2])
    _scan(c, xs, order, cell_start, xs[q, 0], xs[q, 1], xs[q, 2], periodic, box, k, bd, bj, st, tt)


@njit(cache=True, inline="always")
def _visit_outside(o0, o1, o2, q, xs, order, cells, cell_start, ncell, cs, origin, periodic, box, slack, u, k,
                   bd, bj, st, tt, in_stencil, reach):
    """:func:`_visit` for a cell of the outer shells, unless the stencil already had it."""
    if (abs(o0) <= reach[0] and abs(o1) <= reach[1] and abs(o2) <= reach[2]
            and in_stencil[o0 + reach[0], o1 + reach[1], o2 + reach[2]]):
        return
    _visit(o0, o1, o2, q, xs, order, cells, cell_start, ncell, cs, origin, periodic, box, slack, u, k, bd, bj,
           st, tt)


@njit(cache=True, inline="always")
def _search(q, xs, order, cells, cell_start, ncell, cs, origin, periodic, box, slack, off, lb2, sub, in_stencil,
            reach, stencil_bound2, k, bd, bj, st, tt, lo, hi, u, gtab, ctab, sd, sj, guess):
    """The k smallest (r^2, j) of particle q (sorted index), sorted, in (bd, bj)[:k].

    ``guess``: a trial k-th r^2 (inf for none).  Every particle with r^2 <= guess is gathered; if there are at
    least k of them the k smallest are exact, otherwise the search is repeated without a guess.
    """
    b = 0
    for d in range(3):
        u[d] = xs[q, d] - (origin[d] + cells[q, d] * cs[d])
        if periodic[d]:
            lo[d] = -((ncell[d] - 1) // 2)
            hi[d] = ncell[d] - 1 + lo[d]
        else:
            lo[d] = -cells[q, d]
            hi[d] = ncell[d] - 1 - cells[q, d]
        sc = int(u[d] * sub[d] / cs[d])
        b = b * sub[d] + min(max(sc, 0), sub[d] - 1)
    trial = guess
    for attempt in range(2):
        st[0] = 0
        st[1] = _NO_INDEX
        tt[0] = trial
        if not _stencil_pass(q, xs, order, cells, cell_start, ncell, cs, periodic, box, slack, off[b], lb2[b],
                             reach, stencil_bound2, k, bd, bj, st, tt, lo, hi, u, gtab, ctab):
            _shells(q, xs, order, cells, cell_start, ncell, cs, origin, periodic, box, slack, in_stencil, reach, k,
                    bd, bj, st, tt, lo, hi, u)
        if st[0] >= k:
            break
        trial = _UNKNOWN                                # the guess was too small: search without one
    if st[0] > 2 * k:
        _cut(bd, bj, st, tt, k)
    _sort_best(bd, bj, st[0], k, sd, sj)


@njit(cache=True)
def _sort_best(bd, bj, m, k, sd, sj):
    """The k smallest (d, j) of (bd, bj)[:m], sorted, into (bd, bj)[:k]: each placed at its rank, the number
    of smaller d (a branch-free count); exact ties of d fall back to selection and insertion sort."""
    for t in range(k):
        sj[t] = -1
    placed = 0
    for a in range(m):
        d = bd[a]
        r = 0
        for b in range(m):
            r += np.int64(bd[b] < d)
        if r < k:
            sd[r] = d
            sj[r] = bj[a]
            placed += 1
    ok = placed == k
    for t in range(k):
        ok &= sj[t] >= 0
    if ok:
        for t in range(k):
            bd[t] = sd[t]
            bj[t] = sj[t]
        return
    if m > k:
        _select(bd, bj, m, k)
    for a in range(1, k):                               # insertion sort in (d, j) order
        d, j = bd[a], bj[a]
        t = a
        while t > 0 and _less(d, j, bd[t - 1], bj[t - 1]):
            bd[t] = bd[t - 1]
            bj[t] = bj[t - 1]
            t -= 1
        bd[t] = d
        bj[t] = j


@njit(cache=True, inline="always")
def _stencil_pass(q, xs, order, cells, cell_start, ncell, cs, periodic, box, slack, off, lb2, reach, stencil_bound2,
                  k, bd, bj, st, tt, lo, hi, u, gtab, ctab):
    """Visit the sorted stencil (offsets shifted by _R); True if that certifies the k-th distance."""
    # per-axis tables over the stencil's offsets -R..R: distance to that slab of cells (inf outside the
    # window: past an open edge, or a periodic cell already in the window) and its part of the cell index
    for d in range(3):
        for o in range(-reach[d], reach[d] + 1):
            if o < lo[d] or o > hi[d]:
                gtab[d, o + _R] = math.inf
            else:
                g = _axis_gap(u[d], o, cs[d], ncell[d], periodic[d], slack[d])
                gtab[d, o + _R] = g * g
                ctab[d, o + _R] = _wrap_cell(cells[q, d] + o, ncell[d])
    n1, n2 = ncell[1], ncell[2]
    x0, x1, x2 = xs[q, 0], xs[q, 1], xs[q, 2]
    for s in range(off.shape[0]):
        if lb2[s] > tt[0]:
            break
        i0, i1, i2 = off[s, 0], off[s, 1], off[s, 2]
        if gtab[0, i0] + gtab[1, i1] + gtab[2, i2] > tt[0]:
            continue
        c = (ctab[0, i0] * n1 + ctab[1, i1]) * n2 + ctab[2, i2]
        _scan(c, xs, order, cell_start, x0, x1, x2, periodic, box, k, bd, bj, st, tt)
    return tt[0] < stencil_bound2


@njit(cache=True)
def _shells(q, xs, order, cells, cell_start, ncell, cs, origin, periodic, box, slack, in_stencil, reach, k, bd, bj,
            st, tt, lo, hi, u):
    """Shells of cells at Chebyshev distance s = 1, 2, ... (those outside the stencil), until the k-th distance
    is below the distance to every cell not visited, or every cell has been."""
    far = max(max(-lo[0], hi[0]), max(max(-lo[1], hi[1]), max(-lo[2], hi[2])))
    for s in range(1, far + 1):
        a0, b0 = max(-s, lo[0]), min(s, hi[0])
        a1, b1 = max(-s, lo[1]), min(s, hi[1])
        a2, b2 = max(-s, lo[2]), min(s, hi[2])
        for o0 in range(a0, b0 + 1):
            for o1 in range(a1, b1 + 1):
                if abs(o0) == s or abs(o1) == s:          # on the shell for every o2
                    for o2 in range(a2, b2 + 1):
                        _visit_outside(o0, o1, o2, q, xs, order, cells, cell_start, ncell, cs, origin, periodic,
                                       box, slack, u, k, bd, bj, st, tt, in_stencil, reach)
                else:                                     # interior column: only its two ends
                    if a2 == -s:
                        _visit_outside(o0, o1, -s, q, xs, order, cells, cell_start, ncell, cs, origin, periodic,
                                       box, slack, u, k, bd, bj, st, tt, in_stencil, reach)
                    if b2 == s:
                        _visit_outside(o0, o1, s, q, xs, order, cells, cell_start, ncell, cs, origin, periodic,
                                       box, slack, u, k, bd, bj, st, tt, in_stencil, reach)
        bound = math.inf
        for d in range(3):
            if lo[d] < -s or hi[d] > s:
                bound = min(bound, max(s * cs[d] - slack[d], 0.0))
        if bound == math.inf or tt[0] < bound * bound:
            return


@njit(cache=True, parallel=True)
def _knn_grid(xs, order, cells, cell_start, ncell, cs, origin, periodic, box, slack, off, lb2, sub, in_stencil,
              reach, stencil_bound2, k, want, dist, idx):
    n = xs.shape[0]
    nchunk = (n + _CHUNK - 1) // _CHUNK
    for ch in prange(nchunk):
        bd = np.empty(_BUFFER * k)
        bj = np.empty(_BUFFER * k, dtype=np.int64)
        st = np.empty(2, dtype=np.int64)
        tt = np.empty(1)
        lo = np.empty(3, dtype=np.int64)
        hi = np.empty(3, dtype=np.int64)
        u = np.empty(3)
        gtab = np.empty((3, 2 * _R + 1))
        ctab = np.zeros((3, 2 * _R + 1), dtype=np.int64)
        sd = np.empty(k)
        sj = np.empty(k, dtype=np.int64)
        guess = _UNKNOWN
        for q in range(ch * _CHUNK, min(n, (ch + 1) * _CHUNK)):
            i = order[q]
            if not want[i]:
                continue
            _search(q, xs, order, cells, cell_start, ncell, cs, origin, periodic, box, slack, off, lb2, sub,
                    in_stencil, reach, stencil_bound2, k, bd, bj, st, tt, lo, hi, u, gtab, ctab, sd, sj, guess)
            guess = _GUESS * bd[k - 1]                   # the previous particle's k-th r^2, enlarged
            for t in range(k):
                dist[i, t] = math.sqrt(bd[t])
                idx[i, t] = bj[t]
