"""The pressure force on the volume offsets of flip relaxation (``offset_force``, docs/noise.md §9).

With a volume offset delta_i (docs/noise.md §4) particle i carries the mass of its effective volume
W_i/(D+1) + delta_i, but the Eq. 9 force on it is that of its Delaunay star alone: for a linear pressure field
it is exactly F_i = -(W_i/(D+1)) grad P, so the particle's acceleration is -grad P / (rho_i (1 + eps_i)) with
eps_i = (D+1) delta_i / W_i. The flips that made the offset gave that share of the pressure force to the
neighbours whose stars took the volume. This term gives it back:

    dF_i = alpha w_i eps_i F^P_i - (m_i / M) sum_k alpha w_k eps_k F^P_k,

with F^P the Eq. 9 pressure force (without the viscosity). For a linear field the first part is
-alpha w_i delta_i grad P, so with alpha = 1 the acceleration is -grad P / rho_i of the effective volume where
w_i = 1. The weight w_i = c_i / (c_i + K l_i max(0, -(div v)_i)) fades the term in compressions, where the
offsets hide real compressions (behind a shock) rather than flips of a shearing flow. The
second part keeps the momentum exact; the sum is one of noise that vanishes for a uniform gradient, since
sum_k delta_k = 0. The work of dF at the velocities of the energy equation is booked in place, relative to
the mean velocity of the particle's star,

    m_i du_i/dt -= dF_i . (v_i - vbar_i),   vbar_i = sum_{m∋i} V_m <v>_m / W_i,

and what that leaves, R = sum_i dF_i . vbar_i, is shared over the particles in proportion to m_i u_i. So the
total energy is exact and the term is Galilean invariant (dF depends on v only through div v, and R does not
change under a boost because sum_i dF_i = 0). It vanishes under a uniform pressure (F^P = 0, so the paper's
zero-force property holds with it) and in 1D (no flips, no offsets).
"""
import numpy as np
from numba import njit, prange


#: K of the compression weights c_i / (c_i + K l_i max(0, -(div v)_i)): in a compression the offsets hide real
#: compressions (the close pairs behind a shock), so the term fades there (docs/noise.md §9, measured 3-30).
COMPRESSION_CUT = 10.0


@njit(cache=True, parallel=True)
def _star_mean_velocities(ptr, idx, simplices, volumes, v, W):
    """vbar_i = sum_{m∋i} V_m <v>_m / W_i (N, D), <v>_m the mean of simplex m's vertex velocities."""
    n = ptr.shape[0] - 1
    k1, d = simplices.shape[1], v.shape[1]
    out = np.zeros((n, d))
    for i in prange(n):
        for a in range(ptr[i], ptr[i + 1]):
            s = idx[a] // k1
            w = volumes[s] / k1
            for k in range(k1):
                p = simplices[s, k]
                for c in range(d):
                    out[i, c] += w * v[p, c]
        for c in range(d):
            out[i, c] /= W[i]
    return out


def compression_weights(c, lengths, div):
    """c_i / (c_i + K l_i max(0, -(div v)_i)), K = COMPRESSION_CUT: 1 where the particle is not compressed."""
    comp = COMPRESSION_CUT * lengths * np.maximum(-div, 0.0)
    return np.divide(c, c + comp, out=np.ones_like(c), where=comp > 0.0)


def offset_forces(geo, pressure_sums, offsets, alpha):
    """dF (N, D): the pressure force on the volume offsets (module docstring), momentum kept exactly.

    Parameters
    ----------
    geo : DTFEGeometry
        Tessellation, simplex-volume gradients, star volumes W_i and masses of the step.
    pressure_sums : ndarray (M,)
        sum of P_k over the vertices of each simplex (what the Eq. 9 force of :meth:`DTFEScheme.forces` uses).
    offsets : ndarray (N,)
        The volume offsets delta_i, times their :func:`compression_weights`.
    alpha : float
        Strength (1: the whole offset volume feels the pressure gradient).
    """
    d = geo.tess.dim
    fp = geo.tess.star_sum_vectors(pressure_sums / (d + 1), geo.gradients)
    dF = (alpha * (d + 1) * offsets / geo.W)[:, None] * fp
    mass = geo.total(geo.mass)
    net = [geo.total(dF[:, c]) for c in range(d)]
    for c in range(d):
        dF[:, c] -= geo.mass * (net[c] / mass)
    return dF


def offset_heating(geo, dF, v, pressure):
    """m_i du_i/dt: minus the work of the frozen offset forces dF at velocities v, booked in place relative to
    the star's mean velocity, the remainder shared in proportion to m_i u_i (module docstring)."""
    v = np.ascontiguousarray(v, dtype=np.float64)
    ptr, idx = geo.tess.stars()
    vbar = _star_mean_velocities(ptr, idx, geo.tess.simplices, geo.volumes, v, geo.W)
    local = np.einsum("id,id->i", dF, v - vbar)
    rest = geo.total(np.einsum("id,id->i", dF, vbar))
    share = geo.mass * pressure / geo.density  # (gamma - 1) m_i u_i
    return -local - share * (rest / geo.total(share))
