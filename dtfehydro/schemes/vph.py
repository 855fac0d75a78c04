"""Voronoi particle hydrodynamics (Hess & Springel 2010, MNRAS 406, 2289) on the Delaunay tessellation.

The reference for what continuous volumes buy (docs/noise.md §5): the density is rho_i = m_i / V_i with V_i
the volume of particle i's Voronoi cell, built from the same Delaunay tessellation as the DTFE scheme
(:mod:`dtfehydro.mesh.voronoi`). V_i is continuous in the positions (a face created by a flip starts with
zero area), unlike the DTFE star volume W_i. From the Lagrangian sum m v^2/2 - sum m u(rho_i) (paper Eq. 6-7
with the Voronoi density) follow the face forces and the energy equation (docs/voronoi.md §3):

    m_i dv_i/dt = -sum_j [A_ij ((P_i + P_j)/2 + q_ij) e_ij + (P_j - P_i) A_ij c_ij / d_ij]
    m_i du_i/dt = -P_i dV_i/dt + sum_j (1/2) A_ij q_ij max(0, -w_ij) + conduction,

c_ij the face centroid's offset from the edge midpoint, e_ij the unit vector from i to j, w_ij the normal
relative velocity. The force vanishes exactly for a uniform pressure and is -V_i grad P exactly for a
linear one, on any particle arrangement. q_ij is the Monaghan (1992) viscosity on approaching faces,
q = f_ij rho_ij max(0, -w) (alpha c_ij + beta max(0, -w)), with f_ij the mean shock switch of the two ends
(1 without the switch). Momentum and total energy are conserved exactly.
"""
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..estimators.kernels import neighbour_sphere_radius
from ..mesh.tessellator import Tessellator
from ..mesh.voronoi import VoronoiFaces
from .base import ForceTerms, HydroScheme
from .conduction import face_conductances
from .faces import face_forces, face_volume_rates, max_compression, normal_velocities
from .keys import MONAGHAN_KEYS, NOISE_KEYS, SHOCK_SWITCH_KEYS, TESSELLATION_KEYS
from .noise import NoiseControl


@dataclass
class VPHGeometry:
    """Tessellation, Voronoi faces and densities of one step."""

    tess: object
    faces: VoronoiFaces
    density: np.ndarray  # m_i / V_i (N,)
    conduction_pairs: tuple | None = None  # (i, j, G_ij) of the thermal conduction, built on demand

    @property
    def n_elements(self):
        """Number of simplices (reported per step)."""
        return len(self.tess.simplices)

    def take_halo_values(self, refresh):
        """On a rank of a distributed run: the Voronoi cell volumes and densities of the halo copies from their
        owners (``refresh``)."""
        self.faces.volumes, self.density = refresh(self.faces.volumes, self.density)

    @property
    def volumes(self):
        """Voronoi cell volumes V_i (N,)."""
        return self.faces.volumes

    @property
    def lengths(self):
        """Per-particle length V_i^(1/D) of the time-step criterion."""
        return self.faces.volumes ** (1.0 / self.tess.dim)


@njit(cache=True, parallel=True)
def _face_viscosity(ends, w, rho, c, f, alpha, beta):
    """q = f_ij rho_ij max(0, -w) (alpha c_ij + beta max(0, -w)) per face piece."""
    m, ne = w.shape
    out = np.zeros((m, ne))
    for s in prange(m):
        for e in range(ne):
            if w[s, e] < 0.0:
                i, j = ends[s, e, 0], ends[s, e, 1]
                comp = -w[s, e]
                out[s, e] = (0.25 * (f[i] + f[j]) * (rho[i] + rho[j])
                             * comp * (0.5 * alpha * (c[i] + c[j]) + beta * comp))
    return out


class VPHScheme(HydroScheme):
    """Voronoi particle hydrodynamics: geometry, face forces and the compatible energy equation.

    Parameters
    ----------
    gamma : float
        Adiabatic index.
    viscosity_alpha, viscosity_beta : float
        Linear and quadratic Monaghan coefficients of the face viscosity.
    tessellation, retriangulation : str
        As for the DTFE scheme.
    viscosity_switch, viscosity_switch_min, viscosity_switch_decay, conduction, conduction_switch, regularisation
        The noise control of :class:`~dtfehydro.schemes.noise.NoiseControl`.
    """

    name = "vph"
    parameters = {**TESSELLATION_KEYS, **MONAGHAN_KEYS, **SHOCK_SWITCH_KEYS, **NOISE_KEYS}

    def __init__(self, gamma, viscosity_alpha=1.0, viscosity_beta=2.0, tessellation="auto",
                 retriangulation="kinetic", viscosity_switch=None, viscosity_switch_min=0.05,
                 viscosity_switch_decay=0.1, conduction=0.5, conduction_switch=True, regularisation=0.0):
        super().__init__(gamma)
        self.alpha = float(viscosity_alpha)
        self.beta = float(viscosity_beta)
        self.tessellator = Tessellator(tessellation, kinetic=retriangulation == "kinetic")
        self.noise = NoiseControl(viscosity_switch is None or bool(viscosity_switch), viscosity_switch_min, viscosity_switch_decay, conduction,
                                  conduction_switch, regularisation)

    def geometry(self, x, m, box):
        """Re-triangulate; Voronoi faces, volumes and densities."""
        return self.geometry_of(self.tessellator(x, box), x, m)

    def geometry_of(self, tess, x, m):
        """Voronoi faces, volumes and densities of a given tessellation of x (a rank of a distributed run gives
        the certified simplices around its particles, in the serial canonical order)."""
        faces = VoronoiFaces.of(tess, x, moments=self.noise.kappa > 0.0)
        return VPHGeometry(tess, faces, m / faces.volumes)

    def _w(self, geo, v):
        f = geo.faces
        return normal_velocities(f.ends, f.separation, f.distance, np.ascontiguousarray(v, dtype=np.float64))

    def velocity_divergence(self, geo, v):
        """(div v)_i = (dV_i/dt) / V_i."""
        f = geo.faces
        on_i, on_j = face_volume_rates(f.ends, f.area, f.first, f.separation, f.distance,
                                       np.ascontiguousarray(v, dtype=np.float64))
        return f.sum(on_i, on_j) / f.volumes

    def auxiliary_fields(self):
        """The switches' fields (docs/noise.md §1-2)."""
        return self.noise.fields()

    def update_auxiliary(self, geo, u, v, aux, dt_previous):
        """Evolve the switches at the start of a step."""
        self.noise.update(self.velocity_divergence(geo, v), geo, geo.faces, self.sound_speed(geo, u), u, aux,
                          dt_previous)

    def forces(self, geo, u, v, aux=None):
        """Face forces with viscosity (and regularisation); ForceTerms(P_i, q per piece, conduction, shape)."""
        f = geo.faces
        P = self.pressure(geo, u)
        w = self._w(geo, v)
        switch = self.noise.viscosity_factors(aux, len(u))
        q = _face_viscosity(f.ends, w, geo.density, self.sound_speed(geo, u), switch, self.alpha, self.beta)
        pair = face_forces(f.ends, f.area, f.first, f.separation, f.distance, P, q)
        F = f.sum(pair, -pair)
        extra_F, heating, shape = self.noise.terms(geo, f, u, P, v, aux, w)
        return (F if extra_F is None else F + extra_F), ForceTerms(P, q, heating, shape)

    def internal_energy_rate(self, geo, terms, v):
        """m_i du_i/dt = -P_i dV_i/dt + viscous heating (+ conduction, + regularisation work) at velocities v."""
        f = geo.faces
        vv = np.ascontiguousarray(v, dtype=np.float64)
        on_i, on_j = face_volume_rates(f.ends, f.area, f.first, f.separation, f.distance, vv)
        w = normal_velocities(f.ends, f.separation, f.distance, vv)
        visc = -0.5 * f.area * terms.viscosity * w
        out = -terms.pressure * f.sum(on_i, on_j) + f.sum(visc, visc)
        return self.noise.energy_rate(f, terms, vv, out)

    def conductances(self, geo):
        """Thermal conduction across the Voronoi faces (docs/cooling.md §12), built once per geometry."""
        if geo.conduction_pairs is None:
            geo.conduction_pairs = face_conductances(geo.faces, len(geo.density))
        return geo.conduction_pairs

    def support_radius(self, geo, m):
        """Radius H of a sphere holding the default SPH neighbour number at the Voronoi density
        (docs/snapshots.md §3)."""
        return neighbour_sphere_radius(m, geo.density, geo.tess.dim)

    def signal_speed(self, geo, u, v, aux=None):
        """v_sig,i = c_i (1 + alpha f_i) + (1 + beta f_i) max_j max(0, -w_ij), f_i the shock switch (1 without
        it): the face viscosity damps relative velocities at a rate ~ 2 D alpha c / l, which an explicit step must
        resolve; at least the conduction's stability limit (docs/noise.md §2)."""
        comp = max_compression(geo.faces.ends, self._w(geo, v), geo.tess.n)
        c = self.sound_speed(geo, u)
        f = self.noise.viscosity_factors(aux, len(u)) if aux else np.ones(len(u))
        vsig = c * (1.0 + self.alpha * f) + (1.0 + self.beta * f) * comp
        return self.noise.signal_speed(geo, geo.faces, self.pressure(geo, u), v, geo.density * geo.volumes, vsig)
