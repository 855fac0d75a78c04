"""The radial profile of a blast snapshot against the Sedov-Taylor similarity solution
(:mod:`dtfehydro.ics.sedov_solution`; docs/multid.md §3)."""
import numpy as np

from ..ics.sedov_solution import sedov_profile, shock_radius


def _shell_mean(edges, t, E, rho0, gamma, dim, samples=16):
    """The exact density averaged over each radial shell (weight r^(D-1))."""
    f = (np.arange(samples) + 0.5) / samples
    r = edges[:-1, None] + (edges[1:] - edges[:-1])[:, None] * f[None, :]
    w = r ** (dim - 1)
    rho = sedov_profile(r.ravel(), t, E, rho0, gamma, dim).rho.reshape(r.shape)
    return np.sum(w * rho, axis=1) / np.sum(w, axis=1)


def sedov_errors(snap, bins=64, reach=1.3):
    """Radial density profile of a blast snapshot against the similarity solution (docs/multid.md §3).

    Particles are binned in r = |x - box/2| on ``bins`` shells out to ``reach`` R_exact. Returns the exact and
    measured shock radius (the outer half-maximum crossing of the binned density, between the peak and
    rho0), their relative difference, and the L1 of the shell-mean density against the exact shell means
    over r < 1.2 R_exact.
    """
    E, rho0, gamma, dim, t = float(snap.attrs["energy"]), float(snap.attrs["rho0"]), snap.gamma, snap.dim, snap.time
    R = float(shock_radius(t, E, rho0, gamma, dim))
    r = np.linalg.norm(snap.positions - 0.5 * snap.box, axis=1)
    edges = np.linspace(0.0, reach * R, bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    idx = np.digitize(r, edges) - 1
    ok = idx < bins
    counts = np.bincount(idx[ok], minlength=bins)
    mean = np.bincount(idx[ok], weights=snap.density[ok], minlength=bins) / np.maximum(counts, 1)
    exact = _shell_mean(edges, t, E, rho0, gamma, dim)
    use = (counts > 0) & (centres < 1.2 * R)
    peak = int(np.argmax(np.where(counts > 0, mean, -np.inf)))
    half = 0.5 * (mean[peak] + rho0)
    out = peak + int(np.argmax(mean[peak:] < half)) if np.any(mean[peak:] < half) else bins - 1
    a, b = out - 1, out
    R_meas = centres[a] + (half - mean[a]) * (centres[b] - centres[a]) / (mean[b] - mean[a]) if out > peak else centres[out]
    return {"time": t, "shock_radius_exact": R, "shock_radius": float(R_meas),
            "shock_radius_error": float(R_meas / R - 1.0),
            "l1_density_profile": float(np.mean(np.abs(mean[use] - exact[use]))),
            "peak_density": float(mean[peak]), "peak_density_exact": float((gamma + 1.0) / (gamma - 1.0) * rho0),
            "profile": {"r": centres, "density": mean, "exact": exact}, "scatter": (r, snap.density)}
