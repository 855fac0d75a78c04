"""Halo copies: the values of held particles owned elsewhere, refreshed from their owners.

A rank that computes on its held particles (own and imported, sorted by id) gets exact results only for
its own particles; :meth:`HaloCopies.refresh` replaces every other held particle's entry by the value its
owner computed, so that the next stage reads exact values everywhere. The plan (who sends which entries
to whom) is set up once per held set with one exchange of ids.
"""
import numpy as np


class HaloCopies:
    """The exchange plan of one held set.

    Parameters
    ----------
    ids : ndarray (H,) int64
        The held particles, sorted by id.
    owner : ndarray (H,) int64
        The rank owning each.
    comm : communicator
    """

    def __init__(self, ids, owner, comm):
        self.comm = comm
        self.own = np.flatnonzero(owner == comm.rank)
        foreign = np.flatnonzero(owner != comm.rank)
        asked, self._dest = comm.exchange({"ids": ids[foreign]}, owner[foreign])
        self._send = np.searchsorted(ids, asked["ids"])  # held indices of the entries the others ask for
        self._recv = foreign[np.argsort(owner[foreign], kind="stable")]  # where the answers go, in order

    def refresh(self, *arrays):
        """Copies of the per-particle arrays ((H,) or (H, ...)) with every foreign entry set to its owner's
        value (collective); one array is returned as such, several as a tuple."""
        got, _ = self.comm.exchange({k: a[self._send] for k, a in enumerate(arrays)}, self._dest)
        out = []
        for k, a in enumerate(arrays):
            b = np.array(a, copy=True)
            b[self._recv] = got[k]
            out.append(b)
        return out[0] if len(out) == 1 else tuple(out)
