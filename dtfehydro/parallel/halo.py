"""Halo import: the particles of requested cells of the halo grid, from whichever ranks own them.

A cell of level l is one contiguous range of keys (:mod:`~dtfehydro.parallel.keys`), so it lies on the
ranks first..last whose key ranges meet it; each of them answers with one slice of its key-sorted
particles. A :class:`Halo` keeps every particle it received once (its own included, they come through the
same path), sorted by id, with the rank that owns it.
"""
import numpy as np

from .keys import BITS, interleave, key_range, morton_keys


def largest_move(positions, origin, box, comm):
    """(the largest distance any particle of any rank moved from ``origin`` to ``positions`` (H, D), periodic
    minimum images; the displacements (H, D)) (collective)."""
    step = positions - origin
    step -= box * np.floor(step / box + 0.5)
    return float(comm.max(np.float64(np.sqrt(np.max(np.sum(step**2, axis=1), initial=0.0))))), step


def ranges(first, end):
    """Concatenation of arange(first[k], end[k]) over k (vectorised)."""
    lens = np.asarray(end, dtype=np.int64) - np.asarray(first, dtype=np.int64)
    starts = np.repeat(np.cumsum(lens) - lens, lens)
    return np.arange(int(lens.sum()), dtype=np.int64) - starts + np.repeat(first, lens)


class Halo:
    """The particles a rank holds: ``held`` (dict of arrays sorted by id: ``ids``, ``owner`` and the
    imported ``fields``), filled cell by cell with :meth:`import_cells` (collective)."""

    def __init__(self, particles, box, dec, level, comm, fields=("positions",)):
        self.box = np.asarray(box, dtype=np.float64)
        self.dim = len(self.box)
        self.dec, self.level, self.comm = dec, level, comm
        self.fields = ("ids",) + tuple(f for f in fields if f != "ids")
        keys = morton_keys(particles["positions"], self.box)
        order = np.lexsort((particles["ids"], keys))
        self._keys = keys[order]
        self._local = {name: np.asarray(particles[name])[order] for name in self.fields}
        self._shift = self.dim * (BITS[self.dim] - level)
        self.cells = np.zeros(0, dtype=np.int64)  # level-l keys of the cells imported
        self.held = {name: self._local[name][:0] for name in self.fields}
        self.held["owner"] = np.zeros(0, dtype=np.int64)

    def import_cells(self, coords):
        """Import the particles of the cells with wrapped coordinates ``coords`` (K, D) not yet held."""
        cells = np.setdiff1d(interleave(coords, self.level), self.cells)
        first, last = self.dec.cell_owners(cells, self.level)
        dest = ranges(first, last + 1)
        asked, src = self.comm.exchange({"cell": np.repeat(cells, last - first + 1)}, dest)
        lo, end = key_range(asked["cell"], self.level, self.dim)
        a = np.searchsorted(self._keys, lo)
        b = np.searchsorted(self._keys, end)
        take = ranges(a, b)
        send = {name: self._local[name][take] for name in self.fields}
        send["owner"] = np.full(len(take), self.comm.rank, dtype=np.int64)
        got, _ = self.comm.exchange(send, np.repeat(src, b - a))
        merged = {name: np.concatenate([self.held[name], got[name]]) for name in self.held}
        order = np.argsort(merged["ids"], kind="stable")
        self.held = {name: np.ascontiguousarray(a[order]) for name, a in merged.items()}
        self.cells = np.union1d(self.cells, cells)
        return len(got["ids"])

    def cell_keys(self):
        """Level-l key of the cell of every held particle."""
        return morton_keys(self.held["positions"], self.box) >> self._shift

    def index_of(self, ids):
        """Positions in ``held`` of particles ``ids`` (all must be held)."""
        return np.searchsorted(self.held["ids"], ids)

    def points(self, coords):
        """The held particles of cells with unwrapped coordinates ``coords`` (K, D) in [-G, 2G): (held index
        (P,), periodic image (P, D) int8) of every point, cell after cell."""
        g = 1 << self.level
        coords = np.asarray(coords, dtype=np.int64)
        keys = interleave(coords % g, self.level)
        ck = self.cell_keys()
        order = np.argsort(ck, kind="stable")
        a = np.searchsorted(ck[order], keys, side="left")
        b = np.searchsorted(ck[order], keys, side="right")
        idx = order[ranges(a, b)]
        return idx, np.repeat(coords // g, b - a, axis=0).astype(np.int8)
