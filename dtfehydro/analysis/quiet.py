"""A quiet start: a relaxed glass at uniform specific energy must stay quiet (docs/multid.md §5).

Its exact solution is the initial state at rest; the errors are the density scatter std(rho)/mean(rho) of
the scheme's own densities and the rms Mach number sqrt(<v^2 / c^2>) of every snapshot.
"""
import numpy as np

from ..schemes.eos import IdealGas


def quiet_history(snaps):
    """Density scatter and rms Mach number of every snapshot."""
    out = {"times": [], "density_scatter": [], "rms_mach": []}
    for s in snaps:
        c = IdealGas(s.gamma).sound_speed(s.internal_energy)
        out["times"].append(s.time)
        out["density_scatter"].append(float(np.std(s.density) / np.mean(s.density)))
        out["rms_mach"].append(float(np.sqrt(np.mean(np.sum(s.velocities**2, axis=1) / c**2))))
    return out
