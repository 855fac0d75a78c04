"""Thermal conduction of the interstellar gas and its Field length (docs/cooling.md §12).

The heat flux is q = -kappa grad T with the conductivity of neutral atomic gas

    kappa(T) = max(kappa_0 T^(1/2), kappa_floor)   [erg s^-1 cm^-1 K^-1],  kappa_0 = 2.5e3  (Parker 1953),

and a numerical floor: the physical value makes the Field length lambda_F = [kappa T / (n^2 Lambda)]^(1/2)
(Begelman & McKee 1990) a fraction of a parsec, far below the resolution of a galactic box, so without the
floor the thermal instability grows fastest at the particle scale (Koyama & Inutsuka 2004, ApJ 602, L25).
The floor sets lambda_F at the resolution instead (:func:`field_length`).

Each scheme discretises div(kappa grad T) on its own neighbours as a sum of pair exchanges (the Voronoi
faces for DTFE and VPH, the kernel pairs for SPH; ``HydroScheme.conductances``),

    m_i du_i/dt = sum_j G_ij chi_ij (u_j - u_i),   chi = kappa (gamma - 1) mu m_H / k_B,

with chi_ij the harmonic mean of the particles' values (Cleary & Monaghan 1999). Exchanges are
antisymmetric, so the internal energy is conserved exactly. It is integrated explicitly at fixed density,
operator-split like the cooling, in sub-steps h <= courant min_i m_i / sum_j G_ij chi_ij so that every
update is a convex combination of the old energies (no new extrema, u stays positive); the sub-steps, not
the hydro time step, absorb the stiffness of close pairs.
"""
import numpy as np
from numba import njit

from ..parameters import Key, non_negative, positive
from ..units import K_B, M_H
from .rates import lambda_cool

#: Conductivity of neutral atomic hydrogen, kappa = KAPPA_NEUTRAL T^(1/2) erg s^-1 cm^-1 K^-1 (Parker 1953).
KAPPA_NEUTRAL = 2.5e3

#: Keys of the ``Conduction`` config section.
CONDUCTION_PARAMETERS = {
    "model": Key(str, "none", choices=("none", "neutral"),
                 doc="neutral: kappa = max(kappa_0 T^1/2, kappa_floor); none: no thermal conduction"),
    "kappa_0": Key(float, KAPPA_NEUTRAL, non_negative, doc="erg s^-1 cm^-1 K^-3/2 (Parker 1953)"),
    "kappa_floor": Key(float, 0.0, non_negative,
                       doc="erg s^-1 cm^-1 K^-1: numerical floor that resolves the Field length"),
    "courant": Key(float, 0.5, positive, doc="sub-steps h <= courant min_i m_i / sum_j G_ij chi_ij"),
}


def conductivity(T, kappa_0=KAPPA_NEUTRAL, kappa_floor=0.0):
    """kappa(T) = max(kappa_0 T^(1/2), kappa_floor) [erg s^-1 cm^-1 K^-1]."""
    return np.maximum(kappa_0 * np.sqrt(np.asarray(T, dtype=np.float64)), kappa_floor)


def field_length(n_H, T, model, kappa):
    """Field length lambda_F = [kappa T / (n_H^2 Lambda)]^(1/2) [cm] of a cooling model (Begelman & McKee 1990).

    ``kappa`` in erg s^-1 cm^-1 K^-1; the fastest-growing wavelength of the isobaric instability is a few
    lambda_F (Field 1965).
    """
    n = np.asarray(n_H, dtype=np.float64)
    return np.sqrt(np.asarray(kappa) * np.asarray(T) / (n * n * lambda_cool(n, T, model)))


class ThermalConduction:
    """The conduction of a run (module docstring), in code units.

    Parameters
    ----------
    kappa_0, kappa_floor : float
        Conductivity law in cgs.
    gamma, mu : float
        Adiabatic index and mean molecular weight (T = (gamma - 1) mu m_H u / k_B).
    units : UnitSystem
        Code units.
    courant : float
        Safety factor of the sub-steps (<= 1 keeps the updates convex).
    """

    def __init__(self, kappa_0, kappa_floor, gamma, mu, units, courant=0.5):
        self.kappa_0 = float(kappa_0)
        self.kappa_floor = float(kappa_floor)
        self.courant = float(courant)
        self._T_per_u = (gamma - 1.0) * mu * M_H / K_B * units.specific_energy_cgs     # K per code u
        # chi = kappa (gamma - 1) mu m_H / k_B in g s^-1 cm^-1, then in code mass / (time length)
        self._chi_per_kappa = (gamma - 1.0) * mu * M_H / K_B / units.cgs_factor(mass=1, length=-2, velocity=1)

    def chi(self, u):
        """Per-particle chi = kappa (gamma - 1) mu m_H / k_B in code units, for specific energies u."""
        return conductivity(u * self._T_per_u, self.kappa_0, self.kappa_floor) * self._chi_per_kappa

    def exchange(self, scheme, geo, u):
        """(m_i du_i/dt, stiffness sum_j G_ij chi_ij) over the scheme's conduction pairs, chi_ij the harmonic
        mean of the particles' chi."""
        i, j, G = scheme.conductances(geo)
        return pair_exchange(i, j, G, self.chi(u), u)

    def substeps(self, scheme, geo, m, u, dt):
        """Number of explicit sub-steps for dt: dt / n <= courant min_i m_i / sum_j G_ij chi_ij."""
        return self._substeps(m, self.exchange(scheme, geo, u)[1], dt)

    def _substeps(self, m, stiffness, dt, minimum=np.min):
        with np.errstate(divide="ignore"):  # a particle without conducting pairs sets no limit
            limit = self.courant * float(minimum(m / stiffness))
        return max(1, int(np.ceil(dt / limit)))

    def apply(self, scheme, geo, m, u, dt, minimum=np.min, refresh=None):
        """u after conducting for dt at fixed positions, in :meth:`substeps` equal explicit steps (the stiffness
        is summed once, from the energies at the start). On a rank of a distributed run ``minimum`` is the
        minimum over every rank's particles and ``refresh`` gives the halo copies their owners' energies after
        every sub-step, so that the rank's own particles follow the serial operations (docs/parallel.md §8)."""
        i, j, G = scheme.conductances(geo)
        coef = _pair_coefficients(i, j, G, self.chi(u))
        n = self._substeps(m, _pair_sum(i, j, coef, coef, len(u)), dt, minimum)
        h_over_m = (dt / n) / m
        at_floor = self._at_floor(u)
        for k in range(n):
            if k:
                was_at_floor, at_floor = at_floor, self._at_floor(u)
                if not (was_at_floor and at_floor):  # chi changes only where kappa is above its floor
                    coef = _pair_coefficients(i, j, G, self.chi(u))
            u = _substep(i, j, coef, u, h_over_m)
            if refresh is not None:
                u = refresh(u)
        return u

    def _at_floor(self, u):
        """True when every particle's kappa is kappa_floor, so that chi(u) is the same array for any such u: the
        test uses the operations of :func:`conductivity` on the largest u (all of them monotonic)."""
        return bool(self.kappa_0 * np.sqrt(u.max() * self._T_per_u) < self.kappa_floor)


def _pair_coefficients(i, j, G, chi):
    """G_ij chi_ij, chi_ij the harmonic mean of chi_i and chi_j (0 where both vanish)."""
    a, b = chi[i], chi[j]
    return G * np.divide(2.0 * a * b, a + b, out=np.zeros_like(a), where=a + b > 0.0)


@njit(cache=True)
def _substep(i, j, coef, u, h_over_m):
    """One explicit sub-step, u + (sum of the pair fluxes coef (u_j - u_i)) h/m, the fluxes added up in pair order
    on i and on j separately as :func:`_pair_sum` does, so that the result is its bits."""
    n = len(u)
    on_i = np.zeros(n)
    on_j = np.zeros(n)
    for p in range(len(i)):
        flux = coef[p] * (u[j[p]] - u[i[p]])
        on_i[i[p]] += flux
        on_j[j[p]] += -flux
    out = np.empty(n)
    for k in range(n):
        out[k] = u[k] + (on_i[k] + on_j[k]) * h_over_m[k]
    return out


def _pair_sum(i, j, on_i, on_j, n):
    return np.bincount(i, weights=on_i, minlength=n) + np.bincount(j, weights=on_j, minlength=n)


def pair_exchange(i, j, G, chi, u):
    """m_k du_k/dt = sum_pairs G_ij chi_ij (u_j - u_i) and the stiffness sum_pairs G_ij chi_ij per particle k, for
    pairs (i, j) with geometric conductances G and chi_ij the harmonic mean of chi_i and chi_j."""
    coef = _pair_coefficients(i, j, G, chi)
    flux = coef * (u[j] - u[i])
    return _pair_sum(i, j, flux, -flux, len(u)), _pair_sum(i, j, coef, coef, len(u))


def make_conduction(section, gamma, mu, units):
    """The :class:`ThermalConduction` of a resolved ``Conduction`` section, or None for ``model: none``."""
    if section["model"] == "none":
        return None
    return ThermalConduction(section["kappa_0"], section["kappa_floor"], gamma, mu, units, section["courant"])

