"""HDF5 files of gridded fields (``dtfehydro grid``; docs/grids.md §3), which yt opens as a uniform grid.

Layout::

    /Grid     Dimension, Dims, LeftEdge, RightEdge, CellSize (code lengths), Periodic, BoxSize (0 if open),
              GridPoints ("cell centres" or "cell averages"), IndexOrder, length_unit, plus the caller's attributes
    /Units    UnitLength_in_cm, UnitMass_in_g, UnitVelocity_in_cm_per_s, UnitTime_in_s, UnitDensity_in_cgs
    /Fields   one dataset per field, shape Dims (+ component axes), in code units, with the attributes
              units ("<factor>*<cgs unit>", e.g. "6.768e-22*g*cm**-3", parsed by astropy and
              by yt/unyt), cgs_units, to_cgs,
              length_scaling, mass_scaling, velocity_scaling, description

Writes are atomic (a temporary file renamed over the target).
"""
import os

import h5py
import numpy as np

from ..units import UnitSystem

__all__ = ["write_grid", "read_grid", "unit_strings"]




def unit_strings(scaling, units):
    """(factor to cgs, cgs unit string, code unit string) of a quantity length^l mass^m velocity^v."""
    ln, m, v = scaling
    powers = {"g": m, "cm": ln + v, "s": -v}
    cgs = "*".join(name if p == 1 else f"{name}**{p:g}" for name, p in powers.items() if p != 0)
    factor = units.cgs_factor(ln, m, v)
    return factor, cgs, (f"{factor!r}*{cgs}" if cgs else repr(factor))


def write_grid(path, fields, scalings, left, right, dims, units=None, *, periodic=False, box=None, attrs=None,
               descriptions=None):
    """Atomically write gridded fields with their units and the grid geometry.

    Parameters
    ----------
    path : str or os.PathLike
        The file (directories are created).
    fields : dict
        name -> array of shape ``dims`` (+ component axes), code units.
    scalings : dict
        name -> (length, mass, velocity) exponents of the field's unit.
    left, right : array_like (D,)
        Region edges (code lengths); ``dims`` the cells per axis.
    units : UnitSystem, optional
        The code units (default kpc, 1e10 Msun, km/s).
    periodic : bool
        Whether the particles lived in a periodic box (of sides ``box``).
    attrs : dict, optional
        Further /Grid attributes (method, averaging, source, time ...).
    descriptions : dict, optional
        name -> description attribute.
    """
    units = UnitSystem() if units is None else units
    left, right = np.asarray(left, dtype=np.float64), np.asarray(right, dtype=np.float64)
    dims = np.asarray(dims, dtype=np.int64)
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    try:
        with h5py.File(tmp, "w") as f:
            _write_geometry(f.create_group("Grid").attrs, left, right, dims, units, periodic, box, attrs or {})
            ua = f.create_group("Units").attrs
            ua["UnitLength_in_cm"], ua["UnitMass_in_g"] = units.length_cm, units.mass_g
            ua["UnitVelocity_in_cm_per_s"], ua["UnitTime_in_s"] = units.velocity_cm_s, units.time_s
            ua["UnitDensity_in_cgs"] = units.density_cgs
            g = f.create_group("Fields")
            for name, data in fields.items():
                _write_field(g, name, np.asarray(data, dtype=np.float64), scalings.get(name, (0, 0, 0)), units,
                             (descriptions or {}).get(name, name), tuple(dims))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _write_geometry(ga, left, right, dims, units, periodic, box, attrs):
    ga["Dimension"] = np.int32(len(dims))
    ga["Dims"] = dims
    ga["LeftEdge"], ga["RightEdge"] = left, right
    ga["CellSize"] = (right - left) / dims
    ga["Periodic"] = np.int32(bool(periodic))
    ga["BoxSize"] = np.zeros(len(dims)) if box is None else np.asarray(box, dtype=np.float64)
    ga["IndexOrder"] = "C: field[i, j, k] is the cell i along x, j along y, k along z"
    ga["length_unit"] = f"{units.length_cm!r}*cm"
    for key, val in attrs.items():
        ga[str(key)] = val


def _write_field(group, name, data, scaling, units, description, dims):
    if data.shape[:len(dims)] != dims:
        raise ValueError(f"field {name!r} has shape {data.shape}, the grid is {dims}")
    ds = group.create_dataset(name, data=data)
    factor, cgs, code = unit_strings(scaling, units)
    ds.attrs["units"] = code
    ds.attrs["cgs_units"] = cgs
    ds.attrs["to_cgs"] = np.float64(factor)
    for key, p in zip(("length_scaling", "mass_scaling", "velocity_scaling"), scaling):
        ds.attrs[key] = np.float64(p)
    ds.attrs["description"] = description


def read_grid(path):
    """(fields {name: array}, geometry and units {attribute: value}, field attributes {name: {...}})."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"{path}: cannot read grid file: file not found")
    with h5py.File(path, "r") as f:
        if "Grid" not in f or "Fields" not in f:
            raise ValueError(f"{path}: cannot read grid file: missing /Grid or /Fields")
        header = {**dict(f["Grid"].attrs), **dict(f["Units"].attrs)}
        fields = {name: ds[()] for name, ds in f["Fields"].items()}
        meta = {name: dict(ds.attrs) for name, ds in f["Fields"].items()}
    return fields, header, meta
