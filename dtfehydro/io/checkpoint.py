"""Checkpoints: snapshots with a ``/Checkpoint`` group that continue a run bitwise-identically.

A checkpoint is a normal GADGET-layout snapshot (users can open it in yt or pynbody) plus the step
number, time, last time step, output counters, the full resolved config, the code version and a
SHA-256 checksum of the particle state. The KDK integrator carries no half-step quantities between
steps (each step recomputes the geometry and forces from x, v, u), and runs use no random numbers,
so that is everything needed. Files are written atomically; the previous ones are kept until a new
one is complete. A run on R ranks writes a checkpoint as a multi-file set (``<stem>.K.hdf5``, one per rank,
each with its /Checkpoint group and the checksum of its particles; docs/parallel.md §8), read back here
on any number of ranks. A checkpoint of another code version is refused (it would not continue exactly).
"""
import glob
import hashlib
import logging
import os

import numpy as np

from ..version import __version__
from .snapshot import read_group, read_snapshot, snapshot_files, sorted_by_id, write_snapshot

log = logging.getLogger("dtfehydro")


class CheckpointError(ValueError):
    """A checkpoint is missing, unreadable or corrupt."""


def state_checksum(x, v, u, m, ids, t):
    """SHA-256 of the particle state (exact bytes of the float64 arrays and the time)."""
    h = hashlib.sha256()
    for a in (x, v, u, m):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(ids, dtype=np.uint64).tobytes())
    h.update(np.float64(t).tobytes())
    return h.hexdigest()


def checkpoint_group(snap, info):
    """The /Checkpoint group of ``snap``: ``info`` (step, time, ..., config), the code version and the checksum
    of the particles of this file (their number too, for one file of a multi-file set)."""
    group = dict(info)
    group["code_version"] = __version__
    group["checksum"] = state_checksum(snap.positions, snap.velocities, snap.internal_energy, snap.masses,
                                       snap.ids, snap.time)
    group["particles_this_file"] = len(snap)
    return group


def write_checkpoint(path, snap, info):
    """Write snapshot ``snap`` with a /Checkpoint group built from ``info`` (step, time, ..., config)."""
    write_snapshot(path, snap, extra_groups={"Checkpoint": checkpoint_group(snap, info)})


def read_checkpoint(path):
    """Read and verify a checkpoint, one file or a multi-file set (``<stem>.K.hdf5``, one per rank, each with
    its own checksum; any file of the set or its stem), its particles in increasing id; returns
    (Snapshot, info dict of file 0). Raises CheckpointError."""
    try:
        paths = snapshot_files(path)
        snap = read_snapshot(path)
        infos = [read_group(p, "Checkpoint") for p in paths]
    except ValueError as exc:
        raise CheckpointError(f"{path}: not a valid checkpoint ({exc})") from None
    start = 0
    for p, info in zip(paths, infos):
        for key in ("step", "time", "config", "checksum", "n_outputs"):
            if key not in info:
                raise CheckpointError(f"{p}: not a valid checkpoint (no Checkpoint/{key})")
        if info.get("code_version", __version__) != __version__:
            raise CheckpointError(f"{p}: written by dtfehydro {info['code_version']}, this is {__version__}: a restart "
                                  f"would not continue it exactly; restart it with dtfehydro {info['code_version']}")
        if info["step"] != infos[0]["step"]:
            raise CheckpointError(f"{p}: step {info['step']} differs from step {infos[0]['step']} of file 0")
        part = slice(start, start + int(info.get("particles_this_file", len(snap))))
        start = part.stop
        got = state_checksum(snap.positions[part], snap.velocities[part], snap.internal_energy[part],
                             snap.masses[part], snap.ids[part], snap.time)
        if got != info["checksum"]:
            raise CheckpointError(f"{p}: checkpoint is corrupt (checksum mismatch)")
    return (snap if len(paths) == 1 else sorted_by_id(snap)), infos[0]


def checkpoint_files(directory):
    """Checkpoints in a directory, newest (highest step) first: one path per checkpoint, file 0
    (``<stem>.0.hdf5``) of a multi-file set."""
    paths = glob.glob(os.path.join(directory, "*.hdf5"))
    return sorted((p for p in paths if _file_number(p) in (None, 0)), key=_step_of, reverse=True)


def _file_number(path):
    """K of a file ``<stem>.K.hdf5`` of a multi-file set, else None."""
    tail = os.path.splitext(os.path.splitext(os.path.basename(path))[0])[1]
    return int(tail[1:]) if tail[1:].isdigit() else None


def _stem(path):
    name = os.path.splitext(os.path.basename(path))[0]
    return name if _file_number(path) is None else os.path.splitext(name)[0]


def _step_of(path):
    tail = _stem(path).rsplit("_", 1)[-1]
    return int(tail) if tail.isdigit() else -1


def latest_valid(directory):
    """The newest checkpoint that reads and verifies; corrupt ones are reported and skipped."""
    problems = []
    for path in checkpoint_files(directory):
        try:
            read_checkpoint(path)
        except CheckpointError as exc:
            problems.append(str(exc))
            log.warning("%s; trying the previous checkpoint", exc)
            continue
        return path, problems
    detail = f" ({'; '.join(problems)})" if problems else ""
    raise CheckpointError(f"{directory}: no valid checkpoint found{detail}")


def prune(directory, keep):
    """Delete all but the newest ``keep`` checkpoints (every file of a multi-file set)."""
    for path in checkpoint_files(directory)[keep:]:
        if _file_number(path) is None:
            os.remove(path)
            continue
        for part in glob.glob(os.path.join(directory, glob.escape(_stem(path)) + ".*.hdf5")):
            if _file_number(part) is not None:
                os.remove(part)
