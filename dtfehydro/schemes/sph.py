"""SPH hydrodynamics on the same integrator, for side-by-side runs with the DTFE scheme.

The density is the Hernquist & Katz (1989) symmetrised estimate (paper Eq. 2, docs/sph.md §2,
:func:`dtfehydro.estimators.sph.sph_density`) with the M4 kernel and h_i set by N_s neighbours inside 2 h_i.
The equations of motion use the same symmetrised kernel W̄_ij = ½ [W(r_ij, h_i) + W(r_ij, h_j)]
(HK89; Monaghan 1992, ARA&A 30, 543):

    m_i dv_i/dt = - sum_j m_i m_j (P_i/rho_i^2 + P_j/rho_j^2 + Pi_ij) grad_i W̄_ij
    m_i du_i/dt =   sum_j m_i m_j (P_i/rho_i^2 + Pi_ij/2) v_ij . grad_i W̄_ij

with the Monaghan (1992) artificial viscosity (docs/viscosity.md §3), for approaching pairs only,

    Pi_ij = (-alpha c̄_ij mu_ij + beta mu_ij^2) / rhō_ij ,  mu_ij = h̄_ij v_ij.r_ij / (r_ij^2 + eps h̄_ij^2),

optionally multiplied by the Balsara (1995) switch (f_i + f_j)/2. Bars are pair means, eps = 0.01.

The sums run over every unordered pair with r_ij < 2 max(h_i, h_j), built once per geometry from the
k-NN lists. The pair force is exactly antisymmetric, so sum_i F_i = 0, and the work it does,
F_ij . v_ij, is exactly the pair's total heating: with the kick-averaged velocity of the integrator
kinetic plus internal energy is conserved to round-off. (As in HK89 there are no grad-h terms: the
equations are not the variable-h Lagrangian ones, so the discretisation error goes into the entropy.)
"""
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..estimators.kernels import m4_dwdr, neighbour_number
from ..estimators.sph import hk89_density
from ..parameters import Key, positive
from ..threads import numba_threads
from .base import ForceTerms, HydroScheme
from .keys import BALSARA_KEYS, MONAGHAN_KEYS, SHOCK_SWITCH_KEYS
from .switches import VISCOSITY_SWITCH, ShockSwitch, balsara_factors

#: eps in the denominator of mu_ij (Monaghan 1992; Fi's epssph), keeps mu finite as r_ij -> 0.
VISCOSITY_EPS = 0.01
#: beta of the signal velocity v_sig,ij = c_i + c_j - 3 w_ij (Monaghan 1997; SWIFT's Gadget-2 scheme).
SIGNAL_BETA = 3.0
#: Pair kernels run on one thread below this many pairs (or k-NN entries): waking the thread pool costs
#: up to ~10 ms on a busy machine, more than the whole loop.
PARALLEL_MIN_PAIRS = 500_000


@dataclass
class SPHGeometry:
    """Everything the scheme derives from the positions alone (one neighbour search per step)."""

    mass: np.ndarray          # m_i (N,)
    density: np.ndarray       # HK89 rho_i (N,)
    h: np.ndarray             # smoothing lengths h_i, Monaghan convention (support 2h) (N,)
    pair_i: np.ndarray        # first particle of each unordered pair (P,)
    pair_j: np.ndarray        # second particle (P,)
    separation: np.ndarray    # r_ij = x_i - x_j, minimum image (P, D)
    distance: np.ndarray      # |r_ij| (P,)
    kernel_slope: np.ndarray  # (1/r) dW̄_ij/dr, so grad_i W̄_ij = kernel_slope * r_ij (P,)

    @property
    def n_elements(self):
        """Number of neighbour pairs (reported per step)."""
        return len(self.pair_i)

    @property
    def lengths(self):
        """Per-particle length for the time step: the smoothing length h_i."""
        return self.h


# --------------------------------------------------------------------------------------------
# pair kernels (per-pair quantities in parallel; sums over pairs with np.bincount)
# --------------------------------------------------------------------------------------------
@njit(parallel=True, cache=True)
def _owned_neighbours(neighbours):
    """keep[i, k] marks each unordered pair {i, j = neighbours[i, k]} exactly once over all rows:
    j != i and either i < j or i is not in row j."""
    n, k = neighbours.shape
    keep = np.zeros((n, k), dtype=np.bool_)
    for i in prange(n):
        for a in range(k):
            j = neighbours[i, a]
            if j == i:
                continue
            if i < j:
                keep[i, a] = True
            else:
                listed = False
                for b in range(k):
                    if neighbours[j, b] == i:
                        listed = True
                        break
                keep[i, a] = not listed
    return keep


@njit(parallel=True, cache=True)
def _pair_geometry(x, h, box, periodic, pair_i, pair_j):
    """Minimum-image separations r_ij, distances and (1/r) dW̄/dr of the HK89 kernel."""
    npair = pair_i.size
    dim = x.shape[1]
    sep = np.empty((npair, dim))
    dist = np.empty(npair)
    slope = np.empty(npair)
    for p in prange(npair):
        i = pair_i[p]
        j = pair_j[p]
        r2 = 0.0
        for d in range(dim):
            dx = x[i, d] - x[j, d]
            if periodic:
                dx -= box[d] * np.floor(dx / box[d] + 0.5)
            sep[p, d] = dx
            r2 += dx * dx
        r = np.sqrt(r2)
        dist[p] = r
        if r > 0.0:
            slope[p] = 0.5 * (m4_dwdr(r, h[i], dim) + m4_dwdr(r, h[j], dim)) / r
        else:
            slope[p] = 0.0  # coincident pair: grad W̄ = 0
    return sep, dist, slope


@njit(parallel=True, cache=True)
def _radial_velocities(v, sep, pair_i, pair_j):
    """v_ij . r_ij per pair."""
    npair = pair_i.size
    out = np.empty(npair)
    for p in prange(npair):
        i = pair_i[p]
        j = pair_j[p]
        s = 0.0
        for d in range(v.shape[1]):
            s += (v[i, d] - v[j, d]) * sep[p, d]
        out[p] = s
    return out


@njit(parallel=True, cache=True)
def _monaghan_viscosity(vr, dist, pair_i, pair_j, rho, c, h, switch, alpha, beta, eps):
    """Pi_ij = (f_i + f_j)/2 (-alpha c̄ mu + beta mu^2)/rhō if v_ij.r_ij < 0, else 0."""
    npair = pair_i.size
    out = np.zeros(npair)
    for p in prange(npair):
        if vr[p] < 0.0:
            i = pair_i[p]
            j = pair_j[p]
            hbar = 0.5 * (h[i] + h[j])
            mu = hbar * vr[p] / (dist[p] * dist[p] + eps * hbar * hbar)
            cbar = 0.5 * (c[i] + c[j])
            rhobar = 0.5 * (rho[i] + rho[j])
            out[p] = 0.5 * (switch[i] + switch[j]) * (-alpha * cbar * mu + beta * mu * mu) / rhobar
    return out


@njit(parallel=True, cache=True)
def _pair_forces(sep, slope, pair_i, pair_j, m, p_over_rho2, visc):
    """Force on i from j: -m_i m_j (P_i/rho_i^2 + P_j/rho_j^2 + Pi_ij) grad_i W̄_ij (on j: minus that)."""
    npair = pair_i.size
    dim = sep.shape[1]
    out = np.empty((npair, dim))
    for p in prange(npair):
        i = pair_i[p]
        j = pair_j[p]
        s = -m[i] * m[j] * (p_over_rho2[i] + p_over_rho2[j] + visc[p]) * slope[p]
        for d in range(dim):
            out[p, d] = s * sep[p, d]
    return out


@njit(parallel=True, cache=True)
def _pair_energy_rates(vr, slope, pair_i, pair_j, m, p_over_rho2, visc):
    """Heating of i and of j by one pair: m_i m_j (P/rho^2 + Pi_ij/2) v_ij.grad_i W̄_ij
    (v_ji.grad_j W̄_ji = v_ij.grad_i W̄_ij)."""
    npair = pair_i.size
    on_i = np.empty(npair)
    on_j = np.empty(npair)
    for p in prange(npair):
        i = pair_i[p]
        j = pair_j[p]
        rate = m[i] * m[j] * slope[p] * vr[p]
        on_i[p] = rate * (p_over_rho2[i] + 0.5 * visc[p])
        on_j[p] = rate * (p_over_rho2[j] + 0.5 * visc[p])
    return on_i, on_j


@njit(parallel=True, cache=True)
def _pair_curls(v, sep, slope, pair_i, pair_j):
    """v_ij x grad_i W̄_ij per pair: 3 components in 3D, the z component in 2D, none in 1D."""
    npair = pair_i.size
    dim = v.shape[1]
    ncomp = 3 if dim == 3 else dim - 1
    out = np.zeros((npair, ncomp))
    for p in prange(npair):
        i = pair_i[p]
        j = pair_j[p]
        if dim == 2:
            out[p, 0] = slope[p] * ((v[i, 0] - v[j, 0]) * sep[p, 1] - (v[i, 1] - v[j, 1]) * sep[p, 0])
        elif dim == 3:
            for a in range(3):
                b = (a + 1) % 3
                e = (a + 2) % 3
                out[p, a] = slope[p] * ((v[i, b] - v[j, b]) * sep[p, e] - (v[i, e] - v[j, e]) * sep[p, b])
    return out


@njit(cache=True)
def _max_signal_speeds(vr, dist, pair_i, pair_j, c, beta):
    """v_sig,i = max(2 c_i, max_j [c_i + c_j - beta min(w_ij, 0)]), w_ij = v_ij.r_ij / r_ij."""
    vsig = 2.0 * c
    for p in range(pair_i.size):
        i = pair_i[p]
        j = pair_j[p]
        s = c[i] + c[j]
        if vr[p] < 0.0 and dist[p] > 0.0:
            s -= beta * vr[p] / dist[p]
        if s > vsig[i]:
            vsig[i] = s
        if s > vsig[j]:
            vsig[j] = s
    return vsig


def _run(kernel, npair, *args):
    """Call a prange pair kernel, on a single thread for fewer than PARALLEL_MIN_PAIRS pairs."""
    if npair >= PARALLEL_MIN_PAIRS:
        return kernel(*args)
    with numba_threads(1):
        return kernel(*args)


def _pair_sum(geo, on_i, on_j):
    """sum over the pairs of each particle: on_i (P,) or (P, K) for particle i, on_j for particle j."""
    n = len(geo.mass)
    if on_i.ndim == 1:
        return (np.bincount(geo.pair_i, weights=on_i, minlength=n)
                + np.bincount(geo.pair_j, weights=on_j, minlength=n))
    return np.stack([_pair_sum(geo, on_i[:, k], on_j[:, k]) for k in range(on_i.shape[1])], axis=1)


# --------------------------------------------------------------------------------------------
# the scheme
# --------------------------------------------------------------------------------------------
class SPHScheme(HydroScheme):
    """HK89 SPH with Monaghan viscosity: geometry, forces and the compatible energy equation.

    Parameters
    ----------
    gamma : float
        Adiabatic index.
    viscosity_alpha, viscosity_beta : float
        Linear and quadratic Monaghan viscosity coefficients.
    balsara_switch : bool
        Multiply the viscosity by the Balsara (1995) switch.
    n_neighbours : int, optional
        Neighbours inside 2h, counting the particle itself (default 40/14/5 in 3D/2D/1D).
    """

    name = "sph"
    parameters = {
        **MONAGHAN_KEYS,
        "n_neighbours": Key(int, None, positive, doc="SPH: neighbours inside 2h, counting the particle itself "
                                                     "(default 40/14/5 in 3D/2D/1D)"),
        **SHOCK_SWITCH_KEYS, **BALSARA_KEYS,
    }

    def __init__(self, gamma, viscosity_alpha=1.0, viscosity_beta=2.0, balsara_switch=False, n_neighbours=None,
                 viscosity_switch=None, viscosity_switch_min=0.05, viscosity_switch_decay=0.1):
        super().__init__(gamma)
        self.alpha = float(viscosity_alpha)
        self.beta = float(viscosity_beta)
        self.balsara_switch = bool(balsara_switch)  # the key's None: off
        self.n_neighbours = n_neighbours
        self.shock = ShockSwitch(viscosity_switch_min, viscosity_switch_decay) if viscosity_switch else None  # None: off

    def geometry(self, x, m, box):
        """HK89 densities, smoothing lengths and the pair list (r_ij < 2 max(h_i, h_j), each pair once).

        j is in the k-NN list of i (N_s entries, i itself included) exactly when r_ij < 2 h_i, so the
        union of the lists holds every pair with a non-zero W̄_ij.
        """
        m = np.require(np.broadcast_to(np.asarray(m, dtype=np.float64), (len(x),)), np.float64, ("C", "W"))
        rho, h, neighbours = hk89_density(x, m, box, neighbour_number(x.shape[1], self.n_neighbours))
        return self.geometry_of(x, m, box, rho, h, neighbours)

    def geometry_of(self, x, m, box, rho, h, neighbours, keep=None):
        """The pair geometry of given HK89 densities, smoothing lengths and k-NN lists (N, N_s) (a rank of a
        distributed run gives the lists of its held particles; an entry < 0, a particle it does not hold,
        makes no pair; ``keep`` (N,) bool, its own particles: only the pairs with an end among them, in the
        same order)."""
        # one array type for the kernels whatever the caller holds (a view, a read-only broadcast): one compilation
        m, neighbours = np.require(m, np.float64, ("C", "W")), np.require(neighbours, np.int64, "C")
        rows, cols = np.nonzero(_run(_owned_neighbours, neighbours.size, neighbours))
        pair_i, pair_j = rows.astype(np.int64), neighbours[rows, cols].astype(np.int64)
        held = pair_j >= 0
        if keep is not None:
            held &= keep[pair_i] | keep[np.maximum(pair_j, 0)]
        pair_i, pair_j = pair_i[held], pair_j[held]
        periodic = box is not None
        boxv = np.ones(x.shape[1]) if box is None else np.broadcast_to(np.asarray(box, np.float64), (x.shape[1],))
        sep, dist, slope = _run(_pair_geometry, pair_i.size, x, h, np.ascontiguousarray(boxv), periodic,
                                pair_i, pair_j)
        return SPHGeometry(m, rho, h, pair_i, pair_j, sep, dist, slope)

    def radial_velocities(self, geo, v):
        """v_ij . r_ij for every pair."""
        return _run(_radial_velocities, geo.n_elements, np.ascontiguousarray(v, dtype=np.float64), geo.separation,
                    geo.pair_i, geo.pair_j)

    def velocity_divergence(self, geo, v):
        """The SPH estimate div v_i = -(1/rho_i) sum_j m_j v_ij.grad_i W̄_ij."""
        m = geo.mass
        proj = geo.kernel_slope * self.radial_velocities(geo, v)
        return -_pair_sum(geo, m[geo.pair_j] * proj, m[geo.pair_i] * proj) / geo.density

    def auxiliary_fields(self):
        """The shock switch's fields, if it is on (docs/noise.md §1)."""
        return {} if self.shock is None else self.shock.fields()

    def update_auxiliary(self, geo, u, v, aux, dt_previous):
        """Evolve the shock switch at the start of a step (smoothing lengths h_i as the particle sizes)."""
        if self.shock is not None:
            self.shock.update(aux, self.velocity_divergence(geo, v), geo.h, self.sound_speed(geo, u), dt_previous)

    def conductances(self, geo):
        """Thermal conduction over the kernel pairs (Brookshaw 1985; docs/cooling.md §12):
        G_ij = -2 m_i m_j (1/r) dW̄_ij/dr / (rho_i rho_j) >= 0."""
        i, j, m, rho = geo.pair_i, geo.pair_j, geo.mass, geo.density
        return i, j, -2.0 * m[i] * m[j] * geo.kernel_slope / (rho[i] * rho[j])

    def balsara_factors(self, geo, u, v):
        """Balsara (1995) f_i = |div v|_i / (|div v|_i + |curl v|_i + 1e-4 c_i/h_i), with the SPH estimates
        div v_i = -(1/rho_i) sum_j m_j v_ij.grad_i W̄_ij and curl v_i = (1/rho_i) sum_j m_j v_ij x grad_i W̄_ij."""
        m, i, j = geo.mass, geo.pair_i, geo.pair_j
        div = self.velocity_divergence(geo, v)
        curl_pairs = _run(_pair_curls, geo.n_elements, np.ascontiguousarray(v, dtype=np.float64), geo.separation,
                          geo.kernel_slope, i, j)
        curl = np.zeros(len(m))
        if curl_pairs.shape[1]:  # no curl in 1D
            curl_sum = _pair_sum(geo, m[j, None] * curl_pairs, m[i, None] * curl_pairs)
            curl = np.linalg.norm(curl_sum, axis=1) / geo.density
        return balsara_factors(div, curl, self.sound_speed(geo, u), geo.h)

    def viscosity(self, geo, u, v, aux=None):
        """Monaghan (1992) Pi_ij >= 0 per pair, zero for receding pairs (times the Balsara and shock switches
        if on)."""
        switch = self.balsara_factors(geo, u, v) if self.balsara_switch else np.ones(len(geo.mass))
        if self.shock is not None:
            switch = switch * (aux[VISCOSITY_SWITCH] if aux and VISCOSITY_SWITCH in aux else self.shock.minimum)
        return _run(_monaghan_viscosity, geo.n_elements, self.radial_velocities(geo, v), geo.distance, geo.pair_i,
                    geo.pair_j, geo.density, self.sound_speed(geo, u), geo.h, switch, self.alpha, self.beta,
                    VISCOSITY_EPS)

    def forces(self, geo, u, v, aux=None):
        """F_i = m_i dv_i/dt (HK89 momentum equation with Pi_ij); returns (F, ForceTerms(P_i/rho_i^2, Pi_ij))
        so that the energy equation uses the same pair terms."""
        p_over_rho2 = self.pressure(geo, u) / geo.density**2
        visc = self.viscosity(geo, u, v, aux)
        f = _run(_pair_forces, geo.n_elements, geo.separation, geo.kernel_slope, geo.pair_i, geo.pair_j, geo.mass,
                 p_over_rho2, visc)
        return _pair_sum(geo, f, -f), ForceTerms(p_over_rho2, visc)

    def internal_energy_rate(self, geo, terms, v):
        """m_i du_i/dt = sum_j m_i m_j (P_i/rho_i^2 + Pi_ij/2) v_ij.grad_i W̄_ij, evaluated with velocities v."""
        p_over_rho2, visc = terms.pressure, terms.viscosity
        on_i, on_j = _run(_pair_energy_rates, geo.n_elements, self.radial_velocities(geo, v), geo.kernel_slope,
                          geo.pair_i, geo.pair_j, geo.mass, p_over_rho2, visc)
        return _pair_sum(geo, on_i, on_j)

    def support_radius(self, geo, m):
        """Kernel support radius 2h (written as SmoothingLength, GADGET/yt convention; docs/snapshots.md §3)."""
        return 2.0 * geo.h

    def signal_speed(self, geo, u, v, aux=None):
        """Monaghan (1997) v_sig,i = max_j (c_i + c_j - 3 w_ij), w_ij = min(v_ij.r_ij/r_ij, 0); at least 2 c_i
        (docs/viscosity.md §4)."""
        return _max_signal_speeds(self.radial_velocities(geo, v), geo.distance, geo.pair_i, geo.pair_j,
                                  self.sound_speed(geo, u), SIGNAL_BETA)
