"""The driver of a run: steps the integrator to time_end and writes snapshots, logs and checkpoints.

A run directory holds ``used_parameters.yml``, ``run.log``, ``timesteps.txt`` (one line per step),
``statistics.txt`` (mass, momentum, kinetic/internal/total and radiated/injected energy), the snapshots
``<subdir>/<basename>_NNNN.hdf5`` and the checkpoints ``restart/checkpoint_SSSSSS.hdf5`` (written every
``Restarts:delta_time`` of simulation time, every ``Restarts:delta_hours`` of wall clock, at the end,
on SIGINT/SIGTERM and when a run fails; docs/snapshots.md §4-5). A restarted run is bitwise identical to
an uninterrupted one.
"""
import logging
import os
import signal
import sys
import time

import numba
import numpy as np
from tqdm import tqdm

from ..config import dump_config
from ..cooling.conduction import make_conduction
from ..cooling.factory import make_thermal
from ..integrator import Integrator, TimeStepError, conserved
from ..io import checkpoint as ckpt
from ..io.snapshot import Snapshot, write_snapshot
from ..io.statistics import RunLogs
from ..schemes import make_scheme
from ..threads import numba_threads, run_threads
from ..units import UnitSystem, temperature_from_internal_energy
from .initial import checkpoint_config, initial_snapshot, run_dir_of, start_info, state_of
from .schedule import Schedule, step_towards

log = logging.getLogger("dtfehydro")


class Interrupted(RuntimeError):
    """The run was stopped by a signal after writing a checkpoint."""

    def __init__(self, message, signum):
        super().__init__(message)
        self.signum = signum


class Simulation:
    """One run: integrator, scheme, outputs. ``run()`` advances to time_end.

    Parameters
    ----------
    cfg : dict
        The resolved config (:func:`dtfehydro.config.load_config`).
    output_dir : str, optional
        The run directory (default ``runs/<run_name>``).
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal).
    checkpoint : tuple, optional
        A (Snapshot, info) pair from :func:`dtfehydro.io.checkpoint.read_checkpoint`, to continue a run
        instead of starting from the initial conditions.
    """

    def __init__(self, cfg, output_dir=None, progress=None, checkpoint=None):
        self.cfg = cfg
        self.run_name = cfg["MetaData"]["run_name"]
        self.dir = output_dir or os.path.join("runs", self.run_name)
        self.progress = sys.stderr.isatty() if progress is None else progress
        ti = cfg["TimeIntegration"]
        self.time_end = ti["time_end"]
        self.scheme = make_scheme(cfg["Hydro"])
        self.units = UnitSystem.from_config(cfg["InternalUnitSystem"])
        self.gamma = cfg["Hydro"]["adiabatic_index"]
        self.integrator = Integrator(self.scheme, ti["CFL_condition"], ti["dt_min"], ti["dt_max"],
                                     thermal=make_thermal(cfg["Cooling"], self.gamma, self.units),
                                     conduction=make_conduction(cfg["Conduction"], self.gamma,
                                                                cfg["Cooling"]["mean_molecular_weight"], self.units))
        self.restarts = cfg["Restarts"]
        self.restart_dir = os.path.normpath(os.path.join(self.dir, self.restarts["subdir"]))
        snap, info = (initial_snapshot(cfg), start_info(cfg)) if checkpoint is None else checkpoint
        self.attrs = {k: v for k, v in snap.attrs.items() if isinstance(v, (int, float, str)) and k != "step"}
        self.state = state_of(snap, info)
        self.restarted = checkpoint is not None
        self._start_auxiliary(snap, info)
        self.snap_dir = os.path.normpath(os.path.join(self.dir, cfg["Snapshots"]["subdir"]))
        self.n_outputs = int(info["n_outputs"])
        self.schedule = Schedule(cfg, self.state.t, info, self.restarted)
        self.snapshots = []
        self._signal = None

    @classmethod
    def from_checkpoint(cls, path, overrides=(), until=None, output_dir=None, progress=None):
        """Continue a run from a checkpoint file, optionally with config overrides or a later time_end."""
        snap, info = ckpt.read_checkpoint(path)
        cfg = checkpoint_config(path, info, overrides, until)
        output_dir = run_dir_of(path, cfg) if output_dir is None else output_dir
        return cls(cfg, output_dir=output_dir, progress=progress, checkpoint=(snap, info))

    def _start_auxiliary(self, snap, info):
        """The scheme's per-particle fields continue from a checkpoint (a new run starts them in the first step)."""
        n = len(self.state.m)
        for name, initial in self.scheme.auxiliary_fields().items():
            self.state.aux[name] = (np.array(snap.extra[name], dtype=np.float64) if self.restarted and name in snap.extra
                                    else np.full(n, float(initial)))
        self.state.dt_previous = float(info.get("dt_previous", 0.0))

    # ------------------------------------------------------------------ outputs
    def to_snapshot(self):
        """The current state as a Snapshot, with densities, pressures, smoothing lengths (and temperatures)."""
        st = self.state
        density, pressure, support = self.integrator.outputs(st)
        extra = {"Pressure": pressure, **st.aux}
        c = self.cfg["Cooling"]
        if c["model"] != "none":
            extra["Temperature"] = temperature_from_internal_energy(st.u, mu=c["mean_molecular_weight"],
                                                                    gamma=self.gamma, units=self.units)
        return Snapshot(st.x, st.v, st.m, st.u, st.ids, st.box, time=st.t, density=density, smoothing_length=support,
                        extra=extra, gamma=self.gamma, units=self.units,
                        attrs={**self.attrs, "scheme": self.scheme.name, "step": st.step})

    def write_output(self):
        """Write the next snapshot <subdir>/<basename>_NNNN.hdf5; returns its path."""
        name = f"{self.cfg['Snapshots']['basename']}_{self.n_outputs:04d}.hdf5"
        path = os.path.join(self.snap_dir, name)
        write_snapshot(path, self.to_snapshot())
        self.n_outputs += 1
        self.snapshots.append(path)
        log.info("wrote %s at t = %.6g (step %d)", path, self.state.t, self.state.step)
        return path

    def checkpoint_info(self, reason):
        """The /Checkpoint group of the current state (everything besides the particles to continue the run)."""
        st = self.state
        return {"step": st.step, "time": st.t, "n_outputs": self.n_outputs,
                "next_statistics_time": self.schedule.next_statistics, "radiated": st.radiated,
                "injected": st.injected, "next_checkpoint_time": self.schedule.next_checkpoint,
                "dt_previous": st.dt_previous, "reason": reason, "config": dump_config(self.cfg)}

    def write_checkpoint(self, reason):
        """Write restart/<basename>_<step>.hdf5 atomically and prune old checkpoints."""
        st = self.state
        path = os.path.join(self.restart_dir, f"{self.restarts['basename']}_{st.step:06d}.hdf5")
        ckpt.write_checkpoint(path, self.to_snapshot(), self.checkpoint_info(reason))
        ckpt.prune(self.restart_dir, self.restarts["keep"])
        log.info("checkpoint %s (%s) at t = %.6g, step %d", path, reason, st.t, st.step)
        return path

    def _write_statistics(self):
        self.logs.statistics(self.state.step, self.state.t, conserved(self.state))

    # ------------------------------------------------------------------ the run, step by step
    def _open_run_dir(self):
        """The run directory with used_parameters.yml, run.log (a log handler) and the per-step logs."""
        os.makedirs(self.snap_dir, exist_ok=True)
        with open(os.path.join(self.dir, "used_parameters.yml"), "w") as fh:
            fh.write(dump_config(self.cfg))
        handler = logging.FileHandler(os.path.join(self.dir, "run.log"), mode="a" if self.restarted else "w")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        log.addHandler(handler)
        self._handler = handler
        log.setLevel(logging.INFO)
        self.logs = RunLogs(self.dir, self.state.x.shape[1], self.state.step if self.restarted else None)

    def _start_outputs(self):
        """A new run's first statistics line and, when time_first is the start time, its first snapshot."""
        if self.restarted:
            return
        self._write_statistics()
        if self.schedule.output_now(self.state.t):
            self.schedule.outputs.pop(0)
            self.write_output()

    def _advance(self, wall0):
        """One step towards the next snapshot time, with its log lines and the snapshot if it lands there."""
        st = self.state
        target = self.schedule.outputs[0]
        dt, land = step_towards(self.integrator.timestep(st), target - st.t)
        geo = self.integrator.step(st, dt, t_new=target if land else None)
        self.logs.step(st.step, st.t, dt, geo.n_elements, time.perf_counter() - wall0)
        if self.schedule.statistics_due(st.t):
            self._write_statistics()
            self.schedule.statistics_written(st.t)
        if land:
            self.schedule.outputs.pop(0)
            self.write_output()
        return dt

    def _hours_since(self, wall):
        """Wall-clock hours since ``wall`` (perf_counter seconds)."""
        return (time.perf_counter() - wall) / 3600.0

    def _scheduled_checkpoint(self, wall_ckpt):
        """Checkpoint when the simulation time or the wall clock says so; returns the wall time of the last one."""
        hours = self._hours_since(wall_ckpt)
        if self.restarts["enable"] and (self.state.t >= self.schedule.next_checkpoint
                                        or hours >= self.restarts["delta_hours"]):
            self.schedule.checkpoint_written(self.state.t)
            self.write_checkpoint("scheduled")
            return time.perf_counter()
        return wall_ckpt

    def _stop_if_signalled(self):
        """After SIGINT/SIGTERM: write a checkpoint (if enabled) and raise Interrupted."""
        if self._signal is None:
            return
        st = self.state
        name = signal.Signals(self._signal).name
        if not self.restarts["enable"]:
            raise Interrupted(f"stopped by {name} at t = {st.t:.6g} (step {st.step}); checkpoints are "
                              f"disabled (Restarts:enable)", self._signal)
        path = self.write_checkpoint(name)
        raise Interrupted(f"stopped by {name} at t = {st.t:.6g} (step {st.step}); checkpoint {path}; "
                          f"continue with: dtfehydro restart {path}", self._signal)

    def _on_signal(self, signum, frame):
        self._signal = signum

    def _progress_bar(self):
        return tqdm(total=self.time_end - self.state.t, disable=not self.progress, leave=True, dynamic_ncols=True,
                    bar_format="{l_bar}{bar}| [{elapsed}<{remaining}] {postfix}")

    def _show_progress(self, bar, dt, t_before, wall0):
        if not bar.disable:
            rate = self.state.step / max(time.perf_counter() - wall0, 1e-9)
            bar.set_postfix_str(f"t={self.state.t:.4g} dt={dt:.2e} {rate:.1f} steps/s", refresh=False)
            bar.update(self.state.t - t_before)

    def _close(self, handlers, bar, wall0):
        """Restore the signal handlers and close the progress bar, the logs and run.log."""
        for s, h in handlers.items():
            signal.signal(s, h)
        bar.close()
        self.logs.close()
        log.info("stopped after step %d at t = %.6g, %.2f s wall clock", self.state.step, self.state.t,
                 time.perf_counter() - wall0)
        log.removeHandler(self._handler)
        self._handler.close()

    def run(self):
        """Advance to time_end writing outputs and checkpoints; returns the list of snapshot paths."""
        self._open_run_dir()
        st = self.state
        log.info("%s %s: %d particles, %dD, scheme %s, t = %g -> %g", "restart" if self.restarted else "run",
                 self.run_name, len(st.m), st.x.shape[1], self.scheme.name, st.t, self.time_end)
        with numba_threads(run_threads(len(st.m), numba.get_num_threads())) as available:
            log.info("numba threads: %d of %d", numba.get_num_threads(), available)
            return self._advance_to_end()

    def _advance_to_end(self):
        """The steps of :meth:`run`, with their outputs, checkpoints, signals and progress bar."""
        st = self.state
        wall0 = wall_ckpt = time.perf_counter()
        handlers = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        bar = self._progress_bar()
        try:
            self._start_outputs()
            while self.schedule.outputs:
                t_before = st.t
                dt = self._advance(wall0)
                wall_ckpt = self._scheduled_checkpoint(wall_ckpt)
                self._stop_if_signalled()
                self._show_progress(bar, dt, t_before, wall0)
            if self.restarts["enable"] and self.restarts["onexit"]:
                self.write_checkpoint("end of run")
        except (TimeStepError, FloatingPointError, ValueError) as exc:
            path = self.write_checkpoint(f"failed: {exc}")
            log.info("run failed: %s; wrote %s", exc, path)  # the caller reports the error
            raise RuntimeError(f"{exc}; state written to {path}") from None
        finally:
            self._close(handlers, bar, wall0)
        return self.snapshots
