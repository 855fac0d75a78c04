"""Particle migration: every per-particle array goes to the rank that owns the particle's key.

A rank's particles are a dict of arrays with equal first dimension, at least ``ids`` (integer) and
``positions`` (N, D) inside the periodic box. After a migration they are sorted by (key, id), so the
order on a rank depends only on which particles it holds, not on where they came from.
"""
import numpy as np

from .decomposition import decompose, imbalance
from .keys import morton_keys


def sort_by_key(particles, box):
    """The particles sorted by (Morton key, id), and their keys."""
    keys = morton_keys(particles["positions"], box)
    order = np.lexsort((np.asarray(particles["ids"]), keys))
    return {name: np.ascontiguousarray(a[order]) for name, a in particles.items()}, keys[order]


def migrate(particles, dest, comm):
    """Send every particle (all its arrays) to rank dest[k]; returns this rank's new particles (in order of
    the sending rank, then of the sender's order)."""
    n = {len(a) for a in particles.values()}
    if len(n) != 1:
        raise ValueError(f"per-particle arrays of different lengths: {sorted(n)}")
    return comm.exchange(particles, dest)[0]


def distribute(particles, box, comm, weights=None):
    """Decompose by cost and migrate: (this rank's particles sorted by key, the Decomposition).

    ``weights`` (N,): the cost of every particle here (default 1 each).
    """
    keys = morton_keys(particles["positions"], box)
    w = np.ones(len(keys)) if weights is None else weights
    dec = decompose(keys, w, np.shape(particles["positions"])[1], comm)
    moved = migrate(particles, dec.owner(keys), comm)
    return sort_by_key(moved, box)[0], dec


def rebalance(particles, box, dec, comm, weights=None, tolerance=0.1):
    """Migrate particles that left their rank's key range; cut anew first when the cost imbalance (largest
    rank cost over the mean) exceeds 1 + ``tolerance``.

    Returns (particles sorted by key, Decomposition, the imbalance found before any new cut).
    """
    keys = morton_keys(particles["positions"], box)
    w = np.ones(len(keys)) if weights is None else weights
    found = imbalance(keys, w, dec, comm)
    if found > 1.0 + tolerance:
        dec = decompose(keys, w, dec.dim, comm)
    moved = migrate(particles, dec.owner(keys), comm)
    return sort_by_key(moved, box)[0], dec, found
