"""Hydro schemes behind one interface (geometry, pressure, sound_speed, forces, heating, signal_speed,
support_radius); the integrator drives any of them, and a config switch picks one."""
import numpy as np


class IdealGas:
    """The equation of state the schemes share: P = (gamma - 1) rho u, c = sqrt(gamma (gamma - 1) u)."""

    def __init__(self, gamma):
        self.gamma = float(gamma)

    def pressure(self, geo, u):
        return (self.gamma - 1.0) * geo.density * u

    def sound_speed(self, geo, u):
        return np.sqrt(self.gamma * (self.gamma - 1.0) * np.maximum(u, 0.0))
