"""Checks on particle data shared by every public entry point.

Every problem raises :class:`ValueError` with a one-line message that names the count and the first
offending particle indices, so the command line can report it and exit with code 2.
"""
import numpy as np

from .morton import curve_keys

_SHOW = 5


def _first(mask, ids=None):
    idx = np.flatnonzero(mask)
    more = "" if idx.size <= _SHOW else ", ..."
    label, shown = ("indices", idx[:_SHOW]) if ids is None else ("IDs", np.asarray(ids)[idx[:_SHOW]])
    return f"{idx.size} particle(s) (first {label}: {', '.join(map(str, shown))}{more})"


def as_box(box, dim):
    """Periodic box side lengths as a float64 (D,) array, or None for an open set."""
    if box is None:
        return None
    b = np.asarray(box, dtype=np.float64)
    if b.ndim == 0:
        b = np.full(dim, float(b))
    if b.shape != (dim,):
        raise ValueError(f"box must be a scalar or have {dim} entries for {dim}D positions, got shape {b.shape}")
    if not np.all(np.isfinite(b)) or np.any(b <= 0):
        raise ValueError(f"box side lengths must be finite and positive, got {b.tolist()}")
    return b


def check_positions(positions, box=None, ids=None):
    """Validate positions of shape (N, D), D = 1, 2, 3; return (float64 array, box array or None).

    Messages name particle ``ids`` when given, else indices (also in the functions below).
    """
    x = np.asarray(positions, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[1] not in (1, 2, 3):
        raise ValueError(f"positions must have shape (N, D) with D = 1, 2 or 3, got shape {np.shape(positions)}")
    if x.shape[0] == 0:
        raise ValueError("no particles: positions is empty")
    bad = ~np.all(np.isfinite(x), axis=1)
    if bad.any():
        raise ValueError(f"positions contain NaN or inf for {_first(bad, ids)}")
    b = as_box(box, x.shape[1])
    if b is not None:
        out = np.any((x < 0) | (x >= b), axis=1)
        if out.any():
            raise ValueError(f"{_first(out, ids)} lie outside the periodic box [0, {b.tolist()})")
    return x, b


def check_duplicates(x, ids=None):
    """Raise if two particles share a position (they would give a degenerate tessellation).

    Coincident particles share a Z-order key (:func:`~dtfehydro.morton.curve_keys`), so only the
    particles whose key occurs more than once are compared coordinate by coordinate. Named: all but the
    lowest index of each coincident group."""
    if len(x) < 2:
        return
    key = curve_keys(x)
    order = np.argsort(key, kind="stable")
    tie = key[order[1:]] == key[order[:-1]]
    if not tie.any():
        return
    cand = np.unique(np.concatenate([order[1:][tie], order[:-1][tie]]))
    sub = x[cand]
    lex = np.lexsort(sub.T[::-1])
    same = np.all(sub[lex[1:]] == sub[lex[:-1]], axis=1)
    if same.any():
        dup = np.zeros(len(x), dtype=bool)
        dup[cand[lex[1:][same]]] = True
        raise ValueError(f"duplicate positions: {_first(dup, ids)} coincide with another particle")


def check_particles(positions, masses=None, box=None, *, duplicates=True, ids=None):
    """Validate particle positions, masses and box.

    Returns ``(positions (N, D) float64, masses (N,) float64, box (D,) float64 or None)``.
    A scalar mass is broadcast to all particles; ``masses=None`` gives unit masses.
    """
    x, b = check_positions(positions, box, ids)
    n = x.shape[0]
    if masses is None:
        m = np.ones(n)
    else:
        m = np.asarray(masses, dtype=np.float64)
        if m.ndim == 0:
            m = np.full(n, float(m))
        if m.shape != (n,):
            raise ValueError(f"masses must have shape ({n},) to match positions, got {m.shape}")
        bad = ~np.isfinite(m) | (m <= 0)
        if bad.any():
            raise ValueError(f"masses must be finite and positive: {_first(bad, ids)} are not")
    if duplicates:
        check_duplicates(x, ids)
    return x, m, b


def check_field(values, n, name, ids=None, positive=False):
    """Validate a per-particle array of length n (finite values, optionally positive)."""
    v = np.asarray(values, dtype=np.float64)
    if v.shape[:1] != (n,):
        raise ValueError(f"{name} must have {n} entries to match the particles, got shape {v.shape}")
    bad = ~np.all(np.isfinite(v.reshape(n, -1)), axis=1)
    if bad.any():
        raise ValueError(f"{name} contains NaN or inf for {_first(bad, ids)}")
    if positive and np.any(v <= 0):
        raise ValueError(f"{name} must be positive: {_first(v.reshape(n, -1).min(axis=1) <= 0, ids)} are not")
    return v
