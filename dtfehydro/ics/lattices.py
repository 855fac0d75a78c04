"""Periodic 2D lattices for the multi-D tests (docs/multid.md §1).

A hexagonal (triangular) lattice has rows of n_x points spaced a = L_x / n_x, consecutive rows offset by
a/2 and sqrt(3)/2 a apart; it tiles a periodic box seamlessly only with an even number of rows n_y and
L_y / L_x = (sqrt(3)/2) n_y / n_x, which no square box satisfies. :func:`hexagonal_lattice` takes the even
n_y nearest to that and stretches the rows to fit the box (ValueError beyond ``rtol``); its Delaunay
tessellation stays unique (no four co-circular points), unlike a square lattice's.

:func:`equal_mass_two_density` fills a strip with density rho2 and the rest with rho1 from two hexagonal
lattices whose spacings differ by sqrt(rho2 / rho1), so every particle has the same mass (the
Kelvin-Helmholtz set-up); each region holds whole rows half a row spacing inside its edges.
"""
from collections import namedtuple

import numpy as np

__all__ = ["Lattice", "TwoDensityLattice", "hexagonal_lattice", "nearest_good_nx", "equal_mass_two_density"]

SQ3_2 = np.sqrt(3.0) / 2.0

Lattice = namedtuple("Lattice", ["pos", "box", "n_x", "n_y", "spacing",
                                 "stretch"])
Lattice.__doc__ = ("Hexagonal lattice: pos (N, 2), box (Lx, Ly) actually "
                   "tiled, points per row n_x, rows n_y, spacing a, y-stretch "
                   "factor relative to a perfect hexagonal lattice.")

TwoDensityLattice = namedtuple("TwoDensityLattice",
                               ["pos", "mass", "in_strip", "volume", "box",
                                "info"])


def _rows(n_x, n_rows, a, dy, y0, Lx, offset_first=0.0):
    """Rows of a hexagonal lattice: x = (i + 1/4 + (r mod 2)/2) a."""
    i = np.arange(n_x, dtype=np.float64)
    r = np.arange(n_rows)
    X = (i[None, :] + 0.25 + 0.5 * ((r[:, None] + offset_first) % 2)) * a
    Y = np.broadcast_to(y0 + (r[:, None] + 0.5) * dy, X.shape)
    return np.column_stack([np.mod(X.ravel(), Lx), Y.ravel()])


def _jitter(pos, amp, a, seed, box):
    if amp == 0:
        return pos
    if amp < 0 or amp >= 0.5:
        raise ValueError("jitter must satisfy 0 <= jitter < 0.5 (units of a)")
    rng = np.random.default_rng(seed)
    d = rng.uniform(-amp * a, amp * a, size=pos.shape)
    return np.mod(pos + d, np.asarray(box, dtype=np.float64))


def hexagonal_lattice(n_x, box=(1.0, 1.0), mode="stretch", rtol=2e-3,
                      n_y=None, jitter=0.0, seed=0):
    """Periodic hexagonal lattice with n_x points per row.

    Parameters
    ----------
    n_x : int, points per row (spacing a = Lx/n_x).
    box : (Lx, Ly) requested periodic box.
    mode : 'stretch' keeps the box (rows spaced Ly/n_y; ValueError if the
        y-stretch differs from 1 by more than rtol); 'exact' keeps the
        lattice perfect and returns the adjusted box (Lx, n_y sqrt(3)/2 a).
    n_y : even number of rows (default: nearest even to 2 Ly n_x/(sqrt3 Lx)).
    jitter : uniform random displacement amplitude in units of a
        (deterministic for a given seed), 0 = perfect lattice.

    Returns Lattice(pos, box, n_x, n_y, spacing, stretch); pos in [0, box).
    """
    Lx, Ly = (float(b) for b in box)
    n_x = int(n_x)
    if n_x < 1:
        raise ValueError("n_x must be >= 1")
    a = Lx / n_x
    if n_y is None:
        n_y = 2 * max(1, int(np.round(Ly / (SQ3_2 * a) / 2.0)))
    n_y = int(n_y)
    if n_y < 2 or n_y % 2:
        raise ValueError(f"n_y must be even and >= 2 for a periodic "
                         f"hexagonal lattice, got {n_y}")
    if mode == "exact":
        Ly = n_y * SQ3_2 * a
        stretch = 1.0
    elif mode == "stretch":
        stretch = (Ly / n_y) / (SQ3_2 * a)
        if abs(stretch - 1.0) > rtol:
            good = nearest_good_nx(n_x, (Lx, Ly), rtol)
            raise ValueError(
                f"a hexagonal lattice with n_x = {n_x} does not fit the box "
                f"{(Lx, Ly)}: {n_y} rows would need Ly = "
                f"{n_y * SQ3_2 * a:.6g} (y-stretch {stretch:.6f}, tolerance "
                f"{rtol}); the box must satisfy Ly/Lx = (sqrt(3)/2) n_y/n_x "
                f"with n_y even. Use mode='exact' to get the fitting box, "
                f"or n_x in {good}")
    else:
        raise ValueError("mode must be 'stretch' or 'exact'")
    dy = Ly / n_y
    pos = _rows(n_x, n_y, a, dy, 0.0, Lx)
    pos = _jitter(pos, jitter, a, seed, (Lx, Ly))
    return Lattice(pos, (Lx, Ly), n_x, n_y, a, stretch)


def nearest_good_nx(n_x, box=(1.0, 1.0), rtol=2e-3, window=None):
    """n_x values near n_x whose even row count fits the box within rtol."""
    Lx, Ly = (float(b) for b in box)
    window = max(20, n_x // 2) if window is None else window
    cand = np.arange(max(1, n_x - window), n_x + window + 1)
    a = Lx / cand
    ny = 2 * np.maximum(1, np.round(Ly / (SQ3_2 * a) / 2.0))
    s = (Ly / ny) / (SQ3_2 * a)
    ok = np.abs(s - 1) <= rtol
    c = cand[ok]
    return [int(v) for v in c[np.argsort(np.abs(c - n_x))][:5]]


def equal_mass_two_density(n_x, box=(1.0, 1.0), rho1=1.0, rho2=2.0,
                           strip=(0.25, 0.75), stretch_tol=0.02, jitter=0.0,
                           seed=0):
    """Equal-mass particles: density rho2 in the strip, rho1 elsewhere.

    Parameters
    ----------
    n_x : points per row in the rho1 region (spacing a1 = Lx/n_x).
    box : (Lx, Ly) periodic box; strip = (y_lo, y_hi) with
        0 <= y_lo < y_hi <= Ly (the rho2 region, e.g. SWIFT's KH strip).
    stretch_tol : allowed |row stretch - 1| for the strip lattice when
        searching the integer (n2, rows2) that best matches the mass.
    jitter, seed : optional deterministic jitter (units of each local a).

    Returns TwoDensityLattice(pos, mass, in_strip, volume, box, info) with a
    scalar common mass, the strip mask, per-particle volume m/rho_nominal
    and an info dict (n1, rows1, N1, a1, stretch1, n2, rows2, N2, a2,
    stretch2, rho1_achieved, rho2_achieved, rho2_rel_error, N).
    """
    Lx, Ly = (float(b) for b in box)
    y_lo, y_hi = (float(s) for s in strip)
    if not (0.0 <= y_lo < y_hi <= Ly):
        raise ValueError("need 0 <= y_lo < y_hi <= Ly")
    H2 = y_hi - y_lo
    H1 = Ly - H2
    if H1 <= 0:
        raise ValueError("the strip must not fill the whole box")
    n1 = int(n_x)
    a1 = Lx / n1
    r1_0 = max(1, int(np.round(H1 / (SQ3_2 * a1))))
    n2_0 = n1 * np.sqrt(rho2 / rho1)
    window = max(3, int(0.05 * n2_0))
    best = None
    # search over a handful of integers (rows of the rho1 region, points per
    # row and rows of the strip); not a loop over particles
    for rows1 in (r1_0 - 1, r1_0, r1_0 + 1):
        if rows1 < 1:
            continue
        st1 = (H1 / rows1) / (SQ3_2 * a1)
        if rows1 != r1_0 and abs(st1 - 1.0) > stretch_tol:
            continue
        m = rho1 * H1 * Lx / (n1 * rows1)
        target = rho2 * H2 * Lx / m
        for n2 in range(max(1, int(n2_0) - window), int(n2_0) + window + 2):
            a2 = Lx / n2
            for rows2 in {int(np.floor(target / n2)), int(np.ceil(target / n2))}:
                if rows2 < 1:
                    continue
                st2 = (H2 / rows2) / (SQ3_2 * a2)
                if abs(st2 - 1.0) > stretch_tol:
                    continue
                err = abs(n2 * rows2 / target - 1.0)
                key = (round(err, 12), max(abs(st1 - 1.0), abs(st2 - 1.0)))
                if best is None or key < best[0]:
                    best = (key, rows1, n2, rows2, st2, m)
    if best is None:
        raise ValueError("no strip lattice within stretch_tol; increase "
                         "stretch_tol or change n_x")
    _, rows1, n2, rows2, st2, m = best
    N1 = n1 * rows1
    a2 = Lx / n2
    N2 = n2 * rows2
    dy1 = H1 / rows1
    dy2 = H2 / rows2
    outer = _rows(n1, rows1, a1, dy1, y_hi, Lx)
    outer[:, 1] = np.mod(outer[:, 1], Ly)
    inner = _rows(n2, rows2, a2, dy2, y_lo, Lx)
    outer = _jitter(outer, jitter, a1, seed, (Lx, Ly))
    inner = _jitter(inner, jitter, a2, seed + 1, (Lx, Ly))
    pos = np.concatenate([inner, outer])
    in_strip = np.zeros(len(pos), dtype=bool)
    in_strip[:N2] = True
    rho_nom = np.where(in_strip, rho2, rho1)
    volume = m / rho_nom
    info = dict(n1=n1, rows1=rows1, N1=N1, a1=a1,
                stretch1=(dy1 / (SQ3_2 * a1)),
                n2=n2, rows2=rows2, N2=N2, a2=a2, stretch2=st2,
                rho1_achieved=m * N1 / (H1 * Lx),
                rho2_achieved=m * N2 / (H2 * Lx),
                rho2_rel_error=m * N2 / (H2 * Lx) / rho2 - 1.0,
                N=N1 + N2, gap_lo=0.5 * (dy1 + dy2), gap_hi=0.5 * (dy1 + dy2))
    return TwoDensityLattice(pos, m, in_strip, volume, (Lx, Ly), info)
