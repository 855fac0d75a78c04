"""dtfehydro: particle hydrodynamics with DTFE densities (Pelupessy, Schaap & van de Weygaert 2003).

Public API::

    from dtfehydro import dtfe_density, dtfe_field, sph_density, write_snapshot, read_snapshot

The package layout follows the pipeline (README, "Architecture").
"""
import importlib

from .version import __version__

#: The public API and the module of each name, imported on first use, so that a command that needs none of
#: them (``dtfehydro --help``, a config error) starts without numba, scipy and astropy.
_API = {
    "dtfe_density": ".estimators.dtfe", "dtfe_field": ".estimators.dtfe", "dtfe_interpolate": ".estimators.dtfe",
    "dtfe_slice": ".estimators.dtfe", "dtfe_grid": ".estimators.grids", "sph_density": ".estimators.sph",
    "sph_field": ".estimators.sph", "Snapshot": ".io.snapshot", "read_snapshot": ".io.snapshot",
    "write_snapshot": ".io.snapshot", "Tessellation": ".mesh.tessellation", "delaunay": ".mesh.tessellation",
    "UnitSystem": ".units",
}

__all__ = [*_API, "__version__"]


def __getattr__(name):
    if name not in _API:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_API[name], __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
