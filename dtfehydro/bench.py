"""Benchmarks (``dtfehydro bench ...``): per-stage wall times, measured for the compared methods in one run."""
import time

import numpy as np
from scipy.spatial import Delaunay

from .dtfe import contiguous_volumes, dtfe_slice
from .geometry import simplex_volumes
from .integrator import Integrator, State
from .schemes.dtfe import DTFEScheme
from .schemes.sph import SPHScheme
from .sph import smoothing_lengths, sph_density
from .tessellation import _ghosts, delaunay


class _Timer:
    def __init__(self):
        self.stages = {}

    def __call__(self, name, fn, *args, **kw):
        t0 = time.perf_counter()
        out = fn(*args, **kw)
        self.stages[name] = time.perf_counter() - t0
        return out


def baseline_density(x, box, margin=0.15):
    """The plain-scipy pipeline: ghost copies within 15% of the box, scipy Delaunay, np.add.at."""
    n, d = x.shape
    pts, orig, _ = _ghosts(x, box, margin * box)
    tri = Delaunay(pts)
    simp = tri.simplices
    vol = simplex_volumes(pts[simp])
    inside = np.all((pts[simp] >= 0) & (pts[simp] < box), axis=2)  # count simplices at their real vertices
    W = np.zeros(n)
    np.add.at(W, orig[simp][inside], np.broadcast_to(vol[:, None], simp.shape)[inside])
    return (d + 1) / n / W


def bench_density(n, dim, seed=0, npix=256):
    """Time every stage of the DTFE and SPH density pipelines and the baseline at n random points."""
    rng = np.random.default_rng(seed)
    box = np.ones(dim)
    x = rng.random((n, dim))
    m = np.full(n, 1.0 / n)
    delaunay(rng.random((200, dim)), box)  # compile numba kernels outside the timings
    sph_density(rng.random((200, dim)), 1.0, box)
    t = _Timer()
    spacing = (1.0 / n) ** (1.0 / dim)
    t("ghosts", _ghosts, x, box, np.full(dim, 1.9 * spacing))
    tess = t("triangulation (ghosts + Qhull + verification)", delaunay, x, box)
    vol_w = t("volumes W_i", contiguous_volumes, tess, x)
    rho = t("densities", lambda: (dim + 1) * m / vol_w)
    if dim >= 2:
        t(f"slice interpolation {npix}x{npix}", dtfe_slice, x, m, box, npix=npix, tess=tess, density=rho)
    t("SPH neighbour search", smoothing_lengths, x, box)
    t("SPH density", sph_density, x, m, box)
    pipeline = sum(t.stages[k] for k in ("triangulation (ghosts + Qhull + verification)", "volumes W_i", "densities"))
    base = _Timer()
    rho_b = base("baseline (15% ghosts + scipy Delaunay + np.add.at)", baseline_density, x, box)
    agree = float(np.max(np.abs(rho_b / rho - 1.0)))
    stages = {**t.stages, **base.stages}
    return {"n": n, "dim": dim, "stages": stages, "summary": {
        "DTFE density pipeline [s]": round(pipeline, 3),
        "baseline [s]": round(base.stages["baseline (15% ghosts + scipy Delaunay + np.add.at)"], 3),
        "speed-up vs baseline": round(base.stages["baseline (15% ghosts + scipy Delaunay + np.add.at)"] / pipeline, 2),
        "ghost margin [mean spacings]": round(tess.margin / spacing, 3),
        "points triangulated (with ghosts)": int(len(tess.ext_points)),
        "max |rho/rho_baseline - 1|": agree}}


class _TimedScheme:
    """A hydro scheme whose calls add up their wall time per stage (the integrator sees no difference)."""

    STAGES = {"geometry": "geometry", "forces": "forces", "heating": "energy equation", "signal_speed": "time step"}

    def __init__(self, scheme):
        self.scheme = scheme
        self.name = scheme.name
        self.seconds = dict.fromkeys(self.STAGES, 0.0)

    def _timed(self, stage, *args):
        t0 = time.perf_counter()
        out = getattr(self.scheme, stage)(*args)
        self.seconds[stage] += time.perf_counter() - t0
        return out

    def geometry(self, x, m, box):
        return self._timed("geometry", x, m, box)

    def forces(self, geo, u, v):
        return self._timed("forces", geo, u, v)

    def heating(self, geo, work, v):
        return self._timed("heating", geo, work, v)

    def signal_speed(self, geo, u, v):
        return self._timed("signal_speed", geo, u, v)


def _random_flow(n, dim, seed, gamma):
    """Uniform random periodic particles at rho = u = 1 with a random Mach ~0.1 flow (the viscosity acts)."""
    rng = np.random.default_rng(seed)
    v = 0.1 * np.sqrt(gamma * (gamma - 1.0)) * rng.standard_normal((n, dim))
    return State(rng.random((n, dim)), v, np.full(n, 1.0 / n), np.ones(n), np.arange(n, dtype=np.uint64),
                 np.ones(dim))


def bench_step(n, dim, steps=3, seed=0, gamma=5.0 / 3.0):
    """Seconds per KDK step of the DTFE and SPH schemes on the same particles, split by scheme stage.

    Each step is one geometry (re-triangulation or neighbour search, with densities), two force and two
    energy-equation evaluations and one time-step estimate; the initial geometry is not timed.
    """
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    schemes = (DTFEScheme(gamma), SPHScheme(gamma))
    for scheme in schemes:  # compile the numba kernels outside the timings
        warm = _random_flow(500, dim, seed + 1, gamma)
        Integrator(scheme).step(warm, 1e-4)
    stages, summary = {}, {}
    for scheme in schemes:
        timed = _TimedScheme(scheme)
        integ = Integrator(timed)
        state = _random_flow(n, dim, seed, gamma)
        integ.geometry(state)
        timed.seconds = dict.fromkeys(timed.STAGES, 0.0)
        t0 = time.perf_counter()
        for _ in range(steps):
            geo = integ.step(state, integ.timestep(state))
        wall = (time.perf_counter() - t0) / steps
        label = scheme.name.upper()
        stages.update({f"{label} {text}": timed.seconds[stage] / steps for stage, text in timed.STAGES.items()})
        summary[f"{label} [s/step]"] = round(wall, 3)
        summary[f"{label} {'simplices' if scheme.name == 'dtfe' else 'pairs'}"] = int(geo.n_elements)
    summary["DTFE/SPH time per step"] = round(summary["DTFE [s/step]"] / summary["SPH [s/step]"], 2)
    return {"n": n, "dim": dim, "steps": steps, "stages": stages, "summary": summary}
