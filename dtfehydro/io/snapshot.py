"""GADGET-4 style HDF5 snapshots that yt, pynbody and meshoid can open.

Layout (docs/snapshots.md): ``/Header``, ``/Units``, ``/Parameters``, ``/Config`` and
``/PartType0`` with ``Coordinates`` (N, 3), ``Velocities`` (N, 3), ``Masses``, ``ParticleIDs``, ``Density``,
``InternalEnergy`` and ``SmoothingLength``.  1D and 2D runs pad the vectors with zeros and record
``Header/Dimension``.  ``SmoothingLength`` is the kernel support radius H (GADGET/yt convention).

Writes are atomic (temporary file, fsync, ``os.replace``, fsync of the directory).  Read problems raise a
one-line :class:`ValueError` naming the file.
"""
from __future__ import annotations

import math
import os
import re
import time
from dataclasses import dataclass, field
from typing import Any

import h5py
import numpy as np

from ..units import GAMMA_ATOMIC, KM_S_CM_S, KPC_CM, MASS_1E10_MSUN_G, UnitSystem

__all__ = [
    "Snapshot", "SnapshotReadError", "write_snapshot", "read_snapshot", "snapshot_files", "read_group",
    "sorted_by_id", "EXTRA_SCALINGS",
]

SMOOTHING_CONVENTION = "support radius H (W=0 for r>=H); Monaghan h = H/2"
CODE_NAME = b"dtfehydro"
NTYPES = 6


class SnapshotReadError(ValueError):
    """A snapshot file is missing, unreadable or lacks required content (one-line message naming the file)."""


# (length, mass, velocity) exponents and a description for the standard datasets.
_STANDARD = {
    "Coordinates": ((1, 0, 0), "particle positions"),
    "Velocities": ((0, 0, 1), "particle velocities"),
    "Masses": ((0, 1, 0), "particle masses"),
    "ParticleIDs": ((0, 0, 0), "particle identifiers"),
    "Density": ((-3, 1, 0), "mass density"),
    "InternalEnergy": ((0, 0, 2), "specific internal energy u"),
    "SmoothingLength": ((1, 0, 0), "kernel support radius H"),
}

#: Exponents (length, mass, velocity) for extra /PartType0 datasets, matched by exact name first, then by
#: suffix (e.g. any name ending in "Density").  Unknown names are written as dimensionless (to_cgs = 1).
EXTRA_SCALINGS: dict[str, tuple[int, int, int]] = {
    "StructureType": (0, 0, 0),
    "Density": (-3, 1, 0),
    "Pressure": (-3, 1, 2),
    "SoundSpeed": (0, 0, 1),
    "Velocity": (0, 0, 1),
    "Acceleration": (-1, 0, 2),
    "Volume": (3, 0, 0),
    "VelocityDivergencePrevious": (-1, 0, 1),
    "VolumeOffset": (3, 0, 0),
}

_HEADER_KEYS = {
    "NumPart_ThisFile", "NumPart_Total", "NumPart_Total_HighWord", "MassTable", "NumFilesPerSnapshot", "Time",
    "Redshift", "BoxSize", "BoxSizeVector", "Periodic", "HubbleParam", "Dimension", "Code", "Flag_Sfr",
    "Flag_Cooling", "Flag_Feedback", "Flag_StellarAge", "Flag_Metals", "Flag_DoublePrecision", "DensityValid",
    "SmoothingLengthValid", "Omega0", "OmegaLambda",
}
_RESERVED_GROUPS = {"Header", "Units", "Parameters", "Config", "FOF", "Group", "Subhalo", "SUBFIND"} | {
    f"PartType{i}" for i in range(NTYPES)
}


def _vec(a, name: str, n: int | None = None) -> np.ndarray:
    """float64 (N, D) array; a 1D input is one column."""
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 1:
        a = a.reshape(-1, 1)
    if a.ndim != 2 or not 1 <= a.shape[1] <= 3:
        raise ValueError(f"{name} must have shape (N, D) with D in 1..3, got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name} has {a.shape[0]} rows, expected {n}")
    return a


def _scalar_field(a, name: str, n: int) -> np.ndarray:
    """float64 (N,) array."""
    a = np.asarray(a, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    return a


@dataclass(eq=False)
class Snapshot:
    """Gas particle state in code units (:class:`~dtfehydro.units.UnitSystem`).

    Parameters
    ----------
    positions, velocities : array_like (N, D)
        D = 1, 2 or 3.
    masses, internal_energy : array_like (N,)
        Masses and specific internal energies u.
    ids : array_like (N,) of non-negative integers
        Particle IDs (stored as uint64).
    box : float or array_like (D,) or None
        Periodic box side(s); None for open boundaries.
    time : float
        Simulation time.
    density, smoothing_length : array_like (N,), optional
        Densities and kernel support radii H (docs/snapshots.md §3).
    extra : dict
        Further per-particle arrays, written to /PartType0 (e.g. Pressure, Temperature).
    gamma : float
        Adiabatic index.
    units : UnitSystem
        The code units.
    attrs : dict
        Scalars and short strings written to /Header.
    """

    positions: np.ndarray
    velocities: np.ndarray
    masses: np.ndarray
    internal_energy: np.ndarray
    ids: np.ndarray
    box: np.ndarray | None
    time: float = 0.0
    density: np.ndarray | None = None
    smoothing_length: np.ndarray | None = None  # support radius H
    extra: dict = field(default_factory=dict)
    gamma: float = GAMMA_ATOMIC
    units: UnitSystem = field(default_factory=UnitSystem)
    attrs: dict = field(default_factory=dict)

    def __post_init__(self):
        self.positions = _vec(self.positions, "positions")
        n, d = self.positions.shape
        self.velocities = _vec(self.velocities, "velocities", n)
        if self.velocities.shape[1] != d:
            raise ValueError(f"velocities have {self.velocities.shape[1]} components, positions {d}")
        self.masses = _scalar_field(self.masses, "masses", n)
        self.internal_energy = _scalar_field(self.internal_energy, "internal_energy", n)
        ids = np.asarray(self.ids)
        if ids.shape != (n,) or not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(f"ids must be an integer array of shape ({n},), got {ids.dtype} {ids.shape}")
        if np.issubdtype(ids.dtype, np.signedinteger) and n and ids.min() < 0:
            raise ValueError("ids must be non-negative")
        self.ids = ids.astype(np.uint64, copy=False)
        if self.box is not None:
            box = np.asarray(self.box, dtype=np.float64)
            box = np.full(d, float(box)) if box.ndim == 0 else box
            if box.shape != (d,) or not np.all(np.isfinite(box) & (box > 0)):
                raise ValueError(f"box must be {d} positive side lengths, got {self.box!r}")
            self.box = box
        self.time = float(self.time)
        self.gamma = float(self.gamma)
        if self.density is not None:
            self.density = _scalar_field(self.density, "density", n)
        if self.smoothing_length is not None:
            self.smoothing_length = _scalar_field(self.smoothing_length, "smoothing_length", n)
        extra = {}
        for name, arr in dict(self.extra).items():
            arr = np.asarray(arr)
            if np.issubdtype(arr.dtype, np.floating):
                arr = arr.astype(np.float64, copy=False)
            if arr.ndim == 0 or arr.shape[0] != n:
                raise ValueError(f"extra array {name!r} must have {n} rows, got shape {arr.shape}")
            extra[str(name)] = arr
        self.extra = extra
        if not isinstance(self.units, UnitSystem):
            raise ValueError("units must be a UnitSystem")

    @property
    def dim(self) -> int:
        """Number of spatial dimensions D."""
        return self.positions.shape[1]

    def __len__(self) -> int:
        return self.positions.shape[0]

    @property
    def periodic(self) -> bool:
        """True when the particle set lives in a periodic box."""
        return self.box is not None

    @classmethod
    def from_arrays(cls, positions, masses, velocities=None, internal_energy=None, box=None, time=0.0,
                    density=None, smoothing_length=None, ids=None, extra=None, units=None, gamma=GAMMA_ATOMIC,
                    attrs=None) -> "Snapshot":
        """A Snapshot with defaults: zero velocities and u, ids 0..N-1, a scalar mass broadcast.

        Parameters
        ----------
        positions : array_like (N, D)
            Particle positions.
        masses : array_like (N,) or float
            Particle masses.
        velocities, internal_energy, box, time, density, smoothing_length, ids, extra, units, gamma, attrs
            As for :class:`Snapshot`, all optional.

        Returns
        -------
        Snapshot
        """
        pos = _vec(positions, "positions")
        n = pos.shape[0]
        return cls(
            positions=pos,
            velocities=np.zeros_like(pos) if velocities is None else velocities,
            masses=np.broadcast_to(np.asarray(masses, dtype=np.float64), (n,)).copy(),
            internal_energy=np.zeros(n) if internal_energy is None else internal_energy,
            ids=np.arange(n, dtype=np.uint64) if ids is None else ids,
            box=box, time=time, density=density, smoothing_length=smoothing_length,
            extra={} if extra is None else extra, gamma=gamma,
            units=UnitSystem() if units is None else units, attrs={} if attrs is None else attrs,
        )


# ----------------------------------------------------------------------------------------------------- writing

def _nice_ceil(x: float) -> float:
    """Smallest 1-2-5 x 10^k value strictly above x (1.0 for x <= 0)."""
    if not np.isfinite(x) or x <= 0:
        return 1.0
    e = math.floor(math.log10(x))
    for k in (e, e + 1):
        for m in (1.0, 2.0, 5.0):
            v = m * 10.0**k
            if v > x:
                return v
    return 10.0 ** (e + 2)


def _extra_scaling(name: str) -> tuple[int, int, int]:
    if name in EXTRA_SCALINGS:
        return EXTRA_SCALINGS[name]
    for suffix, sc in EXTRA_SCALINGS.items():
        if name.endswith(suffix):
            return sc
    return (0, 0, 0)


def _write_dataset(grp, name, data, scaling, units: UnitSystem, description: str):
    ds = grp.create_dataset(name, data=data)
    ln, m, v = scaling
    ds.attrs["a_scaling"] = np.float64(0.0)
    ds.attrs["h_scaling"] = np.float64(0.0)
    ds.attrs["length_scaling"] = np.float64(ln)
    ds.attrs["mass_scaling"] = np.float64(m)
    ds.attrs["velocity_scaling"] = np.float64(v)
    ds.attrs["to_cgs"] = np.float64(units.cgs_factor(ln, m, v))
    ds.attrs["description"] = description
    # EAGLE/OWLS-style unit attributes, from which pynbody infers the units of every array
    powers = " ".join(f"{key}^{p:g}" for key, p in (("U_L", ln), ("U_M", m), ("U_V", v)) if p)
    ds.attrs["VarDescription"] = f"{description}: {powers or 'dimensionless'} [to_cgs]"
    ds.attrs["CGSConversionFactor"] = ds.attrs["to_cgs"]
    ds.attrs["aexp-scale-exponent"] = np.float64(0.0)
    ds.attrs["h-scale-exponent"] = np.float64(0.0)
    return ds


def _pad3(a: np.ndarray) -> np.ndarray:
    out = np.zeros((a.shape[0], 3), dtype=np.float64)
    out[:, : a.shape[1]] = a
    return out


def _write_group_items(grp, items: dict):
    """Scalars and short strings/bytes become attributes; arrays and long strings/bytes datasets."""
    for key, val in items.items():
        key = str(key)
        if isinstance(val, dict):
            _write_group_items(grp.create_group(key), val)
        elif isinstance(val, str) and len(val) > 16384:
            grp.create_dataset(key, data=val, dtype=h5py.string_dtype())
        elif isinstance(val, (bytes, bytearray)):  # opaque, so embedded NULs survive
            if len(val) > 16384:
                grp.create_dataset(key, data=np.void(bytes(val)))
            else:
                grp.attrs[key] = np.void(bytes(val))
        elif isinstance(val, (list, tuple)) and val and all(isinstance(v, str) for v in val):
            grp.create_dataset(key, data=list(val), dtype=h5py.string_dtype())
        elif isinstance(val, (list, tuple)) or (isinstance(val, np.ndarray) and val.ndim > 0):
            grp.create_dataset(key, data=np.asarray(val))
        elif val is None:
            raise ValueError(f"cannot store None for {grp.name}/{key}")
        else:
            grp.attrs[key] = val


def _box_of(snap: Snapshot) -> np.ndarray:
    """The box written to the header: the periodic box, or for an open set a round box covering [-B, B)."""
    if snap.periodic:
        return snap.box
    n, d = snap.positions.shape
    reach = np.abs(snap.positions).max(axis=0) if n else np.zeros(d)  # readers need a box
    return np.array([_nice_ceil(x) for x in reach], dtype=np.float64)


def _write_header(f: h5py.File, snap: Snapshot, box_vec: np.ndarray, file_set: tuple | None):
    n, d = snap.positions.shape
    num_files, total = (1, n) if file_set is None else (int(file_set[0]), int(file_set[1]))
    npart = np.zeros(NTYPES, dtype=np.uint32)
    npart[0] = n
    low, high = np.zeros(NTYPES, dtype=np.uint32), np.zeros(NTYPES, dtype=np.uint32)
    low[0], high[0] = total & 0xFFFFFFFF, total >> 32
    ha = f.create_group("Header").attrs
    ha["NumPart_ThisFile"] = npart
    ha["NumPart_Total"] = low
    ha["NumPart_Total_HighWord"] = high
    ha["MassTable"] = np.zeros(NTYPES, dtype=np.float64)
    ha["NumFilesPerSnapshot"] = np.int32(num_files)
    ha["Time"] = np.float64(snap.time)
    ha["Redshift"] = np.float64(0.0)
    ha["BoxSize"] = np.float64(float(box_vec.max()))
    ha["BoxSizeVector"] = np.asarray(box_vec, dtype=np.float64)
    ha["Periodic"] = np.int32(int(snap.periodic))
    ha["HubbleParam"] = np.float64(1.0)
    ha["Dimension"] = np.int32(d)
    ha["Code"] = np.bytes_(CODE_NAME)
    for flag in ("Flag_Sfr", "Flag_Cooling", "Flag_Feedback", "Flag_StellarAge", "Flag_Metals"):
        ha[flag] = np.int32(0)
    ha["Flag_DoublePrecision"] = np.int32(1)
    ha["DensityValid"] = np.int32(snap.density is not None)
    ha["SmoothingLengthValid"] = np.int32(snap.smoothing_length is not None)
    for key, val in snap.attrs.items():
        if key in _HEADER_KEYS:
            raise ValueError(f"attrs key {key!r} clashes with a standard Header attribute")
        ha[str(key)] = val


def _write_units_and_parameters(f: h5py.File, snap: Snapshot, box_size: float):
    """/Units, /Parameters and /Config, what yt and pynbody read the units and the box from."""
    un = snap.units
    periodic = int(snap.periodic)
    unit_attrs = {
        "UnitLength_in_cm": un.length_cm,
        "UnitMass_in_g": un.mass_g,
        "UnitVelocity_in_cm_per_s": un.velocity_cm_s,
    }
    ua = f.create_group("Units").attrs
    for key, val in {**unit_attrs, "UnitTime_in_s": un.time_s, "UnitEnergy_in_cgs": un.energy_cgs,
                     "UnitDensity_in_cgs": un.density_cgs, "UnitPressure_in_cgs": un.pressure_cgs}.items():
        ua[key] = np.float64(val)

    pa = f.create_group("Parameters").attrs
    for key, val in unit_attrs.items():
        pa[key] = np.float64(val)
    pa["BoxSize"] = np.float64(box_size)
    pa["ComovingIntegrationOn"] = np.int32(0)
    pa["PeriodicBoundariesOn"] = np.int32(periodic)
    pa["GAMMA"] = np.float64(snap.gamma)
    pa["Time_GYR"] = np.float64(snap.time * un.time_gyr)

    ca = f.create_group("Config").attrs
    if periodic:
        ca["PERIODIC"] = np.int32(1)
    ca["NTYPES"] = np.int32(NTYPES)
    ca["CUBIC_SPLINE_KERNEL"] = np.int32(1)


def _write_particles(f: h5py.File, snap: Snapshot):
    """/PartType0: the standard datasets (vectors padded to 3 components) and the extra arrays."""
    n = len(snap)
    un = snap.units
    g = f.create_group("PartType0")
    zeros = np.zeros(n, dtype=np.float64)
    data = {
        "Coordinates": _pad3(snap.positions),
        "Velocities": _pad3(snap.velocities),
        "Masses": snap.masses,
        "ParticleIDs": snap.ids,
        "Density": zeros if snap.density is None else snap.density,
        "InternalEnergy": snap.internal_energy,
        "SmoothingLength": zeros if snap.smoothing_length is None else snap.smoothing_length,
    }
    for name, arr in data.items():
        scaling, desc = _STANDARD[name]
        _write_dataset(g, name, arr, scaling, un, desc)
    g["SmoothingLength"].attrs["convention"] = SMOOTHING_CONVENTION
    for name, arr in snap.extra.items():
        if name in _STANDARD or name.startswith("GFM_"):
            raise ValueError(f"extra array name {name!r} is reserved")
        scaling = _extra_scaling(name)
        desc = "dimensionless" if scaling == (0, 0, 0) else "code units (see *_scaling attributes)"
        _write_dataset(g, name, arr, scaling, un, desc)


def _write_file(f: h5py.File, snap: Snapshot, extra_groups: dict | None, file_set: tuple | None):
    n = len(snap)
    if n >= 2**32:
        raise ValueError(f"{n} particles do not fit in one GADGET file (NumPart_ThisFile is uint32)")
    box_vec = _box_of(snap)
    _write_header(f, snap, box_vec, file_set)
    _write_units_and_parameters(f, snap, float(box_vec.max()))
    _write_particles(f, snap)
    for gname, items in (extra_groups or {}).items():
        if gname in _RESERVED_GROUPS:
            raise ValueError(f"extra group name {gname!r} is reserved")
        _write_group_items(f.create_group(str(gname)), dict(items))


def _fsync_path(path: str, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        if directory:  # some platforms cannot open directories
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


def write_snapshot(path, snap: Snapshot | None = None, extra_groups: dict | None = None, *,
                   file_set: tuple | None = None, **fields) -> None:
    """Atomically write a snapshot in the GADGET-4 layout of docs/snapshots.md §1.

    Parameters
    ----------
    path : str or os.PathLike
        The file (directories are created).
    snap : Snapshot, optional
        The particles; or give keyword ``fields`` for :meth:`Snapshot.from_arrays` instead.
    extra_groups : dict, optional
        Top-level group name -> ``{name: value}``: scalars and short strings become attributes, arrays and
        long strings datasets, nested dicts subgroups (the checkpoints' /Checkpoint group).
    file_set : (int, int), optional
        For one file of a multi-file snapshot (``<stem>.K.hdf5``, one per rank): (NumFilesPerSnapshot,
        NumPart_Total over all files).
    **fields
        Keyword arguments of :meth:`Snapshot.from_arrays`.

    Returns
    -------
    None
    """
    if snap is None:
        snap = Snapshot.from_arrays(**fields)
    elif fields:
        raise TypeError("pass either a Snapshot or keyword fields, not both")
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    tmp = path + ".tmp"
    try:
        with h5py.File(tmp, "w") as f:
            _write_file(f, snap, extra_groups, file_set)
            f.flush()
        _fsync_path(tmp)
        if os.environ.get("DTFEHYDRO_TEST_WRITE_DELAY"):  # test hook: widen the window before the rename
            time.sleep(float(os.environ["DTFEHYDRO_TEST_WRITE_DELAY"]))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    _fsync_path(directory, directory=True)


# ----------------------------------------------------------------------------------------------------- reading

def _plain(val: Any) -> Any:
    """numpy scalar -> Python scalar, bytes-like strings -> str; arrays unchanged."""
    if isinstance(val, (bytes, np.bytes_)):
        try:
            return bytes(val).decode("utf-8")
        except UnicodeDecodeError:
            return bytes(val)
    if isinstance(val, np.void):
        return val.tobytes()
    if isinstance(val, np.generic):
        return val.item()
    if isinstance(val, np.ndarray) and val.dtype.kind == "O":
        return np.array([_plain(v) for v in val.ravel()], dtype=object).reshape(val.shape)
    return val


def _fail(path, problem) -> SnapshotReadError:
    msg = " ".join(str(problem).split())
    return SnapshotReadError(f"{os.fspath(path)}: cannot read snapshot: {msg}")


def _open(path) -> h5py.File:
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise _fail(path, "file not found")
    try:
        return h5py.File(path, "r")
    except OSError as e:
        raise _fail(path, f"not a readable HDF5 file ({e})") from None


def _require(f: h5py.File, path, names):
    missing = [name for name in names if name not in f]
    if missing:
        raise _fail(path, "missing " + ", ".join("/" + m for m in missing))


def _read(f: h5py.File, path) -> Snapshot:
    _require(f, path, ["Header", "PartType0"])
    req = ["Coordinates", "Velocities", "Masses", "ParticleIDs", "InternalEnergy"]
    _require(f, path, ["PartType0/" + r for r in req])
    ha = f["Header"].attrs
    pa = f["Parameters"].attrs if "Parameters" in f else {}
    ua = f["Units"].attrs if "Units" in f else {}
    g = f["PartType0"]

    d = int(ha.get("Dimension", 3))
    coords = g["Coordinates"][()]
    if coords.ndim != 2 or coords.shape[1] < d:
        raise _fail(path, f"/PartType0/Coordinates has shape {coords.shape}, Dimension is {d}")
    pos = np.ascontiguousarray(coords[:, :d], dtype=np.float64)
    vel = np.ascontiguousarray(g["Velocities"][()][:, :d], dtype=np.float64)

    if "Periodic" in ha:
        periodic = bool(ha["Periodic"])
    elif "PeriodicBoundariesOn" in pa:
        periodic = bool(pa["PeriodicBoundariesOn"])
    else:  # plain GADGET files: periodic unless the Config says otherwise
        periodic = "Config" not in f or "PERIODIC" in f["Config"].attrs
    box = None
    if periodic:
        if "BoxSizeVector" in ha:
            box = np.asarray(ha["BoxSizeVector"], dtype=np.float64)[:d].copy()
        else:
            box = np.full(d, float(ha["BoxSize"]))

    def optional(name, flag):
        if name not in g or not int(ha.get(flag, 1)):
            return None
        return np.asarray(g[name][()], dtype=np.float64)

    units = UnitSystem(
        length_cm=float(ua.get("UnitLength_in_cm", pa.get("UnitLength_in_cm", KPC_CM))),
        mass_g=float(ua.get("UnitMass_in_g", pa.get("UnitMass_in_g", MASS_1E10_MSUN_G))),
        velocity_cm_s=float(ua.get("UnitVelocity_in_cm_per_s", pa.get("UnitVelocity_in_cm_per_s", KM_S_CM_S))),
    )
    extra = {name: g[name][()] for name in g if name not in _STANDARD and isinstance(g[name], h5py.Dataset)}
    attrs = {k: _plain(v) for k, v in ha.items() if k not in _HEADER_KEYS}
    return Snapshot(
        positions=pos,
        velocities=vel,
        masses=np.asarray(g["Masses"][()], dtype=np.float64),
        internal_energy=np.asarray(g["InternalEnergy"][()], dtype=np.float64),
        ids=np.asarray(g["ParticleIDs"][()]).astype(np.uint64, copy=False),
        box=box,
        time=float(ha.get("Time", 0.0)),
        density=optional("Density", "DensityValid"),
        smoothing_length=optional("SmoothingLength", "SmoothingLengthValid"),
        extra=extra,
        gamma=float(pa.get("GAMMA", GAMMA_ATOMIC)),
        units=units,
        attrs=attrs,
    )


def _read_one(path) -> Snapshot:
    with _open(path) as f:
        try:
            return _read(f, path)
        except SnapshotReadError:
            raise
        except ValueError as e:  # inconsistent shapes etc. found while building the Snapshot
            raise _fail(path, e) from None
        except (OSError, KeyError, IndexError, TypeError) as e:
            raise _fail(path, f"{type(e).__name__}: {e}") from None


def _header_counts(path) -> tuple[int, int, int]:
    """(NumFilesPerSnapshot, NumPart_ThisFile, NumPart_Total) of gas in a file."""
    with _open(path) as f:
        if "Header" not in f:
            raise _fail(path, "missing /Header")
        ha = f["Header"].attrs
        total = int(np.asarray(ha.get("NumPart_Total", [0]))[0])
        total += int(np.asarray(ha.get("NumPart_Total_HighWord", [0]))[0]) << 32
        return int(ha.get("NumFilesPerSnapshot", 1)), int(np.asarray(ha.get("NumPart_ThisFile", [0]))[0]), total


def snapshot_files(path) -> list[str]:
    """The files of the snapshot at ``path``: [path] for one file; for a multi-file snapshot
    (``<stem>.K.hdf5``, K = 0..NumFilesPerSnapshot-1) any of its files or its stem gives all of them."""
    path = os.fspath(path)
    match = re.fullmatch(r"(.*)\.(\d+)\.hdf5", path)
    if not os.path.isfile(path) and os.path.isfile(path + ".0.hdf5"):
        stem = path
    elif match and os.path.isfile(path) and _header_counts(path)[0] > 1:
        stem = match.group(1)
    else:
        return [path]
    return [f"{stem}.{k}.hdf5" for k in range(_header_counts(stem + ".0.hdf5")[0])]


def _joined(paths: list[str], parts: list[Snapshot]) -> Snapshot:
    """One Snapshot of the particles of all files of a multi-file snapshot, file after file."""
    total = _header_counts(paths[0])[2]
    for path, part in zip(paths, parts):
        nfiles, this, _ = _header_counts(path)
        if nfiles != len(paths) or this != len(part):
            raise _fail(path, f"NumFilesPerSnapshot {nfiles} / NumPart_ThisFile {this} do not fit the set of "
                        f"{len(paths)} files ({len(part)} particles here)")
        if part.time != parts[0].time or part.dim != parts[0].dim:
            raise _fail(path, "its Time or Dimension differs from file 0 of the set")
    if sum(len(p) for p in parts) != total:
        raise _fail(paths[0], f"NumPart_Total is {total} but the {len(paths)} files hold "
                    f"{sum(len(p) for p in parts)} particles")

    def cat(name):
        arrays = [getattr(p, name) for p in parts]
        return None if any(a is None for a in arrays) else np.concatenate(arrays)

    first = parts[0]
    extra = {k: np.concatenate([p.extra[k] for p in parts]) for k in first.extra if all(k in p.extra for p in parts)}
    return Snapshot(positions=cat("positions"), velocities=cat("velocities"), masses=cat("masses"),
                    internal_energy=cat("internal_energy"), ids=cat("ids"), box=first.box, time=first.time,
                    density=cat("density"), smoothing_length=cat("smoothing_length"), extra=extra,
                    gamma=first.gamma, units=first.units, attrs=first.attrs)


def sorted_by_id(snap: Snapshot) -> Snapshot:
    """The snapshot with its particles in increasing id (the order of the serial arrays of a run)."""
    order = np.argsort(snap.ids, kind="stable")

    def take(a):
        return None if a is None else a[order]

    return Snapshot(positions=snap.positions[order], velocities=snap.velocities[order], masses=snap.masses[order],
                    internal_energy=snap.internal_energy[order], ids=snap.ids[order], box=snap.box, time=snap.time,
                    density=take(snap.density), smoothing_length=take(snap.smoothing_length),
                    extra={k: v[order] for k, v in snap.extra.items()}, gamma=snap.gamma, units=snap.units,
                    attrs=snap.attrs)


def read_snapshot(path) -> Snapshot:
    """Read a snapshot written by :func:`write_snapshot` (or a compatible GADGET HDF5 file).

    Parameters
    ----------
    path : str or os.PathLike
        The file; for a multi-file snapshot any of its files ``<stem>.K.hdf5`` or its stem, which reads
        all files, their particles concatenated file after file (:func:`snapshot_files`).

    Returns
    -------
    Snapshot
        The particles, with the file's units, box, time, gamma and Header attributes; SnapshotReadError (a
        ValueError) with a one-line message naming the file if it cannot be read.
    """
    paths = snapshot_files(path)
    if len(paths) == 1:
        return _read_one(paths[0])
    return _joined(paths, [_read_one(p) for p in paths])


def _read_items(grp: h5py.Group) -> dict:
    out = {k: _plain(v) for k, v in grp.attrs.items()}
    for name, obj in grp.items():
        if isinstance(obj, h5py.Group):
            out[name] = _read_items(obj)
        else:
            out[name] = _plain(obj[()])
    return out


def read_group(path, name: str) -> dict:
    """Attributes and datasets (nested groups as dicts) of top-level group ``name``."""
    with _open(path) as f:
        try:
            if name not in f:
                raise _fail(path, f"missing /{name}")
            return _read_items(f[name])
        except (OSError, KeyError) as e:
            raise _fail(path, f"{type(e).__name__}: {e}") from None
