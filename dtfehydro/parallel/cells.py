"""Held regions: the cells of a uniform grid (a level of the key tree) whose particles a rank holds.

The box is cut into G = 2^l cells per axis, l the :func:`halo_level` of the particle number (about one
mean spacing per cell). A :class:`Region` is a set of cells; a rank that imported a cell holds every
particle in it, so any ball inside the region's cells has all its particles on the rank. With
``images=True`` (Delaunay halos) the cells carry a periodic image: coordinates in [-G, 2G) per axis, the
cell c holding the particles of cell c mod G shifted by floor(c / G) boxes. With ``images=False`` (SPH
halos, minimum-image distances) cells are wrapped into [0, G). A Delaunay region may also be *periodic*
along some axes (:meth:`Region.make_periodic`): there its cells are wrapped as well, for a rank whose
region spans the whole period of the axis and is tessellated with the real periodicity along it. Whether a
ball's cells are all held is one look-up in a summed table of the held cells (:meth:`Region.covers`,
:meth:`Region.boxes_held`), O(2^D) per ball.
"""
import math

import numpy as np
from numba import njit

_MAX_LEVEL = {1: 60, 2: 29, 3: 19}  # codes of [-G, 2G)^D must fit in an int64


def halo_level(n, dim):
    """Level of the halo grid for n particles: 2^l cells per axis, at most one mean spacing wide."""
    return int(np.clip(math.ceil(math.log2(max(n, 2) ** (1.0 / dim))), 1, _MAX_LEVEL[dim]))


@njit(cache=True)
def _code(c, g):
    """Code of one cell with coordinates c in [-G, 2G)^D: sum_k (c_k + G) (3G)^k; -1 outside."""
    code = 0
    for k in range(c.shape[0] - 1, -1, -1):
        if c[k] < -g or c[k] >= 2 * g:
            return -1
        code = code * 3 * g + c[k] + g
    return code


@njit(cache=True, inline="always")
def _box_size(lo, hi, s):
    """Number of cells of box s of [lo, hi] (inclusive)."""
    total = 1
    for k in range(lo.shape[1]):
        total *= max(hi[s, k] - lo[s, k] + 1, 0)
    return total


@njit(cache=True, inline="always")
def _cell_of_box(lo, hi, s, t, g, wrap, c):
    """Coordinates (into c) of the t-th cell of box s of [lo, hi], the first axis fastest (wrapped into the grid
    of g cells along the axes k with wrap[k])."""
    r = t
    for k in range(lo.shape[1]):
        span = hi[s, k] - lo[s, k] + 1
        c[k] = lo[s, k] + r % span
        if wrap[k]:
            c[k] %= g
        r //= span


@njit(cache=True)
def _box_codes(lo, hi, g, wrap, count_only, out):
    """Codes of the cells in the boxes [lo, hi] (inclusive, (M, D)), box after box; their number."""
    m, d = lo.shape
    c = np.empty(d, dtype=np.int64)
    n = 0
    for s in range(m):
        for t in range(_box_size(lo, hi, s)):
            _cell_of_box(lo, hi, s, t, g, wrap, c)
            if not count_only:
                out[n] = _code(c, g)
            n += 1
    return n


@njit(cache=True, inline="always")
def _box_held(first, table, shape, lo, hi):
    """Is every cell of the box [lo, hi] (D,) held? ``table`` (flattened, C order, ``shape``) counts the held
    cells c < t per axis of the bounding box from ``first``: the box's count is the alternating sum of the
    table at its 2^D corners (inclusion-exclusion)."""
    d = lo.shape[0]
    size = 1
    for k in range(d):
        size *= hi[k] - lo[k] + 1
        if lo[k] < first[k] or hi[k] - first[k] + 1 >= shape[k]:
            return False
    count = 0
    for corner in range(1 << d):
        flat, lower = 0, 0
        for k in range(d):
            upper = (corner >> k) & 1
            t = hi[k] - first[k] + 1 if upper else lo[k] - first[k]
            lower += 1 - upper
            flat = flat * shape[k] + t
        count += -table[flat] if lower % 2 else table[flat]
    return count == size


@njit(cache=True)
def _boxes_held(first, table, shape, lo, hi):
    """:func:`_box_held` of each box [lo, hi] (M, D)."""
    ok = np.zeros(lo.shape[0], dtype=np.bool_)
    for s in range(lo.shape[0]):
        ok[s] = _box_held(first, table, shape, lo[s], hi[s])
    return ok


@njit(cache=True)
def _balls_held(centres, radii, width, g, wrapped, first, table, shape):
    """Is every cell that each ball (centres (M, D), radii (M,)) meets held? The ball's cell box as
    :meth:`Region.ball_boxes` and :meth:`Region._clipped` give it, moved into the table's frame along the
    wrapped axes as :meth:`Region.boxes_held` does, then :func:`_box_held`; one pass, no (M, D) temporaries."""
    m, d = centres.shape
    ok = np.zeros(m, dtype=np.bool_)
    lo, hi, start = np.empty(d, dtype=np.int64), np.empty(d, dtype=np.int64), np.empty(d, dtype=np.int64)
    for s in range(m):
        for k in range(d):
            a = np.int64(np.floor(min(max((centres[s, k] - radii[s]) / width[k], -g - 1.0), 2.0 * g)))
            b = np.int64(np.floor(min(max((centres[s, k] + radii[s]) / width[k], -g - 1.0), 2.0 * g)))
            if wrapped[k]:
                b = min(b, a + g - 1) - a
                a = (a - first[k]) % g
                lo[k], hi[k], start[k] = a, a + b, 0
            else:
                lo[k], hi[k], start[k] = a, b, first[k]
        ok[s] = _box_held(start, table, shape, lo, hi)
    return ok


class Region:
    """A set of cells of the halo grid (see the module docstring)."""

    def __init__(self, box, level, images):
        self.box = np.asarray(box, dtype=np.float64)
        self.dim = len(self.box)
        self.level = level
        self.g = 1 << level
        self.images = images
        self.width = self.box / self.g
        self.codes = np.zeros(0, dtype=np.int64)
        self.periodic = np.zeros(self.dim, dtype=bool)
        self._table = None

    @property
    def wrapped(self):
        """(D,) bool: the axes along which cells are wrapped into [0, G) (every axis without images)."""
        return self.periodic | (not self.images)

    def make_periodic(self, axes):
        """Wrap the cells along ``axes`` (D,) bool from now on (a Delaunay region spanning their whole period)."""
        self.periodic = np.asarray(axes, dtype=bool) & self.images
        self.codes = np.unique(self.encode(self.coords(self.codes)))
        self._table = None

    def coords(self, codes):
        """Cell coordinates (K, D) of codes."""
        out = np.empty((len(codes), self.dim), dtype=np.int64)
        rest = np.asarray(codes, dtype=np.int64)
        for k in range(self.dim):
            out[:, k] = rest % (3 * self.g) - self.g
            rest = rest // (3 * self.g)
        return out

    def box_codes(self, lo, hi):
        """Sorted unique codes of the cells in the boxes [lo, hi] (M, D) (wrapped along :attr:`wrapped`)."""
        lo = np.ascontiguousarray(lo, dtype=np.int64)
        hi = np.ascontiguousarray(self._clipped(lo, hi), dtype=np.int64)
        n = _box_codes(lo, hi, self.g, self.wrapped, True, np.zeros(0, dtype=np.int64))
        out = np.empty(n, dtype=np.int64)
        _box_codes(lo, hi, self.g, self.wrapped, False, out)
        return np.unique(out[out >= 0])

    def _clipped(self, lo, hi):
        """hi of boxes [lo, hi], at most G cells along the wrapped axes (a wrapped box never needs more)."""
        return np.where(self.wrapped, np.minimum(hi, lo + self.g - 1), hi)

    def ball_boxes(self, centres, radii):
        """Cell boxes [lo, hi] (M, D) covering balls (centres (M, D), radii (M,)), clipped to [-G-1, 2G]."""
        c = np.asarray(centres, dtype=np.float64)
        r = np.asarray(radii, dtype=np.float64)[:, None]
        lo = np.floor(np.clip((c - r) / self.width, -self.g - 1, 2 * self.g)).astype(np.int64)
        hi = np.floor(np.clip((c + r) / self.width, -self.g - 1, 2 * self.g)).astype(np.int64)
        return lo, hi

    def covers(self, centres, radii):
        """Does the region hold every cell that each ball (centre, radius) meets? (:meth:`boxes_held` of
        the balls' :meth:`ball_boxes`, in one pass.)"""
        start, table, shape = self._summed()
        return _balls_held(np.ascontiguousarray(centres, dtype=np.float64),
                           np.ascontiguousarray(radii, dtype=np.float64), self.width, self.g, self.wrapped,
                           start, table, shape)

    def boxes_held(self, lo, hi):
        """Are all cells of each box [lo, hi] (M, D) held? From the held-cell counts of boxes by inclusion-
        exclusion over a summed table of the held cells (:meth:`_summed_table`), O(2^D) per box."""
        start, table, shape = self._summed()
        wrapped = self.wrapped
        if wrapped.any():  # into the frame of the table along the wrapped axes: from its start, modulo the grid
            width = hi - lo
            lo = np.where(wrapped, (lo - start) % self.g, lo)
            hi, start = lo + width, np.where(wrapped, 0, start)
        return _boxes_held(start, table, shape, lo, hi)

    def _summed(self):
        """The summed table of the held cells (:meth:`_summed_table`), built once per set of cells."""
        if self._table is None:
            self._table = self._summed_table()
        return self._table

    def _summed_table(self):
        """(first cell, summed table (flattened), its shape). Along an axis with images the table covers the
        extent of the held cells. Along a wrapped axis it is unwrapped after the widest run of cells not held,
        or laid out twice if every cell of the axis is held, so that any box of at most G cells along it lies
        in the table without wrapping."""
        cells = self.coords(self.codes)
        if not len(cells):
            return np.zeros(self.dim, dtype=np.int64), np.zeros(1, dtype=np.int32), np.ones(self.dim, dtype=np.int64)
        start = cells.min(axis=0)
        length = cells.max(axis=0) - start + 1
        wrapped = self.wrapped
        for k in np.flatnonzero(wrapped):
            occupied = np.unique(cells[:, k])
            gaps = np.diff(np.append(occupied, occupied[0] + self.g)) - 1  # cells not held after each
            widest = int(np.argmax(gaps))
            start[k] = (occupied[widest] + gaps[widest] + 1) % self.g
            length[k] = self.g - gaps[widest] if gaps[widest] > 0 else 2 * self.g
        frame = np.where(wrapped, (cells - start) % self.g, cells - start)
        for k in np.flatnonzero(wrapped):
            if length[k] == 2 * self.g:
                frame = np.concatenate([frame, frame + np.eye(self.dim, dtype=np.int64)[k] * self.g])
        held = np.zeros(tuple(length + 1), dtype=np.int32)
        held[tuple((frame + 1).T)] = 1
        for k in range(self.dim):
            held = np.cumsum(held, axis=k, dtype=np.int32)
        return start, held.ravel(), np.array(held.shape, dtype=np.int64)

    def add(self, codes):
        """Add cells; returns the codes that were new."""
        new = np.setdiff1d(codes, self.codes, assume_unique=True)
        self.codes = np.union1d(self.codes, new)
        self._table = None
        return new

    def encode(self, coords):
        """Codes (K,) of cell coordinates (K, D) (wrapped first along :attr:`wrapped`); -1 outside [-G, 2G)."""
        c = np.asarray(coords, dtype=np.int64)
        c = np.where(self.wrapped, c % self.g, c)
        code = np.zeros(len(c), dtype=np.int64)
        for k in range(self.dim - 1, -1, -1):
            code = code * (3 * self.g) + c[:, k] + self.g
        return np.where(np.all((c >= -self.g) & (c < 2 * self.g), axis=1), code, -1)

    def dilated(self, coords, reach):
        """Sorted unique codes of the cells within ``reach`` (a length) of cells ``coords`` (K, D) along every
        axis: a box dilation, done on a dense grid over the cells' bounding box one axis at a time (a sliding
        window from cumulative sums), then wrapped or clipped by :meth:`encode`."""
        codes = np.unique(self.encode(coords))
        cells = self.coords(codes[codes >= 0])
        if not len(cells):
            return codes[:0]
        layers = np.array([math.ceil(reach / w) for w in self.width], dtype=np.int64)
        first = cells.min(axis=0) - layers
        grid = np.zeros(tuple(cells.max(axis=0) + layers - first + 1), dtype=bool)
        grid[tuple((cells - first).T)] = True
        for k in range(self.dim):
            pad = [(0, 0)] * self.dim
            pad[k] = (layers[k] + 1, layers[k])
            total = np.cumsum(np.pad(grid, pad).astype(np.int32), axis=k)
            upper = np.take(total, np.arange(2 * layers[k] + 1, total.shape[k]), axis=k)
            lower = np.take(total, np.arange(0, total.shape[k] - 2 * layers[k] - 1), axis=k)
            grid = upper > lower
        codes = np.unique(self.encode(np.argwhere(grid) + first))
        return codes[codes >= 0]
