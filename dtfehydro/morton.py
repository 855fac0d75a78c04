"""Z-order (Morton) keys of a point set relative to its extent, and the order along the curve.

Points close in space get close keys, which makes insertion walks short and memory access coherent; equal
points get equal keys, which lets :func:`~dtfehydro.validation.check_duplicates` compare only the few
points that share a key.
"""
import numpy as np
from numba import njit, prange


def curve_keys(points):
    """Keys (N,) uint64 of points (N, D): coordinates quantised over the set's extent (21 bits per axis in
    3D, 31 in 1D and 2D) with their bits interleaved, highest bit and first axis first."""
    lo = points.min(axis=0)
    span = max(float(np.ptp(points, axis=0).max()), 1e-300)
    bits = 21 if points.shape[1] == 3 else 31
    q = ((points - lo) / span * (2**bits - 1)).astype(np.uint64)
    return _interleave(q, bits)


def morton_order(points):
    """Order of points along a Z-order curve: spatially coherent insertion (and faster Qhull builds)."""
    return np.argsort(curve_keys(points), kind="stable")


@njit(cache=True, parallel=True)
def _interleave(q, bits):
    """The bits of the integer coordinates q (N, D) interleaved, highest bit and first axis first."""
    n, d = q.shape
    key = np.zeros(n, dtype=np.uint64)
    one = np.uint64(1)
    for i in prange(n):
        kv = np.uint64(0)
        for b in range(bits - 1, -1, -1):
            for c in range(d):
                kv = (kv << one) | ((q[i, c] >> np.uint64(b)) & one)
        key[i] = kv
    return key
