"""Snapshots written by all ranks at once, in the GADGET multi-file layout: one file per rank.

Rank K writes its particles to ``<stem>.K.hdf5`` with the datasets of :func:`dtfehydro.io.snapshot.
write_snapshot` and a Header giving ``NumFilesPerSnapshot`` = R, ``NumPart_ThisFile`` (its particles) and
``NumPart_Total`` (all ranks'). :func:`~dtfehydro.io.snapshot.read_snapshot`, yt and pynbody read the set;
checkpoints are written the same way (:func:`write_checkpoint_files`).
"""
import numpy as np

from ..io.checkpoint import checkpoint_group
from ..io.snapshot import Snapshot, write_snapshot


def write_snapshot_files(stem, snap: Snapshot, comm, extra_groups=None):
    """Write this rank's ``snap`` to ``<stem>.<rank>.hdf5`` (collective); returns the path of file 0 once
    every file is complete."""
    total = int(comm.sum_int(np.int64(len(snap))))
    path = f"{stem}.{comm.rank}.hdf5"
    error = None
    try:
        write_snapshot(path, snap, extra_groups, file_set=(comm.size, total))
    except (OSError, ValueError) as exc:
        error = f"{path}: cannot write snapshot: {exc}"
    comm.raise_together(error)
    return f"{stem}.0.hdf5"


def write_checkpoint_files(stem, snap: Snapshot, info, comm):
    """Write this rank's part of a checkpoint to ``<stem>.<rank>.hdf5``, each file with its /Checkpoint group
    and the checksum of its particles (collective); :func:`~dtfehydro.io.checkpoint.read_checkpoint` joins the
    set on any number of ranks. Returns the path of file 0."""
    return write_snapshot_files(stem, snap, comm, {"Checkpoint": checkpoint_group(snap, info)})
