"""Named initial-condition generators usable from a config (``InitialConditions: generator``).

Each generator declares its parameters with the config schema, so a config is validated before any
work, and builds a :class:`~dtfehydro.io.snapshot.Snapshot` in code units.
"""
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..estimators.dtfe import dtfe_density
from ..estimators.sph import sph_density
from ..io.snapshot import Snapshot
from ..parameters import Key, non_negative, positive
from ..periodic import wrap
from ..schemes.eos import IdealGas
from ..units import UnitSystem, internal_energy_from_temperature, mass_density_from_nH
from .glass import glass_positions
from .gresho import gresho
from .kelvin_helmholtz import kelvin_helmholtz
from .lattices import hexagonal_lattice
from .sedov import sedov
from .sod import sod_1d, sod_3d
from .tiling import tile


@dataclass(frozen=True)
class Generator:
    """A config-facing initial-condition generator: its builder, its parameters and a one-line description."""

    build: Callable   # build(params, cfg) -> Snapshot, cfg the resolved run config
    schema: dict
    doc: str


def _sod_1d(p, cfg):
    return sod_1d(n=p["n"], gamma=cfg["Hydro"]["adiabatic_index"], x0=p["x0"])


def _sod_3d(p, cfg):
    glass = glass_positions(p["glass_n"], 3, p["glass_seed"], p["glass_file"])
    return sod_3d(glass, width=p["width"], tiles_across=p["tiles_across"], gamma=cfg["Hydro"]["adiabatic_index"],
                  x0=p["x0"])


def _ism_box(p, cfg):
    """The paper's case study (Sect. 3): uniform neutral gas at n_H and T in a periodic cube, from a tiled glass."""
    units = UnitSystem.from_config(cfg["InternalUnitSystem"])
    cool = cfg["Cooling"]
    gamma = cfg["Hydro"]["adiabatic_index"]
    k = p["glass_tiles"]
    glass = glass_positions(p["glass_n"], 3, p["glass_seed"], p["glass_file"])
    x = wrap(tile(glass, (k, k, k)) / k * p["box"], p["box"])
    n = len(x)
    rho = float(mass_density_from_nH(p["n_H"], X_H=cool["hydrogen_mass_fraction"], units=units))
    u = internal_energy_from_temperature(p["temperature"], mu=cool["mean_molecular_weight"], gamma=gamma, units=units)
    return Snapshot.from_arrays(x, rho * p["box"] ** 3 / n, internal_energy=np.full(n, float(u)), box=p["box"],
                                gamma=gamma, units=units, attrs={"problem": "ism", "n_H": p["n_H"],
                                                                 "temperature": p["temperature"]})


def _gresho(p, cfg):
    """2D: a hexagonal lattice of n per row (rows stretched to fit the unit box by at most 3 %); 3D: a slab of
    tiles x tiles x 1 glass cubes (side 1/tiles) filling the unit square."""
    gamma = cfg["Hydro"]["adiabatic_index"]
    if p["dim"] == 2:
        return gresho(hexagonal_lattice(p["n"], (1.0, 1.0), rtol=0.03).pos, np.ones(2), gamma, p["bulk_velocity"])
    k = p["tiles"]
    glass = glass_positions(p["glass_n"], 3, p["glass_seed"], p["glass_file"])
    box = np.array([1.0, 1.0, 1.0 / k])
    return gresho(wrap(tile(glass, (k, k, 1)) / k, box), box, gamma, p["bulk_velocity"])


def _sedov(p, cfg):
    k = p["tiles"]
    glass = glass_positions(p["glass_n"], 3, p["glass_seed"], p["glass_file"])
    return sedov(wrap(tile(glass, (k, k, k)) / k, np.ones(3)), np.ones(3), cfg["Hydro"]["adiabatic_index"],
                 energy=p["energy"], P0=p["pressure"], n_inject=p["n_inject"],
                 t0=cfg["TimeIntegration"]["time_begin"])


def _kelvin_helmholtz(p, cfg):
    return kelvin_helmholtz(p["n"], cfg["Hydro"]["adiabatic_index"], shear=p["shear"], amplitude=p["amplitude"])


def _uniform(p, cfg):
    gamma = cfg["Hydro"]["adiabatic_index"]
    dim, n = p["dim"], p["n"]
    box = np.full(dim, p["box"])
    if p["kind"] == "random":
        x = np.random.default_rng(p["seed"]).random((n, dim)) * box
    else:
        x = glass_positions(n, dim, p["seed"], p["glass_file"]) * box
    m = p["density"] * float(np.prod(box)) / n
    if p["thermal"] == "specific_energy":  # u = P / ((gamma - 1) rho) at the nominal density
        u = np.full(n, IdealGas(gamma).internal_energy(p["pressure"], p["density"]))
    else:  # u_i from P and the density of the scheme to be run, so that every particle's pressure is P
        rho = dtfe_density(x, m, box) if p["pressure_from"] == "dtfe" else sph_density(x, m, box)[0]
        u = IdealGas(gamma).internal_energy(p["pressure"], rho)
    return Snapshot.from_arrays(x, m, internal_energy=u, box=box, gamma=gamma, attrs={"problem": "uniform"})


def _dim(v):
    return None if v in (1, 2, 3) else "must be 1, 2 or 3"


def _x0(v):
    return None if 0 < v < 1 else "must lie in (0, 1)"


def _x0_periodic(v):
    return None if 0 < v <= 1 else "must lie in (0, 1]"


def _dim23(v):
    return None if v in (2, 3) else "must be 2 or 3"


_GLASS = {"glass_n": Key(int, 512, positive), "glass_seed": Key(int, 0), "glass_file": Key(str, None)}


GENERATORS = {
    "sod_1d": Generator(_sod_1d, {"n": Key(int, 800, positive), "x0": Key(float, 0.5, _x0)},
                        "1D Sod tube, n equal-mass particles in [0, 1] mirrored into a periodic [0, 2)"),
    "sod_3d": Generator(_sod_3d, {
        "glass_n": Key(int, 512, positive), "glass_seed": Key(int, 0), "glass_file": Key(str, None),
        "width": Key(float, 0.1, positive), "tiles_across": Key(int, 2, positive),
        "x0": Key(float, 0.5, _x0_periodic, doc="the interface followed; the other one is at x0 + 1 (mod 2)")},
        "3D Sod tube from tiled glass in a periodic [0,2) x width^2 box with interfaces at x0 and x0 + 1"),
    "gresho": Generator(_gresho, {
        "dim": Key(int, 2, _dim23), "n": Key(int, 64, positive, doc="2D: lattice points per row (N_1D)"),
        "tiles": Key(int, 8, positive, doc="3D: glass tiles across the unit square (one tile thick)"),
        **_GLASS, "bulk_velocity": Key(float, 0.0, doc="velocity along x carrying the vortex across the box")},
        "Gresho-Chan vortex (stationary exact solution) in the unit periodic square (2D) or a thin slab (3D)"),
    "sedov": Generator(_sedov, {
        **_GLASS, "tiles": Key(int, 2, positive, doc="glass tiles per side of the unit box"),
        "energy": Key(float, 1.0, positive), "pressure": Key(float, 1e-6, positive, doc="ambient pressure"),
        "n_inject": Key(int, 15, positive, doc="particles nearest to the centre sharing the energy")},
        "Sedov-Taylor blast in a unit periodic box of tiled glass (rho = 1): a point blast, or the similarity "
        "solution at TimeIntegration:time_begin when that is > 0"),
    "kelvin_helmholtz": Generator(_kelvin_helmholtz, {
        "n": Key(int, 128, positive, doc="lattice points per row in the rho = 1 region"),
        "shear": Key(float, 1.0, positive, doc="velocity jump across the interfaces"),
        "amplitude": Key(float, 0.1, non_negative, doc="amplitude of the seeded v_y")},
        "2D Kelvin-Helmholtz instability with density contrast 2, equal-mass particles (SWIFT's set-up)"),
    "uniform": Generator(_uniform, {
        "dim": Key(int, 3, _dim), "n": Key(int, check=positive), "kind": Key(str, "random", choices=("random", "glass")),
        "box": Key(float, 1.0, positive, unit="length"), "density": Key(float, 1.0, positive, unit="density"),
        "pressure": Key(float, 1.0, positive, unit="pressure"), "seed": Key(int, 0), "glass_file": Key(str, None),
        "pressure_from": Key(str, "dtfe", choices=("dtfe", "sph"),
                             doc="density that sets u: DTFE or SPH (HK89, default neighbour number)"),
        "thermal": Key(str, "pressure", choices=("pressure", "specific_energy"),
                       doc="uniform pressure (u from the estimated density) or uniform specific energy")},
        "uniform pressure (u set from the DTFE or SPH density) in a periodic box, random or glass particles"),
    "ism_box": Generator(_ism_box, {
        "glass_n": Key(int, 8000, positive), "glass_tiles": Key(int, 2, positive, doc="tiles per side"),
        "glass_seed": Key(int, 0), "glass_file": Key(str, None),
        "box": Key(float, check=positive, unit="length"), "n_H": Key(float, check=positive, unit="number_density"),
        "temperature": Key(float, check=positive, unit="temperature")},
        "uniform neutral gas at n_H and T in a periodic cube from a tiled glass (the paper's Sect. 3 case study)"),
}
