"""Benchmark of hydro steps: seconds per KDK step of the DTFE and SPH schemes on the same particles, split by
stage, the stages outside the schemes, and the peak memory of a DTFE step."""
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..cooling.thermal_update import integrate_internal_energy
from ..estimators.dtfe import contiguous_volumes
from ..integrator import Integrator
from ..io.snapshot import Snapshot, write_snapshot
from ..mesh.simplices import volume_gradients
from ..mesh.tessellation import delaunay
from ..schemes.dtfe import DTFEScheme
from ..schemes.sph import SPHScheme
from ..timing import StageTimer
from ..units import GAMMA_ATOMIC, UnitSystem, internal_energy_from_temperature, mass_density_from_nH
from .flows import random_flow
from .kinetic import compile_kinetic


class _TimedScheme:
    """A hydro scheme whose calls add up their wall time per stage (the integrator sees no difference)."""

    STAGES = {"geometry": "geometry", "forces": "forces", "internal_energy_rate": "energy equation",
              "signal_speed": "time step", "update_auxiliary": "switches", "topology_changed": "remap"}

    def __init__(self, scheme):
        self.scheme = scheme
        self.name = scheme.name
        self.timer = StageTimer()

    def geometry(self, x, m, box):
        return self.timer("geometry", self.scheme.geometry, x, m, box)

    def forces(self, geo, u, v, aux=None):
        return self.timer("forces", self.scheme.forces, geo, u, v, aux)

    def internal_energy_rate(self, geo, terms, v):
        return self.timer("internal_energy_rate", self.scheme.internal_energy_rate, geo, terms, v)

    def signal_speed(self, geo, u, v, aux=None):
        return self.timer("signal_speed", self.scheme.signal_speed, geo, u, v, aux)

    def auxiliary_fields(self):
        return self.scheme.auxiliary_fields()

    def update_auxiliary(self, geo, u, v, aux, dt_previous):
        return self.timer("update_auxiliary", self.scheme.update_auxiliary, geo, u, v, aux, dt_previous)

    def topology_changed(self, geo_old, geo_new, x_old, x_moved, m, u, aux=None):
        return self.timer("topology_changed", self.scheme.topology_changed, geo_old, geo_new, x_old, x_moved, m, u,
                          aux)


def _other_stages(state):
    """Stages outside the schemes, timed once on a step's particles: the DTFE geometry split into its
    parts, the radiative update (dm72 at ISM conditions, 0.1 Myr) and a snapshot write."""
    t = StageTimer()
    x, box = state.x, state.box
    tess = t("DTFE geometry: triangulation rebuilt from scratch", delaunay, x, box, check=False)
    vol, _ = t("DTFE geometry: volumes and gradients", volume_gradients, tess.vertex_coordinates(x))
    t("DTFE geometry: W_i", contiguous_volumes, tess, x, volumes=vol)
    units, n = UnitSystem(), len(x)
    rng = np.random.default_rng(1)
    rho = mass_density_from_nH(0.3 * np.exp(rng.standard_normal(n)), units=units)
    u = internal_energy_from_temperature(10 ** rng.uniform(2.0, 4.0, n), units=units)
    integrate_internal_energy(u[:100], rho[:100], 1e-4, units)  # compile
    t("thermal update (dm72, 0.1 Myr)", integrate_internal_energy, u, rho, 1e-4, units)
    snap = Snapshot(x, state.v, state.m, state.u, state.ids, box)
    with tempfile.TemporaryDirectory() as tmp:
        t("snapshot write (HDF5)", write_snapshot, os.path.join(tmp, "snap.hdf5"), snap)
    return t.stages


def bench_step(n, dim, steps=3, seed=0, gamma=GAMMA_ATOMIC):
    """Seconds per KDK step of the DTFE and SPH schemes on the same particles, split by scheme stage.

    Each step is one geometry (kinetic re-triangulation or neighbour search, with densities), two force
    and two energy-equation evaluations and one time-step estimate; a first step at the same size is not timed
    (it holds the process's first touch of the memory it needs at that size).
    The DTFE geometry's parts (with a triangulation rebuilt from scratch), a radiative update and a
    snapshot write are timed once on the same particles.
    """
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    schemes = (DTFEScheme(gamma), SPHScheme(gamma))
    if dim > 1:
        compile_kinetic()
    for scheme in schemes:  # compile the numba kernels outside the timings
        warm = random_flow(500, dim, seed + 1, gamma)
        Integrator(scheme).step(warm, 1e-4)
    stages, summary = {}, {}
    for scheme in schemes:
        timed = _TimedScheme(scheme)
        integ = Integrator(timed)
        state = random_flow(n, dim, seed, gamma)
        integ.step(state, integ.timestep(state))  # untimed: the process's first touch of its memory at this size
        timed.timer = StageTimer()
        t0 = time.perf_counter()
        for _ in range(steps):
            geo = integ.step(state, integ.timestep(state))
        wall = (time.perf_counter() - t0) / steps
        label = scheme.name.upper()
        stages.update({f"{label} {text}": timed.timer.stages.get(stage, 0.0) / steps for stage, text in timed.STAGES.items()})
        summary[f"{label} [s/step]"] = round(wall, 3)
        summary[f"{label} {'simplices' if scheme.name == 'dtfe' else 'pairs'}"] = int(geo.n_elements)
    summary["DTFE/SPH time per step"] = round(summary["DTFE [s/step]"] / summary["SPH [s/step]"], 2)
    if dim >= 2:
        stages.update(_other_stages(state))
    return {"n": n, "dim": dim, "steps": steps, "stages": stages, "summary": summary}


_MEMORY_PROBE = """
import json, sys
from dtfehydro.bench.flows import random_flow
from dtfehydro.integrator import Integrator
from dtfehydro.schemes.dtfe import DTFEScheme
from dtfehydro.units import GAMMA_ATOMIC

def kib(field):
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith(field))

n, dim = int(sys.argv[1]), int(sys.argv[2])
integ = Integrator(DTFEScheme(GAMMA_ATOMIC))
integ.step(random_flow(500, dim, 1), 1e-4)  # compile / load the numba kernels
base = kib("VmRSS:")
state = random_flow(n, dim, 0)
integ.geometry(state)
with open("/proc/self/clear_refs", "w") as fh:  # reset the peak-RSS mark (Linux)
    fh.write("5")
before = kib("VmRSS:")
integ.step(state, integ.timestep(state))
print(json.dumps({"base_kib": base, "before_kib": before, "peak_kib": kib("VmHWM:")}))
"""


def peak_memory(n, dim):
    """Resident memory of one DTFE step per particle, measured in a fresh interpreter (Linux /proc):
    what the state and the geometry hold between steps, and the peak during the step above that."""
    if not os.path.exists("/proc/self/clear_refs"):
        return {"peak memory": "not measurable here (needs Linux /proc)"}
    out = subprocess.run([sys.executable, "-c", _MEMORY_PROBE, str(n), str(dim)], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"the memory probe failed (exit {out.returncode}):\n{out.stderr[-3000:]}")
    r = json.loads(out.stdout.strip().splitlines()[-1])
    return {"peak RSS during the step [MiB]": round(r["peak_kib"] / 1024, 1),
            "state + geometry held between steps [bytes/particle]": round(1024 * (r["before_kib"] - r["base_kib"]) / n),
            "step peak above that [bytes/particle]": round(1024 * (r["peak_kib"] - r["before_kib"]) / n),
            "peak above the empty process [bytes/particle]": round(1024 * (r["peak_kib"] - r["base_kib"]) / n)}
