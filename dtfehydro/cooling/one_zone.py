"""Gas at fixed density under its radiative cooling and heating alone: the one-zone temperature history
(``dtfehydro thermo history``; docs/cooling.md §13)."""
import numpy as np

from ..units import GAMMA_ATOMIC, K_B, M_H, MU_NEUTRAL, X_H, UnitSystem
from .thermal_update import integrate_internal_energy

__all__ = ["temperature_history"]

_CGS = UnitSystem(1.0, 1.0, 1.0)   # cm, g, cm/s: code units equal to cgs


def temperature_history(n_H, times, model="dm72", T0=1.0e4, T_floor=10.0, *, mu=MU_NEUTRAL, gamma=GAMMA_ATOMIC,
                        X_H=X_H):
    """T [K] of gas at fixed density n_H [cm^-3] after ``times`` [s], from T0 [K]: array (len(n_H), len(times)).

    Each time is one exact isochoric integration from the start (docs/cooling.md §9), so the values do not
    depend on which other times are asked for.
    """
    n = np.atleast_1d(np.asarray(n_H, dtype=np.float64))
    t = np.atleast_1d(np.asarray(times, dtype=np.float64))
    if np.any(~(n > 0)) or np.any(t < 0) or not T0 > 0:
        raise ValueError("n_H and T0 must be positive and the times >= 0")
    c_v = K_B / ((gamma - 1.0) * mu * M_H)
    rho, dt = np.meshgrid(n * M_H / X_H, t, indexing="ij")
    update = integrate_internal_energy(np.full(rho.shape, c_v * T0), rho, dt, _CGS, model, T_floor, mu=mu,
                                       gamma=gamma, X_H=X_H)
    return update.u / c_v
