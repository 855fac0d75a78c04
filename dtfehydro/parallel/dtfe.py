"""Distributed DTFE densities rho_i = (D+1) m_i / W_i of a rank's particles, bitwise the serial ones.

The simplex volumes are computed from the same vertex coordinates (the serial translate, vertices in
canonical order) and every star is summed over the same simplices in the same (canonical) order as by
:func:`dtfehydro.estimators.dtfe.dtfe_density`, so the results are the serial bits.
"""
import numpy as np

from ..mesh.simplices import simplex_volumes
from .tessellation import distributed_delaunay


def contiguous_volumes(tess):
    """W (H,) of the held particles of a DistributedTessellation (exact where ``tess.complete``)."""
    return tess.star_sum(simplex_volumes(tess.vertex_coordinates()))


def distributed_dtfe_density(particles, box, dec, comm, *, tess=None):
    """DTFE densities (N_local,) of this rank's particles (``ids``, ``positions``, ``masses``), in their
    order, and the DistributedTessellation used (built if not given; collective)."""
    if tess is None:
        tess = distributed_delaunay(particles, box, dec, comm)
    w = contiguous_volumes(tess)[tess.index_of(particles["ids"])]
    m = np.asarray(particles["masses"], dtype=np.float64)
    return (tess.dim + 1) * m / w, tess
