"""Pair terms across the Voronoi faces of a tessellation (numba kernels shared by the schemes).

Every kernel works on the per-(simplex, edge) face pieces of :class:`dtfehydro.mesh.voronoi.VoronoiFaces`
and returns per-piece values for the edge's first and second end, summed per particle with
``VoronoiFaces.sum``. The pieces of one face add up to the face, so a pair term that is linear in the piece
area and moments is the face's term (docs/voronoi.md §2).
"""
import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def relative_projections(ends, vec, v):
    """vec_ij . (v_j - v_i) per piece (M, E), for per-piece vectors vec (M, E, D)."""
    m, ne, d = vec.shape
    out = np.empty((m, ne))
    for s in prange(m):
        for e in range(ne):
            i, j = ends[s, e, 0], ends[s, e, 1]
            acc = 0.0
            for c in range(d):
                acc += (v[j, c] - v[i, c]) * vec[s, e, c]
            out[s, e] = acc
    return out


def normal_velocities(ends, sep, dist, v):
    """w = (v_j - v_i) . e_ij per piece (M, E); w < 0 for an approaching pair."""
    return relative_projections(ends, sep, v) / dist


@njit(cache=True, parallel=True)
def face_forces(ends, area, first, sep, dist, P, q):
    """Force on the first end of every piece (the second end gets minus it), Hess & Springel (2010):

        f_ij = -A_ij [(P_i + P_j)/2 + q_ij] e_ij - (P_j - P_i) (int y dA)_ij / d_ij

    q (M, E) is the viscous pressure on the face (0 for none). Exact zero for uniform P, exact -V grad P
    for a linear P, pairwise antisymmetric (docs/voronoi.md §3)."""
    m, ne = dist.shape
    d = sep.shape[2]
    out = np.empty((m, ne, d))
    for s in prange(m):
        for e in range(ne):
            i, j = ends[s, e, 0], ends[s, e, 1]
            dd = dist[s, e]
            a = area[s, e] * (0.5 * (P[i] + P[j]) + q[s, e]) / dd
            b = (P[j] - P[i]) / dd
            for c in range(d):
                out[s, e, c] = -a * sep[s, e, c] - b * first[s, e, c]
    return out


@njit(cache=True, parallel=True)
def face_volume_rates(ends, area, first, sep, dist, v):
    """Contributions of each piece to dV_i/dt and dV_j/dt of its ends, with dV_i/dx_j = A (e/2 - c/d):

        dV_i/dt += (A e/2 - int y dA / d) . (v_j - v_i),   dV_j/dt += (A e/2 + int y dA / d) . (v_j - v_i)
    """
    m, ne = dist.shape
    d = sep.shape[2]
    on_i = np.empty((m, ne))
    on_j = np.empty((m, ne))
    for s in prange(m):
        for e in range(ne):
            i, j = ends[s, e, 0], ends[s, e, 1]
            dd = dist[s, e]
            ra = 0.0
            rb = 0.0
            for c in range(d):
                dv = v[j, c] - v[i, c]
                ra += 0.5 * area[s, e] * sep[s, e, c] / dd * dv
                rb += first[s, e, c] / dd * dv
            on_i[s, e] = ra - rb
            on_j[s, e] = ra + rb
    return on_i, on_j


@njit(cache=True, parallel=True)
def face_exchange(ends, coef, value):
    """Flux coef_ij (value_j - value_i) into the first end of every piece (the second end gets minus it)."""
    m, ne = coef.shape
    out = np.empty((m, ne))
    for s in prange(m):
        for e in range(ne):
            out[s, e] = coef[s, e] * (value[ends[s, e, 1]] - value[ends[s, e, 0]])
    return out


@njit(cache=True)
def max_compression(ends, w, n):
    """Per particle max(0, -w) over its faces."""
    out = np.zeros(n)
    m, ne = w.shape
    for s in range(m):
        for e in range(ne):
            c = -w[s, e]
            if c > 0.0:
                i, j = ends[s, e, 0], ends[s, e, 1]
                if c > out[i]:
                    out[i] = c
                if c > out[j]:
                    out[j] = c
    return out

