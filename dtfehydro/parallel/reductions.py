"""Global float sums in a fixed order, the same bits on any number of ranks.

A sum over particles (energies, momenta, masses) is taken in increasing particle id: the ids are cut into
blocks of :data:`BLOCK` consecutive ids; a rank holding all ids of a block adds its values in id order, the
values of any other block b go to rank b mod R, which does the same with them; the block partial sums go to
rank 0, which adds them in block order and broadcasts the total. Where a particle lives never changes the
order, so the result is independent of R and of the decomposition. Minima and maxima (the time step) are exact anyway (``comm.min``/``comm.max``).

:func:`index_sum` is the same sum in one process over an array whose ids are its indices: the serial code
takes its global sums with it (the energy budget, the flip relaxation's shares), so a run on R ranks repeats
them bitwise without gathering N values on one rank.
"""
import numpy as np
from numba import njit

BLOCK = 1024  # particle ids per block


@njit(cache=True)
def _segment_sums(block, values):
    """Sequential sums of the rows of values (n, k) over runs of equal, sorted ``block``: (blocks, sums)."""
    n, k = values.shape
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, k))
    starts = [0]
    for i in range(1, n):
        if block[i] != block[i - 1]:
            starts.append(i)
    out = np.zeros((len(starts), k))
    keys = np.empty(len(starts), dtype=np.int64)
    for s in range(len(starts)):
        lo = starts[s]
        hi = starts[s + 1] if s + 1 < len(starts) else n
        keys[s] = block[lo]
        for c in range(k):
            acc = 0.0
            for i in range(lo, hi):
                acc += values[i, c]
            out[s, c] = acc
    return keys, out


def ordered_sum(values, ids, comm):
    """Sum over all ranks' particles of ``values`` ((N,) or (N, k)) in increasing ``ids`` (collective).

    A block whose :data:`BLOCK` ids are all on this rank is summed here (particles sorted along the curve
    keep most blocks whole on one rank); only the rows of the other blocks travel to rank b mod R."""
    v = np.asarray(values, dtype=np.float64)
    flat = v.reshape(len(v), -1)
    ids = np.asarray(ids, dtype=np.int64)
    if np.any(ids[1:] < ids[:-1]):
        order = np.argsort(ids, kind="stable")
        ids, flat = ids[order], flat[order]
    block = ids // BLOCK
    starts = np.flatnonzero(np.diff(block, prepend=-1))
    sizes = np.diff(starts, append=len(block))
    whole = np.repeat(sizes == BLOCK, sizes)
    rest = ~whole
    got, _ = comm.exchange({"ids": ids[rest], "v": flat[rest]}, block[rest] % comm.size)
    order = np.argsort(got["ids"], kind="stable")
    here = _segment_sums(block[whole], np.ascontiguousarray(flat[whole]))
    sent = _segment_sums(got["ids"][order] // BLOCK, np.ascontiguousarray(got["v"][order]))
    all_blocks = comm.gather_rows(np.concatenate([here[0], sent[0]]))
    all_partial = comm.gather_rows(np.concatenate([here[1], sent[1]]))
    total = None
    if comm.rank == 0:
        order = np.argsort(all_blocks, kind="stable")
        total = _segment_sums(np.zeros(len(order), dtype=np.int64), all_partial[order])[1]
        total = total[0] if len(total) else np.zeros(flat.shape[1])
    total = comm.bcast(total)
    return float(total[0]) if v.ndim == 1 else total.reshape(v.shape[1:])


def index_sum(values):
    """:func:`ordered_sum` of ``values`` (N,) whose ids are 0..N-1 in array order, in this process: the same
    bits as that sum over the same particles spread over any number of ranks."""
    v = np.ascontiguousarray(values, dtype=np.float64).reshape(-1, 1)
    _, partial = _segment_sums(np.arange(len(v), dtype=np.int64) // BLOCK, v)
    total = _segment_sums(np.zeros(len(partial), dtype=np.int64), partial)[1]
    return float(total[0, 0]) if len(total) else 0.0


def gathered_by_id(ids, comm, *arrays):
    """Every rank's rows of the arrays, joined on rank 0 in increasing ``ids`` (the order of the serial
    arrays); None on the other ranks (collective)."""
    all_ids = comm.gather_rows(np.asarray(ids, dtype=np.int64))
    rows = [comm.gather_rows(np.ascontiguousarray(a)) for a in arrays]
    if comm.rank != 0:
        return None
    order = np.argsort(all_ids, kind="stable")
    return [r[order] for r in rows]
