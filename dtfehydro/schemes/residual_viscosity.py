"""The residual viscosity of the DTFE scheme: a friction on the velocity noise (docs/noise.md §7).

Across the Voronoi face of area A_ij between particles i and j (the same faces as the conduction), a
friction on the part of the velocity difference that a linear velocity field does not explain,

    f_ij = alpha rho_ij c_ij A_ij Delta_ij,   Delta_ij = (v_j - v_i) - (G_i + G_j)/2 (x_j - x_i),

acts on i (and -f_ij on j); rho_ij, c_ij are the pair's mean density and sound speed and G_i the velocity
gradient of particle i, the volume-weighted mean of the exact linear gradients of the simplices around it.
Any linear velocity field (uniform motion, rigid rotation, uniform shear or compression) has Delta = 0 and
feels nothing, so smooth flows keep their shear; particle-scale noise decays at a rate ~ alpha c / l. This is
the idea of the linearly reconstructed dissipation of modern SPH (Rosswog 2015, MNRAS 448, 3628), here as a
full-vector friction across the faces of the tessellation. The forces are pairwise antisymmetric, so momentum
is exact (angular momentum is not: f_ij need not lie along x_ij); their work is booked as heat, half at each
end, so total energy is exact.
"""
import numpy as np
from numba import njit, prange

from .faces import relative_projections


@njit(cache=True, parallel=True)
def _star_gradients(ptr, idx, simplices, gradients, v, W):
    """G_i = sum_{m∋i} sum_{k∈m} v_k (x) dV_m/dx_k / W_i (N, D, D), summed in the star's order."""
    n = ptr.shape[0] - 1
    k1, d = gradients.shape[1], gradients.shape[2]
    out = np.zeros((n, d, d))
    for i in prange(n):
        for a in range(ptr[i], ptr[i + 1]):
            s = idx[a] // k1
            for k in range(k1):
                p = simplices[s, k]
                for r in range(d):
                    for c in range(d):
                        out[i, r, c] += v[p, r] * gradients[s, k, c]
        for r in range(d):
            for c in range(d):
                out[i, r, c] /= W[i]
    return out


@njit(cache=True, parallel=True)
def _frictions(ends, area, sep, rho, c, G, v, alpha):
    """f_ij = alpha rho_ij c_ij A_ij Delta_ij on the first end of every face piece (M, E, D); the signed
    pieces of a face add up to its area."""
    m, ne = area.shape
    d = sep.shape[2]
    f = np.empty((m, ne, d))
    for s in prange(m):
        for e in range(ne):
            i, j = ends[s, e, 0], ends[s, e, 1]
            k = alpha * 0.25 * (rho[i] + rho[j]) * (c[i] + c[j]) * area[s, e]
            for a in range(d):
                lin = 0.0
                for b in range(d):
                    lin += 0.5 * (G[i, a, b] + G[j, a, b]) * sep[s, e, b]
                f[s, e, a] = k * (v[j, a] - v[i, a] - lin)
    return f


def particle_gradients(geo, v):
    """G_i (N, D, D): the volume-weighted mean over the simplices around particle i of their exact linear
    velocity gradients, V_m grad v_m = sum_k v_k (x) dV_m/dx_k. On a rank of a distributed run the halo
    copies, whose stars the rank does not hold, get their owners' values (``geo.halo_values``)."""
    ptr, idx = geo.tess.stars()
    v = np.ascontiguousarray(v, dtype=np.float64)
    G = _star_gradients(ptr, idx, geo.tess.simplices, geo.gradients, v, geo.W)
    return G if geo.halo_values is None else geo.halo_values(G)


def residual_forces(faces, rho, c, v, G, alpha):
    """The friction forces (N, D) and the per-piece forces f (M, E, D) that :func:`residual_heating` books.

    Parameters
    ----------
    faces : VoronoiFaces
        The Voronoi faces of the same tessellation.
    rho, c : ndarray (N,)
        Densities and sound speeds.
    v : ndarray (N, D)
        Velocities.
    G : ndarray (N, D, D)
        The particles' velocity gradients at v (:func:`particle_gradients`).
    alpha : float
        Strength of the friction.
    """
    v = np.ascontiguousarray(v, dtype=np.float64)
    f = _frictions(faces.ends, faces.area, faces.separation, rho, c, G, v, float(alpha))
    return faces.sum(f, -f), f


def residual_heating(faces, f, v):
    """m_i du_i/dt: the work f_ij . (v_j - v_i) of the frozen per-piece frictions f at velocities v, half to
    each end."""
    w = 0.5 * relative_projections(faces.ends, f, np.ascontiguousarray(v, dtype=np.float64))
    return faces.sum(w, w)
