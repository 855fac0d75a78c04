"""Cost of the noise control (docs/noise.md): seconds per hydro step of the DTFE and VPH schemes with each
method on its own and combined, and of the SPH scheme, on the same particles in one run."""
import time

from ..integrator import Integrator
from ..schemes import SCHEMES
from ..units import GAMMA_ATOMIC
from .flows import random_flow
from .kinetic import compile_kinetic

#: The paper's DTFE scheme: every noise control off.
PAPER = {"conduction": 0.0, "flip_relaxation": 0.0, "residual_viscosity": 0.0, "balsara_switch": False}

#: The measured variants: (label, scheme, Hydro keys); the first is the reference of the relative costs.
VARIANTS = (
    ("DTFE, paper (no noise control)", "dtfe", PAPER),
    ("+ viscosity switch", "dtfe", {**PAPER, "viscosity_switch": True}),
    ("+ conduction 0.5", "dtfe", {**PAPER, "conduction": 0.5}),
    ("+ regularisation 0.1", "dtfe", {**PAPER, "regularisation": 0.1}),
    ("+ flip remap 1", "dtfe", {**PAPER, "flip_remap": 1.0}),
    ("+ flip relaxation 300 (Voronoi target, offset force 1)", "dtfe", {**PAPER, "flip_relaxation": 300.0}),
    ("+ residual viscosity 0.02", "dtfe", {**PAPER, "residual_viscosity": 0.02}),
    ("+ Balsara switch", "dtfe", {**PAPER, "balsara_switch": True}),
    ("flip relaxation 300 (Voronoi target, offset force 1) + conduction 0.5", "dtfe",
     {"residual_viscosity": 0.0, "balsara_switch": False}),
    ("DTFE default (the same + residual viscosity 0.02 + Balsara switch)", "dtfe", {}),
    ("DTFE default + regularisation 0.1", "dtfe", {"regularisation": 0.1}),
    ("DTFE default without the offset force", "dtfe", {"offset_force": 0.0}),
    ("VPH, no switch, no conduction", "vph", {"viscosity_switch": False, "conduction": 0.0}),
    ("VPH default (switch + conduction 0.5)", "vph", {}),
    ("SPH", "sph", {}),
)


def bench_noise(n, dim, steps=2, seed=0, gamma=GAMMA_ATOMIC):
    """Seconds per KDK step of every variant of :data:`VARIANTS` on the random flow of ``bench step``.

    Returns
    -------
    dict
        ``{"n", "dim", "steps", "rows": [{"method", "s/step", "relative to paper DTFE"}]}``.
    """
    if dim > 1:
        compile_kinetic()
    rows = []
    for label, name, keys in VARIANTS:
        warm, small = Integrator(SCHEMES[name](gamma, **keys)), random_flow(500, dim, seed + 1, gamma)
        for _ in range(3):  # compile every kernel, flips included, outside the timing
            warm.step(small, warm.timestep(small))
        integ = Integrator(SCHEMES[name](gamma, **keys))
        state = random_flow(n, dim, seed, gamma)
        integ.step(state, integ.timestep(state))  # the first step builds what later steps update
        t0 = time.perf_counter()
        for _ in range(steps):
            integ.step(state, integ.timestep(state))
        rows.append({"method": label, "s/step": round((time.perf_counter() - t0) / steps, 3)})
    base = rows[0]["s/step"]
    for r in rows:
        r["relative to paper DTFE"] = round(r["s/step"] / base, 2)
    return {"n": n, "dim": dim, "steps": steps, "rows": rows}
