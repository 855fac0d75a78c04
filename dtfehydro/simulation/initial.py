"""The start of a run: initial particles from the config, or the state and config of a checkpoint."""
import dataclasses
import os

import numpy as np
import yaml

from ..config import apply_overrides, resolve
from ..ics.generators import GENERATORS
from ..integrator import State
from ..io.snapshot import read_snapshot
from ..morton import morton_order
from ..validation import check_field, check_particles


def initial_snapshot(cfg):
    """The initial particles of a resolved config, from a file or a generator, validated.

    Parameters
    ----------
    cfg : dict
        The resolved config (``InitialConditions`` section).

    Returns
    -------
    Snapshot
        The particles; ValueError naming the file or generator for invalid particles. Generated particles
        are numbered along a Morton curve (:func:`in_curve_order`); a file's are taken in its order.
    """
    ic = cfg["InitialConditions"]
    if ic["generator"] is not None:
        snap = in_curve_order(GENERATORS[ic["generator"]].build(ic["parameters"], cfg))
    else:
        snap = read_snapshot(ic["file_name"])
    where = ic["file_name"] or f"generator {ic['generator']}"
    try:
        check_particles(snap.positions, snap.masses, snap.box, ids=snap.ids)
        check_field(snap.internal_energy, len(snap.masses), "internal energies", ids=snap.ids, positive=True)
        check_field(snap.velocities, len(snap.masses), "velocities", ids=snap.ids)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return snap


def in_curve_order(snap):
    """The particles renumbered along a Morton (Z-order) curve, ids 0..N-1 in that order: particles close in
    space are close in memory, so the loops over simplices, faces and pairs read memory in order
    (docs/snapshots.md §6)."""
    order = morton_order(snap.positions)
    per_particle = {name: getattr(snap, name) for name in ("positions", "velocities", "masses", "internal_energy",
                                                           "density", "smoothing_length")}
    per_particle = {name: None if a is None else a[order] for name, a in per_particle.items()}
    return dataclasses.replace(snap, **per_particle, ids=np.arange(len(order), dtype=np.uint64),
                               extra={name: a[order] for name, a in snap.extra.items()})


def start_info(cfg):
    """The checkpoint-like information of a new run: step 0 at time_begin, no outputs yet."""
    return {"step": 0, "time": cfg["TimeIntegration"]["time_begin"], "n_outputs": 0}


def state_of(snap, info):
    """The integrator state of a snapshot at the step, time and energy budget recorded in ``info``."""
    return State(snap.positions.copy(), snap.velocities.copy(), snap.masses.copy(), snap.internal_energy.copy(),
                 snap.ids.copy(), snap.box, float(info["time"]), int(info["step"]), float(info.get("radiated", 0.0)),
                 float(info.get("injected", 0.0)))


def checkpoint_config(path, info, overrides=(), until=None):
    """The resolved config stored in a checkpoint, with overrides and optionally a later time_end."""
    raw = yaml.safe_load(info["config"])
    overrides = list(overrides) + ([f"TimeIntegration:time_end:{until!r}"] if until is not None else [])
    cfg = resolve(apply_overrides(raw, overrides), GENERATORS)
    if cfg["TimeIntegration"]["time_end"] <= float(info["time"]):
        raise ValueError(f"{path}: the checkpoint is at t = {float(info['time']):.6g}; time_end "
                         f"{cfg['TimeIntegration']['time_end']:.6g} must be later (use --until)")
    return cfg


def run_dir_of(path, cfg):
    """The run directory of a checkpoint file: the directory above its Restarts:subdir."""
    here = os.path.dirname(os.path.abspath(path))
    sub = os.path.normpath(cfg["Restarts"]["subdir"])
    return here[: -len(sub)].rstrip(os.sep) if here.endswith(os.sep + sub) else os.path.dirname(here)
