"""Growth of the seeded Kelvin-Helmholtz mode against linear theory (docs/multid.md §4).

Linear theory of a vortex sheet (Chandrasekhar 1961, Hydrodynamic and Hydromagnetic Stability, §101): a mode
of wavenumber k grows as exp(sigma t), sigma = k |dv| sqrt(rho1 rho2) / (rho1 + rho2). The mode amplitude is
measured as in McNally, Lyra & Passy (2012, ApJS 201, 18) with particle volumes as weights:

    s = sum_i V_i v_y,i sin(k x_i) e_i,   c = sum_i V_i v_y,i cos(k x_i) e_i,   d = sum_i V_i e_i,
    e_i = exp(-k |y_i - y_I|) (y_I the nearer interface),   M = 2 sqrt(s^2 + c^2) / d.

The measured growth rate is the steepest least-squares slope of ln M over ``window`` consecutive
snapshots while M stays below ``linear_limit`` (the linear phase).
"""
import numpy as np

from ..ics.kelvin_helmholtz import STRIP, WAVENUMBER


def linear_growth_rate(k, dv, rho1, rho2):
    """sigma = k |dv| sqrt(rho1 rho2) / (rho1 + rho2)."""
    return k * abs(dv) * np.sqrt(rho1 * rho2) / (rho1 + rho2)


def mode_amplitude(x, v, volumes, k=WAVENUMBER, interfaces=STRIP):
    """McNally et al. (2012) amplitude M of the mode k (module docstring); periodic unit box in y."""
    y = x[:, 1]
    dist = np.min([np.minimum(np.abs(y - yi), 1.0 - np.abs(y - yi)) for yi in interfaces], axis=0)
    e = np.exp(-k * dist)
    s = np.sum(volumes * v[:, 1] * np.sin(k * x[:, 0]) * e)
    c = np.sum(volumes * v[:, 1] * np.cos(k * x[:, 0]) * e)
    return float(2.0 * np.hypot(s, c) / np.sum(volumes * e))


def growth_rate(times, amplitudes, window=4, linear_limit=0.3):
    """Steepest slope of ln M over ``window`` consecutive samples with M < linear_limit: (rate, (t0, t1))."""
    t = np.asarray(times, dtype=np.float64)
    lnm = np.log(np.asarray(amplitudes, dtype=np.float64))
    best = (np.nan, (np.nan, np.nan))
    for a in range(len(t) - window + 1):
        sl = slice(a, a + window)
        if np.exp(lnm[sl]).max() >= linear_limit:
            break
        rate = np.polyfit(t[sl], lnm[sl], 1)[0]
        if not np.isfinite(best[0]) or rate > best[0]:
            best = (float(rate), (float(t[a]), float(t[a + window - 1])))
    return best


def kh_history(snaps):
    """Amplitude of every snapshot, the measured and the linear growth rate, tau_KH."""
    first = snaps[0]
    sigma = linear_growth_rate(WAVENUMBER, float(first.attrs.get("shear", 1.0)),
                               float(first.attrs.get("rho_strip", 2.0)), float(first.attrs.get("rho_outer", 1.0)))
    times = [s.time for s in snaps]
    amps = [mode_amplitude(s.positions, s.velocities, s.masses / s.density) for s in snaps]
    rate, span = growth_rate(times, amps)
    return {"times": times, "amplitude": amps, "growth_rate": rate, "growth_window": span,
            "linear_rate": float(sigma), "rate_ratio": float(rate / sigma) if np.isfinite(rate) else None,
            "tau_kh": float(1.0 / sigma)}
