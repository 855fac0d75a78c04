"""Errors of a Gresho-Chan vortex run against its stationary exact solution (docs/multid.md §2).

The error measure is AREPO's (examples/gresho_2d/check.py): the volume-weighted L1 of the azimuthal velocity
over all particles, L1 = sum_i V_i |v_phi,i - v_phi(r_i)| / sum_i V_i with V_i = m_i / rho_i, measured about
the vortex centre carried by the bulk flow and with the bulk velocity removed. AREPO's pass threshold,
0.03 (N_1D / 40)^-1.4 with N_1D = N^(1/D) of a 2D run, is empirical and set for its moving-mesh code.
"""
import numpy as np

from ..ics.gresho import azimuthal_velocity, offsets

#: Radial bins of the profile figures, and the radii at which the figures draw the exact v_phi.
PROFILE_EDGES = np.linspace(0.0, 0.5, 26)
FINE_R = np.linspace(0.0, 0.5, 501)


def measured_vphi(x, v, t, bulk, box):
    """(v_phi, r) of every particle about the moving centre, the bulk velocity removed."""
    d = offsets(x, t, bulk, box)
    r = np.hypot(d[:, 0], d[:, 1])
    vx = v[:, 0] - bulk
    with np.errstate(invalid="ignore", divide="ignore"):
        vphi = np.where(r > 0.0, (d[:, 0] * v[:, 1] - d[:, 1] * vx) / r, 0.0)
    return vphi, r


def threshold(n_1d):
    """AREPO's empirical pass threshold 0.03 (N_1D / 40)^-1.4."""
    return 0.03 * (n_1d / 40.0) ** -1.4


def gresho_errors(snap):
    """L1 errors of one snapshot: the volume-weighted L1(v_phi) (AREPO), the per-particle mean, and the
    radial profile (bin centres, mean v_phi, exact) for the figure."""
    bulk = float(snap.attrs.get("bulk_velocity", 0.0))
    vphi, r = measured_vphi(snap.positions, snap.velocities, snap.time, bulk, snap.box)
    err = np.abs(vphi - azimuthal_velocity(r))
    volumes = snap.masses / snap.density
    idx = np.digitize(r, PROFILE_EDGES) - 1
    ok = idx < len(PROFILE_EDGES) - 1
    counts = np.bincount(idx[ok], minlength=len(PROFILE_EDGES) - 1)
    mean = np.bincount(idx[ok], weights=vphi[ok], minlength=len(counts)) / np.maximum(counts, 1)
    centres = 0.5 * (PROFILE_EDGES[1:] + PROFILE_EDGES[:-1])
    n_1d = len(snap.masses) ** (1.0 / 2.0) if snap.dim == 2 else None
    return {"time": snap.time, "l1_vphi": float(np.sum(volumes * err) / np.sum(volumes)),
            "l1_vphi_particles": float(np.mean(err)), "n_1d": n_1d,
            "arepo_threshold": None if n_1d is None else threshold(n_1d),
            "density_scatter": float(np.std(snap.density) / np.mean(snap.density)),
            "profile": {"r": centres, "vphi": mean, "exact": azimuthal_velocity(centres),
                        "exact_curve": (FINE_R, azimuthal_velocity(FINE_R))},
            "scatter": (r, vphi)}
