"""Distributed periodic Delaunay tessellation with certified halos (docs/parallel.md §3).

Each rank triangulates the particles of a held region of cells (:mod:`~dtfehydro.parallel.cells`), its
own and imported ones with their periodic images, on the connectivity coordinates of the serial code
(positions + the same perturbation per particle; :mod:`~dtfehydro.parallel.local_mesh`, which updates it
kinetically while the held set stays the same). A simplex is *certified* when its circumsphere lies inside
the region (then its emptiness was tested against every particle image that could be inside it) and it is
not foreign to the real box (no dummy vertex, not wrapped across the local box). The simplices needed are
those incident to the *centres*: ring 1 the real copies of the rank's particles, ring r+1 every vertex of
a simplex incident to ring r. Until all of them are certified on every rank, the region grows by the cells
that the uncertified spheres reach and the triangulation is redone. A certified simplex is a simplex of the
serial tessellation and a centre's certified star is its whole star, so the union over ranks is exact.

Every simplex is then moved to the serial code's translate (circumcentre in the box) and sorted in the
serial canonical order, so volumes and star sums repeat the serial floating-point operations. In 1D the
serial line has its own convention, which the segments follow: the left end in the box and first, the
segments in increasing x of their left ends (:func:`_line_keys`).
"""
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..mesh.ghosts import PERTURBATION
from ..mesh.simplices import centre_is_certain, simplex_points, star_sum, translate_sphere, vertex_stars
from ..mesh.tessellation import decode_vertex_keys, sort_vertex_keys
from ..validation import check_duplicates, check_positions
from .cells import Region, halo_level
from .decomposition import check_rank_count
from .halo import Halo, largest_move
from .keys import cell_coords
from .local_mesh import LocalMesh
from .noise import perturbation_rows

#: First halo reach per certified ring, in mean spacings beyond the cells of the rank's particles (measured
#: on 32k Poisson points on 2 ranks: one round from 2.0 in 3D and 4.0 in 2D, whose spheres are larger; 3 in 1D).
REACH = {1: 3.0, 2: 4.0, 3: 2.5}
_GROW = 1.25        # an uncertified sphere asks for the cells within 1.25 times its radius (+ one cell)
_MAX_ROUNDS = 30


@dataclass
class DistributedTessellation:
    """The certified simplices a rank holds, as indices into its held particles.

    ``ids``, ``positions``, ``owner``: the held particles (sorted by id) and the rank owning each;
    ``simplices`` (M, D+1) / ``images`` (M, D+1, D): the certified simplices in the serial canonical order
    (the serial translate: x = positions[s] + images * box); ``ring`` (M,): 1 for the simplices incident to
    one of this rank's particles, r for those certified for the r-th ring of centres; ``complete`` (H,):
    held particles whose whole star is among the simplices. ``n`` is the global particle number, ``rounds``
    the halo rounds taken and ``points`` the held points of the local tessellation; ``halo``, ``region``,
    ``origin`` (positions when imported) and ``mesh`` (the local tessellation) the held set, for
    :func:`moved_tessellation`.
    """

    dim: int
    n: int
    box: np.ndarray
    rank: int
    ids: np.ndarray
    positions: np.ndarray
    owner: np.ndarray
    simplices: np.ndarray
    images: np.ndarray
    ring: np.ndarray
    complete: np.ndarray
    rounds: int
    points: int
    halo: Halo | None = None
    region: Region | None = None
    origin: np.ndarray | None = None
    mesh: LocalMesh | None = None
    _stars: tuple | None = None

    @property
    def local(self):
        """Held particles owned by this rank."""
        return self.owner == self.rank

    @property
    def owned(self):
        """Simplices whose lowest-id vertex (the first) is owned here: over all ranks, each simplex once."""
        return self.owner[self.simplices[:, 0]] == self.rank

    def index_of(self, ids):
        """Held indices of particles ``ids``."""
        return np.searchsorted(self.ids, ids)

    def vertex_coordinates(self, positions=None):
        """Unwrapped vertex coordinates (M, D+1, D) (of the held ``positions``, default their positions)."""
        x = self.positions if positions is None else positions
        return simplex_points(x, self.simplices, self.images, self.box)

    def star_sum(self, w):
        """Per held particle, the sum of w (M,) over its simplices in canonical order (the serial order);
        exact for ``complete`` particles."""
        if self._stars is None:
            self._stars = vertex_stars(self.simplices, len(self.ids))
        ptr, idx = self._stars
        return star_sum(ptr, idx, self.dim + 1, np.ascontiguousarray(w, dtype=np.float64))

    def global_simplices(self, mask=None):
        """(particle ids (K, D+1), images) of the simplices selected by ``mask`` (default all)."""
        sel = slice(None) if mask is None else mask
        return self.ids[self.simplices[sel]], self.images[sel]


def _rings(centre, simp, rings):
    """Ring (M,) of every simplex (0: not needed) and the centres of the last ring (P,) bool."""
    ring = np.zeros(len(simp), dtype=np.int8)
    for r in range(1, rings + 1):
        hit = (ring == 0) & np.any(centre[simp], axis=1)
        ring[hit] = r
        if r < rings:
            centre = centre.copy()
            centre[simp[ring > 0].ravel()] = True
    return ring, centre


def _uncertified(region, cen, rad, foreign, slack):
    """Among simplices with circumspheres (centres (M, D), radii (M,)), those not certified: (mask, radii
    capped at three box sides)."""
    rad = np.minimum(rad, 3.0 * float(region.box.max()))
    covered = region.covers(cen, rad * (1.0 + 1e-9) + slack)
    return ~covered | foreign, rad


@njit(cache=True)
def _serial_keys(simplices, held, img, positions, noise, box, spheres):
    """The (particle, image) keys of the vertices of the translate the serial code keeps (circumcentre in
    the box) of simplices of points (held index ``held``; ``img`` (M, D+1, D) the periodic image of each
    vertex). Where the circumcentre at these images (``spheres``: centres, radii, det E) certainly gives the
    same translate (:func:`~dtfehydro.mesh.simplices.centre_is_certain`, the vertex size bounded by
    |centre| + radius), its box is subtracted from the images; otherwise the translate is found from one
    translation-invariant representative so that every rank chooses alike: the vertices sorted by (particle,
    image), the lowest at image 0 (the held particles are sorted by id, so held indices order as the ids),
    its circumcentre's box then subtracted. Returns (keys (M, D+1) int64, particle * 3^D + image code as
    :func:`~dtfehydro.mesh.tessellation.sort_vertex_keys` takes them, sorted within each simplex; whether
    some image is beyond -1..1, which a key cannot hold)."""
    m, k = simplices.shape
    d = img.shape[2]
    centres, radii, dets = spheres
    keys = np.empty((m, k), dtype=np.int64)
    wide = False
    parts, imgs, order = np.empty(k, dtype=np.int64), np.empty((k, d), dtype=np.int64), np.empty(k, dtype=np.int64)
    x, cof, cen, shift = np.empty((k, d)), np.zeros((k, d)), np.empty(d), np.empty(d, dtype=np.int64)
    for s in range(m):
        size = radii[s]
        for q in range(d):
            size = max(size, abs(centres[s, q]) + radii[s])
        for a in range(k):
            parts[a] = held[simplices[s, a]]
            for q in range(d):
                imgs[a, q] = img[s, a, q]
        if centre_is_certain(size, centres[s], radii[s], dets[s], box):
            for q in range(d):
                shift[q] = np.int64(np.floor(centres[s, q] / box[q]))
        else:
            translate_sphere(positions, noise, box, parts, imgs, order, x, cof, cen)
            for q in range(d):
                shift[q] = np.int64(np.floor(cen[q] / box[q])) + imgs[order[0], q]
        for a in range(k):
            code = 0
            for q in range(d):
                r = imgs[a, q] - shift[q]
                wide |= r < -1 or r > 1
                code = code * 3 + r + 1
            kv = parts[a] * 3**d + code
            b = a - 1  # insertion sort of the D+1 keys
            while b >= 0 and keys[s, b] > kv:
                keys[s, b + 1] = keys[s, b]
                b -= 1
            keys[s, b + 1] = kv
    return keys, wide


@njit(cache=True)
def _run_starts(key):
    """Rows of sorted keys (M, K) that differ from the row before (the first row included)."""
    m, k = key.shape
    first = np.ones(m, dtype=np.bool_)
    for r in range(1, m):
        same = True
        for a in range(k):
            same &= key[r, a] == key[r - 1, a]
        first[r] = not same
    return np.flatnonzero(first)


def _line_keys(simp, held, img, positions, box):
    """1D: the needed segments as the serial line has them (:func:`~dtfehydro.mesh.tessellation.delaunay` in
    1D): the left end first and in the box, the segments in increasing x of their left ends (the one across
    the box's end last). Returns (rows of ``simp`` in that order, keys (M, 3): left end, right end (held
    indices), the right end's image)."""
    parts, rows = held[simp], np.arange(len(simp))
    left = np.argmin(positions[parts, 0] + img[:, :, 0] * box[0], axis=1)
    key = np.stack([parts[rows, left], parts[rows, 1 - left],
                    img[rows, 1 - left, 0].astype(np.int64) - img[rows, left, 0]], axis=1)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0], positions[key[:, 0], 0]))
    return order, key[order]


def _canonical_set(simp, ring, held, img, spheres, halo, noise, box, comm):
    """The needed simplices in the serial translate and canonical order, each once, as held indices (vertex
    images ``img`` (M, D+1, D), circumspheres ``spheres`` at them); with their ring (1 where a vertex is owned
    by this rank). In 1D the serial line's order and translate (:func:`_line_keys`)."""
    positions = halo.held["positions"]
    if len(box) == 1:
        rows, key = _line_keys(simp, held, img, positions, box)
    else:
        key, wide = _serial_keys(simp, held, img, positions, noise, box, spheres)
        comm.raise_together("a Delaunay simplex spans more than the periodic box: too few particles for this box"
                            if wide else None)
        rows, key = sort_vertex_keys(key)
    starts = _run_starts(key)
    ring = np.minimum.reduceat(ring[rows], starts) if len(starts) else ring[:0]
    if len(box) == 1:
        s, images = np.ascontiguousarray(key[starts, :2]), np.zeros((len(starts), 2, 1), dtype=np.int8)
        images[:, 1, 0] = key[starts, 2]
    else:
        s, images = decode_vertex_keys(key[starts], len(box))
    ring = np.where(np.any(halo.held["owner"][s] == comm.rank, axis=1), 1, np.maximum(ring, 2)).astype(np.int8)
    return s, images, ring


class NotCertified(RuntimeError):
    """A fixed held set cannot certify the tessellation at moved positions (raised on every rank together):
    the caller imports a larger region and starts over."""


def distributed_delaunay(particles, box, dec, comm, *, rings=1, reach=None):
    """The certified simplices around this rank's particles (collective).

    Parameters
    ----------
    particles : dict
        This rank's ``ids`` (over all ranks 0..N-1, the particles' indices in the serial arrays) and
        ``positions`` (inside the periodic box), after :func:`~dtfehydro.parallel.migration.distribute`.
    box : array_like (D,)
        The periodic box, D = 1, 2 or 3.
    dec : Decomposition
        The key ranges of the ranks.
    comm : communicator
    rings : int
        Rings of centres whose whole stars are certified: 1 for densities (the stars of the rank's
        particles), 2 for forces (also the stars of their Delaunay neighbours).
    reach : float, optional
        First halo reach per ring in mean spacings (default :data:`REACH`); grown as needed.

    Returns
    -------
    DistributedTessellation
        With its ``halo`` and ``region``, for :func:`moved_tessellation`.
    """
    x, ids = particles["positions"], np.asarray(particles["ids"], dtype=np.int64)
    error = None
    try:
        x, b = check_positions(x, box)
        check_duplicates(x)  # coincident particles share a key, hence a rank
        if b.shape[0] not in (1, 2, 3):
            raise ValueError(f"the distributed tessellation needs D = 1, 2 or 3, got D = {b.shape[0]}")
    except ValueError as exc:
        error = exc
    comm.raise_together(error)
    n = check_rank_count(len(ids), comm)
    if int(comm.max(np.int64(ids.max()))) >= n or int(comm.min(np.int64(ids.min()))) < 0:
        raise ValueError(f"particle ids must be the indices 0..{n - 1} of the particles (the connectivity "
                         f"perturbation is drawn by id)")
    d = b.shape[0]
    spacing = (float(np.prod(b)) / n) ** (1.0 / d)
    region = Region(b, halo_level(n, d), images=True)
    halo = Halo({"ids": ids, "positions": x}, b, dec, region.level, comm)
    first = rings * (REACH[d] if reach is None else reach) * spacing
    want = region.dilated(np.unique(cell_coords(x, b, region.level), axis=0), first)
    cells = region.coords(want)
    region.make_periodic(cells.max(axis=0, initial=-region.g) - cells.min(axis=0, initial=2 * region.g) + 1
                         >= region.g)  # the first cells span the period: tessellate along it periodically
    return _certified(halo, region, n, comm, rings, np.unique(region.encode(cells)), 0.0, None)


def moved_tessellation(tess, positions, comm, *, rings=1):
    """The certified simplices of the same held particles at new ``positions`` (H,) (inside the box), without
    importing anything (collective). Every particle moved by at most d since its cells were imported, so a
    sphere whose d-neighbourhood lies in the held cells still has all its particles on the rank. Raises
    :class:`NotCertified` on every rank when some needed simplex is not certified."""
    halo, region = tess.halo, tess.region
    moved, step = largest_move(positions, tess.origin, region.box, comm)
    # a particle that crossed a box face since the import is centred at the image next to where it was
    home = np.rint((tess.origin + step - positions) / region.box).astype(np.int64)
    halo.held["positions"] = np.ascontiguousarray(positions)
    return _certified(halo, region, tess.n, comm, rings, None, moved * (1.0 + 1e-9), tess.origin, home, tess.mesh)


def _certified(halo, region, n, comm, rings, want, moved, origin, home=None, mesh=None):
    """The certification loop of :func:`distributed_delaunay` (``want``: the first cells to import, None for
    a fixed held set, tessellated by ``mesh``, whose particles moved by at most ``moved`` from ``origin``,
    their positions when imported, and by ``home`` (H, D) boxes across the real box's faces). The centres
    are the own particles' copies at image 0 when imported."""
    b = region.box
    d = len(b)
    spacing = (float(np.prod(b)) / n) ** (1.0 / d)
    slack = 4.0 * PERTURBATION * spacing + moved  # connectivity coordinates are off by < 2e-8 spacings
    for rounds in range(1, _MAX_ROUNDS + 1):
        if want is not None:
            new = region.add(want)
            halo.import_cells(region.coords(new) % region.g)  # import_cells takes each cell once
            mesh = LocalMesh(halo, region, perturbation_rows(halo.held["ids"], n, b))
        simp, foreign = mesh.tessellate(halo.held["positions"], home)
        held = mesh.held
        centre = np.zeros(len(held) + len(mesh.dummies), dtype=bool)
        centre[:len(held)] = (halo.held["owner"][held] == comm.rank) & np.all(mesh.img == 0, axis=1)
        ring, last = _rings(centre, simp, rings)
        need = np.flatnonzero(ring > 0)
        spheres = mesh.spheres(need)
        bad, rad = _uncertified(region, spheres[0], spheres[1], foreign[need], slack)
        if int(comm.sum_int(np.int64(bad.sum()))) == 0:
            break
        if want is None:
            raise NotCertified("the held particles moved too far for their halo")
        want = region.box_codes(*region.ball_boxes(spheres[0][bad], _GROW * rad[bad] + region.width.max()))
    else:
        raise ValueError(f"the halo could not be certified in {_MAX_ROUNDS} rounds (too few particles for "
                         f"{comm.size} ranks, or an extremely clustered set)")
    s, images, sring = _canonical_set(simp[need], ring[need], held, mesh.vertex_images(need), spheres, halo,
                                      mesh.particle_noise, b, comm)
    complete = np.zeros(len(halo.held["ids"]), dtype=bool)
    complete[held[last[:len(held)]]] = True
    return DistributedTessellation(d, n, b, comm.rank, halo.held["ids"], halo.held["positions"],
                                   halo.held["owner"], s, images, sring, complete, rounds, mesh.n_points,
                                   halo, region, halo.held["positions"] if origin is None else origin, mesh)
