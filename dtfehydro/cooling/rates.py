"""Radiative cooling and heating rates of neutral atomic gas, 10 K - 1e8 K (docs/cooling.md §2-7).

Everything here is cgs: n = n_H [cm^-3] is the hydrogen-nucleus density, T [K], Lambda(n, T)
[erg cm^3 s^-1] the cooling per n_H^2 and Gamma(n, T) [erg s^-1] the heating per H nucleus, so the net
volumetric cooling rate is::

    L = n^2 Lambda - n Gamma     [erg cm^-3 s^-1],  thermal equilibrium where n Lambda = Gamma.

Two models (:func:`get_model`):

``ki02``
    Koyama & Inutsuka (2002, ApJ 564, L97) fit with the corrected constants (Vazquez-Semadeni et al. 2007;
    docs/cooling.md §3): Lambda/Gamma = 1e7 exp[-118400/(T+1000)] + 1.4e-2 sqrt(T) exp(-92/T) cm^3,
    Gamma = 2e-26 erg/s.  Meant for T <~ 2e4 K (no hot-gas cooling).
``dm72`` (default)
    Built from the processes behind the Dalgarno & McCray (1972, ARA&A 10, 375; DM72) curve, with the electron
    fraction from ionization balance and Bakes & Tielens (1994) / Wolfire et al. (1995; W95) photoelectric
    heating, modelled on the ingredients of the first author's code Fi (docs/cooling.md §4-6).  See
    :class:`DM72` for the ingredients and their references.

Functions take ``model`` as a name or a model instance and broadcast over numpy arrays; the rates are
numba kernels (:func:`model_rates`, :func:`net_cooling`), so the equilibrium solver
(:mod:`dtfehydro.cooling.equilibrium`) and the per-particle integrator (:mod:`dtfehydro.cooling.thermal_update`)
run compiled.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..units import GAMMA_ATOMIC, K_B, MU_NEUTRAL, X_H

__all__ = [
    "KI02", "DM72", "MODELS", "GS98", "get_model", "model_rates", "net_cooling", "lambda_cool", "gamma_heat",
    "cooling_rate", "electron_fraction", "pe_efficiency", "cooling_time",
]

EV = 1.602176634e-12                 # erg

_KI02, _DM72 = 0, 1

# Grevesse & Sauval (1998, Space Sci. Rev. 85, 161) solar abundances by number relative to H.
GS98 = {"C": 3.31e-4, "O": 6.76e-4, "Si": 3.55e-5, "Fe": 3.16e-5}

# DM72 cooling for collisional-ionization equilibrium, the T >= 1e4 K segments of a piecewise power-law fit
# to the DM72 curve (per n_H^2, docs/cooling.md §4): Lambda = c (T/s)^a on [T_lo, next T_lo).
_CIE_TLO = np.array([1.0e4, 1.7e4, 3.98e4, 7.94e4, 2.51e5, 5.62e5, 1.78e6, 2.75e6, 3.16e7])
_CIE_C = np.array([7.63e-81, 1.479e-21, 1.0e-31, 6.31e-22, 3.98e-11, 1.3e-22, 3.89e-4, 5.188e-21, 3.090e-27])
_CIE_A = np.array([13.8, -0.216, 2.0, 0.01, -2.0, 0.01, -2.95, -0.33, 0.5])
_CIE_S = np.array([1.0, 1.0, 1.0, 1.0e6, 1.0, 1.5e5, 1.0, 1.0, 1.0])
# The explicit low-temperature processes hand over to the CIE fit between these temperatures [K].
_BLEND_LO, _BLEND_HI = 1.5e4, 2.0e4


# ------------------------------------------------------------------------------------------------ models

@dataclass(frozen=True)
class KI02:
    """Koyama & Inutsuka (2002) cooling with constant heating ``heating`` [erg/s per H] (docs/cooling.md §3)."""

    heating: float = 2.0e-26
    name = "ki02"
    kind = _KI02

    @property
    def params(self) -> np.ndarray:
        return np.array([self.heating], dtype=np.float64)


@dataclass(frozen=True)
class DM72:
    """Dalgarno & McCray (1972)-type cooling with computed x_e, PE and cosmic-ray heating.

    Cooling per n_H^2 below 1.5e4 K is the sum of

    * fine-structure lines, electron impact from DM72 (docs/cooling.md §4) and H impact from Hollenbach & McKee
      (1989, ApJ 342, 306, Table 8; HM89): C+ 158 um (92 K), Si+ 35 um (413 K), Fe+ 26 and 35 um
      (554, 961 K) as two-level ions with collisional de-excitation (critical densities from the radiative
      rates A = 2.3e-6, 2.2e-4, 2.13e-3, 1.57e-3 s^-1), O 63 and 44 um (228, 326 K) in the low-density limit
      (n_crit > 1e5 cm^-3).  C, Si, Fe are singly ionized, O neutral.  The Si+ H-impact rate
      8e-10 (T/100)^-0.07 cm^3/s is the value used by Santoro & Shull (2006) [unverified];
    * [O I] 6300 A (22700 K) by electron impact (DM72);
    * Lyman alpha, 7.5e-19 exp(-118348/T)/(1 + sqrt(T/1e5)) x_e x_HI (Cen 1992, ApJS 78, 341);
    * optionally (``grain_recombination``) electron recombination on grains,
      4.65e-30 T^0.94 psi^(0.74/T^0.068) x_e (Bakes & Tielens 1994; W95), off by default because neither
      DM72 nor Fi include it (with it on, n_H = 0.3 falls just outside the unstable range 0.15-0.23).

    Between 1.5e4 and 2e4 K this hands over (log-T smoothstep) to the DM72 collisional-ionization-equilibrium
    fit of docs/cooling.md §4, which includes H, He and metals up to 1e8 K.

    The electron fraction x_e = x + A_C (H+ plus one electron per carbon atom, so x_e >= A_C) follows from
    zeta (1 - x) + k_ci n_e (1 - x) = alpha_B n_e x, with case-B recombination
    alpha_B = 2.54e-13 T4^(-0.8163 - 0.0208 ln T4) (Draine 2011, Physics of the ISM, eq. 14.6) and
    collisional ionization k_ci = 5.85e-11 sqrt(T) exp(-157809/T)/(1 + sqrt(T/1e5)) (Cen 1992).
    Helium is left out of the balance. ``electron_fraction`` > 0 prescribes x_e instead (the constant-x_e
    DM72 curves; Gerritsen & Icke 1997 use 0.1, FLASH-type ISM boxes 0.01).

    Heating per H: photoelectric Gamma_pe = 1e-24 eps(psi, T) G0 exp[-(T/2e4)^2] (W95 eq. 1-2 with Fi's
    high-T cut-off, docs/cooling.md §6), psi = G0 sqrt(T)/n_e, or with ``pe_efficiency`` > 0 a constant
    eps (Gerritsen & Icke 1997 and Fi's simple efficiency use 0.05: Gamma_pe = 8.5e-26 exp[-(T/2e4)^2]
    erg/s at G0 = 1.7), plus cosmic rays zeta x_HI q_HI with
    q_HI = 6.5 + 26.4 sqrt(x_e/(x_e + 0.07)) eV (Draine 2011, eq. 30.1).

    Abundances default to undepleted solar values (Grevesse & Sauval 1998), as in DM72's curves and in Fi;
    with ISM gas-phase depletions (e.g. C 1.4e-4, O 3.2e-4, Si 1.7e-6, Fe 1e-6) the curve becomes
    Wolfire-like (unstable 1.3-14 cm^-3) and n_H = 0.3 is a stable 9000 K warm phase instead.
    """

    G0: float = 1.7                   # FUV field in Habing units
    zeta: float = 1.8e-17             # cosmic-ray ionization rate per H atom [s^-1] (Fi InitIon)
    carbon: float = GS98["C"]         # gas-phase abundances by number relative to H
    oxygen: float = GS98["O"]
    silicon: float = GS98["Si"]
    iron: float = GS98["Fe"]
    grain_recombination: bool = False
    electron_fraction: float = 0.0    # > 0: prescribed x_e instead of the ionization balance
    pe_efficiency: float = 0.0        # > 0: constant photoelectric efficiency instead of W95 eq. 2
    name = "dm72"
    kind = _DM72

    @property
    def params(self) -> np.ndarray:
        return np.array([self.G0, self.zeta, self.carbon, self.oxygen, self.silicon, self.iron,
                         float(self.grain_recombination), self.electron_fraction, self.pe_efficiency],
                        dtype=np.float64)


MODELS = {"dm72": DM72, "ki02": KI02}


def get_model(model="dm72"):
    """A model instance from a name in :data:`MODELS` (default parameters) or an instance itself."""
    if isinstance(model, (KI02, DM72)):
        return model
    if isinstance(model, str) and model.lower() in MODELS:
        return MODELS[model.lower()]()
    raise ValueError(f"unknown cooling model {model!r}; expected one of {', '.join(MODELS)} or a model instance")


# ------------------------------------------------------------------------------------------ numba kernels

@njit(cache=True)
def _pe_eps(psi, T):
    """W95 eq. 2 photoelectric efficiency (scalars or arrays)."""
    return 4.9e-2 / (1.0 + (psi / 1925.0) ** 0.73) + 3.7e-2 * (T / 1.0e4) ** 0.7 / (1.0 + psi / 5000.0)


@njit(cache=True)
def _ki02(T, p):
    lam = p[0] * (1.0e7 * math.exp(-1.184e5 / (T + 1000.0)) + 1.4e-2 * math.sqrt(T) * math.exp(-92.0 / T))
    return lam, p[0], math.nan


@njit(cache=True)
def _ionized_hydrogen(n, T, zeta, x_c):
    """H+ fraction x from zeta (1-x) + k_ci n x_e (1-x) = alpha_B n x_e x with x_e = x + x_c."""
    t4 = T * 1.0e-4
    a = 2.54e-13 * t4 ** (-0.8163 - 0.0208 * math.log(t4)) * n
    b = 5.85e-11 * math.sqrt(T) * math.exp(-157809.1 / T) / (1.0 + math.sqrt(T / 1.0e5)) * n
    # (a + b) x^2 + B x - C = 0, solved without cancellation
    B = a * x_c + zeta + b * x_c - b
    C = zeta + b * x_c
    disc = math.sqrt(B * B + 4.0 * (a + b) * C)
    return 2.0 * C / (B + disc) if B > 0.0 else (disc - B) / (2.0 * (a + b))


@njit(cache=True)
def _two_level(abund, E_K, g_ratio, qe_ul, qh_ul, a_ul, n_e, n_h0, n, T):
    """Line cooling per n_H^2 of a two-level ion; q_ul are de-excitation rate coefficients [cm^3/s]."""
    q_ul = n_e * qe_ul + n_h0 * qh_ul
    q_lu = q_ul * g_ratio * math.exp(-E_K / T)
    return abund * q_lu * K_B * E_K / (1.0 + (q_lu + q_ul) / a_ul) / n


@njit(cache=True)
def _cie(T):
    """DM72 collisional-ionization-equilibrium fit (docs/cooling.md §4), per n_H^2, T >= 1e4 K."""
    i = np.searchsorted(_CIE_TLO, T, side="right") - 1
    return _CIE_C[i] * (T / _CIE_S[i]) ** _CIE_A[i]


@njit(cache=True)
def _dm72(n, T, p):
    G0, zeta, a_c, a_o, a_si, a_fe, grain_rec, x_e_fixed, eps_fixed = p[0], p[1], p[2], p[3], p[4], p[5], p[6], \
        p[7], p[8]
    if x_e_fixed > 0.0:  # prescribed electron fraction (Gerritsen & Icke 1997 use 0.1), H+ makes up the rest
        x_e = x_e_fixed
        x = min(max(x_e - a_c, 0.0), 1.0)
    else:
        x = _ionized_hydrogen(n, T, zeta, a_c)
        x_e = x + a_c
    n_e = x_e * n
    n_h0 = (1.0 - x) * n
    rt = math.sqrt(T)
    t2 = T / 100.0
    psi = G0 * rt / n_e
    eps = eps_fixed if eps_fixed > 0.0 else _pe_eps(psi, T)
    heat = 1.0e-24 * eps * G0 * math.exp(-(T / 2.0e4) ** 2) \
        + zeta * (1.0 - x) * (6.5 + 26.4 * math.sqrt(x_e / (x_e + 0.07))) * EV
    if T >= _BLEND_HI:
        return _cie(T), heat, x_e
    # electron de-excitation rates from the DM72 excitation rates C T^-1/2 exp(-E/T) = q_lu k E
    lam = _two_level(a_c, 92.0, 2.0, 7.9e-20 / (K_B * 92.0 * 2.0) / rt, 8.0e-10 * t2 ** 0.07, 2.3e-6,
                     n_e, n_h0, n, T)
    lam += _two_level(a_si, 413.0, 2.0, 1.9e-18 / (K_B * 413.0 * 2.0) / rt, 8.0e-10 * t2 ** -0.07, 2.2e-4,
                      n_e, n_h0, n, T)
    lam += _two_level(a_fe, 554.0, 0.8, 1.1e-18 / (K_B * 554.0 * 0.8) / rt, 9.5e-10, 2.13e-3,
                      n_e, n_h0, n, T)
    lam += _two_level(a_fe, 961.0, 0.6, 1.43e-18 / (K_B * 961.0 * 0.6) / rt, 5.7e-10, 1.57e-3,
                      n_e, n_h0, n, T)
    # O 63 and 44 um: DM72 electron impact (bracket clipped at 0 below ~60 K) and HM89 H impact
    o_e = 1.74e-24 * rt * (max(1.0 - 7.6 / rt, 0.0) * math.exp(-228.0 / T)
                           + 0.38 * max(1.0 - 7.7 / rt, 0.0) * math.exp(-326.0 / T))
    o_h = K_B * (9.2e-11 * t2 ** 0.67 * 0.6 * 228.0 * math.exp(-228.0 / T)
                 + 4.3e-11 * t2 ** 0.80 * 0.2 * 326.0 * math.exp(-326.0 / T))
    lam += a_o * (x_e * (o_e + 9.4e-23 * rt * math.exp(-22700.0 / T)) + (1.0 - x) * o_h)
    lam += 7.5e-19 * math.exp(-118348.0 / T) / (1.0 + math.sqrt(T / 1.0e5)) * x_e * (1.0 - x)
    if grain_rec > 0.0:
        lam += 4.65e-30 * T ** 0.94 * psi ** (0.74 / T ** 0.068) * x_e
    if T > _BLEND_LO:
        s = math.log(T / _BLEND_LO) / math.log(_BLEND_HI / _BLEND_LO)
        w = s * s * (3.0 - 2.0 * s)
        lam = (1.0 - w) * lam + w * _cie(T)
    return lam, heat, x_e


@njit(cache=True)
def model_rates(kind, n, T, p):
    """(Lambda per n_H^2, Gamma per H, x_e) of model ``kind``."""
    if kind == _KI02:
        return _ki02(T, p)
    return _dm72(n, T, p)


@njit(cache=True)
def _rates_array(kind, n, T, p):
    out = np.empty((3, n.size))
    for i in range(n.size):
        out[0, i], out[1, i], out[2, i] = model_rates(kind, n[i], T[i], p)
    return out


@njit(cache=True)
def net_cooling(kind, n, T, p):
    """Net cooling per H nucleus, n Lambda - Gamma [erg/s]."""
    lam, gam, _ = model_rates(kind, n, T, p)
    return n * lam - gam


# ------------------------------------------------------------------------------------------------ rates

def _evaluate(model, n_H, T) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m = get_model(model)
    n, t = np.broadcast_arrays(np.asarray(n_H, dtype=np.float64), np.asarray(T, dtype=np.float64))
    out = _rates_array(m.kind, np.array(n).ravel(), np.array(t).ravel(), m.params)   # copies, not broadcast views
    return tuple(out[k].reshape(n.shape) for k in range(3))


def lambda_cool(n_H, T, model="dm72") -> np.ndarray:
    """Cooling function Lambda(n_H, T) per n_H^2 [erg cm^3 s^-1]."""
    return _evaluate(model, n_H, T)[0]


def gamma_heat(n_H, T, model="dm72") -> np.ndarray:
    """Heating rate Gamma(n_H, T) per H nucleus [erg s^-1]."""
    return _evaluate(model, n_H, T)[1]


def electron_fraction(n_H, T, model="dm72") -> np.ndarray:
    """Electron fraction x_e = n_e/n_H of the ``dm72`` ionization balance (NaN for ``ki02``)."""
    return _evaluate(model, n_H, T)[2]


def cooling_rate(n_H, T, model="dm72") -> np.ndarray:
    """Net volumetric cooling n_H^2 Lambda - n_H Gamma [erg cm^-3 s^-1]; positive means net cooling."""
    lam, gam, _ = _evaluate(model, n_H, T)
    n = np.asarray(n_H, dtype=np.float64)
    return n * n * lam - n * gam


def pe_efficiency(psi, T) -> np.ndarray:
    """Photoelectric heating efficiency eps(psi, T) of W95 eq. 2 (Bakes & Tielens 1994), psi = G0 sqrt(T)/n_e.

    This is the bare formula; :class:`DM72` multiplies it by exp[-(T/2e4)^2].
    """
    psi, T = np.broadcast_arrays(np.asarray(psi, dtype=np.float64), np.asarray(T, dtype=np.float64))
    return _pe_eps(np.ascontiguousarray(psi).ravel(), np.ascontiguousarray(T).ravel()).reshape(psi.shape)


def cooling_time(n_H, T, model="dm72", *, mu: float = MU_NEUTRAL, gamma: float = GAMMA_ATOMIC,
                 X_H: float = X_H) -> np.ndarray:
    """t_cool = rho u / |n^2 Lambda - n Gamma| [s]; rho u = n k T (m_H/X_H)/((gamma-1) mu m_H) (1.65 n k T)."""
    n = np.asarray(n_H, dtype=np.float64)
    energy = n * K_B * np.asarray(T, dtype=np.float64) / ((gamma - 1.0) * mu * X_H)
    return energy / np.abs(cooling_rate(n_H, T, model))
