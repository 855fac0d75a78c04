"""Particle sets in motion for the benchmarks: uniform random periodic particles at rho = u = 1 with a random
or a smooth velocity field, numbered along a Morton curve as a run numbers generated particles
(docs/snapshots.md §6)."""
import numpy as np

from ..integrator import State
from ..morton import morton_order
from ..schemes.eos import IdealGas
from ..units import GAMMA_ATOMIC


def random_flow(n, dim, seed, gamma=GAMMA_ATOMIC):
    """Uniform random periodic particles at rho = u = 1 with a random Mach ~0.1 flow (the viscosity acts)."""
    rng = np.random.default_rng(seed)
    v = 0.1 * IdealGas(gamma).sound_speed(1.0) * rng.standard_normal((n, dim))
    x = rng.random((n, dim))
    return State(x[morton_order(x)], v, np.full(n, 1.0 / n), np.ones(n), np.arange(n, dtype=np.uint64),
                 np.ones(dim))


def smooth_flow(n, seed, gamma=GAMMA_ATOMIC, mach=1.0, modes=64, kmax=8, dim=3):
    """Uniform random periodic particles at rho = u = 1 moving with a smooth random velocity field (the
    sum of Fourier modes of wavelength >= box/kmax) of rms Mach number `mach`: turbulence-like moves."""
    rng = np.random.default_rng(seed)
    x = rng.random((n, dim))
    x = x[morton_order(x)]
    k = 2.0 * np.pi * rng.integers(-kmax, kmax + 1, size=(modes, dim))
    v = np.cos(x @ k.T + rng.uniform(0.0, 2.0 * np.pi, modes)) @ rng.standard_normal((modes, dim))
    v *= mach * IdealGas(gamma).sound_speed(1.0) / np.sqrt(np.mean(np.sum(v**2, axis=1)))
    return State(x, v, np.full(n, 1.0 / n), np.ones(n), np.arange(n, dtype=np.uint64), np.ones(dim))
