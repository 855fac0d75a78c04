"""The Sedov-Taylor blast (docs/multid.md §3): a uniform glass of density rho0 at a tiny pressure P0 and
either the point blast as SWIFT's SedovBlast_3D sets it up (the energy E shared equally by the n_inject
particles nearest to the box centre) or the similarity solution itself at a time t0 > 0."""
import numpy as np

from ..io.snapshot import Snapshot
from ..schemes.eos import IdealGas
from .sedov_solution import ball_volume, enclosed_mass, sedov_profile, shock_radius


def sedov(positions, box, gamma, energy=1.0, rho0=1.0, P0=1e-6, n_inject=15, t0=0.0):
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
        Point blast (t0 = 0): number of particles nearest to the centre that share the energy.
    t0 : float
        > 0: start from the similarity solution at t0 instead (:func:`resolved_blast`).

    Returns
    -------
    Snapshot (at time t0)
    """
    x = np.asarray(positions, dtype=np.float64)
    n = len(x)
    b = np.asarray(box, dtype=np.float64)
    m = rho0 * float(np.prod(b)) / n
    u = np.full(n, IdealGas(gamma).internal_energy(P0, rho0))
    v = np.zeros_like(x)
    if t0 > 0.0:
        x, v, u = resolved_blast(x, 0.5 * b, m, u, gamma, energy, rho0, t0)
    else:
        centre_dist = np.linalg.norm(x - 0.5 * b, axis=1)
        u[np.argsort(centre_dist, kind="stable")[:n_inject]] = energy / (n_inject * m)
    return Snapshot.from_arrays(x, m, velocities=v, internal_energy=u, box=b, gamma=gamma, time=t0,
                                attrs={"problem": "sedov", "energy": float(energy), "rho0": float(rho0)})


def resolved_blast(x, centre, m, u, gamma, energy, rho0, t0):
    """Uniform particles x (mass m each, ambient specific energy u) turned into the similarity solution at
    t0: inside the shock radius R0 = R(t0) each particle moves radially from r' to the r where the exact
    mass inside r equals the uniform mass inside r', and takes the exact radial velocity and specific
    energy there; the thermal energies are then scaled by a common factor so that the total energy is E.
    Returns (positions, velocities, specific energies)."""
    d = x.shape[1]
    R0 = float(shock_radius(t0, energy, rho0, gamma, d))
    sep = x - centre
    rp = np.linalg.norm(sep, axis=1)
    inside = rp < R0
    rg, mass = enclosed_mass(t0, energy, rho0, gamma, d)
    r = np.interp(rho0 * ball_volume(rp[inside], d), mass, rg)
    unit = sep[inside] / rp[inside][:, None]
    exact = sedov_profile(r, t0, energy, rho0, gamma, d)
    x, v, u = x.copy(), np.zeros_like(x), u.copy()
    x[inside] = centre + unit * r[:, None]
    v[inside] = unit * exact.v[:, None]
    kinetic = 0.5 * m * float(np.sum(exact.v ** 2))
    u[inside] = exact.u * (energy - kinetic) / (m * float(np.sum(exact.u)))
    return x, v, u

