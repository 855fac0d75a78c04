"""The Gresho-Chan vortex (Gresho & Chan 1990, Int. J. Numer. Meth. Fluids 11, 621), a stationary exact
solution of the Euler equations (docs/multid.md §2).

In a unit periodic box with rho = 1 and the centre at (0.5, 0.5) (r the distance in the x-y plane):

    v_phi = 5 r (r < 0.2),  2 - 5 r (0.2 <= r < 0.4),  0 (r >= 0.4)
    P     = 5 + 12.5 r^2,   9 + 12.5 r^2 - 20 r + 4 ln(5 r),  3 + 4 ln 2

so that dP/dr = rho v_phi^2 / r. The vortex turns counter-clockwise (as in SWIFT's GreshoVortex_2D; AREPO's
examples/gresho_2d turns it the other way). A bulk velocity carries it across the periodic box; in 3D it is
a column along z.
"""
import numpy as np

from ..io.snapshot import Snapshot
from ..schemes.eos import IdealGas

CENTRE = (0.5, 0.5)


def azimuthal_velocity(r):
    """Exact v_phi(r)."""
    r = np.asarray(r, dtype=np.float64)
    return np.where(r < 0.2, 5.0 * r, np.where(r < 0.4, 2.0 - 5.0 * r, 0.0))


def pressure(r):
    """Exact P(r)."""
    r = np.asarray(r, dtype=np.float64)
    with np.errstate(divide="ignore"):
        middle = 9.0 + 12.5 * r * r - 20.0 * r + 4.0 * np.log(5.0 * np.maximum(r, 1e-300))
    return np.where(r < 0.2, 5.0 + 12.5 * r * r, np.where(r < 0.4, middle, 3.0 + 4.0 * np.log(2.0)))


def offsets(x, t=0.0, bulk=0.0, box=1.0):
    """Minimum-image offsets (N, 2) in the x-y plane from the vortex centre carried by the bulk velocity."""
    b = np.broadcast_to(np.asarray(box, dtype=np.float64), (np.shape(x)[1],))[:2]
    centre = np.mod(np.asarray(CENTRE) + np.array([bulk * t, 0.0]), b)
    d = np.asarray(x, dtype=np.float64)[:, :2] - centre
    return d - b * np.round(d / b)


def velocities(x, t=0.0, bulk=0.0, box=1.0):
    """The exact velocity field at positions x (N, 2 or 3): rotation plus the bulk velocity along x."""
    d = offsets(x, t, bulk, box)
    r = np.hypot(d[:, 0], d[:, 1])
    vphi = azimuthal_velocity(r)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(r > 0.0, vphi / r, 0.0)
    v = np.zeros(np.shape(x))
    v[:, 0] = -f * d[:, 1] + bulk
    v[:, 1] = f * d[:, 0]
    return v


def gresho(positions, box, gamma, bulk=0.0):
    """Equal-mass particles of the vortex at positions (N, D) in the periodic ``box`` (rho = 1).

    Parameters
    ----------
    positions : ndarray (N, 2) or (N, 3)
    box : ndarray (D,)
        Box sides (1 in x and y).
    gamma : float
        Adiabatic index.
    bulk : float
        Bulk velocity along x.

    Returns
    -------
    Snapshot
        With u = P(r) / ((gamma - 1) rho) at the nominal density rho = 1.
    """
    x = np.asarray(positions, dtype=np.float64)
    n = len(x)
    r = np.hypot(*offsets(x, box=box).T)
    u = IdealGas(gamma).internal_energy(pressure(r), 1.0)
    return Snapshot.from_arrays(x, float(np.prod(box)) / n, velocities=velocities(x, bulk=bulk, box=box),
                                internal_energy=u, box=box, gamma=gamma,
                                attrs={"problem": "gresho", "bulk_velocity": float(bulk)})
