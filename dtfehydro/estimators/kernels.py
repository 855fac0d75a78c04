"""Monaghan M4 cubic-spline kernel (Monaghan 1992, ARA&A 30, 543), D = 1, 2, 3.

Convention: support radius 2h, q = r/h (the "Monaghan h"; docs/sph.md §1)::

    W(r, h) = sigma_D / h^D * { 1 - 3/2 q^2 + 3/4 q^3    0 <= q < 1
                                1/4 (2 - q)^3            1 <= q < 2
                                0                        q >= 2 }

    dW/dr  = sigma_D / h^(D+1) * { -3 q + 9/4 q^2 ;  -3/4 (2 - q)^2 ;  0 }

with sigma_1 = 2/3, sigma_2 = 10/(7 pi), sigma_3 = 1/pi.  This is the same kernel as the
Gadget/SWIFT form with support radius H = 2h.

The scalar functions :func:`m4_w` and :func:`m4_dwdr` are numba ``@njit`` functions meant to be
called from other jitted code; :func:`m4_kernel` and :func:`m4_gradient` are the vectorised
(broadcasting) numpy front ends. :func:`neighbour_number` resolves the number N_s of particles inside the
support 2h (docs/sph.md §3).
"""

import math

import numpy as np
from numba import njit

__all__ = ["SIGMA", "DEFAULT_NEIGHBOURS", "neighbour_number", "m4_w", "m4_dwdr", "m4_kernel", "m4_gradient"]

#: Normalisation constants sigma_D of the M4 kernel in the Monaghan convention.
SIGMA = {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi}

#: Neighbour numbers N_s inside 2h, counting the particle itself (40 in 3D as in the paper; 14 and 5 are
#: the 2D/1D numbers at the same support radius in mean spacings, R/dx = 2.12; docs/sph.md §3).
DEFAULT_NEIGHBOURS = {1: 5, 2: 14, 3: 40}


def neighbour_number(dim, n_neighbours=None):
    """The neighbour number N_s inside the kernel support 2h.

    Parameters
    ----------
    dim : int
        Number of dimensions, 1, 2 or 3.
    n_neighbours : int, optional
        Requested N_s (counting the particle itself); None for :data:`DEFAULT_NEIGHBOURS` ``[dim]``.

    Returns
    -------
    int
        N_s; ValueError for a D other than 1-3 or an N_s that is not a positive integer.
    """
    if dim not in DEFAULT_NEIGHBOURS:
        raise ValueError(f"positions must have D = 1, 2 or 3 columns, got D = {dim}")
    n = DEFAULT_NEIGHBOURS[dim] if n_neighbours is None else n_neighbours
    if isinstance(n, bool) or not np.isscalar(n) or int(n) != n or int(n) < 1:
        raise ValueError(f"n_neighbours must be a positive integer, got {n_neighbours!r}")
    return int(n)


def neighbour_sphere_radius(m, density, dim):
    """Radius H of the sphere (disc, interval) holding the default SPH neighbour number of particles of mass
    m at the given density: the ``SmoothingLength`` that tessellation schemes write to snapshots, so that
    yt and pynbody deposit them like SPH runs (docs/snapshots.md §3)."""
    vol = neighbour_number(dim) * m / density
    if dim == 3:
        return (3.0 * vol / (4.0 * np.pi)) ** (1.0 / 3.0)
    return np.sqrt(vol / np.pi) if dim == 2 else 0.5 * vol


@njit(cache=True)
def _sigma(dim):
    if dim == 1:
        return 2.0 / 3.0
    elif dim == 2:
        return 10.0 / (7.0 * math.pi)
    else:
        return 1.0 / math.pi


@njit(cache=True)
def m4_w(r, h, dim):
    """M4 kernel W(r, h) for one distance r >= 0 and smoothing length h > 0 (support 2h)."""
    q = r / h
    norm = _sigma(dim) / h**dim
    if q < 1.0:
        return norm * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    elif q < 2.0:
        t = 2.0 - q
        return norm * 0.25 * t * t * t
    return 0.0


@njit(cache=True)
def m4_dwdr(r, h, dim):
    """Radial derivative dW/dr of the M4 kernel for one distance r >= 0 (support 2h)."""
    q = r / h
    norm = _sigma(dim) / h ** (dim + 1)
    if q < 1.0:
        return norm * (-3.0 * q + 2.25 * q * q)
    elif q < 2.0:
        t = 2.0 - q
        return -norm * 0.75 * t * t
    return 0.0


@njit(cache=True)
def _w_array(r, h, dim, out):
    for k in range(r.size):
        out[k] = m4_w(r[k], h[k], dim)


@njit(cache=True)
def _dwdr_array(r, h, dim, out):
    for k in range(r.size):
        out[k] = m4_dwdr(r[k], h[k], dim)


def _prepare(r, h, dim):
    if dim not in (1, 2, 3):
        raise ValueError(f"dim must be 1, 2 or 3, got {dim!r}")
    r = np.asarray(r, dtype=np.float64)
    h = np.asarray(h, dtype=np.float64)
    rb, hb = np.broadcast_arrays(r, h)
    if rb.size and not (np.all(hb > 0.0) and np.all(np.isfinite(hb))):
        raise ValueError("smoothing lengths h must be finite and > 0")
    if rb.size and np.any(rb < 0.0):
        raise ValueError("distances r must be >= 0")
    shape = rb.shape
    return (np.ascontiguousarray(rb).ravel(), np.ascontiguousarray(hb).ravel(), int(dim), shape)


def m4_kernel(r, h, dim):
    """M4 kernel W(r, h) in D = ``dim`` dimensions (Monaghan convention, support 2h).

    ``r`` and ``h`` are broadcast against each other; returns a float64 array of the broadcast
    shape (a numpy scalar for scalar input).
    """
    rf, hf, dim, shape = _prepare(r, h, dim)
    out = np.empty(rf.size, dtype=np.float64)
    _w_array(rf, hf, dim, out)
    return out.reshape(shape)[()]


def m4_gradient(r, h, dim):
    """Radial derivative dW/dr of the M4 kernel (Monaghan convention, support 2h).

    The gradient vector is ``dW/dr * (x_i - x_j) / r_ij``.  Broadcasting as in :func:`m4_kernel`.
    """
    rf, hf, dim, shape = _prepare(r, h, dim)
    out = np.empty(rf.size, dtype=np.float64)
    _dwdr_array(rf, hf, dim, out)
    return out.reshape(shape)[()]
