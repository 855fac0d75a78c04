"""A run on R MPI ranks (``mpiexec -n R dtfehydro run CONFIG``; docs/parallel.md §8), equal to the serial run.

Every rank reads the initial conditions (or the checkpoint, whose files it joins whatever rank count wrote
them) and keeps a block of ids; the first step migrates the particles to the ranks owning their keys. The
steps are those of :class:`~dtfehydro.distributed.integrator.DistributedIntegrator`. Snapshots and
checkpoints are written one file per rank (GADGET multi-file layout, the particles of each file in
increasing id); the statistics are computed on rank 0 from the particles gathered in id order, with the
serial code's sums, and rank 0 alone writes the logs. Decisions that end a run (signals, the wall clock of
the checkpoints) are taken together.
"""
import logging
import os
import signal

import numpy as np

from ..distributed.integrator import DistributedIntegrator
from ..integrator import State, conserved
from ..io import checkpoint as ckpt
from ..io.snapshot import sorted_by_id
from ..parallel.comm import world
from ..parallel.reductions import gathered_by_id
from ..parallel.snapshots import write_checkpoint_files, write_snapshot_files
from .driver import Simulation

log = logging.getLogger("dtfehydro")


class _NoLogs:
    """The per-step logs of ranks other than 0."""

    def step(self, *args):
        pass

    def statistics(self, *args):
        pass

    def close(self):
        pass


class DistributedSimulation(Simulation):
    """One run on the ranks of ``comm`` (default: every rank of the MPI launcher); as :class:`Simulation`."""

    def __init__(self, cfg, output_dir=None, progress=None, checkpoint=None, comm=None):
        self.comm = world() if comm is None else comm
        super().__init__(cfg, output_dir, progress if self.comm.rank == 0 else False, checkpoint)
        self.comm.raise_together("a run on more than one rank needs a periodic box, and these initial conditions "
                                 "have none (run it on one rank)" if self.state.box is None else None)
        serial = self.integrator
        domain = cfg["DomainDecomposition"]
        self.integrator = DistributedIntegrator(self.scheme, self.comm, serial.cfl, serial.dt_min, serial.dt_max,
                                                thermal=serial.thermal, conduction=serial.conduction,
                                                cost=domain["cost"], trigger=domain["trigger"])
        st, n, r, size = self.state, len(self.state.m), self.comm.rank, self.comm.size
        block = slice(n * r // size, n * (r + 1) // size)
        self.state = State(st.x[block], st.v[block], st.m[block], st.u[block], st.ids[block], st.box, st.t,
                           st.step, st.radiated, st.injected, {k: a[block] for k, a in st.aux.items()},
                           st.dt_previous)

    # ------------------------------------------------------------------ outputs, one file per rank
    def to_snapshot(self):
        """This rank's particles as a Snapshot, in increasing id."""
        return sorted_by_id(super().to_snapshot())

    def write_output(self):
        name = f"{self.cfg['Snapshots']['basename']}_{self.n_outputs:04d}"
        path = write_snapshot_files(os.path.join(self.snap_dir, name), self.to_snapshot(), self.comm)
        self.n_outputs += 1
        self.snapshots.append(path)
        log.info("wrote %s (%d files) at t = %.6g (step %d)", path, self.comm.size, self.state.t, self.state.step)
        return path

    def write_checkpoint(self, reason):
        st = self.state
        stem = os.path.join(self.restart_dir, f"{self.restarts['basename']}_{st.step:06d}")
        path = write_checkpoint_files(stem, self.to_snapshot(), self.checkpoint_info(reason), self.comm)
        if self.comm.rank == 0:
            ckpt.prune(self.restart_dir, self.restarts["keep"])
        self.comm.barrier()
        log.info("checkpoint %s (%s, %d files) at t = %.6g, step %d", path, reason, self.comm.size, st.t, st.step)
        return path

    def _write_statistics(self):
        st = self.state
        joined = gathered_by_id(st.ids.astype(np.int64), self.comm, st.m, st.v, st.u)
        if joined is not None:
            m, v, u = joined
            self.logs.statistics(st.step, st.t, conserved(State(None, v, m, u, None, st.box, st.t, st.step,
                                                                st.radiated, st.injected)))

    # ------------------------------------------------------------------ rank 0 writes the logs
    def _open_run_dir(self):
        os.makedirs(self.snap_dir, exist_ok=True)
        os.makedirs(self.restart_dir, exist_ok=True)
        self.comm.barrier()
        if self.comm.rank == 0:
            super()._open_run_dir()
        else:
            self.logs, self._handler = _NoLogs(), None
        log.info("on %d ranks, %d particles over all; the counts below are rank 0's", self.comm.size,
                 int(self.comm.sum_int(np.int64(len(self.state.m)))))

    def _close(self, handlers, bar, wall0):
        if self.comm.rank == 0:
            return super()._close(handlers, bar, wall0)
        for s, h in handlers.items():
            signal.signal(s, h)
        self.logs.close()
        bar.close()

    # ------------------------------------------------------------------ decisions taken together
    def _hours_since(self, wall):
        return self.comm.bcast(super()._hours_since(wall))  # rank 0's clock decides for all

    def _stop_if_signalled(self):
        signum = int(self.comm.max(np.int64(self._signal or 0)))
        self._signal = signum or None
        super()._stop_if_signalled()


def simulation_class():
    """:class:`DistributedSimulation` under an MPI launcher with more than one rank, else the serial
    :class:`~dtfehydro.simulation.driver.Simulation`."""
    return DistributedSimulation if world().size > 1 else Simulation
