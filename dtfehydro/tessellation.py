"""Delaunay tessellation of a particle set, open or periodic, behind one small interface.

``delaunay(positions, box)`` returns a :class:`Tessellation`; the physics only uses its fields
``simplices`` (real particle indices, every periodic simplex exactly once), ``images`` (the periodic
image of each vertex) and, for point location, the extended triangulation. A faster backend only has to
produce the same object.

Periodic boxes are tessellated with ghost images inside a margin around the box. The margin is
*verified*: every kept simplex must have its circumsphere inside the ghost region (then its emptiness
was tested against every periodic image that could lie inside it), and the kept volumes must tile the
box. Otherwise the margin grows and the triangulation is rebuilt.

Degenerate inputs: coincident particles are rejected by validation. Co-spherical sets (lattices) have
no unique Delaunay tessellation; connectivity is then computed on positions displaced by a
deterministic, translation-consistent perturbation of 1e-8 of the mean spacing (the same for every
periodic image of a particle), so all images are split the same way and the result is a valid
(weak) Delaunay tessellation of the exact positions, whose volumes are evaluated exactly. Sets that
span no D-dimensional volume, and particles Qhull drops as coplanar, raise ``ValueError``.
"""
from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay, QhullError

from .geometry import circumspheres, simplex_volumes
from .validation import check_duplicates, check_positions

PERTURBATION = 1e-8
# initial ghost margin in mean spacings: just above the largest Delaunay circumradius of Poisson sets
# of ~1e5 points (1.6 in 3D, 2.2 in 2D); clustered sets grow it to the measured need.
_MARGIN = {2: 2.5, 3: 1.9}
_SEED = 20030306  # fixed: the connectivity perturbation is part of the algorithm, not of the data


@dataclass
class Tessellation:
    """Delaunay tessellation of N particles in D dimensions.

    simplices : (M, D+1) int64, real particle indices; every simplex of the (periodic) tessellation once.
    images    : (M, D+1, D) int8, periodic image of each vertex: x = positions[s] + images * box.
    ext_points, ext_simplices, ext_neighbors, ext_orig : the triangulation Qhull built (with ghosts for
        periodic boxes) used for point location; ext_orig maps its vertices to real particles.
    margin    : ghost margin used (0 for an open set).
    margin_needed : largest circumradius of a kept simplex, the smallest margin that verifies (0 if open).
    """

    dim: int
    n: int
    box: np.ndarray | None
    simplices: np.ndarray
    images: np.ndarray
    ext_points: np.ndarray
    ext_simplices: np.ndarray
    ext_neighbors: np.ndarray
    ext_orig: np.ndarray
    margin: float
    margin_needed: float = 0.0

    def vertex_coordinates(self, positions):
        """Unwrapped vertex coordinates (M, D+1, D) of the simplices for the given positions."""
        vx = positions[self.simplices]
        if self.box is not None:
            vx = vx + self.images * self.box
        return vx


def _ghosts(x, box, margin):
    """Periodic images within `margin` of the box: (points, original index, image shifts)."""
    n, d = x.shape
    pts, orig, img = x, np.arange(n), np.zeros((n, d), dtype=np.int8)
    for k in range(d):
        lo = pts[:, k] < margin[k]
        hi = pts[:, k] >= box[k] - margin[k]
        shift = np.zeros(d)
        shift[k] = box[k]
        add_i = np.zeros(d, dtype=np.int8)
        add_i[k] = 1
        pts = np.concatenate([pts, pts[lo] + shift, pts[hi] - shift])
        orig = np.concatenate([orig, orig[lo], orig[hi]])
        img = np.concatenate([img, img[lo] + add_i, img[hi] - add_i])
    return pts, orig, img


def _perturbation(n, d, spacing):
    return np.random.default_rng(_SEED).uniform(-1.0, 1.0, size=(n, d)) * (PERTURBATION * spacing)


def _qhull(points):
    try:
        tri = Delaunay(points, qhull_options="Qbb Qc Qz Q12")
    except QhullError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "Qhull failed"
        raise ValueError(
            "cannot tessellate: the particles span no full-dimensional volume "
            f"(collinear or coplanar set?); Qhull says: {first}"
        ) from None
    return tri


def _line(x, box):
    """1D: the Delaunay 'simplices' are the segments between sorted neighbours."""
    n = x.shape[0]
    order = np.argsort(x[:, 0], kind="stable")
    if box is None:
        simp = np.stack([order[:-1], order[1:]], axis=1)
        images = np.zeros((n - 1, 2, 1), dtype=np.int8)
        ext_pts = x[order]
        ext_orig = order
    else:
        if n < 2:
            raise ValueError("a periodic 1D tessellation needs at least 2 particles")
        simp = np.stack([order, np.roll(order, -1)], axis=1)
        images = np.zeros((n, 2, 1), dtype=np.int8)
        images[-1, 1, 0] = 1
        # extended line for point location: one image on each side
        ext_pts = np.concatenate([x[order[-1:]] - box, x[order], x[order[:1]] + box])
        ext_orig = np.concatenate([order[-1:], order, order[:1]])
    ne = ext_pts.shape[0]
    ext_simp = np.stack([np.arange(ne - 1), np.arange(1, ne)], axis=1)
    nb = np.full((ne - 1, 2), -1, dtype=np.int64)
    nb[:-1, 0] = np.arange(1, ne - 1)  # opposite vertex 0 (left end) lies the right neighbour
    nb[1:, 1] = np.arange(0, ne - 2)
    return Tessellation(1, n, box, simp.astype(np.int64), images, ext_pts, ext_simp, nb, ext_orig.astype(np.int64), 0.0)


def _morton_order(points):
    """Order points along a Z-order curve (Qhull builds spatially sorted input ~15% faster)."""
    lo = points.min(axis=0)
    span = max(float(np.ptp(points, axis=0).max()), 1e-300)
    bits = 21 if points.shape[1] == 3 else 31
    q = ((points - lo) / span * (2**bits - 1)).astype(np.uint64)
    key = np.zeros(len(points), dtype=np.uint64)
    for b in range(bits - 1, -1, -1):
        for k in range(points.shape[1]):
            key = (key << np.uint64(1)) | ((q[:, k] >> np.uint64(b)) & np.uint64(1))
    return np.argsort(key, kind="stable")


def _tiles(vx, vol_box):
    return abs(simplex_volumes(vx).sum() - vol_box) <= 1e-9 * vol_box


def _vertex_keys(orig_v, img_v, d):
    """Integer key (particle, image) of every simplex vertex, and the image code of a real particle."""
    code = np.zeros(orig_v.shape, dtype=np.int64)
    for k in range(d):
        code = code * 3 + (img_v[..., k].astype(np.int64) + 1)
    return orig_v.astype(np.int64) * 3**d + code, code, sum(3**k for k in range(d))


def _lowest_vertex_real(orig_v, img_v, d):
    """Mask of the one translate of every periodic simplex whose lowest (particle, image) vertex is real."""
    key, code, real = _vertex_keys(orig_v, img_v, d)
    return code[np.arange(len(key)), np.argmin(key, axis=1)] == real


def _canonical_order(orig_v, img_v, d):
    """Sort vertices within each simplex and the simplices themselves by (particle, image) keys, so the
    result depends only on the tessellation, not on Qhull's output order, the ghosts or the margin."""
    key, _, _ = _vertex_keys(orig_v, img_v, d)
    within = np.argsort(key, axis=1)
    key = np.take_along_axis(key, within, axis=1)
    if key.max() < 2**31:  # pack pairs of keys into one int64 each: a 2-key lexsort instead of D+1 keys
        packed = [key[:, k] << 32 | key[:, k + 1] for k in range(0, key.shape[1] - 1, 2)]
        if key.shape[1] % 2:
            packed.append(key[:, -1])
        rows = np.lexsort(packed[::-1])
    else:
        rows = np.lexsort(key.T[::-1])
    within = within[rows]
    simp = np.take_along_axis(orig_v[rows], within, axis=1)
    images = np.take_along_axis(img_v[rows], within[:, :, None], axis=1)
    return simp, images


def delaunay(positions, box=None, *, margin=None, check=True):
    """Delaunay tessellation of particles (N, D) in an open set (box=None) or a periodic box [0, box).

    ``margin`` (periodic only) is the initial ghost margin (default ``_MARGIN`` mean spacings); it grows
    to 1.1 times the largest circumradius found until the tessellation is verified.
    """
    x, b = check_positions(positions, box)
    if check:
        check_duplicates(x)
    n, d = x.shape
    if d == 1:
        return _line(x, b)
    if n < d + 1:
        raise ValueError(f"a {d}D tessellation needs at least {d + 1} particles, got {n}")
    if b is None:
        span = np.ptp(x, axis=0).max()
        sv = np.linalg.svd(x - x.mean(axis=0), compute_uv=False)
        if sv[-1] <= 1e-10 * sv[0]:
            raise ValueError(f"cannot tessellate: the {n} particles are collinear or coplanar (they span no "
                             f"{d}D volume)")
        spacing = span / n ** (1.0 / d)
        tri = _qhull(x + _perturbation(n, d, spacing))
        simp = tri.simplices.astype(np.int64)
        tess = Tessellation(d, n, None, simp, np.zeros(simp.shape + (d,), dtype=np.int8), x, simp,
                            tri.neighbors.astype(np.int64), np.arange(n), 0.0)
        _check_vertices(tess, n, simplex_volumes(x[simp]))
        return tess

    vol_box = float(np.prod(b))
    spacing = (vol_box / n) ** (1.0 / d)
    m = np.full(d, _MARGIN[d] * spacing if margin is None else float(margin))
    m = np.minimum(m, b)
    noise = _perturbation(n, d, spacing)
    for _ in range(20):
        pts, orig, img = _ghosts(x, b, m)
        order = _morton_order(pts)
        pts, orig, img = pts[order], orig[order], img[order]
        moved = pts + noise[orig]
        tri = _qhull(moved)
        ext = tri.simplices.astype(np.int64)
        # Qhull tested the emptiness of the perturbed points' circumspheres. Keep the one translate of
        # each periodic simplex whose circumcentre lies in the box; it is a true Delaunay simplex if its
        # sphere lies inside the ghost region, i.e. if its radius is at most the margin.
        cen, rad = circumspheres(moved[ext])
        keep = np.all((cen >= 0.0) & (cen < b), axis=1)
        need = np.full(d, rad[keep].max())
        tiles = _tiles(pts[ext[keep]], vol_box)
        if not tiles and np.all(need <= m):
            # a circumcentre on the box boundary (co-spherical sets) can be counted twice or never:
            # select instead the translate whose lowest (particle, image) vertex is a real particle
            keep = _lowest_vertex_real(orig[ext], img[ext], d)
            need = np.max(np.maximum(rad[keep, None] - cen[keep], cen[keep] + rad[keep, None] - b), axis=0)
            tiles = _tiles(pts[ext[keep]], vol_box)
        if np.all(need <= m) and tiles:
            simp, images = _canonical_order(orig[ext[keep]], img[ext[keep]], d)
            tess = Tessellation(d, n, b, simp, images, pts, ext, tri.neighbors.astype(np.int64),
                                orig.astype(np.int64), float(m.max()), float(need.max()))
            _check_vertices(tess, n, simplex_volumes(tess.vertex_coordinates(x)))
            return tess
        if np.all(m >= b):
            break
        m = np.minimum(np.maximum(1.1 * need, (1.0 if tiles else 1.5) * m), b)
    raise ValueError(
        f"periodic tessellation could not be verified with a ghost margin up to the box size "
        f"({n} particles is too few for this box, or the point set is extremely clustered)"
    )


def _check_vertices(tess, n, volumes):
    """Every particle must be a vertex with a star of positive volume."""
    W = np.bincount(tess.simplices.ravel(), weights=np.repeat(volumes, tess.dim + 1), minlength=n)
    flat = W <= 1e-12 * W.mean()
    if flat.any():
        idx = np.flatnonzero(flat)
        raise ValueError(
            f"{idx.size} particle(s) have no Delaunay star of positive volume (first indices: "
            f"{', '.join(map(str, idx[:5]))}): they coincide with other particles to round-off or the set "
            f"is degenerate"
        )
