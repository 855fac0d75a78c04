"""Delaunay tessellation of a particle set, open or periodic, behind one small interface.

``delaunay(positions, box)`` returns a :class:`Tessellation`; the physics only uses its fields
``simplices`` (real particle indices, every periodic simplex exactly once), ``images`` (the periodic
image of each vertex) and, for point location, ``location_mesh()``. A time integrator asks a
:class:`~dtfehydro.mesh.tessellator.Tessellator` instead, which updates the previous step's tessellation
kinetically where it can and gives the same result. A backend only has to return simplices and
neighbours of a point set (``_triangulate``):

* ``"qhull"``: scipy's Qhull wrapper;
* ``"bowyer-watson"``: the numba incremental construction of :mod:`dtfehydro.mesh.bowyer_watson` with
  exact predicates, 2-5x faster than Qhull, but without the convex-hull simplices, so periodic boxes only;
* ``"auto"`` (default): Bowyer-Watson for periodic boxes, Qhull for open sets.

Both give identical results (tested).

Periodic boxes are tessellated with ghost images inside a margin around the box
(:mod:`dtfehydro.mesh.ghosts`). The margin is *verified*: every kept simplex must have its circumsphere
inside the ghost region (then its emptiness was tested against every periodic image that could lie inside
it), and the kept volumes must tile the box. Otherwise the margin grows and the triangulation is rebuilt
(docs/tessellation.md §1).

Degenerate inputs: coincident particles are rejected by validation. Co-spherical sets (lattices) have
no unique Delaunay tessellation; connectivity is then computed on positions displaced by a
deterministic, translation-consistent perturbation of 1e-8 of the mean spacing (the same for every
periodic image of a particle), so all images are split the same way and the result is a valid
(weak) Delaunay tessellation of the exact positions, whose volumes are evaluated exactly. Sets that
span no D-dimensional volume, and particles Qhull drops as coplanar, raise ``ValueError``.
"""
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numba import get_num_threads, njit, prange
from scipy.spatial import Delaunay, QhullError

from ..validation import check_duplicates, check_positions
from .bowyer_watson import triangulate
from .ghosts import ghost_points, perturbation, perturbation_at_spacing
from .simplices import bucket_order, circumspheres, signed_volumes_at, simplex_points, simplex_volumes, star_sum, sphere_and_det, star_sum_vectors, translate_is_certain, translate_sphere, vertex_stars

# initial ghost margin in mean spacings: just above the largest Delaunay circumradius of Poisson sets
# of ~1e5 points (1.6 in 3D, 2.2 in 2D); clustered sets grow it to the measured need.
_MARGIN = {2: 2.5, 3: 1.9}
#: Triangulation backends of :func:`delaunay` (config key Hydro:tessellation).
BACKENDS = ("auto", "qhull", "bowyer-watson")
_SLAB_MIN_POINTS = 20000  # smallest slab worth a thread of its own


@dataclass
class Tessellation:
    """Delaunay tessellation of N particles in D dimensions (docs/tessellation.md), in canonical order.

    Parameters
    ----------
    dim, n : int
        D and N.
    box : ndarray (D,) or None
        Periodic box sides; None for an open set.
    simplices : ndarray (M, D+1) int64
        Real particle indices; every simplex of the (periodic) tessellation once.
    images : ndarray (M, D+1, D) int8
        Periodic image of each vertex: x = positions[s] + images * box.
    positions : ndarray (N, D)
        The particles tessellated.
    margin : float
        Ghost margin of the point-location mesh (0 for an open set).
    margin_needed : float
        Largest circumradius of a kept simplex, the smallest margin that verifies (0 if open).
    """

    dim: int
    n: int
    box: np.ndarray | None
    simplices: np.ndarray
    images: np.ndarray
    positions: np.ndarray
    margin: float = 0.0
    margin_needed: float = 0.0
    _location: tuple | None = None
    _stars: tuple | None = None

    def stars(self):
        """(ptr, idx): the simplex entries around every particle (simplices.vertex_stars), built once."""
        if self._stars is None:
            self._stars = vertex_stars(self.simplices, self.n)
        return self._stars

    def star_sum(self, w):
        """sum over the simplices around each particle of the per-simplex values w (M,)."""
        ptr, idx = self.stars()
        return star_sum(ptr, idx, self.dim + 1, np.ascontiguousarray(w, dtype=np.float64))

    def star_sum_vectors(self, coef, vec):
        """sum over the simplices m around each particle i of coef[m] * vec[m, slot of i] (vec (M, D+1, D))."""
        ptr, idx = self.stars()
        return star_sum_vectors(ptr, idx, np.ascontiguousarray(coef, dtype=np.float64), vec)

    def location_mesh(self):
        """(points, particle of each point, simplices, neighbours): one triangulation of the particles
        and, in a periodic box, their ghost images within the margin, for point location (Eq. 5).
        Built on first use unless the tessellation was computed in one piece."""
        if self._location is None:
            pts, orig, _, moved = ghost_points(self.positions, self.box, np.full(self.dim, self.margin))
            self._location = (pts, orig) + _triangulate(moved, "bowyer-watson")
        return self._location

    def vertex_coordinates(self, positions):
        """Unwrapped vertex coordinates (M, D+1, D) of the simplices for the given positions."""
        return simplex_points(positions, self.simplices, self.images, self.box)

    def signed_volumes(self, positions):
        """Signed volumes (M,) of the simplices for the given positions (unwrapped periodic images)."""
        return signed_volumes_at(positions, self.simplices, self.images, self.box)


def _triangulate(points, backend):
    """(simplices, neighbours) of a point set, int64; the point set must be Morton-ordered."""
    if backend == "bowyer-watson":
        return triangulate(points, order=np.arange(len(points)))
    try:
        tri = Delaunay(points, qhull_options="Qbb Qc Qz Q12")
    except QhullError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "Qhull failed"
        raise ValueError(
            "cannot tessellate: the particles span no full-dimensional volume "
            f"(collinear or coplanar set?); Qhull says: {first}"
        ) from None
    return tri.simplices.astype(np.int64), tri.neighbors.astype(np.int64)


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
    return Tessellation(1, n, box, simp.astype(np.int64), images, x,
                        _location=(ext_pts, ext_orig.astype(np.int64), ext_simp, nb))


def _slabs(ghosts, box, backend, margin):
    """Triangulations of the ghost-extended point set and the simplices each one keeps: the one translate of
    each periodic simplex whose circumcentre lies in the box and in the slab's range [lo, hi) along x.
    Returns [(simplices, neighbours, kept simplices, largest kept circumradius)].

    With the Bowyer-Watson backend and several numba threads, large sets are cut into slabs along x,
    each holding the points within the margin of its range, triangulated and filtered on parallel threads
    (nothing of it holds the GIL). A simplex kept by a slab (circumcentre in its range, radius <= margin) has
    its circumsphere inside the slab's points, so it is the same Delaunay simplex as in one global
    triangulation. ``ghosts``: see :func:`_kept`; its first entry, the connectivity coordinates, is triangulated.
    """
    moved = ghosts[0]
    width = box[0]
    k = min(get_num_threads(), len(moved) // _SLAB_MIN_POINTS, int(width // (2.0 * margin)))
    cuts = width * np.arange(k + 1) / max(k, 1)
    idx = [np.flatnonzero((moved[:, 0] >= cuts[j] - margin) & (moved[:, 0] < cuts[j + 1] + margin))
           for j in range(k)] if backend == "bowyer-watson" and k >= 2 else []
    if not idx or min(len(i) for i in idx) < _SLAB_MIN_POINTS // 4:
        ext, nbrs = _triangulate(moved, backend)  # one piece (also when clustered along x)
        return [(ext, nbrs, *_kept(ext, -np.inf, np.inf, box, ghosts))]
    lo, hi = cuts.copy(), cuts[1:].copy()
    lo[0], hi[-1] = -np.inf, np.inf

    def slab(j):
        ext = idx[j][triangulate(moved[idx[j]], order=np.arange(len(idx[j])))[0]]
        return (ext, None, *_kept(ext, lo[j], hi[j], box, ghosts))

    with ThreadPoolExecutor(k) as pool:
        return list(pool.map(slab, range(k)))


@njit(cache=True, nogil=True)
def _kept_mask(moved, ext, lo, hi, box, x, noise, orig, img):
    """Keep the simplex ext[s] of ghost points (connectivity coordinates moved, particle orig, image img) if it
    is the translate whose circumcentre lies in the box, with x in [lo, hi): the circumcentre of its
    representative (:func:`~dtfehydro.mesh.simplices.translate_sphere`), so every translate and every slab
    decides alike; the circumcentre at the ghost coordinates decides where it certainly gives the same."""
    m, k = ext.shape
    d = x.shape[1]
    keep = np.zeros(m, dtype=np.bool_)
    xs, cof, cen = np.empty((k, d)), np.zeros((k, d)), np.empty(d)
    parts, imgs, order = np.empty(k, dtype=np.int64), np.empty((k, d), dtype=np.int64), np.empty(k, dtype=np.int64)
    need = 0.0
    for s in range(m):
        for a in range(k):
            for c in range(d):
                xs[a, c] = moved[ext[s, a], c]
        rad, det = sphere_and_det(xs, cof, cen)
        if translate_is_certain(xs, cen, rad, det, box, lo, hi):
            inside = cen[0] >= lo and cen[0] < hi
            for c in range(d):
                inside = inside and cen[c] >= 0.0 and cen[c] < box[c]
            if inside:
                keep[s] = True
                need = max(need, rad)
            continue
        for a in range(k):
            parts[a] = orig[ext[s, a]]
            for c in range(d):
                imgs[a, c] = img[ext[s, a], c]
        rad = translate_sphere(x, noise, box, parts, imgs, order, xs, cof, cen)
        inside = True  # this translate is the chosen one: its reference vertex at minus the centre's box
        for c in range(d):
            inside = inside and imgs[order[0], c] == -np.floor(cen[c] / box[c])
        centre_x = cen[0] - np.floor(cen[0] / box[0]) * box[0]
        if inside and centre_x >= lo and centre_x < hi:
            keep[s] = True
            need = max(need, rad)
    return keep, need


def _kept(ext, lo, hi, box, ghosts):
    """(simplices of ext that are the translate with circumcentre in the box, with x in [lo, hi), their largest
    circumradius); ghosts = (connectivity coordinates, particle positions, noise, particle, image) of the ghost
    points."""
    moved, x, noise, orig, img = ghosts
    keep, need = _kept_mask(moved, ext, float(lo), float(hi), np.array(box, dtype=np.float64), x, noise, orig, img)
    return ext[keep], need


def _tiles(points, simplices, vol_box):
    """(do the simplex volumes tile the box?, the volumes)"""
    vol = np.abs(signed_volumes_at(points, simplices))
    return abs(vol.sum() - vol_box) <= 1e-9 * vol_box, vol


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


@njit(cache=True, parallel=True)
def _vertex_order(orig, img, simplices):
    """(particle, image) key of every vertex of the simplices (point ids), particle * 3^D + image code of the
    point (orig[p], img[p]), the keys sorted within each simplex (insertion sort of D+1 entries)."""
    m, k = simplices.shape
    d = img.shape[1]
    key = np.empty((m, k), dtype=np.int64)
    for s in prange(m):
        for a in range(k):
            p = simplices[s, a]
            code = 0
            for c in range(d):
                code = code * 3 + img[p, c] + 1
            kv = np.int64(orig[p]) * 3**d + code
            b = a - 1
            while b >= 0 and key[s, b] > kv:
                key[s, b + 1] = key[s, b]
                b -= 1
            key[s, b + 1] = kv
    return key


@njit(cache=True, parallel=True)
def _lexsort_rows(key, n, threads):
    """The stable lexicographic order of the rows of key (np.lexsort of its columns, first column first) and
    the rows in that order: a counting sort by the particle of the first key, then an insertion sort of each
    particle's few rows, on a copy of the rows in bucket order."""
    m, k = key.shape
    start, rows = bucket_order(key[:, 0] // 3 ** (k - 1), n, threads)
    out = np.empty((m, k), dtype=np.int64)
    for s in prange(m):
        for a in range(k):
            out[s, a] = key[rows[s], a]
    for i in prange(n):
        for a in range(start[i] + 1, start[i + 1]):
            b = a
            while b > start[i] and _row_less(out, b, b - 1):  # move row a down by adjacent swaps (stable)
                rows[b], rows[b - 1] = rows[b - 1], rows[b]
                for c in range(k):
                    out[b, c], out[b - 1, c] = out[b - 1, c], out[b, c]
                b -= 1
    return rows, out


@njit(cache=True, inline="always")
def _row_less(key, r, q):
    """Row r of key before row q, lexicographically."""
    for a in range(key.shape[1]):
        if key[r, a] != key[q, a]:
            return key[r, a] < key[q, a]
    return False


@njit(cache=True, parallel=True)
def _gather(sorted_key, d):
    """(particles, images) of the simplices, decoded from their vertex keys."""
    m, k = sorted_key.shape
    cells = 3**d
    simp = np.empty((m, k), dtype=np.int64)
    images = np.empty((m, k, d), dtype=np.int8)
    for s in prange(m):
        for a in range(k):
            particle = sorted_key[s, a] // cells
            code = sorted_key[s, a] - particle * cells
            simp[s, a] = particle
            for c in range(d - 1, -1, -1):
                images[s, a, c] = code % 3 - 1
                code //= 3
    return simp, images


def _canonical_order(orig, img, simplices, n):
    """Sort vertices within each simplex and the simplices themselves by (particle, image) keys, so the
    result depends only on the tessellation, not on the backend's output order, the ghosts or the margin.
    ``simplices`` index points of particle ``orig`` (< n) and image ``img``. Returns (simplices, images,
    rows), rows the order of the input simplices."""
    key = _vertex_order(np.ascontiguousarray(orig, dtype=np.int64), np.ascontiguousarray(img, dtype=np.int8),
                        np.ascontiguousarray(simplices, dtype=np.int64))
    rows, sorted_key = _lexsort_rows(key, n, get_num_threads())
    return (*_gather(sorted_key, img.shape[1]), rows)


def sort_vertex_keys(key):
    """The canonical order of simplices given by their vertex keys (M, D+1) int64, particle * 3^D + image code
    (each image component in -1..1 a base-3 digit + 1), sorted within each simplex: (rows, the keys in that
    order); :func:`decode_vertex_keys` gives the simplices and images."""
    m, k = key.shape
    n = int(key[:, 0].max(initial=-1)) // 3 ** (k - 1) + 1
    return _lexsort_rows(key, n, get_num_threads())


def decode_vertex_keys(key, dim):
    """(particles (M, D+1), images (M, D+1, D) int8) of simplices given by their vertex keys."""
    return _gather(key, dim)


def canonical_order(vertex_particles, vertex_images):
    """The canonical order of simplices given by their vertex particles (M, D+1) and images (M, D+1, D) in
    {-1, 0, 1}: (simplices, images, rows), rows the order of the input simplices (used by the distributed
    tessellation, mesh-independent like the serial one)."""
    m, k, d = vertex_images.shape
    return _canonical_order(vertex_particles.ravel(), vertex_images.reshape(m * k, d),
                            np.arange(m * k).reshape(m, k), int(vertex_particles.max(initial=-1)) + 1)


def check_backend(backend):
    """Raise ValueError unless ``backend`` is one of :data:`BACKENDS`."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown tessellation backend {backend!r}; choose one of {', '.join(BACKENDS)}")


def delaunay(positions, box=None, *, margin=None, check=True, backend="auto", noise=None):
    """Delaunay tessellation of particles in an open set or a periodic box [0, box).

    Parameters
    ----------
    positions : array_like (N, D)
        Particle positions, D = 1, 2 or 3 (inside the box if periodic).
    box : float or array_like (D,), optional
        Periodic box side(s); None for an open set.
    margin : float, optional
        Periodic only: the initial ghost margin (default ``_MARGIN`` mean spacings); it grows to 1.1 times
        the largest circumradius found until the tessellation is verified.
    check : bool
        Reject coincident particles first.
    backend : str
        One of :data:`BACKENDS`.
    noise : ndarray (N, D), optional
        Periodic only: the connectivity perturbation of each particle (default
        :func:`~dtfehydro.mesh.ghosts.perturbation`).

    Returns
    -------
    Tessellation
        Every simplex once, in canonical order (independent of the backend and of the margin).
    """
    check_backend(backend)
    x, b = check_positions(positions, box)
    if check:
        check_duplicates(x)
    n, d = x.shape
    if d == 1:
        return _line(x, b)
    if n < d + 1:
        raise ValueError(f"a {d}D tessellation needs at least {d + 1} particles, got {n}")
    if b is None:
        return _open_delaunay(x, backend)
    return _periodic_delaunay(x, b, margin, "bowyer-watson" if backend == "auto" else backend,
                              perturbation(n, b) if noise is None else noise)


def _open_delaunay(x, backend):
    """Qhull tessellation of an open set (connectivity from perturbed positions, volumes exact)."""
    n, d = x.shape
    span = np.ptp(x, axis=0).max()
    sv = np.linalg.svd(x - x.mean(axis=0), compute_uv=False)
    if sv[-1] <= 1e-10 * sv[0]:
        raise ValueError(f"cannot tessellate: the {n} particles are collinear or coplanar (they span no "
                         f"{d}D volume)")
    if backend == "bowyer-watson":
        raise ValueError("the bowyer-watson backend needs a periodic box (it builds no convex hull)")
    spacing = span / n ** (1.0 / d)
    simp, nbrs = _triangulate(x + perturbation_at_spacing(n, d, spacing), "qhull")
    tess = Tessellation(d, n, None, simp, np.zeros(simp.shape + (d,), dtype=np.int8), x,
                        _location=(x, np.arange(n), simp, nbrs))
    _check_vertices(tess, n, simplex_volumes(x[simp]))
    return tess


def _keep_lowest_real(ext, moved, orig, img, b):
    """For co-spherical sets, whose circumcentres on the box boundary can be counted twice or never: the
    translate whose lowest (particle, image) vertex is a real particle, and the margin it needs per axis."""
    cen, rad = circumspheres(simplex_points(moved, ext))
    keep = _lowest_vertex_real(orig[ext], img[ext], len(b))
    need = np.max(np.maximum(rad[keep, None] - cen[keep], cen[keep] + rad[keep, None] - b), axis=0)
    return ext[keep], need


def _periodic_delaunay(x, b, margin, backend, noise):
    """Periodic tessellation with a verified ghost margin, grown until every kept simplex is Delaunay and
    the kept volumes tile the box (docs/tessellation.md §1)."""
    n, d = x.shape
    vol_box = float(np.prod(b))
    spacing = (vol_box / n) ** (1.0 / d)
    m = np.full(d, _MARGIN[d] * spacing if margin is None else float(margin))
    m = np.minimum(m, b)
    for _ in range(20):
        pts, orig, img, moved = ghost_points(x, b, m, noise)
        # the backend tested the emptiness of the perturbed points' circumspheres
        slabs = _slabs((moved, x, noise, orig, img), b, backend, m[0])
        ext_keep = np.concatenate([kept for _, _, kept, _ in slabs])
        need = np.full(d, max(r for _, _, _, r in slabs))
        tiles, vol = _tiles(pts, ext_keep, vol_box)
        ext, nbrs = slabs[0][:2] if len(slabs) == 1 else (None, None)
        if not tiles and np.all(need <= m):
            if ext is None:
                ext, nbrs = _triangulate(moved, backend)
            ext_keep, need = _keep_lowest_real(ext, moved, orig, img, b)
            tiles, vol = _tiles(pts, ext_keep, vol_box)
        if np.all(need <= m) and tiles:
            simp, images, rows = _canonical_order(orig, img, ext_keep, n)
            tess = Tessellation(d, n, b, simp, images, x, float(m.max()), float(need.max()),
                                None if ext is None else (pts, orig.astype(np.int64), ext, nbrs))
            _check_vertices(tess, n, vol[rows])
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
    W = tess.star_sum(volumes)
    flat = W <= 1e-12 * W.mean()
    if flat.any():
        idx = np.flatnonzero(flat)
        raise ValueError(
            f"{idx.size} particle(s) have no Delaunay star of positive volume (first indices: "
            f"{', '.join(map(str, idx[:5]))}): they coincide with other particles to round-off or the set "
            f"is degenerate"
        )
