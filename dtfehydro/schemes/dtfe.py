"""DTFE particle hydrodynamics (paper Sect. 4).

Density rho_i = (D+1) m_i / W_i (Eq. 4). Forces from the Lagrangian (Eq. 6-9) with the particle mass
restored and the exact simplex-volume gradients (docs/dtfe.md §3-4):

    m_i dv_i/dt = 1/(D+1) sum_{m∋i} P(T_m) dV_m/dx_i ,  P(T_m) = sum_{j∈m} P_j + (D+1) q_m

and the energy equation that makes the pair exactly conservative,

    m_i du_i/dt = -1/(D+1) sum_{m∋i} (P_i + q_m) dV_m/dt ,  dV_m/dt = sum_{k∈m} dV_m/dx_k . v_k .

q_m is a von Neumann-Richtmyer quadratic plus a linear (Landshoff) viscosity on compressing simplices,
built from the simplex's exact divergence (div v)_m = (1/V_m) dV_m/dt (docs/viscosity.md §1):

    q_m = rho_m [C2 (l_m div)^2 - C1 c_m l_m div]  if div < 0, else 0,  l_m = V_m^(1/D).

The time step uses the well-conditioned compression rate of each particle's contiguous Voronoi cell,
(div v)_i = (dW_i/dt) / W_i, not that of single (possibly flat) simplices.

It vanishes for uniform expansion (div > 0) and rigid motion (dV_m/dt = 0), and its heating
-q_m dV_m/dt/(D+1) is never negative.

Noise control (docs/noise.md), each behind its own ``Hydro`` key: the shock switch multiplies q_m by the
mean switch of the simplex's vertices; conduction and the centroidal regularisation work on the Voronoi
faces of the same tessellation; where a re-triangulation changes a particle's star volume W_i,
``flip_relaxation`` absorbs the jump in a volume offset that relaxes towards the Voronoi cell
(``flip_relaxation_target``), ``offset_force`` lets the pressure gradient act on the offset
(:mod:`~dtfehydro.schemes.offset_force`), and ``flip_remap`` keeps (a fraction of) its pressure
(:meth:`DTFEScheme.topology_changed`); ``residual_viscosity`` is a friction across the faces on the part of
the velocity field that is not linear (:mod:`~dtfehydro.schemes.residual_viscosity`). The defaults (flip
relaxation with the offset force, conduction and the residual viscosity) were chosen from the measurements
of docs/noise.md §0, §7, §9 and §10; flip relaxation, conduction and the residual viscosity off give the
paper's scheme.
"""
from dataclasses import dataclass

import numpy as np

from ..estimators.dtfe import contiguous_volumes
from ..estimators.kernels import neighbour_sphere_radius
from ..mesh.simplices import simplex_sums, volume_gradients, volume_rates
from ..mesh.tessellator import Tessellator
from ..mesh.voronoi import VoronoiFaces
from ..parallel.reductions import index_sum
from ..parameters import Key, non_negative
from .base import ForceTerms, HydroScheme
from .conduction import face_conductances
from .keys import BALSARA_KEYS, FLIP_REMAP_KEYS, NOISE_KEYS, SHOCK_SWITCH_KEYS, TESSELLATION_KEYS
from .noise import NoiseControl
from .offset_force import compression_weights, offset_forces, offset_heating
from .residual_viscosity import particle_gradients, residual_forces, residual_heating
from .switches import balsara_factors

#: Snapshot name of the volume offsets of ``flip_relaxation``.
VOLUME_OFFSET = "VolumeOffset"

#: Bounds of the volume offsets in units of W_i/(D+1): the effective volume stays within 5 % and 21 x W_i/(D+1).
OFFSET_BOUNDS = (-0.95, 20.0)


def _stable_friction(alpha):
    """The residual viscosity is explicit and has no time-step term of its own: with the CFL step its rate
    obeys dt K_i <= 1.6 alpha (measured, docs/noise.md §7-8), so alpha <= 0.5 keeps dt K_i <= 0.8."""
    return None if 0.0 <= alpha <= 0.5 else "must be in [0, 0.5] (the explicit friction's stability limit)"


@dataclass
class DTFEGeometry:
    """Everything the scheme derives from the positions alone (one tessellation per step)."""

    tess: object
    volumes: np.ndarray     # V_m (M,)
    gradients: np.ndarray   # dV_m/dx_k (M, D+1, D)
    W: np.ndarray           # contiguous Voronoi volumes W_i (N,)
    density: np.ndarray     # rho_i (N,)
    faces: VoronoiFaces | None = None  # the Voronoi faces, when conduction or regularisation need them
    mass: np.ndarray | None = None     # m_i (N,): the densities with a volume offset and the lengths
    positions: np.ndarray | None = None  # x_i (N, D), to build the faces on demand
    conduction_pairs: tuple | None = None  # (i, j, G_ij) of the thermal conduction, built on demand
    particle_sum: object = None  # sum over all particles of a per-particle array (None: np.sum; set across ranks)
    halo_values: object = None  # on a rank of a distributed run: per-particle arrays with the halo entries set
    #                             from their owners (None: serial, nothing to set)

    @property
    def n_elements(self):
        """Number of simplices (reported per step)."""
        return len(self.tess.simplices)

    @property
    def lengths(self):
        """Per-particle length (m_i/rho_i)^(1/D) of the time step, the switches and the offset relaxation:
        (W_i/(D+1))^(1/D), or with a volume offset that of the effective volume W_i + (D+1) delta_i, which sets
        the particle's pressure response (docs/noise.md §8; the raw W_i of a particle squeezed by flips can be
        20x smaller and would set a needlessly short step)."""
        d = self.tess.dim
        return (self.mass / self.density) ** (1.0 / d)

    def take_halo_values(self, refresh):
        """On a rank of a distributed run: the star volumes and densities of the halo copies from their owners
        (``refresh``)."""
        self.W, self.density = refresh(self.W, self.density)

    def total(self, values):
        """The sum over all particles of values (N,) in particle order (:func:`~dtfehydro.parallel.reductions.
        index_sum`); on a rank of a distributed run the same sum over every rank's particles (``particle_sum``)."""
        return index_sum(values) if self.particle_sum is None else self.particle_sum(values)


class DTFEScheme(HydroScheme):
    """DTFE hydro scheme: geometry, forces and the compatible energy equation.

    Parameters
    ----------
    gamma : float
        Adiabatic index.
    viscosity_C1, viscosity_C2 : float
        Linear (Landshoff) and quadratic (von Neumann-Richtmyer) viscosity coefficients.
    tessellation : str
        Triangulation backend, one of :data:`dtfehydro.mesh.tessellation.BACKENDS`.
    retriangulation : str
        ``"kinetic"``: update the previous step's tessellation (periodic 2D and 3D boxes, same result);
        ``"rebuild"``: build a new one every step.
    viscosity_switch, viscosity_switch_min, viscosity_switch_decay, conduction, conduction_switch, regularisation
        The noise control of :class:`~dtfehydro.schemes.noise.NoiseControl`.
    flip_remap : float
        Fraction of the pressure kept at topology changes (:meth:`topology_changed`).
    flip_relaxation : float
        Relaxation time of the volume offsets in units of l_i/c_i (0: off; :meth:`topology_changed`).
    flip_relaxation_compression : float
        Further relaxation rate of the offsets, in units of the compression rate max(0, -(div v)_i) (0: off).
    flip_relaxation_target : str
        What the effective volume relaxes to: ``"star"``, W_i/(D+1) (the offsets relax to 0), or ``"voronoi"``,
        the Voronoi cell volume V_i (the offsets relax to V_i - W_i/(D+1); :meth:`update_auxiliary`).
    offset_force : float
        Strength of the pressure force on the volume offsets (0: off; :mod:`~dtfehydro.schemes.offset_force`).
    residual_viscosity : float
        Strength alpha of the friction on the non-linear part of the velocity field (0: off).
    balsara_switch : bool
        Multiply q_m by the mean Balsara factor of its vertices (:meth:`balsara_factors`).
    """

    name = "dtfe"
    parameters = {
        **TESSELLATION_KEYS,
        "viscosity_C1": Key(float, 0.25, non_negative, doc="DTFE: linear (Landshoff) viscosity coefficient"),
        "viscosity_C2": Key(float, 1.0, non_negative, doc="DTFE: quadratic (von Neumann-Richtmyer) coefficient"),
        "residual_viscosity": Key(float, 0.02, _stable_friction,
                                  doc="DTFE: friction alpha (0 to 0.5) across the Voronoi faces on the part of the "
                                      "velocity differences that the particles' linear velocity gradients do not "
                                      "explain (0: off)"),
        **SHOCK_SWITCH_KEYS, **BALSARA_KEYS, **NOISE_KEYS, **FLIP_REMAP_KEYS,
    }

    #: cap on the compression speed l_m |div v|_m in units of c_m: a sliver about to flip has an unbounded
    #: rate, and an unbounded q would need an unbounded time-step restriction
    max_compression = 2.0

    def __init__(self, gamma, viscosity_C1=0.25, viscosity_C2=1.0, tessellation="auto", retriangulation="kinetic",
                 viscosity_switch=None, viscosity_switch_min=0.05, viscosity_switch_decay=0.1, conduction=0.5,
                 conduction_switch=True, regularisation=0.0, flip_remap=0.0, flip_relaxation=300.0,
                 flip_relaxation_compression=0.0, flip_relaxation_target="voronoi", offset_force=1.0,
                 residual_viscosity=0.02, balsara_switch=True):
        super().__init__(gamma)
        self.C1 = float(viscosity_C1)
        self.C2 = float(viscosity_C2)
        self.tessellator = Tessellator(tessellation, kinetic=retriangulation == "kinetic")
        self.noise = NoiseControl(bool(viscosity_switch), viscosity_switch_min, viscosity_switch_decay, conduction,
                                  conduction_switch, regularisation)
        self.flip_remap = float(flip_remap)
        self.flip_relaxation = float(flip_relaxation)
        self.flip_relaxation_compression = float(flip_relaxation_compression)
        self.voronoi_target = flip_relaxation > 0.0 and flip_relaxation_target == "voronoi"
        self.offset_force = float(offset_force)
        self.residual_viscosity = float(residual_viscosity)
        self.balsara_switch = balsara_switch is None or bool(balsara_switch)  # the key's None: on

    def geometry(self, x, m, box):
        """Re-triangulate and compute volumes, gradients, W_i and the DTFE densities.

        The tessellation is the Delaunay tessellation of x in canonical order however it was obtained
        (kinetic update or rebuild), so the method never changes the result.
        """
        return self.geometry_of(self.tessellator(x, box), x, m)

    def geometry_of(self, tess, x, m):
        """Volumes, gradients, W_i and the DTFE densities of a given tessellation of x (a rank of a distributed
        run gives the certified simplices around its particles, in the serial canonical order)."""
        vol, grad = volume_gradients(tess.vertex_coordinates(x))
        W = contiguous_volumes(tess, x, volumes=vol)
        need = self.noise.needs_faces or self.residual_viscosity > 0.0 or self.voronoi_target
        faces = VoronoiFaces.of(tess, x, moments=self.noise.kappa > 0.0) if need else None
        return DTFEGeometry(tess, vol, grad, W, (tess.dim + 1) * m / W, faces, m, x)

    def volume_rates(self, geo, v):
        """dV_m/dt for velocities v (docs/dtfe.md §3)."""
        return volume_rates(geo.gradients, geo.tess.simplices, np.ascontiguousarray(v, dtype=np.float64))

    def vertex_divergence(self, geo, rate):
        """(div v)_i = (dW_i/dt) / W_i, the compression rate of each particle's contiguous Voronoi cell."""
        return geo.tess.star_sum(rate) / geo.W

    def velocity_divergence(self, geo, v):
        """(div v)_i of the contiguous Voronoi cells, the indicator of the shock switch."""
        return self.vertex_divergence(geo, self.volume_rates(geo, v))

    def auxiliary_fields(self):
        """The switches' fields (docs/noise.md §1-2) and the volume offsets of ``flip_relaxation`` (§4)."""
        return {**self.noise.fields(), **({VOLUME_OFFSET: 0.0} if self.flip_relaxation > 0.0 else {})}

    def update_auxiliary(self, geo, u, v, aux, dt_previous):
        """Evolve the switches and relax the volume offsets at the start of a step, towards
        :meth:`offset_target`, at the rate c_i/(tau l_i) plus k max(0, -(div v)_i) with
        ``flip_relaxation_compression`` k (docs/noise.md §4, §10)."""
        if self.flip_relaxation > 0.0:  # a geometry built from the positions alone (a restart) takes the offsets
            self._offset_density(geo, aux)  # first, so the lengths are the same as in an uninterrupted run
        c = self.sound_speed(geo, u)
        div = self.velocity_divergence(geo, v)
        self.noise.update(div, geo, geo.faces, c, u, aux, dt_previous)
        if self.flip_relaxation > 0.0:
            delta = aux[VOLUME_OFFSET]
            rate = c / (self.flip_relaxation * geo.lengths) + self.flip_relaxation_compression * np.maximum(-div, 0.0)
            change = (delta - self.offset_target(geo)) * np.expm1(-dt_previous * rate)
            # the offsets sum to zero; what the unequal rates leave over is shared in proportion to W_i
            aux[VOLUME_OFFSET] = delta + change - geo.W * (geo.total(change) / geo.total(geo.W))
            self._offset_density(geo, aux)

    def offset_target(self, geo):
        """The offsets the relaxation tends to: 0 (the effective volume W_i/(D+1) + delta_i relaxes to the star
        share W_i/(D+1), which jumps at every flip), or with ``flip_relaxation_target: voronoi`` V_i - W_i/(D+1),
        V_i the Voronoi cell volume, continuous in the positions, so what relaxes is continuous too and no
        flip jump is ever released (docs/noise.md §10). Both sum to zero: sum_i V_i = sum_i W_i/(D+1) = V."""
        if not self.voronoi_target:
            return 0.0
        return geo.faces.volumes - geo.W / (geo.tess.dim + 1)

    def _offset_density(self, geo, aux):
        """rho_i = (D+1) m_i / (W_i + (D+1) delta_i): the density with the particle's volume offset, the offset
        kept within OFFSET_BOUNDS x W_i/(D+1) (so the effective volume stays positive); what the bound removes is
        shared in proportion to W_i, keeping sum_i delta_i = 0 (docs/noise.md §4: a tight bound makes the shared
        excess a net flow of volume into quiet regions)."""
        d1 = geo.tess.dim + 1
        delta = aux[VOLUME_OFFSET]
        lo, hi = OFFSET_BOUNDS
        bounded = np.clip(delta, lo * geo.W / d1, hi * geo.W / d1)
        aux[VOLUME_OFFSET] = bounded + geo.W * (geo.total(delta - bounded) / geo.total(geo.W))
        geo.density = d1 * geo.mass / (geo.W + d1 * aux[VOLUME_OFFSET])

    def _old_star_volumes(self, geo_old, x_old, x_moved):
        """W'_i: the star volumes of the old simplices at the moved positions (signed, relative to their
        orientation before the drift, so they are defined however the particles moved)."""
        tess = geo_old.tess
        return tess.star_sum(tess.signed_volumes(x_moved) * np.sign(tess.signed_volumes(x_old)))

    def topology_changed(self, geo_old, geo_new, x_old, x_moved, m, u, aux=None):
        """Pressure-keeping remap of u where the drift changed the tessellation (docs/noise.md §4).

        W'_i, the star volume of the old simplices at the moved positions (signed, so it is defined however
        they moved), differs from the new W_i only where the topology changed. There u_i becomes
        u_i (W_i / W'_i)^beta (1 + eps): beta = 1 keeps P_i, beta = 0 (off) keeps u_i; the common factor eps
        over the changed particles keeps the total internal energy exact (it is second order in the
        pressure's curvature, since both tessellations integrate a linear field exactly). In violent flows a
        step can change W_i by large factors; the remap factor is bounded to [1/2, 2].

        With ``flip_relaxation`` the jump W_i - W'_i goes instead into the particle's volume offset delta_i,
        rho_i = (D+1) m_i / (W_i + (D+1) delta_i), so the density and the pressure stay continuous; the offset
        relaxes at the rate c_i / (tau l_i) (:meth:`update_auxiliary`) at fixed u, the sum of the changes shared
        back in proportion to W_i. Both changes keep the total energy, and sum_i delta_i = 0 (a flip moves volume
        between particles), so sum_i m_i/rho_i = V.
        """
        if self.flip_remap == 0.0 and self.flip_relaxation == 0.0:
            return u
        W_old = self._old_star_volumes(geo_old, x_old, x_moved)
        if self.flip_relaxation > 0.0:  # the offset takes the jump: W + (D+1) delta stays continuous
            aux[VOLUME_OFFSET] = aux[VOLUME_OFFSET] - (geo_new.W - W_old) / (geo_new.tess.dim + 1)
            self._offset_density(geo_new, aux)
        if self.flip_remap == 0.0:
            return u
        ratio = geo_new.W / W_old
        changed = np.abs(ratio - 1.0) > 1e-10
        scaled = np.where(changed, u * np.clip(ratio ** self.flip_remap, 0.5, 2.0), 0.0)
        # the totals over the changed particles are sums over all of them (ordered, so across ranks too)
        before, after = geo_new.total(np.where(changed, m * u, 0.0)), geo_new.total(m * scaled)
        if after == 0.0:  # nothing changed anywhere
            return u
        eps = before / after - 1.0
        return np.where(changed, scaled * (1.0 + eps), u)

    def viscous_pressure(self, geo, u, v, switch=None):
        """q_m >= 0 on compressing simplices (von Neumann-Richtmyer + linear term), zero elsewhere.

        Built from the simplex's own exact divergence (div v)_m = (dV_m/dt) / V_m and l_m = V_m^(1/D)
        (docs/viscosity.md §1). On the flat "sliver" simplices of 3D tessellations this is large exactly where
        a flip is about to happen, which damps the pressure noise that flips inject.
        """
        d = geo.tess.dim
        simp = geo.tess.simplices
        vol = geo.volumes
        div = np.divide(self.volume_rates(geo, v), vol, out=np.zeros_like(vol), where=vol > 0)
        c_m = simplex_sums(self.sound_speed(geo, u), simp) / (d + 1)
        comp = np.clip(vol ** (1.0 / d) * div, -self.max_compression * c_m, 0.0)
        rho_m = simplex_sums(geo.density, simp) / (d + 1)
        q = rho_m * (self.C2 * comp**2 - self.C1 * c_m * comp)
        return q if switch is None else q * (simplex_sums(switch, simp) / (d + 1))

    @staticmethod
    def balsara_factors(geo, c, G):
        """Balsara factors B_i (switches.balsara_factors) for sound speeds c from G_i (N, D, D), the volume-weighted
        mean of the exact linear velocity gradients of the simplices around i: div = tr G_i, |curl| = |G_i - G_i^T|
        / sqrt 2."""
        A = G - np.transpose(G, (0, 2, 1))
        curl = np.sqrt(0.5 * np.sum(A * A, axis=(1, 2)))
        return balsara_factors(np.trace(G, axis1=1, axis2=2), curl, c, geo.lengths)

    def forces(self, geo, u, v, aux=None):
        """F_i = m_i dv_i/dt (Eq. 9 with viscosity); returns (F, ForceTerms(P_i, q_m)), what the energy
        equation needs so that the pair conserves energy exactly (docs/dtfe.md §4)."""
        d = geo.tess.dim
        simp = geo.tess.simplices
        P = self.pressure(geo, u)
        c = self.sound_speed(geo, u)
        G = particle_gradients(geo, v) if self.balsara_switch or self.residual_viscosity > 0.0 else None
        switch = self.noise.viscosity_factors(aux, len(u)) if self.noise.shock else None
        if self.balsara_switch:
            B = self.balsara_factors(geo, c, G)
            switch = B if switch is None else switch * B
        q = self.viscous_pressure(geo, u, v, switch)
        P_sum = simplex_sums(P, simp)
        PT = P_sum + (d + 1) * q
        F = geo.tess.star_sum_vectors(PT / (d + 1), geo.gradients)
        extra_F, heating, shape = self.noise.terms(geo, geo.faces, u, P, v, aux) if self.noise.needs_faces \
            else (None, None, None)
        F = F if extra_F is None else F + extra_F
        friction = None
        if self.residual_viscosity > 0.0:
            Fr, friction = residual_forces(geo.faces, geo.density, c, v, G, self.residual_viscosity)
            F = F + Fr
        offset = None
        if self.offset_force > 0.0 and aux is not None and VOLUME_OFFSET in aux:
            weights = compression_weights(c, geo.lengths, self.velocity_divergence(geo, v))
            offset = offset_forces(geo, P_sum, aux[VOLUME_OFFSET] * weights, self.offset_force)
            F = F + offset
        return F, ForceTerms(P, q, heating, shape, friction, offset)

    def internal_energy_rate(self, geo, terms, v):
        """m_i du_i/dt = -1/(D+1) sum_{m∋i} (P_i + q_m) dV_m/dt, evaluated with velocities v."""
        P, q = terms.pressure, terms.viscosity
        rate = self.volume_rates(geo, v)
        A = geo.tess.star_sum(rate)
        Q = geo.tess.star_sum(q * rate)
        out = -(P * A + Q) / (geo.tess.dim + 1)
        if terms.friction is not None:
            out = out + residual_heating(geo.faces, terms.friction, v)
        if terms.offset is not None:
            out = out + offset_heating(geo, terms.offset, v, P)
        return out if geo.faces is None else self.noise.energy_rate(geo.faces, terms, v, out)

    def conductances(self, geo):
        """Thermal conduction across the Voronoi faces of the tessellation (docs/cooling.md §12), built once per
        geometry."""
        if geo.conduction_pairs is None:
            faces = geo.faces if geo.faces is not None else VoronoiFaces.of(geo.tess, geo.positions, moments=False)
            geo.conduction_pairs = face_conductances(faces, len(geo.W))
        return geo.conduction_pairs

    def support_radius(self, geo, m):
        """Radius H of a sphere holding the default SPH neighbour number at the DTFE density: the
        SmoothingLength written to snapshots, so yt and pynbody can deposit DTFE runs like SPH runs
        (docs/snapshots.md §3)."""
        return neighbour_sphere_radius(m, geo.density, geo.tess.dim)

    def signal_speed(self, geo, u, v, aux=None):
        """Per-particle signal speed: c_i (1 + C1) + 2 C2 l_i max(0, -(div v)_i) (docs/viscosity.md §2), at least
        the conduction's stability limit (docs/noise.md §2)."""
        div = self.velocity_divergence(geo, v)
        c = self.sound_speed(geo, u)
        vsig = c * (1.0 + self.C1) + 2.0 * self.C2 * geo.lengths * np.maximum(-div, 0.0)
        if geo.faces is None:
            return vsig
        return self.noise.signal_speed(geo, geo.faces, self.pressure(geo, u), v, geo.mass, vsig)
