"""The Sedov-Taylor point blast (docs/multid.md §3), as SWIFT's SedovBlast_3D sets it up: a uniform glass
of density rho0 at a tiny pressure P0, and the energy E shared equally by the n_inject particles nearest to
the box centre."""
import numpy as np

from ..io.snapshot import Snapshot
from ..schemes.eos import IdealGas


def sedov(positions, box, gamma, energy=1.0, rho0=1.0, P0=1e-6, n_inject=15):
    """The blast's initial particles.

    Parameters
    ----------
    positions : ndarray (N, D)
        A uniform particle set in the periodic ``box``.
    box : ndarray (D,)
    gamma : float
        Adiabatic index.
    energy, rho0, P0 : float
        Blast energy, ambient density and pressure.
    n_inject : int
        Number of particles nearest to the centre that share the energy.

    Returns
    -------
    Snapshot
    """
    x = np.asarray(positions, dtype=np.float64)
    n = len(x)
    b = np.asarray(box, dtype=np.float64)
    m = rho0 * float(np.prod(b)) / n
    u = np.full(n, IdealGas(gamma).internal_energy(P0, rho0))
    centre_dist = np.linalg.norm(x - 0.5 * b, axis=1)
    u[np.argsort(centre_dist, kind="stable")[:n_inject]] = energy / (n_inject * m)
    return Snapshot.from_arrays(x, m, internal_energy=u, box=b, gamma=gamma,
                                attrs={"problem": "sedov", "energy": float(energy), "rho0": float(rho0)})
