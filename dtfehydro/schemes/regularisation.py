"""A conservative regularisation term that steers particles towards the centroids of their Voronoi cells
(docs/noise.md §3; after Hess & Springel 2010, MNRAS 406, 2289, with the cell's second moment as the shape
measure, the energy of centroidal Voronoi tessellations).

For particle i with Voronoi cell V_i (volume V_i, centroid s_i) the term adds to the Lagrangian the energy

    E = sum_i w_i J_i,   J_i = int_{V_i} |x - x_i|^2 dV - S_D V_i^(1 + 2/D),   w_i = kappa P_i / V_i^(2/D)

J_i = V_i |x_i - s_i|^2 + (the cell's second moment about its centroid - that of a ball of its volume): it
is smallest for a particle at the centroid of a round cell, and it does not change under a uniform
compression of a cell (S_D = 1/12, 1/(2 pi), (3/5)(3/(4 pi))^(2/3) in 1, 2, 3D is the moment of the ball),
so it adds no pressure. The weights are frozen within each force evaluation. The forces are the exact
gradients -dE/dx at fixed w, pairwise antisymmetric across each face (momentum conserved exactly), and
the work they do is booked into the particles' internal energy, m_i du_i/dt = w_i dJ_i/dt (total energy
conserved exactly with the integrator's compatible update). With the Voronoi face moments of
:func:`dtfehydro.mesh.voronoi.voronoi_pieces` (y = x - M on the face between a and b, e from a to b):

    dI_a/dx_b = -G_ba / d,   G_ba = int_face |x - x_b|^2 (x - x_b) dA
              = int |y|^2 y + (d^2/4) int y - (d/2) e int |y|^2 - (d^3/8) A e
    dV_a/dx_b = A e / 2 - (int y dA) / d
"""
from typing import NamedTuple

import numpy as np
from numba import njit, prange

#: Normalised second moment S_D = int_ball |x|^2 dV / V^(1 + 2/D) of a ball.
BALL_MOMENT = {1: 1.0 / 12.0, 2: 1.0 / (2.0 * np.pi), 3: 0.6 * (3.0 / (4.0 * np.pi)) ** (2.0 / 3.0)}


class ShapeTerms(NamedTuple):
    """What the force evaluation hands to the energy equation: the frozen weights w_i and the per-piece
    derivatives dJ_a/dx_b and dJ_b/dx_a (M, E, D)."""

    weights: np.ndarray
    d_first: np.ndarray
    d_second: np.ndarray


@njit(cache=True, parallel=True)
def _shape_derivatives(ends, area, first, second, third, sep, dist, V, ball):
    """dJ_a/dx_b and dJ_b/dx_a of every face piece (module docstring)."""
    m, ne = dist.shape
    d = sep.shape[2]
    p = 1.0 + 2.0 / d
    da = np.empty((m, ne, d))
    db = np.empty((m, ne, d))
    for s in prange(m):
        for e in range(ne):
            a, b = ends[s, e, 0], ends[s, e, 1]
            dd = dist[s, e]
            ka = ball * p * V[a] ** (p - 1.0)
            kb = ball * p * V[b] ** (p - 1.0)
            for c in range(d):
                ec = sep[s, e, c] / dd
                base = third[s, e, c] + 0.25 * dd * dd * first[s, e, c]
                spin = 0.5 * dd * ec * second[s, e] + 0.125 * dd * dd * dd * area[s, e] * ec
                # dI_a/dx_b = -G_ba/d, dI_b/dx_a = -G_ab/d; dV_a/dx_b, dV_b/dx_a
                dia = -(base - spin) / dd
                dib = -(base + spin) / dd
                dva = 0.5 * area[s, e] * ec - first[s, e, c] / dd
                dvb = -(0.5 * area[s, e] * ec + first[s, e, c] / dd)
                da[s, e, c] = dia - ka * dva
                db[s, e, c] = dib - kb * dvb
    return da, db


@njit(cache=True, parallel=True)
def _pair_forces(ends, w, da, db):
    """Force on the first end of every piece, -(w_b dJ_b/dx_a - w_a dJ_a/dx_b) (the second end: minus it)."""
    m, ne, d = da.shape
    out = np.empty((m, ne, d))
    for s in prange(m):
        for e in range(ne):
            a, b = ends[s, e, 0], ends[s, e, 1]
            for c in range(d):
                out[s, e, c] = w[a] * da[s, e, c] - w[b] * db[s, e, c]
    return out


@njit(cache=True, parallel=True)
def _energy_booking(ends, w, da, db, v):
    """w_a dJ_a/dx_b . (v_b - v_a) for the first end and w_b dJ_b/dx_a . (v_a - v_b) for the second."""
    m, ne, d = da.shape
    on_a = np.empty((m, ne))
    on_b = np.empty((m, ne))
    for s in prange(m):
        for e in range(ne):
            a, b = ends[s, e, 0], ends[s, e, 1]
            ra = 0.0
            rb = 0.0
            for c in range(d):
                dv = v[b, c] - v[a, c]
                ra += da[s, e, c] * dv
                rb -= db[s, e, c] * dv
            on_a[s, e] = w[a] * ra
            on_b[s, e] = w[b] * rb
    return on_a, on_b


def shape_weights(kappa, P, volumes, dim):
    """w_i = kappa P_i / V_i^(2/D)."""
    return kappa * P / volumes ** (2.0 / dim)


def shape_forces(faces, weights):
    """The regularisation forces -dE/dx_i (N, D) and the terms the energy equation needs.

    Parameters
    ----------
    faces : VoronoiFaces
        The Voronoi faces of the tessellation.
    weights : ndarray (N,)
        The frozen weights w_i (:func:`shape_weights`).

    Returns
    -------
    F : ndarray (N, D)
    terms : ShapeTerms
    """
    d = faces.tess.dim
    da, db = _shape_derivatives(faces.ends, faces.area, faces.first, faces.second, faces.third, faces.separation,
                                faces.distance, faces.volumes, BALL_MOMENT[d])
    f = _pair_forces(faces.ends, weights, da, db)
    return faces.sum(f, -f), ShapeTerms(weights, da, db)


def shape_energy_rate(faces, terms, v):
    """m_i du_i/dt = w_i dJ_i/dt at velocities v: the work of the regularisation forces, booked as heat."""
    on_a, on_b = _energy_booking(faces.ends, terms.weights, terms.d_first, terms.d_second,
                                 np.ascontiguousarray(v, dtype=np.float64))
    return faces.sum(on_a, on_b)


def shape_measure(faces):
    """J_i of every cell (N,): (D + 2) I_i = sum_j (d_ij / 2) int_face |x - x_i|^2 dA, minus S_D V_i^(1+2/D)."""
    d = faces.tess.dim
    s = (0.5 * faces.distance) * (faces.second + 0.25 * faces.distance**2 * faces.area)
    inertia = faces.sum(s, s) / (d + 2.0)
    return inertia - BALL_MOMENT[d] * faces.volumes ** (1.0 + 2.0 / d)
