"""A rank's held particles for one scheme: its own particles and the halo they need, the certified geometry
of the serial scheme on them, and the refresh of halo copies from their owners.

DTFE and VPH: the certified simplices around the own particles (ring 1, :func:`~dtfehydro.parallel.tessellation.
distributed_delaunay`) as a :class:`~dtfehydro.mesh.tessellation.Tessellation` of the held particles, in the
serial canonical order, so the scheme's star sums repeat the serial operations for every own particle.
After the drift the same held set is triangulated again at the new positions
(:func:`~dtfehydro.parallel.tessellation.moved_tessellation`); :class:`~dtfehydro.parallel.tessellation.
NotCertified` then asks for a larger halo.

SPH: every own particle's k-NN row (N_s + 1 nearest, the serial search on the held particles sorted by id)
certified as in :mod:`~dtfehydro.parallel.sph`, and the halo also holds every particle within 2 h_max of an
own particle, so every j with r_ij < 2 h_j is there. The rows, smoothing lengths and densities of the halo
copies come from their owners; the scheme then builds its pairs from the rows of all held particles in
the serial order, so every own particle has its serial pairs, in the serial order of the pair sums.
"""
import math

import numpy as np

from ..estimators.kernels import neighbour_number
from ..estimators.neighbours import knn
from ..estimators.sph import hk89_sums
from ..mesh.tessellation import Tessellation
from ..parallel.cells import Region, halo_level
from ..parallel.copies import HaloCopies
from ..parallel.decomposition import check_rank_count
from ..parallel.halo import Halo, largest_move
from ..parallel.keys import cell_coords
from ..parallel.reductions import ordered_sum
from ..parallel.sph import support_error
from ..parallel.tessellation import REACH, NotCertified, distributed_delaunay, moved_tessellation

_UNIT_BALL = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}


class _Held:
    """What the held sets of both schemes share: the own particles among the held ones (``ids`` sorted,
    ``owner``), the refresh of the halo copies and the sums over every rank's own particles."""

    def _start(self, ids, owner, origin, comm):
        self.ids, self.owner, self.origin, self.comm = ids, owner, origin, comm
        self.own = np.flatnonzero(owner == comm.rank)
        self.copies = HaloCopies(ids, owner, comm)
        self._moved = False

    @property
    def positions(self):
        """Held positions (H, D) when the halo was imported."""
        return self.origin

    def own_minimum(self, values):
        """The minimum over every rank's own particles of held values (H,)."""
        return float(self.comm.min(np.float64(np.min(values[self.own], initial=np.inf))))

    def particle_sum(self, values):
        """The serial code's :func:`~dtfehydro.parallel.reductions.index_sum` of every rank's own values (from
        held values (H,)): the ordered sum in increasing id."""
        return ordered_sum(values[self.own], self.ids[self.own], self.comm)


class HeldTessellation(_Held):
    """The held particles of one rank for the tessellation schemes (DTFE and VPH).

    Parameters
    ----------
    scheme : DTFEScheme or VPHScheme
        The serial scheme.
    particles : dict
        This rank's ``ids`` and ``positions`` (after migration).
    box : ndarray (D,)
        The periodic box.
    dec : Decomposition
    comm : communicator
    margin : float
        Halo reach beyond the certified ring, in mean spacings, for the drift of the particles.
    """

    def __init__(self, scheme, particles, box, dec, comm, margin):
        self.scheme = scheme
        self.tess = distributed_delaunay(particles, box, dec, comm, rings=1, reach=REACH[len(box)] + margin)
        self._start(self.tess.ids, self.tess.owner, self.tess.origin, comm)

    def geometry(self, x, m):
        """The scheme's geometry of the held particles at positions x (H, D), exact for the own particles,
        with the volumes (DTFE: the star volumes W_i; VPH: the Voronoi cells V_i) and rho_i of the halo copies
        from their owners (collective). The first call is at the positions of the import; later ones
        re-certify the same particles at moved positions."""
        if self._moved:
            self.tess = moved_tessellation(self.tess, x, self.comm)
        self._moved = True
        t = self.tess
        geo = self.scheme.geometry_of(Tessellation(t.dim, len(t.ids), t.box, t.simplices, t.images, x), x, m)
        geo.take_halo_values(self.copies.refresh)
        geo.particle_sum = self.particle_sum
        geo.halo_values = self.copies.refresh
        return geo

    def n_elements(self):
        """Simplices over all ranks (each counted by the owner of its lowest-id vertex)."""
        return int(self.comm.sum_int(np.int64(np.count_nonzero(self.tess.owned))))


class HeldSPH(_Held):
    """The held particles of one rank for the SPH scheme; parameters as :class:`HeldTessellation`."""

    def __init__(self, scheme, particles, box, dec, comm, margin):
        self.scheme, self.box = scheme, np.asarray(box, dtype=np.float64)
        d = len(self.box)
        n = check_rank_count(len(particles["ids"]), comm)
        self.nn = neighbour_number(d, scheme.n_neighbours)
        if n < self.nn + 1:
            raise ValueError(f"need at least n_neighbours + 1 = {self.nn + 1} particles to set h, got {n}")
        self.region = Region(self.box, halo_level(n, d), images=False)
        self.halo = Halo(particles, self.box, dec, self.region.level, comm)
        ball = ((self.nn + 1) * float(np.prod(self.box)) / (n * _UNIT_BALL[d])) ** (1.0 / d)
        spacing = (float(np.prod(self.box)) / n) ** (1.0 / d)
        cells = np.unique(cell_coords(particles["positions"], self.box, self.region.level), axis=0)
        self.halo.import_cells(self.region.coords(self.region.add(
            self.region.dilated(cells, 2.0 * ball + margin * spacing))))
        self.comm = comm
        self.rows = self._certified_rows(0.0, grow=True)
        self._start(self.halo.held["ids"], self.halo.held["owner"], self.halo.held["positions"], comm)
        self._pairs = 0

    def _certified_rows(self, slack, grow):
        """(distances, held indices) (L, N_s + 1) of the own particles' nearest held particles, once every row
        and the ball of 2 h_max around every own particle lie in the held cells (grown if ``grow``, else
        NotCertified on every rank)."""
        region, halo, k = self.region, self.halo, self.nn + 1
        while True:
            pos = halo.held["positions"]
            mine = halo.held["owner"] == self.comm.rank
            own = np.flatnonzero(mine)
            if len(pos) >= k:
                dist, idx = knn(pos, self.box, k, query=mine)
                support = 0.5 * (dist[:, k - 2] + dist[:, k - 1])
                reach = np.maximum(dist[:, k - 1], float(self.comm.max(np.float64(support.max(initial=0.0)))))
                ok = region.covers(pos[own], reach * (1.0 + 1e-12) + slack)
            else:  # too few held for a row: ask for a ball reaching every other cell
                reach = np.full(len(own), 0.5 * float(self.box.max()))
                ok = np.zeros(len(own), dtype=bool)
            if int(self.comm.sum_int(np.int64((~ok).sum()))) == 0:
                return dist, idx
            if not grow:
                raise NotCertified("the held particles moved too far for their halo")
            want = region.box_codes(*region.ball_boxes(pos[own][~ok], reach[~ok] + slack + region.width.max()))
            halo.import_cells(region.coords(region.add(want)))

    def geometry(self, x, m):
        """The scheme's geometry of the held particles at positions x (H, D), exact for the own particles (the
        rows, h_i and rho_i of the halo copies from their owners; collective)."""
        if self._moved:
            moved, _ = largest_move(x, self.origin, self.box, self.comm)
            self.halo.held["positions"] = np.ascontiguousarray(x)
            self.rows = self._certified_rows(moved * (1.0 + 1e-9), grow=False)
        self._moved = True
        dist, idx = self.rows
        nn, held = self.nn, len(self.ids)
        support = 0.5 * (dist[:, nn - 1] + dist[:, nn])
        self.comm.raise_together(support_error(support, self.box))
        rows, lists, h = np.full((held, nn), -1, dtype=np.int64), np.zeros((held, nn)), np.zeros(held)
        rows[self.own], lists[self.own], h[self.own] = self.ids[idx[:, :nn]], dist[:, :nn], 0.5 * support
        rows, lists, h = self.copies.refresh(rows, lists, h)
        mine = self.owner == self.comm.rank
        local = np.full((held, nn), -1, dtype=np.int64)  # rows as held indices, -1 for particles not held
        local[self.own] = idx[:, :nn]
        copy = np.flatnonzero(~mine)
        found = np.searchsorted(self.ids, rows[copy]).clip(0, held - 1)
        local[copy] = np.where(self.ids[found] == rows[copy], found, -1)
        rho = self.copies.refresh(hk89_sums(lists, local, h, m, x.shape[1]))
        geo = self.scheme.geometry_of(x, m, self.box, rho, h, local, keep=mine)
        self._pairs = np.count_nonzero(self.owner[geo.pair_i] == self.comm.rank)
        return geo

    def n_elements(self):
        """Neighbour pairs over all ranks (each counted by the rank whose particle's row holds it)."""
        return int(self.comm.sum_int(np.int64(self._pairs)))
