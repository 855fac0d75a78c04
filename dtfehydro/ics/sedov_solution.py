"""The Sedov-Taylor point-blast similarity solution in D = 1, 2, 3 (docs/multid.md §3).

Sedov (1959, Similarity and Dimensional Methods in Mechanics, Ch. IV) in the closed form used by Kamm &
Timmes (2007, LA-UR-07-2849): with lambda = r/R, R = xi0 (E t^2 / rho0)^(1/(D+2)), v = dR/dt lambda V,
rho = rho0 G and the energy integral Z = gamma (gamma - 1)(1 - V) V^2 / (2 (gamma V - 1)), lambda(V) and
G(V) are products of powers of V, gamma V - 1, (D+2) - (2 + D(gamma - 1)) V and 1 - V; the profile is
evaluated by inverting lambda(V) with a bracketed Newton iteration in ln(gamma V - 1), which keeps full
precision near the centre. xi0 follows from the energy integral (E the energy in the full symmetric
blast, also in 1D). xi0(5/3, 3D) = 1.15167; xi0(7/5, 3D) = 1.03278 (Landau & Lifshitz, Fluid Mechanics
§106: 1.033). gamma = 2 is the singular case and is rejected.
"""
from functools import lru_cache
from collections import namedtuple

import numpy as np
from scipy import integrate

__all__ = [
    "xi0",
    "energy_alpha",
    "shock_radius",
    "shock_velocity",
    "post_shock_state",
    "similarity_functions",
    "sedov_profile",
    "SedovProfile",
    "ball_volume",
    "enclosed_mass",
]

SedovProfile = namedtuple("SedovProfile", ["rho", "v", "P", "u"])
SedovProfile.__doc__ = (
    "Sedov profile at given radii: density, radial velocity, pressure and "
    "specific internal energy u = P/((gamma-1) rho)."
)

_SIGMA = {1: 2.0, 2: 2.0 * np.pi, 3: 4.0 * np.pi}


def _check(gamma, dim):
    if dim not in (1, 2, 3):
        raise ValueError(f"dim must be 1, 2 or 3, got {dim!r}")
    gamma = float(gamma)
    if not (1.0 < gamma < 3.0):
        raise ValueError(f"gamma must satisfy 1 < gamma < 3, got {gamma}")
    if abs(gamma - 2.0) < 1e-6:
        raise ValueError(
            "gamma = 2 is the singular exponent case (Kamm & Timmes 2007) "
            "and is not implemented"
        )
    return gamma, int(dim)


@lru_cache(maxsize=None)
def _constants(gamma, dim):
    """Exponents and shock-side normalisations of the closed form."""
    g, j = gamma, dim
    e = 2.0 + j * (g - 1.0)
    K = j + 2.0 * (g - 1.0)
    a0 = 2.0 / (j + 2.0)
    a2p = (g - 1.0) / K
    a1 = (g + 1.0) / e - 2.0 / (j + 2.0) + (g - 1.0) / K
    a3 = j / K
    a4 = (j + 2.0) * a1 / (2.0 - g)
    a5 = -2.0 / (2.0 - g)
    V2 = 2.0 / (g + 1.0)
    w2 = g * V2 - 1.0  # = (g-1)/(g+1)
    D2 = (j + 2.0) - e * V2
    return dict(g=g, j=j, e=e, K=K, a0=a0, a2p=a2p, a1=a1, a3=a3, a4=a4,
                a5=a5, V2=V2, w2=w2, D2=D2, ell2=np.log(w2))


def _from_ell(ell, c):
    """Closed-form pieces as functions of ell = ln(gamma V - 1).

    Returns V, ln(lambda), ln(G), "regular" part of ln(G lambda^2 Z) (which
    is finite at the centre because the ln(w) powers cancel exactly), and
    dln(lambda)/dell.
    """
    g, j = c["g"], c["j"]
    w = np.exp(ell)
    V = (1.0 + w) / g
    D = (j + 2.0) - c["e"] * V
    one_m_V = 1.0 - V
    lnV = np.log(V / c["V2"])
    lnD = np.log(D / c["D2"])
    ln1mV = np.log(one_m_V / (1.0 - c["V2"]))
    lnw = ell - c["ell2"]
    ln_lam = -c["a0"] * lnV + c["a2p"] * lnw - c["a1"] * lnD
    ln_G = np.log((g + 1.0) / (g - 1.0)) + c["a3"] * lnw + c["a4"] * lnD \
        + c["a5"] * ln1mV
    # ln Z = ln(g(g-1)/2) + ln(1-V) + 2 ln V - ell; the coefficient of ell in
    # ln G + 2 ln lambda + ln Z is a3 + 2 a2p - 1 = 0 identically, so drop it.
    reg = (
        np.log((g + 1.0) / (g - 1.0))
        + c["a4"] * lnD + c["a5"] * ln1mV
        + 2.0 * (-c["a0"] * lnV - c["a1"] * lnD)
        + np.log(g * (g - 1.0) / 2.0) + np.log(one_m_V) + 2.0 * np.log(V)
        - (c["a3"] + 2.0 * c["a2p"]) * c["ell2"]
    )
    # dln(lambda)/dV * dV/dell, dV/dell = w/g
    # N(V) * w with N = g+1 - 2/V + (g-1)/w, written to stay finite as w -> 0
    Nw = (g + 1.0 - 2.0 / V) * w + (g - 1.0)
    dlnlam_dell = Nw / (D * g)
    return V, ln_lam, ln_G, reg, dlnlam_dell


def _invert(lam, c, tol=1e-15, maxiter=200):
    """Solve ln(lambda(ell)) = ln(lam) for ell, lam in (0, 1] (vectorised)."""
    lnl = np.log(lam)
    ell_hi = np.full_like(lnl, c["ell2"])
    # asymptotically ln(lambda) ~ a2p * ell + const near the centre: choose a
    # lower bracket safely below the solution
    _, ln_lam_lo_ref, _, _, _ = _from_ell(np.array(c["ell2"] - 1.0), c)
    guess_lo = c["ell2"] - 1.0 + (lnl - ln_lam_lo_ref) / c["a2p"]
    ell_lo = np.minimum(guess_lo, c["ell2"]) - 5.0
    # make sure the bracket really brackets (expand where needed)
    for _ in range(60):
        f_lo = _from_ell(ell_lo, c)[1] - lnl
        bad = f_lo > 0
        if not np.any(bad):
            break
        ell_lo = np.where(bad, ell_lo - 2.0 * (1.0 + np.abs(ell_lo)), ell_lo)
    ell = np.clip(guess_lo, ell_lo, ell_hi)
    for _ in range(maxiter):
        _, ln_l, _, _, slope = _from_ell(ell, c)
        f = ln_l - lnl
        # update bracket (ln lambda is increasing in ell)
        ell_lo = np.where(f < 0, ell, ell_lo)
        ell_hi = np.where(f > 0, ell, ell_hi)
        step = f / slope
        new = ell - step
        outside = (new < ell_lo) | (new > ell_hi) | ~np.isfinite(new)
        new = np.where(outside, 0.5 * (ell_lo + ell_hi), new)
        done = (np.abs(new - ell) <= tol * (1.0 + np.abs(ell))) | (f == 0)
        ell = new
        if np.all(done):
            break
    return ell


def similarity_functions(lam, gamma, dim):
    """Dimensionless profiles at lambda = r/R in [0, 1].

    Returns (G, F, H) with rho = rho0 G, v = dR/dt F, P = rho0 (dR/dt)^2 H.
    At lambda = 0: G = 0, F = 0, H = finite central pressure.
    """
    gamma, dim = _check(gamma, dim)
    c = _constants(gamma, dim)
    lam = np.asarray(lam, dtype=np.float64)
    if np.any((lam < 0) | (lam > 1)):
        raise ValueError("lambda must lie in [0, 1]")
    G = np.zeros_like(lam)
    F = np.zeros_like(lam)
    H = np.zeros_like(lam)
    pos = lam > 0
    if np.any(pos):
        ell = _invert(lam[pos], c)
        V, ln_lam, ln_G, reg, _ = _from_ell(ell, c)
        G[pos] = np.exp(ln_G)
        F[pos] = lam[pos] * V
        H[pos] = np.exp(reg) / gamma
    if np.any(~pos):
        # centre: ell -> -infinity, V -> 1/gamma; reg is continuous there
        _, _, _, reg0, _ = _from_ell(np.array(-800.0), c)
        H[~pos] = np.exp(reg0) / gamma
    return G, F, H


@lru_cache(maxsize=None)
def _xi0_cached(gamma, dim):
    c = _constants(gamma, dim)

    def integrand(ell):
        V, ln_lam, ln_G, reg, dlnlam = _from_ell(np.asarray(ell), c)
        lam = np.exp(ln_lam)
        # G lam^(j+1) (V^2/2 + Z/(g(g-1))) dlambda, dlambda = lam dlnlam dell
        kin = np.exp(ln_G + (dim + 2.0) * ln_lam) * 0.5 * V * V
        # G lam^2 Z = exp(reg)  ->  G lam^(j+2) Z = exp(reg) lam^j
        th = np.exp(reg) * lam ** dim / (gamma * (gamma - 1.0))
        return float((kin + th) * dlnlam)

    # integrand decays like exp(p*ell) with p > 0 as ell -> -inf
    I, err = integrate.quad(integrand, -np.inf, c["ell2"], epsabs=0.0,
                            epsrel=1e-13, limit=400)
    delta = 2.0 / (dim + 2.0)
    return (_SIGMA[dim] * delta ** 2 * I) ** (-1.0 / (dim + 2.0))


def xi0(gamma, dim):
    """Dimensionless shock-position constant xi0(gamma, dim).

    R(t) = xi0 * (E t^2 / rho0)^(1/(dim+2)), from the energy integral
    E = sigma_j int (rho v^2/2 + P/(gamma-1)) r^(j-1) dr (see module doc;
    Sedov 1959 Ch. IV Sect. 11; Kamm & Timmes 2007 Sect. 2.3, alpha =
    xi0^-(j+2)).  Values: xi0(5/3,3) = 1.15167, xi0(7/5,3) = 1.03278.
    """
    gamma, dim = _check(gamma, dim)
    return _xi0_cached(gamma, dim)


def energy_alpha(gamma, dim):
    """alpha = xi0^-(dim+2), so that E = alpha rho0 R^(dim+2) / t^2."""
    return xi0(gamma, dim) ** (-(dim + 2.0))


def shock_radius(t, E, rho0, gamma, dim):
    """Shock radius R = xi0 (E t^2 / rho0)^(1/(dim+2)) (Sedov 1959)."""
    t = np.asarray(t, dtype=np.float64)
    return xi0(gamma, dim) * (E * t ** 2 / rho0) ** (1.0 / (dim + 2.0))


def shock_velocity(t, E, rho0, gamma, dim):
    """dR/dt = 2/(dim+2) R/t."""
    t = np.asarray(t, dtype=np.float64)
    return 2.0 / (dim + 2.0) * shock_radius(t, E, rho0, gamma, dim) / t


def post_shock_state(t, E, rho0, gamma, dim):
    """Strong-shock Rankine-Hugoniot state just behind the shock.

    Returns (rho2, v2, P2) = ((g+1)/(g-1) rho0, 2/(g+1) Rdot,
    2/(g+1) rho0 Rdot^2) (e.g. Landau & Lifshitz Sect. 89, strong-shock limit).
    """
    g, dim = _check(gamma, dim)
    Rd = shock_velocity(t, E, rho0, g, dim)
    return ((g + 1.0) / (g - 1.0) * rho0, 2.0 / (g + 1.0) * Rd,
            2.0 / (g + 1.0) * rho0 * Rd ** 2)


def sedov_profile(r, t, E, rho0, gamma, dim):
    """Sedov-Taylor solution at radii r (>= 0) and time t > 0.

    Parameters
    ----------
    r : array_like, distance from the blast centre (for dim=1 pass |x|).
    t : float, time since the explosion.
    E : float, blast energy (dim=1: total per unit area of the symmetric slab;
        dim=2: per unit length; dim=3: total).
    rho0 : float, ambient density (ambient pressure is zero).
    gamma : float, adiabatic index, 1 < gamma < 3, gamma != 2.
    dim : 1, 2 or 3.

    Returns
    -------
    SedovProfile(rho, v, P, u) with the same shape as r: density, radial
    velocity, pressure and specific internal energy u = P/((gamma-1) rho).
    For r > R the ambient state (rho0, 0, 0, 0) is returned; at r = 0 exactly
    rho = 0, v = 0, P = P_centre and u = inf (the central temperature of the
    similarity solution diverges; likewise where rho underflows to 0, which
    happens only extremely close to the centre since rho ~ r^(dim/(gamma-1))).
    """
    gamma, dim = _check(gamma, dim)
    if not np.isscalar(t) and np.ndim(t) != 0:
        raise ValueError("t must be a scalar")
    t = float(t)
    if t <= 0:
        raise ValueError("t must be positive")
    r = np.asarray(r, dtype=np.float64)
    if np.any(r < 0):
        raise ValueError("r must be non-negative (pass |x| in 1D)")
    R = float(shock_radius(t, E, rho0, gamma, dim))
    Rd = 2.0 / (dim + 2.0) * R / t
    rho = np.full(r.shape, float(rho0))
    v = np.zeros(r.shape)
    P = np.zeros(r.shape)
    u = np.zeros(r.shape)
    inside = r <= R
    if np.any(inside):
        G, F, H = similarity_functions(r[inside] / R, gamma, dim)
        rho[inside] = rho0 * G
        v[inside] = Rd * F
        P[inside] = rho0 * Rd ** 2 * H
        Gpos = G > 0
        ui = np.full(G.shape, np.inf)
        ui[Gpos] = H[Gpos] * Rd ** 2 / ((gamma - 1.0) * G[Gpos])
        u[inside] = ui
    return SedovProfile(rho, v, P, u)


def ball_volume(r, dim):
    """Volume of the ball of radius r in dim dimensions (dim = 1: the segment [-r, r])."""
    return _SIGMA[dim] / dim * np.asarray(r, dtype=np.float64) ** dim


def enclosed_mass(t, E, rho0, gamma, dim, samples=20001):
    """(r, M(r)) on ``samples`` radii from 0 to R(t): the mass inside r in the similarity solution, by the
    trapezoidal rule, scaled so that M(R) is exactly the swept-up mass rho0 V(R)."""
    R = float(shock_radius(t, E, rho0, gamma, dim))
    r = np.linspace(0.0, R, samples)
    shell = _SIGMA[dim] * r ** (dim - 1) * sedov_profile(r, t, E, rho0, gamma, dim).rho
    mass = np.concatenate([[0.0], np.cumsum(0.5 * (shell[1:] + shell[:-1]) * np.diff(r))])
    return r, mass * (rho0 * float(ball_volume(R, dim)) / mass[-1])
