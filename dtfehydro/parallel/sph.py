"""Distributed SPH densities (paper Eq. 2, :func:`dtfehydro.estimators.sph.sph_density`), bitwise the serial ones.

Smoothing lengths: a rank holds a region of cells (no periodic images: distances are minimum-image, as in
the serial code) and finds the N_s + 1 nearest held particles of each of its own particles with the serial
k-NN search, on the held particles sorted by id (so exact ties are broken alike). A row is certified when
the ball out to its (N_s+1)-th neighbour lies inside the region; an uncertified ball (its radius can only
be too large) asks for its cells and the search is redone. The halo then holds every particle within the
kernel support 2 h_i < d_(N_s+1) of every own particle i.

Density: rho_i = 0.5 (gather_i + scatter_i). The gather sum is row i of the serial (N, N_s) array, summed
alike. The scatter terms m_i W(r_ij, h_i) are computed by the owner of i and sent to the owner of j, which
adds them in increasing i, the order of the serial ``np.bincount``.
"""
import math

import numpy as np

from ..estimators.kernels import neighbour_number
from ..estimators.neighbours import knn
from ..estimators.sph import pair_weights
from ..validation import check_positions
from .cells import Region, halo_level
from .decomposition import check_rank_count
from .halo import Halo
from .keys import cell_coords

_UNIT_BALL = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}


def _certified_neighbours(halo, region, rows_ids, k, comm):
    """(distances, held indices) (L, k) of the k nearest particles of the rank's particles, growing the
    region until every row is certified."""
    while True:
        pos = halo.held["positions"]
        rows = halo.index_of(rows_ids)
        if len(pos) >= k:
            dist, idx = knn(pos, region.box, k)
            dist, idx = dist[rows], idx[rows]
            reach = dist[:, k - 1]
        else:  # too few held for a row: ask for a ball reaching every other cell
            dist = idx = None
            reach = np.full(len(rows), 0.5 * float(region.box.max()))
        ok = region.covers(pos[rows], reach * (1.0 + 1e-12)) if dist is not None else np.zeros(len(rows), bool)
        if int(comm.sum_int(np.int64((~ok).sum()))) == 0:
            return dist, idx
        want = region.box_codes(*region.ball_boxes(pos[rows][~ok], reach[~ok] + region.width.max()))
        halo.import_cells(region.coords(region.add(want)))


def support_error(support, box):
    """The serial one-line errors for a kernel support beyond half the box or of zero length (or None)."""
    if np.any(support > 0.5 * np.min(box)):
        return ("kernel support 2h exceeds half the periodic box "
                f"(max 2h = {support.max():.4g}, min(box)/2 = {0.5 * np.min(box):.4g}); "
                "use more particles or fewer neighbours")
    if np.any(support <= 0.0):
        return "zero smoothing length: more than n_neighbours coincident particles"
    return None


def distributed_sph_density(particles, box, dec, comm, n_neighbours=None):
    """SPH densities and smoothing lengths (N_local,) of this rank's particles (``ids``, ``positions``,
    ``masses``; periodic box), in their order, and the Halo used (collective)."""
    ids = np.asarray(particles["ids"], dtype=np.int64)
    error, b = None, np.asarray(box, dtype=np.float64)
    try:
        b = check_positions(particles["positions"], box)[1]
    except ValueError as exc:
        error = exc
    comm.raise_together(error)
    d = len(b)
    n = check_rank_count(len(ids), comm)
    nn = neighbour_number(d, n_neighbours)
    if n < nn + 1:
        raise ValueError(f"need at least n_neighbours + 1 = {nn + 1} particles to set h, got {n}")
    region = Region(b, halo_level(n, d), images=False)
    halo = Halo(particles, b, dec, region.level, comm, fields=("positions", "masses"))
    guess = ((nn + 1) * float(np.prod(b)) / (n * _UNIT_BALL[d])) ** (1.0 / d)
    cells = np.unique(cell_coords(particles["positions"], b, region.level), axis=0)
    halo.import_cells(region.coords(region.add(region.dilated(cells, 1.5 * guess))))
    dist, idx = _certified_neighbours(halo, region, ids, nn + 1, comm)
    support = 0.5 * (dist[:, nn - 1] + dist[:, nn])
    comm.raise_together(support_error(support, b))
    h = 0.5 * support
    m = np.asarray(particles["masses"], dtype=np.float64)
    on_i, on_j = pair_weights(dist[:, :nn], idx[:, :nn], h, halo.held["masses"], m, d)
    gather = on_i.sum(axis=1)
    nbr = idx[:, :nn].ravel()
    sent = {"target": halo.held["ids"][nbr], "source": np.repeat(ids, nn), "value": on_j.ravel()}
    got, _ = comm.exchange(sent, halo.held["owner"][nbr])
    order = np.lexsort((got["source"], got["target"]))
    by_id = np.argsort(ids)
    slot = by_id[np.searchsorted(ids[by_id], got["target"][order])]
    scatter = np.bincount(slot, weights=got["value"][order], minlength=len(ids))
    return 0.5 * (gather + scatter), h, halo
