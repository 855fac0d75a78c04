"""The communicator: MPI through mpi4py under an MPI launcher, else a serial stand-in with the same methods.

:func:`world` returns :class:`MPIComm` when the process was started by ``mpiexec`` (or ``DTFEHYDRO_MPI=1``)
and :class:`SerialComm` otherwise, so a serial run never imports mpi4py and R = 1 goes through the same
code. Every collective here is deterministic: integer sums and float minima/maxima are exact, data moves
in rank order, and float sums are left to :mod:`dtfehydro.parallel.reductions`.
"""
import os
import time

import numpy as np

#: Environment variables set by MPI launchers (MPICH/Hydra, Open MPI, PMIx).
LAUNCHER_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK")


def under_mpi():
    """True when this process was started by an MPI launcher or DTFEHYDRO_MPI=1 asks for MPI."""
    forced = os.environ.get("DTFEHYDRO_MPI", "")
    if forced:
        return forced not in ("0", "no", "false")
    return any(v in os.environ for v in LAUNCHER_VARIABLES)


def world(use_mpi=None):
    """The communicator of all ranks: MPI if ``use_mpi`` (default: :func:`under_mpi`), else serial."""
    if not (under_mpi() if use_mpi is None else use_mpi):
        return SerialComm()
    try:
        from mpi4py import MPI
    except ImportError:
        raise RuntimeError("MPI requested but mpi4py is not installed: pip install 'dtfehydro[mpi]'") from None
    return MPIComm(MPI.COMM_WORLD)


class _Comm:
    """What both communicators share: the all-to-all exchange of several per-row arrays."""

    rank = 0
    size = 1
    #: Seconds this rank spent in collectives (waiting for the others and moving data), for measured costs.
    waited = 0.0

    def exchange(self, arrays, dest):
        """Send row k of every array in ``arrays`` (dict name -> (n, ...)) to rank dest[k].

        Rows keep their order per destination; received rows come from rank 0 first, then rank 1, ...
        Returns (dict of received arrays, source rank of every received row).
        """
        dest = np.asarray(dest, dtype=np.int64)
        order = np.argsort(dest, kind="stable")
        counts = np.bincount(dest, minlength=self.size).astype(np.int64)
        out, recv = {}, None
        for name, a in arrays.items():
            out[name], recv = self.alltoallv(np.ascontiguousarray(np.asarray(a)[order]), counts)
        if recv is None:
            recv = self.alltoall_counts(counts)
        return out, np.repeat(np.arange(self.size), recv)


    def raise_together(self, error):
        """Collective: raise ValueError on every rank if any rank passes an error (message of the lowest)."""
        found = [e for e in self.allgather(None if error is None else str(error)) if e is not None]
        if found:
            raise ValueError(found[0])


class SerialComm(_Comm):
    """One rank: every collective is the identity."""

    def sum_int(self, a):
        """Exact global sum of int64 values (scalar or array)."""
        return np.asarray(a, dtype=np.int64).copy()

    def max(self, a):
        return np.asarray(a).copy()

    def min(self, a):
        return np.asarray(a).copy()

    def allgather(self, obj):
        return [obj]

    def bcast(self, obj, root=0):
        return obj

    def alltoall_counts(self, counts):
        return np.asarray(counts, dtype=np.int64).copy()

    def alltoallv(self, a, counts):
        """(received rows, rows received from each rank): here the rows sent to rank 0."""
        return a.copy(), np.asarray(counts, dtype=np.int64).copy()

    def gather_rows(self, a, root=0):
        """All ranks' rows concatenated in rank order on ``root`` (None elsewhere)."""
        return np.asarray(a).copy()

    def barrier(self):
        pass


class _Timed:
    """An mpi4py communicator whose calls add their wall time to ``seconds``."""

    def __init__(self, comm):
        self._comm = comm
        self.seconds = 0.0

    def __getattr__(self, name):
        call = getattr(self._comm, name)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return call(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0
        return timed


class MPIComm(_Comm):
    """R ranks of an mpi4py communicator."""

    def __init__(self, comm):
        from mpi4py import MPI

        self._mpi = MPI
        self.comm = _Timed(comm)
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()

    @property
    def waited(self):
        return self.comm.seconds

    def _reduce(self, a, op, dtype):
        a = np.array(a, dtype=dtype)  # a copy, C-contiguous, scalars stay 0-dimensional
        out = np.empty_like(a)
        self.comm.Allreduce(a.reshape(-1), out.reshape(-1), op=op)
        return out

    def sum_int(self, a):
        """Exact global sum of int64 values (scalar or array)."""
        return self._reduce(a, self._mpi.SUM, np.int64)

    def max(self, a):
        a = np.asarray(a)
        return self._reduce(a, self._mpi.MAX, a.dtype)

    def min(self, a):
        a = np.asarray(a)
        return self._reduce(a, self._mpi.MIN, a.dtype)

    def allgather(self, obj):
        return self.comm.allgather(obj)

    def bcast(self, obj, root=0):
        return self.comm.bcast(obj, root=root)

    def alltoall_counts(self, counts):
        recv = np.empty(self.size, dtype=np.int64)
        self.comm.Alltoall(np.ascontiguousarray(counts, dtype=np.int64), recv)
        return recv

    def alltoallv(self, a, counts):
        """(received rows, rows received from each rank) of rows grouped by destination in rank order."""
        recv = self.alltoall_counts(counts)
        row = a.dtype.itemsize * int(np.prod(a.shape[1:], dtype=np.int64))
        out = np.empty((int(recv.sum()),) + a.shape[1:], dtype=a.dtype)
        sc, rc = np.asarray(counts, dtype=np.int64) * row, recv * row
        sd = np.concatenate([[0], np.cumsum(sc)[:-1]])
        rd = np.concatenate([[0], np.cumsum(rc)[:-1]])
        byte = self._mpi.BYTE
        self.comm.Alltoallv([a.reshape(-1).view(np.uint8), (sc, sd), byte],
                            [out.reshape(-1).view(np.uint8), (rc, rd), byte])
        return out, recv

    def gather_rows(self, a, root=0):
        """All ranks' rows concatenated in rank order on ``root`` (None elsewhere)."""
        a = np.ascontiguousarray(a)
        counts = np.asarray(self.comm.gather(len(a), root=root) or [], dtype=np.int64)
        row = a.dtype.itemsize * int(np.prod(a.shape[1:], dtype=np.int64))
        out = np.empty((int(counts.sum()),) + a.shape[1:], dtype=a.dtype) if self.rank == root else None
        recv = [out.reshape(-1).view(np.uint8), (counts * row, None), self._mpi.BYTE] if out is not None else None
        self.comm.Gatherv(a.reshape(-1).view(np.uint8), recv, root=root)
        return out

    def barrier(self):
        self.comm.Barrier()
