"""Delaunay Tessellation Field Estimator (Schaap & van de Weygaert 2000; paper Sect. 2.2; docs/dtfe.md §1-2).

* :func:`contiguous_volumes`: W_i, the volume of the simplices around particle i (paper Eq. 3).
* :func:`dtfe_density`: rho_i = (D+1) m_i / W_i (paper Eq. 4).
* :func:`dtfe_interpolate` / :func:`dtfe_field`: the linear interpolation inside each simplex (paper Eq. 5),
  with points located by a numba visibility walk started from the nearest particle (:class:`PointLocator`).
* :func:`dtfe_slice`: maps of the interpolated density for figures; fields on regular grids are in
  :mod:`dtfehydro.estimators.grids`.
"""
import numpy as np
from scipy.spatial import cKDTree

from ..morton import morton_order
from ..mesh.simplices import locate_points
from ..mesh.tessellation import delaunay
from ..validation import check_field, check_particles


def contiguous_volumes(tess, positions, volumes=None):
    """W_i = sum of the volumes of the simplices that have particle i as a vertex (paper Eq. 3)."""
    vol = np.abs(tess.signed_volumes(positions)) if volumes is None else volumes
    return tess.star_sum(vol)


def dtfe_density(positions, masses, box=None, *, tess=None):
    """DTFE density at each particle, rho_i = (D+1) m_i / W_i (paper Eq. 4).

    In an open set the stars of hull particles are incomplete, so their densities are biased high (their
    W_i is too small).

    Parameters
    ----------
    positions : array_like (N, D)
        Particle positions, D = 1, 2 or 3.
    masses : array_like (N,) or float
        Particle masses (a scalar is broadcast).
    box : float or array_like (D,), optional
        Periodic box side(s), the box starting at the origin; None for an open set.
    tess : Tessellation, optional
        The tessellation of the positions, if already built.

    Returns
    -------
    ndarray (N,)
        The densities.

    Without ``tess`` the particles are tessellated renumbered along a Morton curve, so that the loops over
    simplices read memory nearly in order (about 6 % faster at 256k random points, alternating runs); the
    densities are those of the same tessellation, up to the order of the floating-point sums.
    """
    x, m, b = check_particles(positions, masses, box)
    if tess is not None:
        return (tess.dim + 1) * m / contiguous_volumes(tess, x)
    order = morton_order(x)
    xs = x[order]
    try:
        tess = delaunay(xs, b, check=False)
    except ValueError:
        delaunay(x, b, check=False)  # raises the same error, naming particles in the caller's numbering
        raise
    rho = np.empty(len(x))
    rho[order] = (tess.dim + 1) * m[order] / contiguous_volumes(tess, xs)
    return rho


class PointLocator:
    """Point location in the point-location mesh of a tessellation (``tess.location_mesh()``).

    A visibility walk (:func:`~dtfehydro.mesh.simplices.locate_points`) started by default at a simplex
    incident on the nearest mesh vertex (a k-d tree query); ``points``, ``orig``, ``mesh`` and
    ``neighbours`` are the mesh (in a periodic box: particles and ghost images, ``orig`` the particle of
    each point).
    """

    def __init__(self, tess):
        self.points, self.orig, self.mesh, self.neighbours = tess.location_mesh()
        self._first = np.zeros(len(self.points), dtype=np.int64)
        self._first[self.mesh.ravel()] = np.repeat(np.arange(len(self.mesh)), tess.dim + 1)
        self._tree = None

    def starts(self, points):
        """A simplex incident on the mesh vertex nearest to each point (P,)."""
        if self._tree is None:
            self._tree = cKDTree(self.points)
        _, near = self._tree.query(points, workers=-1)
        return self._first[near]

    def __call__(self, points, start=None):
        """(simplex (P,) of the mesh, -1 outside the hull; barycentric coordinates (P, D+1)) of points
        already wrapped into a periodic box; ``start``: the simplices the walks begin in."""
        p = np.ascontiguousarray(points, dtype=np.float64)
        start = self.starts(p) if start is None else np.ascontiguousarray(start, dtype=np.int64)
        return locate_points(p, self.points, self.mesh, self.neighbours, start, 1e-12)


def _wrap(points, box, dim):
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1:
        p = p[:, None] if dim == 1 else p[None, :]
    if p.ndim != 2 or p.shape[1] != dim:
        raise ValueError(f"points must have shape (P, {dim}), got {np.shape(points)}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points contain NaN or inf")
    return np.mod(p, box) if box is not None else p


def dtfe_interpolate(positions, values, points, box=None, *, tess=None):
    """Linear interpolation of particle values inside the Delaunay simplices (paper Eq. 5).

    Reproduces any linear function exactly inside the hull (docs/dtfe.md §2).

    Parameters
    ----------
    positions : array_like (N, D)
        Particle positions.
    values : array_like (N,) or (N, k)
        Values at the particles.
    points : array_like (P, D)
        Where to interpolate (wrapped into a periodic box).
    box : float or array_like (D,), optional
        Periodic box side(s); None for an open set.
    tess : Tessellation, optional
        The tessellation of the positions, if already built.

    Returns
    -------
    ndarray (P,) or (P, k)
        Interpolated values; NaN for points outside the convex hull of an open set.
    """
    x, _, b = check_particles(positions, None, box)
    v = check_field(values, x.shape[0], "values")
    if tess is None:
        tess = delaunay(x, b, check=False)
    p = _wrap(points, b, tess.dim)
    loc = PointLocator(tess)
    simplex, bary = loc(p)
    vv = v.reshape(len(v), -1)
    node = loc.orig[loc.mesh[np.maximum(simplex, 0)]]  # (P, D+1)
    out = np.einsum("pk,pkc->pc", bary, vv[node])
    out[simplex < 0] = np.nan
    return out.reshape((len(p),) + v.shape[1:])


def dtfe_field(positions, masses, points, box=None, *, tess=None, density=None):
    """DTFE density field at arbitrary points: Eq. 4 at the particles, interpolated with Eq. 5.

    Parameters
    ----------
    positions : array_like (N, D)
        Particle positions.
    masses : array_like (N,) or float
        Particle masses.
    points : array_like (P, D)
        Where to evaluate the field.
    box : float or array_like (D,), optional
        Periodic box side(s); None for an open set.
    tess : Tessellation, optional
        The tessellation of the positions, if already built.
    density : array_like (N,), optional
        The DTFE densities at the particles, if already computed.

    Returns
    -------
    ndarray (P,)
        The density at the points (NaN outside the hull of an open set).
    """
    x, m, b = check_particles(positions, masses, box)
    if tess is None:
        tess = delaunay(x, b, check=False)
    rho = dtfe_density(x, m, b, tess=tess) if density is None else density
    return dtfe_interpolate(x, rho, points, b, tess=tess)


def slice_points(box, axis=2, position=None, npix=512, extent=None):
    """Pixel centres of an npix x npix slice perpendicular to `axis` (3D) or of the plane itself (2D).

    Returns (points (npix*npix, D), extent (xmin, xmax, ymin, ymax), (ax_u, ax_v)); the image is
    ``field.reshape(npix, npix)`` with rows along the second in-plane axis (origin lower left).
    """
    box = np.asarray(box, dtype=np.float64)
    d = box.size
    if d not in (2, 3):
        raise ValueError("slices need 2D or 3D data")
    axes = (0, 1) if d == 2 else tuple(k for k in range(3) if k != axis)
    if d == 3 and axis not in (0, 1, 2):
        raise ValueError(f"slice axis must be 0, 1 or 2, got {axis}")
    if extent is None:
        extent = (0.0, box[axes[0]], 0.0, box[axes[1]])
    u = extent[0] + (np.arange(npix) + 0.5) * (extent[1] - extent[0]) / npix
    w = extent[2] + (np.arange(npix) + 0.5) * (extent[3] - extent[2]) / npix
    uu, ww = np.meshgrid(u, w)
    pts = np.zeros((npix * npix, d))
    pts[:, axes[0]] = uu.ravel()
    pts[:, axes[1]] = ww.ravel()
    if d == 3:
        pts[:, axis] = 0.5 * box[axis] if position is None else position
    return pts, tuple(float(e) for e in extent), axes


def dtfe_slice(positions, masses, box, axis=2, position=None, npix=512, *, extent=None, tess=None, density=None):
    """DTFE density on an npix x npix slice of zero thickness (paper Fig. 1).

    Parameters
    ----------
    positions : array_like (N, D)
        Particle positions, D = 2 or 3.
    masses : array_like (N,) or float
        Particle masses.
    box : float or array_like (D,)
        Periodic box side(s) (slices need a periodic box).
    axis : int
        3D: the slice normal (0, 1, 2).
    position : float, optional
        3D: where the slice cuts the axis (default mid-box).
    npix : int
        Pixels per side.
    extent : tuple, optional
        (umin, umax, vmin, vmax) of the image in the plane (default the whole box).
    tess, density : optional
        The tessellation and the DTFE densities, if already computed.

    Returns
    -------
    image : ndarray (npix, npix)
        The density at the pixel centres, rows along the second in-plane axis (origin lower left).
    extent : tuple
        The extent of the image.
    """
    x, m, b = check_particles(positions, masses, box)
    if b is None:
        raise ValueError("dtfe_slice needs a periodic box")
    pts, ext, _ = slice_points(b, axis, position, npix, extent)
    img = dtfe_field(x, m, pts, b, tess=tess, density=density)
    return img.reshape(npix, npix), ext
