"""Kick-drift-kick leapfrog with a global adaptive time step, for any hydro scheme.

A scheme (:class:`~dtfehydro.schemes.base.HydroScheme`) provides ``geometry(x, m, box)`` (re-triangulation
or neighbour search, densities, lengths), ``forces(geo, u, v, aux) -> (F, terms)``,
``internal_energy_rate(geo, terms, v) -> m du/dt`` (adiabatic, viscous, conductive) and
``signal_speed(geo, u, v)``, and two hooks: ``update_auxiliary`` evolves the scheme's per-particle fields
(viscosity and conduction switches, kept in ``State.aux``) once at the start of each step, and
``topology_changed`` may remap u where the tessellation changed during the drift. The integrator never
looks inside them.

Each half kick updates v with F and then u with the energy equation evaluated at the time-centred velocity
(v_old + v_new)/2 (the "compatible" energy update of Caramana et al. 1998; docs/integration.md). For the
DTFE and SPH schemes, whose pair terms are antisymmetric, the kinetic energy gained in a kick then equals the
internal energy lost to round-off, and the drift changes neither: total energy is conserved to
round-off in every step, also across re-triangulations. Discretisation error goes into the entropy.

Radiative cooling and heating (``thermal``) are operator-split around the hydro step (Strang): half a
step at fixed density before the first kick and half after the second. The radiated and injected
energies are accumulated in the state, so E_total + radiated - injected stays constant. Thermal
conduction (``conduction``) is split the same way, each half step before the cooling, in its own
explicit sub-steps; it conserves the internal energy exactly (docs/cooling.md §12).
"""
from dataclasses import dataclass, field

import numpy as np

from .parallel.reductions import index_sum
from .periodic import wrap


class TimeStepError(RuntimeError):
    """The time step fell below dt_min."""


@dataclass
class State:
    """Particle state at the start of a step (everything needed to continue the run)."""

    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    u: np.ndarray
    ids: np.ndarray
    box: np.ndarray | None
    t: float = 0.0
    step: int = 0
    radiated: float = 0.0   # energy radiated so far (code units)
    injected: float = 0.0   # energy injected by heating (and the temperature floor) so far
    aux: dict = field(default_factory=dict)  # per-particle fields the scheme evolves (its switches)
    dt_previous: float = 0.0  # the last step's dt (0 before the first step)


def conserved(state):
    """Mass, momentum (D,), kinetic, internal and total energy."""
    m = state.m
    ekin = 0.5 * float(np.sum(m[:, None] * state.v**2))
    eint = float(np.sum(m * state.u))
    return {"mass": float(m.sum()), "momentum": (m[:, None] * state.v).sum(axis=0),
            "kinetic": ekin, "internal": eint, "total": ekin + eint,
            "radiated": state.radiated, "injected": state.injected}


def _same(key, other):
    """Cache keys (state, step, t) equal: the same state object at the same step and time."""
    return key is not None and key[0] is other[0] and key[1:] == other[1:]


class Integrator:
    """KDK leapfrog driving one hydro scheme; the geometry at the current positions is cached.

    Parameters
    ----------
    scheme : HydroScheme
        The hydro scheme (:mod:`dtfehydro.schemes`).
    cfl : float
        Courant factor of the time step.
    dt_min, dt_max : float
        A step below dt_min raises :class:`TimeStepError`; steps are at most dt_max.
    thermal : callable, optional
        ``thermal(u, rho, dt) -> (u_new, radiated, injected)`` (specific energies), the radiative source
        terms at fixed density (:func:`dtfehydro.cooling.factory.make_thermal`); None for adiabatic runs.
    conduction : ThermalConduction, optional
        Thermal conduction (:func:`dtfehydro.cooling.conduction.make_conduction`); None for none.
    particle_sum : callable, optional
        The sum over all particles of a per-particle array of the state (the radiated and injected energies);
        default :func:`~dtfehydro.parallel.reductions.index_sum` (in particle order). A rank of a distributed
        run, whose state also holds halo copies, sums its own particles across the ranks in the same order.
    """

    def __init__(self, scheme, cfl=0.3, dt_min=1e-12, dt_max=np.inf, thermal=None, conduction=None,
                 particle_sum=None):
        self.scheme = scheme
        self.particle_sum = particle_sum or index_sum
        self.thermal = thermal
        self.conduction = conduction
        self.cfl = float(cfl)
        self.dt_min = float(dt_min)
        self.dt_max = float(dt_max)
        self._geo = None
        # what the cached geometry and auxiliary fields belong to: the state object itself (held, and compared by
        # identity, so a new state cannot pass for an old one that happened to have the same id) and its (step, t)
        self._geo_key = None
        self._aux_key = None

    def geometry(self, state):
        key = (state, state.step, state.t)
        if self._geo is None or not _same(self._geo_key, key):
            self._geo = self.scheme.geometry(state.x, state.m, state.box)
            self._geo_key = key
        return self._geo

    def outputs(self, state):
        """(density, pressure, support radius H) of every particle at the state's positions, for snapshots."""
        geo = self.geometry(state)
        return geo.density, self.scheme.pressure(geo, state.u), self.scheme.support_radius(geo, state.m)

    def prepare(self, state):
        """The geometry at the state's positions and the scheme's per-particle fields evolved to the state's
        time, once per step (before the time step is chosen, so the signal speeds see the current switches)."""
        geo = self.geometry(state)
        if not _same(self._aux_key, (state, state.step, state.t)):
            for name, initial in self.scheme.auxiliary_fields().items():  # fields a new state does not hold yet
                if name not in state.aux:
                    state.aux[name] = np.full(len(state.m), float(initial))
            self.scheme.update_auxiliary(geo, state.u, state.v, state.aux, state.dt_previous)
            self._aux_key = (state, state.step, state.t)
        return geo

    def timestep(self, state):
        """CFL condition dt = C min_i l_i / v_sig,i, limited by dt_max."""
        geo = self.prepare(state)
        vsig = self.scheme.signal_speed(geo, state.u, state.v, state.aux)
        with np.errstate(divide="ignore"):
            dt = self.cfl * float(np.min(geo.lengths / vsig))
        return min(dt, self.dt_max)

    def _kick(self, geo, u, v, m, half_dt, v_visc, aux):
        """Half kick: v and u over half_dt (viscosity from the velocities v_visc), with the forces."""
        F, terms = self.scheme.forces(geo, u, v_visc, aux)
        v_new = v + F * (half_dt / m)[:, None]
        du = self.scheme.internal_energy_rate(geo, terms, 0.5 * (v + v_new)) * (half_dt / m)
        return v_new, u + du, F

    def _cool(self, state, geo, half_dt):
        """Thermal conduction, then the radiative source terms, over half_dt at fixed density (the radiated and
        injected energies accumulated in the state)."""
        if self.conduction is not None:
            state.u = self.conduction.apply(self.scheme, geo, state.m, state.u, half_dt)
        if self.thermal is None:
            return
        state.u, radiated, injected = self.thermal(state.u, geo.density, half_dt)
        state.radiated += self.particle_sum(state.m * radiated)
        state.injected += self.particle_sum(state.m * injected)

    def step(self, state, dt, t_new=None):
        """Advance the state by dt in place (kick, drift, re-triangulate, kick).

        ``t_new`` sets the new time exactly (landing on an output time) instead of t + dt.
        """
        if not dt >= self.dt_min:
            raise TimeStepError(f"time step {dt:.3e} fell below dt_min = {self.dt_min:.3e} at t = {state.t:.6g}")
        half_dt = 0.5 * dt
        m = state.m
        geo = self.prepare(state)
        self._cool(state, geo, half_dt)
        v1, u1, F = self._kick(geo, state.u, state.v, m, half_dt, state.v, state.aux)
        moved = state.x + v1 * dt
        x = moved if state.box is None else wrap(moved, state.box)
        geo2 = self.scheme.geometry(x, m, state.box)
        u1 = self.scheme.topology_changed(geo, geo2, state.x, moved, m, u1, state.aux)
        v_pred = v1 + F * (half_dt / m)[:, None]
        v2, u2, _ = self._kick(geo2, u1, v1, m, half_dt, v_pred, state.aux)
        state.x, state.v, state.u = x, v2, u2
        self._cool(state, geo2, half_dt)
        state.t = state.t + dt if t_new is None else float(t_new)
        state.dt_previous = float(dt)
        state.step += 1
        self._geo, self._geo_key = geo2, (state, state.step, state.t)
        bad = ~(np.isfinite(state.u).all() and np.isfinite(state.v).all())
        if bad:
            raise FloatingPointError(f"NaN or inf in the particle state after step {state.step} (t = {state.t:.6g})")
        return geo2
