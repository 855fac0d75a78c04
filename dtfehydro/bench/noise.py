"""Cost of the noise control (docs/noise.md): seconds per hydro step of the DTFE and VPH schemes with each
method on its own and combined, and of the SPH scheme, on the same particles in one run."""
import time

from ..integrator import Integrator
from ..schemes import SCHEMES
from ..units import GAMMA_ATOMIC
from .flows import random_flow
from .kinetic import compile_kinetic

#: The measured variants: (label, scheme, Hydro keys).
VARIANTS = (
    ("DTFE", "dtfe", {}),
    ("DTFE + viscosity switch", "dtfe", {"viscosity_switch": True}),
    ("DTFE + conduction", "dtfe", {"conduction": 0.5}),
    ("DTFE + regularisation", "dtfe", {"regularisation": 0.1}),
    ("DTFE + flip remap", "dtfe", {"flip_remap": 1.0}),
    ("DTFE + flip relaxation", "dtfe", {"flip_relaxation": 3.0}),
    ("DTFE + conduction + regularisation", "dtfe", {"conduction": 0.5, "regularisation": 0.1}),
    ("VPH", "vph", {}),
    ("VPH + viscosity switch", "vph", {"viscosity_switch": True}),
    ("VPH + switch + conduction", "vph", {"viscosity_switch": True, "conduction": 0.5}),
    ("SPH", "sph", {}),
)


def bench_noise(n, dim, steps=2, seed=0, gamma=GAMMA_ATOMIC):
    """Seconds per KDK step of every variant of :data:`VARIANTS` on the random flow of ``bench step``.

    Returns
    -------
    dict
        ``{"n", "dim", "steps", "rows": [{"method", "s/step", "relative to DTFE"}]}``.
    """
    if dim == 3:
        compile_kinetic()
    rows = []
    for label, name, keys in VARIANTS:
        Integrator(SCHEMES[name](gamma, **keys)).step(random_flow(500, dim, seed + 1, gamma), 1e-4)  # compile
        integ = Integrator(SCHEMES[name](gamma, **keys))
        state = random_flow(n, dim, seed, gamma)
        integ.step(state, integ.timestep(state))  # the first step builds what later steps update
        t0 = time.perf_counter()
        for _ in range(steps):
            integ.step(state, integ.timestep(state))
        rows.append({"method": label, "s/step": round((time.perf_counter() - t0) / steps, 3)})
    base = rows[0]["s/step"]
    for r in rows:
        r["relative to DTFE"] = round(r["s/step"] / base, 2)
    return {"n": n, "dim": dim, "steps": steps, "rows": rows}
