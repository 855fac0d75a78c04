"""The 2D Kelvin-Helmholtz test as SWIFT's KelvinHelmholtz_2D sets it up (docs/multid.md §4).

Unit periodic box; the strip 0.25 < y < 0.75 has rho = 2 and v_x = +0.5, the rest rho = 1 and v_x = -0.5;
P = 2.5 everywhere; the seed v_y = A sin(4 pi x) [exp(-(y - 0.25)^2 / (2 s^2)) + exp(-(y - 0.75)^2 / (2 s^2))],
A = 0.1, s = 0.05 / sqrt(2). Equal-mass particles on two hexagonal lattices
(:func:`dtfehydro.ics.lattices.equal_mass_two_density`).
"""
import numpy as np

from ..io.snapshot import Snapshot
from ..schemes.eos import IdealGas
from .lattices import equal_mass_two_density

STRIP = (0.25, 0.75)
WAVENUMBER = 4.0 * np.pi


def seed_velocity(x, amplitude=0.1, width=0.05 / np.sqrt(2.0)):
    """v_y of the seeded mode at positions x (N, 2)."""
    y = x[:, 1]
    g = sum(np.exp(-((y - yi) ** 2) / (2.0 * width**2)) for yi in STRIP)
    return amplitude * np.sin(WAVENUMBER * x[:, 0]) * g


def kelvin_helmholtz(n_x, gamma, rho_strip=2.0, rho_outer=1.0, shear=1.0, pressure=2.5, amplitude=0.1):
    """The KH particles with n_x per row in the outer (rho_outer) lattice.

    Parameters
    ----------
    n_x : int
        Particles per row in the outer region (the strip has about sqrt(rho_strip/rho_outer) times as many).
    gamma : float
        Adiabatic index.
    rho_strip, rho_outer, shear, pressure, amplitude : float
        Densities, velocity jump, pressure and seed amplitude.

    Returns
    -------
    Snapshot
        u from the nominal densities; ``attrs`` record the set-up (for the analysis).
    """
    lat = equal_mass_two_density(n_x, (1.0, 1.0), rho1=rho_outer, rho2=rho_strip, strip=STRIP)
    x = lat.pos
    v = np.zeros_like(x)
    v[:, 0] = np.where(lat.in_strip, 0.5 * shear, -0.5 * shear)
    v[:, 1] = seed_velocity(x, amplitude)
    rho = np.where(lat.in_strip, rho_strip, rho_outer)
    u = IdealGas(gamma).internal_energy(pressure, rho)
    return Snapshot.from_arrays(x, lat.mass, velocities=v, internal_energy=u, box=np.ones(2), gamma=gamma,
                                attrs={"problem": "kelvin_helmholtz", "rho_strip": rho_strip,
                                       "rho_outer": rho_outer, "shear": shear})
