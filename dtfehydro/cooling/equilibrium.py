"""Thermal equilibrium of the cooling models: T_eq(n_H), the pressure curve P_eq/k = n_H T_eq and the
isobarically unstable range (docs/cooling.md §8)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .rates import get_model, net_cooling

__all__ = ["T_EQ_RANGE", "SUMMARY_GRID", "equilibrium_temperature", "EquilibriumCurve", "equilibrium_curve",
           "two_phase", "bistable_range", "equilibrium_summary"]

T_EQ_RANGE = (10.0, 4.0e4)           # K, bracket of the equilibrium solver
SUMMARY_GRID = np.logspace(-2.0, 4.0, 121)   # n_H grid of equilibrium_summary, 20 points per decade

_N_SCAN = 400   # log-T scan points of the equilibrium bracket


@njit(cache=True)
def _teq(kind, n, p, t_lo, t_hi, warm):
    """Stable equilibrium temperature (net cooling changes sign - to + with rising T) by scan + bisection.

    ``warm``: the highest such root (reached by gas cooling from above), else the lowest; NaN if none.
    """
    x0, x1 = math.log(t_lo), math.log(t_hi)
    xa, fa = x0, net_cooling(kind, n, t_lo, p)
    root = math.nan
    for i in range(1, _N_SCAN + 1):
        xb = x0 + (x1 - x0) * i / _N_SCAN
        fb = net_cooling(kind, n, math.exp(xb), p)
        if fa < 0.0 <= fb:
            lo, hi = xa, xb
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if mid <= lo or mid >= hi:
                    break
                if net_cooling(kind, n, math.exp(mid), p) < 0.0:
                    lo = mid
                else:
                    hi = mid
            root = math.exp(0.5 * (lo + hi))
            if not warm:
                return root
        xa, fa = xb, fb
    return root


@njit(cache=True)
def _teq_array(kind, n, p, t_lo, t_hi, warm):
    out = np.empty(n.size)
    for i in range(n.size):
        out[i] = _teq(kind, n[i], p, t_lo, t_hi, warm)
    return out


@njit(cache=True)
def _field_slope(kind, n, T, p):
    """d ln P_eq / d ln n = 1 + d ln T_eq/d ln n = 1 - (df/dln n)/(df/dln T) at an equilibrium (n, T)."""
    d = 1.0e-5
    e = math.exp(d)
    f_n = (net_cooling(kind, n * e, T, p) - net_cooling(kind, n / e, T, p)) / (2.0 * d)
    f_t = (net_cooling(kind, n, T * e, p) - net_cooling(kind, n, T / e, p)) / (2.0 * d)
    return 1.0 - f_n / f_t


# ------------------------------------------------------------------------------------------- public

def equilibrium_temperature(n_H, model="dm72", branch: str = "warm") -> np.ndarray:
    """Thermal-equilibrium temperature [K] where n_H Lambda = Gamma, searched on 10 K - 4e4 K.

    Only roots that are stable at fixed density count (net cooling rises through zero with T).  If there are
    several, ``branch="warm"`` returns the highest (the one gas cooling from high T settles on) and
    ``branch="cold"`` the lowest; the default ``dm72`` and ``ki02`` have a single root for 0.01 <= n_H <= 1e4, the
    case study's preset two in a narrow range (:func:`bistable_range`).  NaN where no equilibrium lies in the
    bracket.
    """
    if branch not in ("warm", "cold"):
        raise ValueError(f"branch must be 'warm' or 'cold', got {branch!r}")
    m = get_model(model)
    n = np.asarray(n_H, dtype=np.float64)
    out = _teq_array(m.kind, np.ascontiguousarray(n).ravel(), m.params, *T_EQ_RANGE, branch == "warm")
    return out.reshape(n.shape)


@dataclass(frozen=True)
class EquilibriumCurve:
    """Equilibrium T_eq(n) and P_eq/k = n T_eq on a grid, and the isobarically unstable range.

    ``unstable_n_H`` = (low, high) is the widest interval with dP_eq/dn < 0 (isobaric Field criterion), its
    edges refined by bisection; P_max/k = P_eq/k at ``low`` and P_min/k at ``high``.  All three are None
    when the curve is monotonic on the grid.
    """

    n_H: np.ndarray
    T_eq: np.ndarray
    P_eq_over_k: np.ndarray
    P_min_over_k: float | None
    P_max_over_k: float | None
    unstable_n_H: tuple[float, float] | None


def equilibrium_curve(n_grid=SUMMARY_GRID, model="dm72", branch: str = "warm") -> EquilibriumCurve:
    """T_eq, P_eq/k and the unstable range of ``model`` on ``n_grid`` [cm^-3] (sorted, ascending).

    The grid only has to resolve where d ln P_eq/d ln n changes sign; the edges are then located to 1e-10
    in ln n.
    """
    m = get_model(model)
    n = np.asarray(n_grid, dtype=np.float64)
    if n.ndim != 1 or n.size < 3 or np.any(np.diff(n) <= 0) or n[0] <= 0:
        raise ValueError("n_grid must be a 1D ascending array of at least 3 positive densities")
    warm = branch == "warm"
    T = equilibrium_temperature(n, m, branch)

    def slope(nn):
        t = _teq(m.kind, nn, m.params, *T_EQ_RANGE, warm)
        return _field_slope(m.kind, nn, t, m.params), t

    s = np.array([_field_slope(m.kind, v, t, m.params) for v, t in zip(n, T)])   # NaN where no T_eq
    edges = []
    for i in np.flatnonzero((np.sign(s[1:]) * np.sign(s[:-1]) < 0)):
        lo, hi = math.log(n[i]), math.log(n[i + 1])
        s_lo = s[i]
        while hi - lo > 1e-10:
            mid = 0.5 * (lo + hi)
            if np.sign(slope(math.exp(mid))[0]) == np.sign(s_lo):
                lo = mid
            else:
                hi = mid
        edges.append((math.exp(0.5 * (lo + hi)), s_lo > 0))
    # intervals open where the slope turns negative (P maximum) and close where it turns positive again
    intervals = []
    start = n[0] if s[0] < 0 else None
    for x, falling in edges:
        if falling:
            start = x
        elif start is not None:
            intervals.append((start, x))
            start = None
    if start is not None:
        intervals.append((start, n[-1]))
    if not intervals:
        return EquilibriumCurve(n, T, n * T, None, None, None)
    low, high = max(intervals, key=lambda iv: iv[1] / iv[0])
    return EquilibriumCurve(n, T, n * T, high * slope(high)[1], low * slope(low)[1], (low, high))


def two_phase(curve: EquilibriumCurve, pressure_over_k=None) -> dict | None:
    """The warm and cold stable phases at one pressure inside (P_min, P_max) (default their geometric mean):
    ``{"P_over_k", "warm": (n_H, T), "cold": (n_H, T)}`` interpolated in log on the stable branches below and
    above the unstable range, or None without an unstable range."""
    if curve.unstable_n_H is None:
        return None
    p = math.sqrt(curve.P_min_over_k * curve.P_max_over_k) if pressure_over_k is None else float(pressure_over_k)
    low, high = curve.unstable_n_H
    out = {"P_over_k": p}
    for name, sel in (("warm", curve.n_H < low), ("cold", curve.n_H > high)):
        n, P, T = curve.n_H[sel], curve.P_eq_over_k[sel], curve.T_eq[sel]
        ok = np.isfinite(P)
        n, P, T = n[ok], P[ok], T[ok]
        if len(P) < 2 or not P.min() <= p <= P.max():
            out[name] = None
            continue
        order = np.argsort(P)
        lp = np.log(p)
        out[name] = (float(np.exp(np.interp(lp, np.log(P[order]), np.log(n[order])))),
                     float(np.exp(np.interp(lp, np.log(P[order]), np.log(T[order])))))
    return out


def _bistable(model, n):
    """Whether gas at fixed density n_H has two distinct stable equilibria (a warm and a cold one)."""
    warm = equilibrium_temperature(n, model, "warm")
    return warm > 1.01 * equilibrium_temperature(n, model, "cold")


def bistable_range(model="dm72", n_grid=SUMMARY_GRID):
    """(low, high) [cm^-3]: the densities at which gas at fixed density has a warm and a cold stable equilibrium.

    Above ``high`` the warm equilibrium is gone and gas at fixed density cools to the cold branch from any
    temperature; just above it the net cooling of the warm gas is close to zero, so the cooling is slow and
    very sensitive to n_H (docs/cooling.md §13). Edges between grid points by bisection (to 1e-6 relative);
    the outermost edges if there are several intervals; None if there is none on ``n_grid``.
    """
    n = np.asarray(n_grid, dtype=np.float64)
    two = np.flatnonzero(_bistable(model, n))
    if not len(two):
        return None

    def edge(a, b, inside_at_a):
        while b / a - 1.0 > 1e-6:
            mid = math.sqrt(a * b)
            if bool(_bistable(model, mid)) == inside_at_a:
                a = mid
            else:
                b = mid
        return a if inside_at_a else b

    low = edge(n[two[0] - 1], n[two[0]], False) if two[0] > 0 else n[0]
    high = edge(n[two[-1]], n[two[-1] + 1], True) if two[-1] < len(n) - 1 else n[-1]
    return float(low), float(high)


def equilibrium_summary(model="dm72") -> dict:
    """JSON-ready equilibrium curve on a log grid 0.01 - 1e4 cm^-3 (missing values are None)."""
    c = equilibrium_curve(SUMMARY_GRID, model)

    def clean(v):
        return None if v is None or not np.isfinite(v) else float(v)

    return {
        "n_H": [float(v) for v in c.n_H],
        "T_eq": [clean(v) for v in c.T_eq],
        "P_eq_over_k": [clean(v) for v in c.P_eq_over_k],
        "P_min_over_k": clean(c.P_min_over_k),
        "P_max_over_k": clean(c.P_max_over_k),
        "unstable_n_H": None if c.unstable_n_H is None else [float(v) for v in c.unstable_n_H],
        "two_phase": two_phase(c),
        "bistable_n_H": bistable_range(model),
    }
