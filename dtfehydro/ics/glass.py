"""Glass initial conditions relaxed with the DTFE forces themselves (docs/dtfe.md §6).

Random points in a periodic box feel the DTFE pressure forces (paper Eq. 9) of a gas at fixed entropy,
P = rho^gamma, and move overdamped: each particle steps along its force by
kappa * (F_i/m_i) l_i^2 / c_i^2 (at most l_i/4), l_i = (W_i/(D+1))^(1/D). The potential energy
sum m u(rho_i) at fixed sum m/rho_i = V is lowest when all rho_i are equal, so the DTFE density
scatter falls. Relaxation stops at the target scatter or after max_steps.
"""
import logging
import os

import numpy as np

from ..io.snapshot import Snapshot, read_snapshot, write_snapshot
from ..periodic import wrap
from ..schemes.dtfe import DTFEScheme
from ..units import GAMMA_ATOMIC

log = logging.getLogger("dtfehydro")


def make_glass(n, dim=3, box=1.0, seed=0, target_scatter=0.01, max_steps=200, kappa=0.2, progress=None):
    """Relax n random points into a DTFE glass in [0, box)^dim; returns (Snapshot, scatter per step)."""
    rng = np.random.default_rng(seed)
    boxv = np.full(dim, float(box))
    x = rng.random((n, dim)) * boxv
    m = np.full(n, float(np.prod(boxv)) / n)
    scheme = DTFEScheme(GAMMA_ATOMIC, viscosity_C1=0.0, viscosity_C2=0.0, conduction=0.0, flip_relaxation=0.0,
                        residual_viscosity=0.0, balsara_switch=False)
    still = np.zeros((n, dim))
    history = []
    while True:
        geo = scheme.geometry(x, m, boxv)
        rho = geo.density
        history.append(float(np.std(rho) / np.mean(rho)))
        if progress is not None:
            progress(len(history) - 1, history[-1])
        if history[-1] <= target_scatter or len(history) > max_steps:
            break
        u = rho ** (GAMMA_ATOMIC - 1.0) / (GAMMA_ATOMIC - 1.0)
        F, _ = scheme.forces(geo, u, still)
        ell = geo.lengths
        dx = kappa * F / m[:, None] * (ell**2 / (GAMMA_ATOMIC * rho ** (GAMMA_ATOMIC - 1.0)))[:, None]
        norm = np.linalg.norm(dx, axis=1)
        dx *= np.minimum(1.0, 0.25 * ell / np.maximum(norm, 1e-300))[:, None]
        x = wrap(x + dx, boxv)
    log.info("glass: %d points in %dD, DTFE density scatter %.4f after %d steps", n, dim, history[-1], len(history) - 1)
    snap = Snapshot.from_arrays(x, m, box=boxv, density=rho, gamma=GAMMA_ATOMIC,
                                attrs={"glass_scatter": history[-1], "glass_steps": len(history) - 1})
    return snap, np.array(history)


def glass_positions(n, dim, seed, glass_file=None):
    """Unit-box glass positions, read from glass_file if it exists, else relaxed (and saved there)."""
    if glass_file and os.path.exists(glass_file):
        snap = read_snapshot(glass_file)
        if snap.dim != dim or len(snap) != n or snap.box is None:
            raise ValueError(f"{glass_file}: holds a {snap.dim}D set of {len(snap)} particles, expected a "
                             f"periodic {dim}D glass of {n}")
        return snap.positions / snap.box
    snap, _ = make_glass(n, dim, seed=seed)
    if glass_file:
        write_snapshot(glass_file, snap)
    return snap.positions
