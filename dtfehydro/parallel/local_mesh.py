"""A rank's Delaunay tessellation of its held points, updated kinetically while the held set is fixed.

The held points are the particles of the held cells with the periodic image of their cell
(:meth:`~dtfehydro.parallel.halo.Halo.points`). They are tessellated as a *periodic* set in the *local box*,
the bounding box of the held cells, with one fixed dummy point in every cell of it that is not held, so
that no simplex spans an empty stretch. The serial machinery then builds the tessellation
(:func:`~dtfehydro.mesh.tessellation.delaunay`) and, while the held set stays the same, updates it from step
to step (:class:`~dtfehydro.mesh.tessellator.Tessellator`: kinetic flips, a rebuild where they fail), on
the connectivity coordinates of the serial code.

The local box's periodicity and the dummies are not the real box's: a simplex with a dummy vertex or one
wrapped across a face of the local box is *foreign*. Any other simplex whose circumsphere lies in held
cells is a simplex of the real tessellation: every real point inside the sphere is a point of the local set
at its real place, and the sphere is empty of the local set (docs/parallel.md §3). Along an axis where the
region is periodic (it spans the whole period, :meth:`~dtfehydro.parallel.cells.Region.make_periodic`) the
local box is the real box and its periodicity the real one: the particles are held once, without images, and
a simplex wrapped across that face is real.
"""
import numpy as np
from numba import njit

from ..mesh.simplices import sphere_and_det
from ..mesh.tessellator import Tessellator

_DUMMY_SEED = 20030307  # the dummies' jitter (fixed: part of the algorithm)


class LocalMesh:
    """The held points of a region and their tessellation in the local box.

    Parameters
    ----------
    halo : Halo
        The held particles (``held["ids"]``, ``held["positions"]``).
    region : Region
        The held cells (with periodic images).
    noise : ndarray (H, D)
        The connectivity perturbation of every held particle (the serial rows), kept as ``particle_noise``.
    """

    def __init__(self, halo, region, noise):
        cells = region.coords(region.codes)
        self.held, self.img = halo.points(cells)
        self.box = region.box
        self.periodic = region.periodic
        first = np.where(self.periodic, 0, cells.min(axis=0))
        last = np.where(self.periodic, region.g - 1, cells.max(axis=0))
        self.lo = first * region.width
        self.side = (last - first + 1) * region.width
        self.dummies = self._dummies(region, first, last)
        self.particle_noise = noise
        self.noise = np.concatenate([noise[self.held], np.zeros_like(self.dummies)])
        self.tessellator = Tessellator(kinetic=True)

    @staticmethod
    def _dummies(region, first, last):
        """One point per cell of the local box that is not held (cell centre, jittered by up to 1/4 cell)."""
        axes = [np.arange(a, b + 1) for a, b in zip(first, last)]
        every = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(first))
        empty = every[~np.isin(region.encode(every), region.codes)]
        jitter = np.random.default_rng(_DUMMY_SEED).uniform(-0.25, 0.25, size=empty.shape)
        return (empty + 0.5 + jitter) * region.width

    @property
    def n_points(self):
        """Held points (periodic images counted), dummies not counted."""
        return len(self.held)

    def tessellate(self, positions, home=None):
        """Tessellate the held points at held ``positions`` (H, D), each particle's points shifted by ``home``
        (H, D) boxes (default 0: continuous motion across the real box's faces).

        Returns (simplices (M, D+1) into the points, dummies after the held ones; foreign (M,) bool); the
        circumspheres of chosen simplices are :meth:`spheres`, the points' periodic images ``point_images``."""
        self.point_images = self.img.astype(np.int64) if home is None else self.img + home[self.held]
        real = np.concatenate([positions[self.held] + self.point_images * self.box, self.dummies])
        local = real - self.lo
        wrap = np.floor(local / self.side)
        local -= wrap * self.side
        for k, side in enumerate(self.side):  # round-off can leave a point just outside [0, side)
            over, under = local[:, k] >= side, local[:, k] < 0.0
            local[over, k] -= side
            wrap[over, k] += 1.0
            local[under, k] += side
            wrap[under, k] -= 1.0
        local = np.minimum(local, np.nextafter(self.side, 0.0))
        tess = self.tessellator(local, self.side, self.noise)
        self._simplices, self._images, self._wrap = tess.simplices, tess.images, wrap.astype(np.int64)
        self._real = real + self.noise
        return tess.simplices, _foreign(tess.simplices, tess.images, self._wrap, len(self.held), self.periodic)

    def vertex_images(self, rows):
        """Periodic images (K, D+1, D) int8 of the vertices of simplices ``rows`` (K,) of the last :meth:`tessellate` in
        the real box: the image of the point, and along the periodic axes the wrap of the simplex across the box."""
        return _vertex_images(self._simplices, self._images, self._wrap, self.point_images, self.periodic, rows)

    def spheres(self, rows):
        """Circumcentres (K, D), circumradii (K,) and det E (K,) (:func:`~dtfehydro.mesh.simplices.sphere_and_det`)
        of simplices ``rows`` (K,) of the last :meth:`tessellate`, from their connectivity coordinates in the
        real frame."""
        return _circumspheres(self._real, self._simplices, self._images, self._wrap, self.side, rows)


@njit(cache=True)
def _foreign(simplices, images, wrap, n_held, periodic):
    """Simplices with a dummy vertex (index >= n_held) or a vertex off its real place: along an axis that is
    not ``periodic``, a local-box image ``images`` other than the ``wrap`` of its point."""
    m, k = simplices.shape
    out = np.zeros(m, dtype=np.bool_)
    for s in range(m):
        for a in range(k):
            v = simplices[s, a]
            if v >= n_held:
                out[s] = True
            for q in range(wrap.shape[1]):
                if not periodic[q] and images[s, a, q] != wrap[v, q]:
                    out[s] = True
    return out


@njit(cache=True)
def _vertex_images(simplices, images, wrap, point_images, periodic, rows):
    """:meth:`LocalMesh.vertex_images`: point_images[v] + (images[s, a] - wrap[v]) along the periodic axes."""
    k, d = simplices.shape[1], wrap.shape[1]
    out = np.empty((len(rows), k, d), dtype=np.int8)  # images of a simplex that fits in the box: -2..2
    for r in range(len(rows)):
        s = rows[r]
        for a in range(k):
            v = simplices[s, a]
            for q in range(d):
                out[r, a, q] = point_images[v, q] + (images[s, a, q] - wrap[v, q] if periodic[q] else 0)
    return out


@njit(cache=True)
def _circumspheres(real, simplices, images, wrap, side, rows):
    """:func:`~dtfehydro.mesh.simplices.sphere_and_det` of simplices ``rows``, vertex a of simplex s at
    real[v] + (images[s, a] - wrap[v]) * side in the real frame (v = simplices[s, a])."""
    k, d = simplices.shape[1], real.shape[1]
    cen = np.empty((len(rows), d))
    rad = np.empty(len(rows))
    det = np.empty(len(rows))
    x, cof = np.empty((k, d)), np.zeros((k, d))
    for r in range(len(rows)):
        s = rows[r]
        for a in range(k):
            v = simplices[s, a]
            for q in range(d):
                x[a, q] = real[v, q] + (images[s, a, q] - wrap[v, q]) * side[q]
        rad[r], det[r] = sphere_and_det(x, cof, cen[r])
    return cen, rad, det
