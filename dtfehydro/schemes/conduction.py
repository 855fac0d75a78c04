"""Artificial conduction of internal energy across the Voronoi faces (docs/noise.md §2).

Price (2008, JCP 227, 10040) in the finite-volume form of the faces: across the face of area A_ij between
particles i and j,

    m_i du_i/dt = sum_j alpha_ij rho_ij A_ij v_ij (u_j - u_i),  v_ij = sqrt(2 |P_i - P_j| / (rho_i + rho_j)) + |w_ij|

with alpha_ij the mean of the particles' alpha_D (:class:`~dtfehydro.schemes.switches.ConductionSwitch`),
rho_ij the mean density and w_ij the normal relative velocity (the signal speed of SWIFT's SPHENIX). The
flux is antisymmetric, so total energy is conserved exactly; it does not depend on velocities beyond w, so
it enters the energy equation as a velocity-independent heating (``ForceTerms.heating``).

:func:`face_conductances` gives the same faces, one per Delaunay edge, to the physical thermal conduction
of :mod:`dtfehydro.cooling.conduction`.
"""
import numpy as np
from numba import njit, prange

from .faces import face_exchange


@njit(cache=True, parallel=True)
def _coefficients(ends, area, rho, P, alpha, w):
    m, ne = area.shape
    out = np.empty((m, ne))
    for s in prange(m):
        for e in range(ne):
            i, j = ends[s, e, 0], ends[s, e, 1]
            rsum = rho[i] + rho[j]
            speed = np.sqrt(2.0 * abs(P[i] - P[j]) / rsum) + abs(w[s, e])
            out[s, e] = 0.25 * (alpha[i] + alpha[j]) * rsum * area[s, e] * speed
    return out


def conduction_rate(faces, rho, P, u, alpha, w):
    """m_i du_i/dt of the artificial conduction (module docstring).

    Parameters
    ----------
    faces : VoronoiFaces
        The faces of the tessellation.
    rho, P, u, alpha : ndarray (N,)
        Densities, pressures, specific internal energies and conduction coefficients alpha_D.
    w : ndarray (M, E)
        Normal relative velocities of the face pieces.

    Returns
    -------
    ndarray (N,)
    """
    flux = face_exchange(faces.ends, _coefficients(faces.ends, faces.area, rho, P, alpha, w), u)
    return faces.sum(flux, -flux)


def laplacian(faces, values):
    """Finite-volume Laplacian sum_j A_ij (a_j - a_i) / (d_ij V_i) of particle values a (exact for
    quadratic fields on a lattice; consistent in general)."""
    flux = face_exchange(faces.ends, faces.area / faces.distance, values)
    return faces.sum(flux, -flux) / faces.volumes



def conduction_signal_speed(faces, rho, P, m, alpha, w, lengths):
    """The signal speed l_i K_i / 2 that keeps the explicit conduction stable: K_i = sum_j kappa_ij / m_i is the
    particle's conductance with the largest alpha_D, so that with the CFL time step dt K_i <= 2 C_CFL."""
    k = _coefficients(faces.ends, np.abs(faces.area), rho, P, np.full(len(m), alpha), w)
    return 0.5 * lengths * faces.sum(k, k) / m


def face_conductances(faces, n):
    """Thermal-conduction pairs of the Voronoi faces (docs/cooling.md §12): every Delaunay edge (i < j) once,
    with its geometric conductance G_ij = A_ij / d_ij, A_ij the face area summed over its signed pieces.

    Returns
    -------
    i, j : ndarray (E,) int64
    G : ndarray (E,)
    """
    ends = faces.ends.reshape(-1, 2)
    lo, hi = np.minimum(ends[:, 0], ends[:, 1]), np.maximum(ends[:, 0], ends[:, 1])
    keys, inverse = np.unique(lo * np.int64(n) + hi, return_inverse=True)
    G = np.bincount(inverse.ravel(), weights=(faces.area / faces.distance).ravel(), minlength=len(keys))
    return keys // n, keys % n, G
