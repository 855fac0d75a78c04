"""Running a simulation from a resolved config: outputs, statistics, logs and progress.

A run directory holds ``used_parameters.yml``, ``run.log``, ``timesteps.txt`` (one line per step),
``statistics.txt`` (mass, momentum, kinetic/internal/total energy), the snapshots
``<subdir>/<basename>_NNNN.hdf5`` and, if a run stops on an error, ``restart/checkpoint_failed.hdf5``.
"""
import logging
import os
import sys
import time

import numpy as np
from tqdm import tqdm

from .config import dump_config
from .ics.generators import GENERATORS
from .integrator import Integrator, State, TimeStepError, conserved
from .schemes.dtfe import DTFEScheme
from .snapshot import Snapshot, UnitSystem, read_snapshot, write_snapshot
from .validation import check_field, check_particles

log = logging.getLogger("dtfehydro")

NGB_EQUIVALENT = {1: 5, 2: 14, 3: 40}


def make_scheme(hydro):
    if hydro["scheme"] == "dtfe":
        return DTFEScheme(hydro["adiabatic_index"], hydro["viscosity_C1"], hydro["viscosity_C2"])
    raise ValueError(f"unknown hydro scheme '{hydro['scheme']}'")


def initial_snapshot(cfg):
    """The initial particles from a file or a generator, validated."""
    ic = cfg["InitialConditions"]
    gamma = cfg["Hydro"]["adiabatic_index"]
    if ic["generator"] is not None:
        snap = GENERATORS[ic["generator"]].build(ic["parameters"], gamma)
    else:
        snap = read_snapshot(ic["file_name"])
    x, m, box = check_particles(snap.positions, snap.masses, snap.box)
    u = check_field(snap.internal_energy, len(m), "internal energies")
    if np.any(u <= 0):
        bad = np.flatnonzero(u <= 0)
        raise ValueError(f"internal energies must be positive: {bad.size} particle(s) are not "
                         f"(first ids: {', '.join(map(str, snap.ids[bad[:5]]))})")
    check_field(snap.velocities, len(m), "velocities")
    return snap


def kernel_support(rho, m, dim, n_ngb=None):
    """Support radius H enclosing about n_ngb particles at density rho (written as SmoothingLength)."""
    n_ngb = NGB_EQUIVALENT[dim] if n_ngb is None else n_ngb
    vol = n_ngb * m / rho
    if dim == 3:
        return (3.0 * vol / (4.0 * np.pi)) ** (1.0 / 3.0)
    if dim == 2:
        return np.sqrt(vol / np.pi)
    return 0.5 * vol


class Simulation:
    """One run: integrator, scheme, outputs. ``run()`` advances to time_end."""

    def __init__(self, cfg, output_dir=None, progress=None):
        self.cfg = cfg
        self.run_name = cfg["MetaData"]["run_name"]
        self.dir = output_dir or os.path.join("runs", self.run_name)
        self.progress = sys.stderr.isatty() if progress is None else progress
        ti = cfg["TimeIntegration"]
        self.time_end = ti["time_end"]
        self.scheme = make_scheme(cfg["Hydro"])
        self.integrator = Integrator(self.scheme, ti["CFL_condition"], ti["dt_min"], ti["dt_max"])
        us = cfg["InternalUnitSystem"]
        self.units = UnitSystem(us["UnitLength_in_cgs"], us["UnitMass_in_cgs"], us["UnitVelocity_in_cgs"])
        snap = initial_snapshot(cfg)
        self.gamma = cfg["Hydro"]["adiabatic_index"]
        self.attrs = {k: v for k, v in snap.attrs.items() if isinstance(v, (int, float, str))}
        self.state = State(snap.positions.copy(), snap.velocities.copy(), snap.masses.copy(),
                           snap.internal_energy.copy(), snap.ids.copy(), snap.box, ti["time_begin"], 0)
        sn = cfg["Snapshots"]
        self.snap_dir = os.path.normpath(os.path.join(self.dir, sn["subdir"]))
        self.output_times = self._output_times(sn["time_first"], sn["delta_time"])
        self.snapshots = []
        self.stats_dt = cfg["Statistics"]["delta_time"]
        self._next_stats = ti["time_begin"]

    def _output_times(self, first, delta):
        t0 = self.state.t
        k = np.arange(int(np.floor((self.time_end - first) / delta + 1e-9)) + 1)
        times = first + k * delta
        times = [float(t) for t in times if t >= t0 - 1e-12 * max(1.0, abs(t0)) and t < self.time_end - 1e-12]
        return times + [self.time_end]

    # ------------------------------------------------------------------ outputs
    def _setup_dir(self):
        os.makedirs(self.snap_dir, exist_ok=True)
        with open(os.path.join(self.dir, "used_parameters.yml"), "w") as fh:
            fh.write(dump_config(self.cfg))
        handler = logging.FileHandler(os.path.join(self.dir, "run.log"), mode="w")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        log.addHandler(handler)
        self._handler = handler
        log.setLevel(logging.INFO)
        self._steps = open(os.path.join(self.dir, "timesteps.txt"), "w")
        self._steps.write("# step time dt n_elements(simplices or pairs) wall_clock_s\n")
        self._stats = open(os.path.join(self.dir, "statistics.txt"), "w")
        d = self.state.x.shape[1]
        mom = " ".join(f"momentum_{a}" for a in "xyz"[:d])
        self._stats.write(f"# step time mass {mom} kinetic_energy internal_energy total_energy\n")

    def _write_stats(self):
        c = conserved(self.state)
        mom = " ".join(f"{p:.17e}" for p in c["momentum"])
        self._stats.write(f"{self.state.step} {self.state.t:.17e} {c['mass']:.17e} {mom} "
                          f"{c['kinetic']:.17e} {c['internal']:.17e} {c['total']:.17e}\n")
        self._stats.flush()

    def to_snapshot(self):
        st = self.state
        geo = self.integrator.geometry(st)
        d = st.x.shape[1]
        rho = geo.density
        return Snapshot(st.x, st.v, st.m, st.u, st.ids, st.box, time=st.t, density=rho,
                        smoothing_length=kernel_support(rho, st.m, d),
                        extra={"Pressure": self.scheme.pressure(geo, st.u)}, gamma=self.gamma, units=self.units,
                        attrs={**self.attrs, "scheme": self.scheme.name, "step": st.step})

    def write_output(self):
        name = f"{self.cfg['Snapshots']['basename']}_{len(self.snapshots):04d}.hdf5"
        path = os.path.join(self.snap_dir, name)
        write_snapshot(path, self.to_snapshot())
        self.snapshots.append(path)
        log.info("wrote %s at t = %.6g (step %d)", path, self.state.t, self.state.step)
        return path

    def write_checkpoint(self, reason):
        path = os.path.join(self.dir, "restart", "checkpoint_failed.hdf5")
        write_snapshot(path, self.to_snapshot(), extra_groups={"Checkpoint": {
            "step": self.state.step, "time": self.state.t, "reason": reason, "config": dump_config(self.cfg)}})
        return path

    # ------------------------------------------------------------------ main loop
    def run(self):
        """Advance to time_end writing outputs; returns the list of snapshot paths."""
        self._setup_dir()
        st = self.state
        log.info("run %s: %d particles, %dD, scheme %s, t = %g -> %g", self.run_name, len(st.m), st.x.shape[1],
                 self.scheme.name, st.t, self.time_end)
        wall0 = time.perf_counter()
        bar = tqdm(total=self.time_end - st.t, disable=not self.progress, leave=True, dynamic_ncols=True,
                   bar_format="{l_bar}{bar}| [{elapsed}<{remaining}] {postfix}")
        try:
            self._write_stats()
            if abs(self.output_times[0] - st.t) <= 1e-12 * max(1.0, abs(st.t)):
                self.output_times.pop(0)
                self.write_output()
            while self.output_times:
                target = self.output_times[0]
                dt = self.integrator.timestep(st)
                remaining = target - st.t
                land = remaining <= dt * (1.0 + 1e-6)
                if land:
                    dt = remaining
                elif remaining < 2.0 * dt:
                    dt = 0.5 * remaining  # two equal steps instead of a sliver at the output time
                t_before = st.t
                geo = self.integrator.step(st, dt)
                if land:
                    st.t = target  # land exactly on output times
                    self.output_times.pop(0)
                self._steps.write(f"{st.step} {st.t:.17e} {dt:.17e} {geo.n_elements} "
                                  f"{time.perf_counter() - wall0:.3f}\n")
                self._steps.flush()
                if self.stats_dt == 0 or st.t >= self._next_stats - 1e-12:
                    self._write_stats()
                    self._next_stats = st.t + self.stats_dt
                if land:
                    self.write_output()
                if not bar.disable:
                    rate = st.step / max(time.perf_counter() - wall0, 1e-9)
                    bar.set_postfix_str(f"t={st.t:.4g} dt={dt:.2e} {rate:.1f} steps/s", refresh=False)
                    bar.update(st.t - t_before)
        except (TimeStepError, FloatingPointError, ValueError) as exc:
            path = self.write_checkpoint(str(exc))
            log.error("%s; wrote %s", exc, path)
            raise RuntimeError(f"{exc}; state written to {path}") from None
        finally:
            bar.close()
            self._steps.close()
            self._stats.close()
            log.info("finished after %d steps, %.2f s wall clock", st.step, time.perf_counter() - wall0)
            log.removeHandler(self._handler)
            self._handler.close()
        return self.snapshots
