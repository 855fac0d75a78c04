"""The connectivity perturbation of chosen particles, bitwise the rows of the serial one.

The serial tessellation of N particles displaces particle i by row i of :func:`~dtfehydro.mesh.ghosts.
perturbation` (N, D): D uniform draws per particle from one seeded stream, times 1e-8 mean spacings. A rank
needs only the rows of the particles it holds: for every block of :data:`BLOCK` consecutive ids that holds
one, the stream is advanced to the block's first draw and only that block is drawn.
"""
import numpy as np

from ..mesh.ghosts import PERTURBATION, perturbation_stream

BLOCK = 4096  # particles drawn per block


def perturbation_rows(ids, n, box):
    """Rows ``ids`` (K,) of ``ghosts.perturbation(n, box)`` (K, D), drawing only the blocks they fall in."""
    box = np.asarray(box, dtype=np.float64)
    d = len(box)
    ids = np.asarray(ids, dtype=np.int64)
    spacing = (float(np.prod(box)) / n) ** (1.0 / d)
    blocks, where = np.unique(ids // BLOCK, return_inverse=True)
    start = perturbation_stream().bit_generator.state
    drawn = np.empty((len(blocks), BLOCK, d))
    for j, b in enumerate(blocks):  # one draw per block of BLOCK particles, not per particle
        gen = np.random.Generator(np.random.PCG64())
        gen.bit_generator.state = start
        gen.bit_generator.advance(int(b) * BLOCK * d)
        rows = min(BLOCK, n - int(b) * BLOCK)
        drawn[j, :rows] = gen.uniform(-1.0, 1.0, size=(rows, d))
    return drawn[where, ids % BLOCK] * (PERTURBATION * spacing)
