"""dtfehydro: particle hydrodynamics with DTFE densities (Pelupessy, Schaap & van de Weygaert 2003).

Public API::

    from dtfehydro import dtfe_density, dtfe_field, sph_density, write_snapshot, read_snapshot

The package layout follows the pipeline (README, "Architecture").
"""
from .estimators.dtfe import dtfe_density, dtfe_field, dtfe_interpolate, dtfe_slice
from .estimators.grids import dtfe_grid
from .estimators.sph import sph_density, sph_field
from .io.snapshot import Snapshot, read_snapshot, write_snapshot
from .mesh.tessellation import Tessellation, delaunay
from .units import UnitSystem
from .version import __version__

__all__ = [
    "dtfe_density", "dtfe_field", "dtfe_grid", "dtfe_interpolate", "dtfe_slice", "sph_density", "sph_field",
    "Snapshot", "UnitSystem", "read_snapshot", "write_snapshot", "Tessellation", "delaunay", "__version__",
]
