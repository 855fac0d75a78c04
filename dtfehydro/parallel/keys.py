"""Morton (Z-order) keys of positions in a periodic box, and the cells of the key tree.

A position x in [0, B) is quantised per axis to q = floor(x / B * 2^L) (L = :data:`BITS` per axis, 60 or
62 key bits, so the end of the last key range still fits in an int64) and the key interleaves the bits of
q, axis 0 most significant within each level. The cell of level l holding x has coordinates
q >> (L - l); its particles are exactly the keys in the contiguous range :func:`key_range` of its level-l
key, which is what lets a rank answer a request for a cell with one slice of its key-sorted particles.
"""
import numpy as np

#: Bits per axis of a key (int64, non-negative).
BITS = {1: 62, 2: 31, 3: 20}


def quantised(positions, box):
    """Integer coordinates q = floor(x / B * 2^L) (N, D) int64 of positions in [0, B)."""
    x = np.asarray(positions, dtype=np.float64)
    bits = BITS[x.shape[1]]
    q = np.floor(x / np.asarray(box, dtype=np.float64) * float(2**bits)).astype(np.int64)
    return np.clip(q, 0, 2**bits - 1)


def interleave(coords, level):
    """Morton key (N,) int64 of integer cell coordinates (N, D) of a level with 2^level cells per axis."""
    c = np.asarray(coords, dtype=np.int64).astype(np.uint64)
    key = np.zeros(c.shape[0], dtype=np.uint64)
    one = np.uint64(1)
    for b in range(level - 1, -1, -1):
        for k in range(c.shape[1]):
            key = (key << one) | ((c[:, k] >> np.uint64(b)) & one)
    return key.astype(np.int64)


def morton_keys(positions, box):
    """Keys (N,) int64 of positions in the periodic box (finest level)."""
    q = quantised(positions, box)
    return interleave(q, BITS[q.shape[1]])


def cell_coords(positions, box, level):
    """Coordinates (N, D) of the level-``level`` cells holding the positions (consistent with the keys)."""
    q = quantised(positions, box)
    return q >> (BITS[q.shape[1]] - level)


def key_range(cell_keys, level, dim):
    """[first, end) finest-level keys of the particles in cells with level-``level`` keys ``cell_keys``."""
    shift = dim * (BITS[dim] - level)
    first = np.asarray(cell_keys, dtype=np.int64) << shift
    return first, first + (np.int64(1) << shift)
