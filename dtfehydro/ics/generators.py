"""Named initial-condition generators usable from a config (``InitialConditions: generator``).

Each generator declares its parameters with the config schema, so a config is validated before any
work, and builds a :class:`~dtfehydro.snapshot.Snapshot` in code units.
"""
import os
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..config import Key, _positive
from ..dtfe import dtfe_density
from ..snapshot import Snapshot, read_snapshot, write_snapshot
from .glass import make_glass
from .sod import sod_1d, sod_3d


@dataclass(frozen=True)
class Generator:
    build: Callable   # build(params, gamma) -> Snapshot
    schema: dict
    doc: str


def glass_positions(n, dim, seed, glass_file=None):
    """Unit-box glass positions, read from glass_file if it exists, else relaxed (and saved there)."""
    if glass_file and os.path.exists(glass_file):
        snap = read_snapshot(glass_file)
        if snap.dim != dim or len(snap) != n or snap.box is None:
            raise ValueError(f"{glass_file}: holds a {snap.dim}D set of {len(snap)} particles, expected a "
                             f"periodic {dim}D glass of {n}")
        return snap.positions / snap.box
    snap, _ = make_glass(n, dim, seed=seed)
    if glass_file:
        write_snapshot(glass_file, snap)
    return snap.positions


def _sod_1d(p, gamma):
    return sod_1d(n=p["n"], gamma=gamma, x0=p["x0"])


def _sod_3d(p, gamma):
    glass = glass_positions(p["glass_n"], 3, p["glass_seed"], p["glass_file"])
    return sod_3d(glass, width=p["width"], tiles_across=p["tiles_across"], gamma=gamma, x0=p["x0"])


def _uniform(p, gamma):
    dim, n = p["dim"], p["n"]
    box = np.full(dim, p["box"])
    if p["kind"] == "random":
        x = np.random.default_rng(p["seed"]).random((n, dim)) * box
    else:
        x = glass_positions(n, dim, p["seed"], p["glass_file"]) * box
    m = p["density"] * float(np.prod(box)) / n
    # u_i = P / ((gamma - 1) rho_i) with the DTFE density, so that the pressure of every particle is P
    u = p["pressure"] / ((gamma - 1.0) * dtfe_density(x, m, box))
    return Snapshot.from_arrays(x, m, internal_energy=u, box=box, gamma=gamma, attrs={"problem": "uniform"})


def _dim(v):
    return None if v in (1, 2, 3) else "must be 1, 2 or 3"


def _x0(v):
    return None if 0 < v < 1 else "must lie in (0, 1)"


GENERATORS = {
    "sod_1d": Generator(_sod_1d, {"n": Key(int, 800, _positive), "x0": Key(float, 0.5, _x0)},
                        "1D Sod tube, n equal-mass particles in [0, 1] mirrored into a periodic [0, 2)"),
    "sod_3d": Generator(_sod_3d, {
        "glass_n": Key(int, 512, _positive), "glass_seed": Key(int, 0), "glass_file": Key(str, None),
        "width": Key(float, 0.1, _positive), "tiles_across": Key(int, 2, _positive), "x0": Key(float, 0.5, _x0)},
        "3D Sod tube from tiled glass in a periodic [0,2) x width^2 box with interfaces at x0 and x0 + 1"),
    "uniform": Generator(_uniform, {
        "dim": Key(int, 3, _dim), "n": Key(int, check=_positive), "kind": Key(str, "random", choices=("random", "glass")),
        "box": Key(float, 1.0, _positive), "density": Key(float, 1.0, _positive),
        "pressure": Key(float, 1.0, _positive), "seed": Key(int, 0), "glass_file": Key(str, None)},
        "uniform pressure (u set from the DTFE density) in a periodic box, random or glass particles"),
}
