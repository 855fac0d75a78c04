"""Domain decomposition: R contiguous ranges of Morton keys cut by particle cost.

Rank r owns the particles with keys in [cuts[r], cuts[r+1]). The cuts put the cost (a weight per particle:
a measured time, a star size, or 1) as evenly as the granularity of single keys allows. Costs are
quantised to integers first, so every global cost sum is exact and the cuts depend only on the particles
and their weights, never on how they happen to be spread over the ranks.
"""
from dataclasses import dataclass

import numpy as np

from .keys import BITS, key_range

_COST_UNIT = 2**24  # the largest weight becomes this many integer cost units


@dataclass(frozen=True)
class Decomposition:
    """The key ranges of R ranks: rank r owns keys in [cuts[r], cuts[r+1]) (cuts (R+1,) int64)."""

    cuts: np.ndarray
    dim: int

    @property
    def size(self):
        return len(self.cuts) - 1

    def owner(self, keys):
        """Rank owning each key."""
        return np.searchsorted(self.cuts, keys, side="right") - 1

    def cell_owners(self, cell_keys, level):
        """(first, last) rank whose range meets each level-``level`` cell: a cell spans ranks first..last."""
        first, end = key_range(cell_keys, level, self.dim)
        return self.owner(first), self.owner(end - 1)


def integer_costs(weights, comm):
    """Weights (N,) >= 0 as int64 cost units, the global largest weight being :data:`_COST_UNIT`."""
    w = np.asarray(weights, dtype=np.float64)
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ValueError("particle costs must be finite and non-negative")
    top = float(comm.max(np.float64(w.max(initial=0.0))))
    if top <= 0.0:
        return np.ones(len(w), dtype=np.int64)
    return np.rint(w / top * _COST_UNIT).astype(np.int64)


def check_rank_count(n_local, comm):
    """The global particle number; ValueError (one line) if there are fewer particles than ranks."""
    n = int(comm.sum_int(np.int64(n_local)))
    if n < comm.size:
        raise ValueError(f"{comm.size} ranks for {n} particles: use at most {n} ranks")
    return n


def decompose(keys, weights, dim, comm):
    """The :class:`Decomposition` that splits the global cost of the particles into R nearly equal parts.

    Cut r is the smallest key k with C(k) >= r C_total / R, C(k) the global cost of the keys below k, found
    by a bisection of the key space common to all ranks (each probe one exact integer Allreduce).
    ``keys`` (N,) and ``weights`` (N,) are this rank's particles; every rank must end up with particles.
    """
    check_rank_count(len(keys), comm)
    order = np.argsort(keys, kind="stable")
    k = np.asarray(keys, dtype=np.int64)[order]
    below = np.concatenate([[0], np.cumsum(integer_costs(weights, comm)[order])])
    total = int(comm.sum_int(below[-1]))
    r = np.arange(1, comm.size, dtype=np.int64)
    target = (r * total + comm.size - 1) // comm.size  # ceil(r C_total / R), exact in integers
    lo = np.zeros(comm.size - 1, dtype=np.int64)
    hi = np.full(comm.size - 1, np.int64(1) << (dim * BITS[dim]))
    while np.any(lo < hi):
        mid = lo + (hi - lo) // 2
        reached = comm.sum_int(below[np.searchsorted(k, mid, side="left")]) >= target
        hi = np.where(reached, mid, hi)
        lo = np.where(reached, lo, mid + 1)
    cuts = np.concatenate([[0], lo, [np.int64(1) << (dim * BITS[dim])]]).astype(np.int64)
    dec = Decomposition(cuts, dim)
    counts = comm.sum_int(np.bincount(dec.owner(k), minlength=comm.size))
    if np.any(counts == 0):
        raise ValueError(f"rank {int(np.argmin(counts))} would own no particles: too many ranks for "
                         f"{int(counts.sum())} particles of these costs")
    return dec


def rank_costs(keys, weights, dec, comm):
    """Global integer cost (R,) of every rank's key range under ``dec``, for the particles where they are now."""
    local = np.zeros(comm.size, dtype=np.int64)
    np.add.at(local, dec.owner(keys), integer_costs(weights, comm))
    return comm.sum_int(local)


def imbalance(keys, weights, dec, comm):
    """Largest rank cost over the mean under ``dec`` (1 = perfect balance)."""
    c = rank_costs(keys, weights, dec, comm)
    return float(c.max()) * len(c) / max(float(c.sum()), 1.0)
