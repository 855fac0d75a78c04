"""The KDK step of the particles of one rank among R, equal to the serial step (docs/parallel.md §8).

The rank's :class:`~dtfehydro.integrator.State` holds its own particles. Each step the serial
:class:`~dtfehydro.integrator.Integrator` advances a *local* state, the rank's held particles (own and
halo copies, sorted by id), through :class:`~dtfehydro.distributed.scheme.SharedScheme`; then the own
particles' new values go back to the rank's state. The global time step is the exact minimum over the
ranks and the integrator's sums are the serial code's ordered sums over every rank's particles
(:func:`~dtfehydro.parallel.reductions.ordered_sum`, in increasing id as the serial
:func:`~dtfehydro.parallel.reductions.index_sum`).

The held set is kept from step to step while it certifies the moved geometry (the step's second
geometry is the next step's first, as in the serial integrator); when it no longer does, the particles
migrate to the ranks owning their keys (cutting the key space anew if the load drifted: with
``cost="measured"`` a particle costs what its rank's steps took since the last migration, time in collectives
left out, per own particle; with ``"particles"`` each costs 1), a new halo is imported (with a wider drift
margin if the old one could not do a single step) and the step is redone from its start.
"""
import time

import numpy as np

from ..integrator import Integrator, State
from ..parallel.migration import distribute, rebalance
from ..parallel.tessellation import NotCertified
from .held import HeldSPH, HeldTessellation
from .scheme import SharedConduction, SharedScheme

#: Held sets of the schemes that run across ranks.
HELD = {"dtfe": HeldTessellation, "vph": HeldTessellation, "sph": HeldSPH}
#: First drift margin of a halo, in mean spacings (the 50k tube of configs/sod_3d.yaml on 2 ranks to t = 0.05:
#: DTFE 84, 64 and 67 s with 1, 2 and 3; SPH 49 and 53 s with 1 and 2; docs/parallel.md §9; VPH as DTFE).
_MARGIN = {"dtfe": 2.0, "vph": 2.0, "sph": 1.0}
_MAX_ATTEMPTS = 6    # halo rebuilds within one step


def halo_errors():
    """No warnings for the 0/0 of held particles outside every certified simplex (W = 0) before their owners'
    values replace them; the state's finite check still sees every value a step keeps."""
    return np.errstate(divide="ignore", invalid="ignore")


class StepResult:
    """What the driver reads of a step's geometry: the global number of simplices or pairs."""

    def __init__(self, n_elements):
        self.n_elements = n_elements


class DistributedIntegrator:
    """KDK leapfrog of the rank's own particles (module docstring); the methods of
    :class:`~dtfehydro.integrator.Integrator` that the driver uses, all collective.

    Parameters
    ----------
    scheme : HydroScheme
        The serial scheme (``dtfe``).
    comm : communicator
    cfl, dt_min, dt_max, thermal, conduction
        As for :class:`~dtfehydro.integrator.Integrator`.
    cost : {"measured", "particles"}
        The particle costs that cut the key space (module docstring).
    trigger : float
        Cut anew at a migration when the largest rank cost exceeds the mean by this fraction.
    """

    def __init__(self, scheme, comm, cfl=0.3, dt_min=1e-12, dt_max=np.inf, thermal=None, conduction=None,
                 cost="measured", trigger=0.1):
        problem = unsupported(scheme)
        comm.raise_together(problem)
        self.scheme, self.comm = scheme, comm
        self.shared = SharedScheme(scheme)
        shared_conduction = None if conduction is None else SharedConduction(conduction, self.shared)
        self.local = Integrator(self.shared, cfl, dt_min, dt_max, thermal=thermal, conduction=shared_conduction,
                                particle_sum=self._sum)
        self.dec = None
        self.margin = _MARGIN[scheme.name]
        self.cost, self.trigger = cost, trigger
        self._busy, self._steps = 0.0, 0  # this rank's seconds of work and the steps since the last migration
        self._local = None   # (state key, local State, held index of every own particle)
        self._fresh = False  # no step done yet on the current held set

    def _sum(self, values):
        return self.shared.held.particle_sum(values)

    @staticmethod
    def _key(state):
        return id(state), state.step, state.t

    def _migrate(self, state):
        """Send the own particles to the ranks owning their keys; the state then holds the new own particles."""
        parts = {"ids": state.ids.astype(np.int64), "positions": state.x, "velocities": state.v, "masses": state.m,
                 "u": state.u, **{"aux:" + k: a for k, a in state.aux.items()}}
        if self.dec is None:
            parts, self.dec = distribute(parts, state.box, self.comm)
        else:
            weights = None
            if self.cost == "measured" and self._steps:  # the same step count on every rank
                weights = np.full(len(state.ids), max(self._busy, 1e-9) / max(len(state.ids), 1))
            parts, self.dec, _ = rebalance(parts, state.box, self.dec, self.comm, weights, self.trigger)
        self._busy, self._steps = 0.0, 0
        state.ids = parts["ids"].astype(state.ids.dtype)
        state.x, state.v, state.m, state.u = parts["positions"], parts["velocities"], parts["masses"], parts["u"]
        state.aux = {k[4:]: a for k, a in parts.items() if k.startswith("aux:")}

    def _local_state(self, state):
        """The local state of the held particles for the rank's state (built anew after a migration)."""
        if self._local is not None and self._local[0] == self._key(state):
            return self._local[1]
        self._migrate(state)
        held = HELD[self.scheme.name](self.scheme, {"ids": state.ids.astype(np.int64), "positions": state.x},
                                      state.box, self.dec, self.comm, self.margin)
        self.shared.held = held
        where = np.searchsorted(held.ids, state.ids.astype(np.int64))

        def spread(a):  # own values at their held places, halo copies from their owners
            out = np.zeros((len(held.ids),) + a.shape[1:], dtype=a.dtype)
            out[where] = a
            return held.copies.refresh(out)

        local = State(held.positions, spread(state.v), spread(state.m), spread(state.u), held.ids, state.box,
                      state.t, state.step, state.radiated, state.injected,
                      {k: spread(a) for k, a in state.aux.items()}, state.dt_previous)
        self._local = (self._key(state), local, where)
        self._fresh = True
        return local

    def timestep(self, state):
        """The global CFL time step (the exact minimum over the ranks)."""
        with halo_errors():
            return float(self.comm.min(np.float64(self.local.timestep(self._local_state(state)))))

    def outputs(self, state):
        """(density, pressure, support radius) of the own particles, in the state's order."""
        with halo_errors():
            local = self._local_state(state)
            return tuple(a[self._local[2]] for a in self.local.outputs(local))

    def step(self, state, dt, t_new=None):
        """Advance the rank's state by dt (collective); returns the step's global number of simplices."""
        t0, waited = time.perf_counter(), self.comm.waited
        for _ in range(_MAX_ATTEMPTS):
            local = self._local_state(state)
            error = None
            try:
                with halo_errors():
                    self.local.step(local, dt, t_new)
            except NotCertified:  # a new halo; a wider one if this one could not do a single step
                self.margin += _MARGIN[self.scheme.name] if self._fresh else 0.0
                self._local = None
                continue
            except FloatingPointError as exc:
                error = exc
            self.comm.raise_together(error)
            break
        else:
            raise ValueError(f"the halo could not follow the particles in {_MAX_ATTEMPTS} attempts")
        where = self._local[2]
        state.x, state.v, state.u = local.x[where], local.v[where], local.u[where]
        state.aux = {k: a[where] for k, a in local.aux.items()}
        state.t, state.step, state.dt_previous = local.t, local.step, local.dt_previous
        state.radiated, state.injected = local.radiated, local.injected
        self._local = (self._key(state), local, where)
        self._fresh = False
        self._busy += time.perf_counter() - t0 - (self.comm.waited - waited)
        self._steps += 1
        return StepResult(self.shared.held.n_elements())


def unsupported(scheme):
    """The one-line reason why a run cannot go across ranks, or None."""
    if scheme.name not in HELD:
        return f"the {scheme.name} scheme does not run on more than one rank yet (use {' or '.join(HELD)})"
    return None
