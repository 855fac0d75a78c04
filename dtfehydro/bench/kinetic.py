"""Benchmark of the kinetic re-triangulation against rebuilding, at the moves of CFL-limited DTFE steps."""
import time

import numpy as np

from ..integrator import Integrator
from ..mesh.tessellator import Tessellator
from ..periodic import wrap
from ..schemes.dtfe import DTFEScheme
from ..units import GAMMA_ATOMIC
from .flows import random_flow, smooth_flow


def compile_kinetic():
    """Run every kernel of the kinetic updates once, outside the timings: moves of 3% of the spacing
    give flips and inverted tetrahedra to remove and re-insert (the 2D updates run the same kernels)."""
    rng = np.random.default_rng(1)
    x = rng.random((4000, 3))
    tessellate = Tessellator()
    for _ in range(3):
        tessellate(x, np.ones(3))
        x = wrap(x + 0.002 * rng.standard_normal(x.shape), 1.0)


def bench_kinetic(n, steps=5, seed=0, flow="smooth", gamma=GAMMA_ATOMIC, dim=3):
    """Kinetic update against rebuild of the periodic tessellation (D = ``dim``) at CFL-limited moves.

    The positions come from DTFE hydro steps (time step from the CFL condition) of random particles in a
    smooth Mach 1 flow (``flow="smooth"``) or with uncorrelated Mach 0.1 velocities (``"random"``, the
    flow of ``bench step``, the worst case: neighbours move independently). Each step's positions are then
    tessellated both ways and the results compared.
    """
    if flow not in ("smooth", "random"):
        raise ValueError(f"flow must be 'smooth' or 'random', got {flow!r}")
    state = smooth_flow(n, seed, gamma, dim=dim) if flow == "smooth" else random_flow(n, dim, seed, gamma)
    integ = Integrator(DTFEScheme(gamma, retriangulation="rebuild"))
    positions = [state.x.copy()]
    for _ in range(steps):
        integ.step(state, integ.timestep(state))
        positions.append(state.x.copy())
    compile_kinetic()
    kinetic, rebuild = Tessellator(), Tessellator(kinetic=False)
    kinetic(positions[0], state.box)
    rebuild(positions[0], state.box)
    spacing = n ** (-1.0 / dim)
    rows = []
    for prev, x in zip(positions[:-1], positions[1:]):
        t0 = time.perf_counter()
        tk = kinetic(x, state.box)
        t1 = time.perf_counter()
        tr = rebuild(x, state.box)
        t2 = time.perf_counter()
        d = x - prev
        d -= np.rint(d)
        moved = np.sqrt(np.sum(d**2, axis=1)) / spacing
        rows.append({"kinetic [s]": t1 - t0, "rebuild [s]": t2 - t1, "method": kinetic.last["method"],
                     "equal": bool(np.array_equal(tk.simplices, tr.simplices) and np.array_equal(tk.images, tr.images)),
                     "mean move [spacings]": float(moved.mean()), "max move [spacings]": float(moved.max()),
                     **{k: kinetic.last.get(k, 0) for k in ("flips", "inverted", "removed", "created")},
                     "simplices": len(tr.simplices)})
    tk, tr = (float(np.mean([r[k] for r in rows])) for k in ("kinetic [s]", "rebuild [s]"))
    return {"n": n, "dim": dim, "flow": flow, "steps": rows, "summary": {
        "kinetic update [s]": round(tk, 4), "rebuild [s]": round(tr, 4), "rebuild / kinetic": round(tr / tk, 2),
        "all equal to the rebuild": all(r["equal"] for r in rows),
        "kinetic updates / steps": f"{kinetic.counts['kinetic']}/{steps}",
        "simplices created per step [%]": round(100 * np.mean([r["created"] / r["simplices"] for r in rows]), 2),
        "mean move [spacings]": round(float(np.mean([r["mean move [spacings]"] for r in rows])), 4),
        "max move [spacings]": round(max(r["max move [spacings]"] for r in rows), 4)}}
