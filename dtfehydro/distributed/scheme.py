"""The serial hydro scheme and thermal conduction on a rank's held particles, with every per-particle result
refreshed on the halo copies from their owners.

The integrator (:class:`~dtfehydro.integrator.Integrator`, unchanged) drives this wrapper on the held
particles. A result of the scheme (forces, energy rates, signal speeds, the evolved auxiliary fields, the
densities of a geometry, u after a topology change) is exact for the rank's own particles, whose stencils
the held set covers; the halo copies then get their owners' values, so every array the integrator builds
from them (v, u and x after a kick or a drift) holds the serial bits for every held particle.
"""


class SharedScheme:
    """A :class:`~dtfehydro.schemes.base.HydroScheme` run on held particles (the module docstring); everything
    not overridden is the serial scheme's. ``held`` is the current held set (:mod:`~dtfehydro.distributed.held`)."""

    def __init__(self, scheme):
        self.scheme = scheme
        self.held = None

    def __getattr__(self, name):
        return getattr(self.scheme, name)

    def _refresh(self, *arrays):
        return self.held.copies.refresh(*arrays)

    def _refresh_fields(self, geo, aux):
        """The densities of ``geo`` and every auxiliary field, from their owners."""
        names = sorted(aux)
        out = self._refresh(geo.density, *(aux[name] for name in names))
        out = out if names else (out,)
        geo.density = out[0]
        aux.update(zip(names, out[1:]))

    def geometry(self, x, m, box):
        return self.held.geometry(x, m)

    def update_auxiliary(self, geo, u, v, aux, dt_previous):
        self.scheme.update_auxiliary(geo, u, v, aux, dt_previous)
        self._refresh_fields(geo, aux)

    def signal_speed(self, geo, u, v, aux=None):
        return self._refresh(self.scheme.signal_speed(geo, u, v, aux))

    def forces(self, geo, u, v, aux=None):
        F, terms = self.scheme.forces(geo, u, v, aux)
        return self._refresh(F), terms

    def internal_energy_rate(self, geo, terms, v):
        return self._refresh(self.scheme.internal_energy_rate(geo, terms, v))

    def topology_changed(self, geo_old, geo_new, x_old, x_moved, m, u, aux=None):
        u = self._refresh(self.scheme.topology_changed(geo_old, geo_new, x_old, x_moved, m, u, aux))
        self._refresh_fields(geo_new, aux if aux is not None else {})
        return u


class SharedConduction:
    """A :class:`~dtfehydro.cooling.conduction.ThermalConduction` run on held particles: the number of sub-steps
    from the minimum over every rank's own particles (the halo copies' partial pair sums are not theirs), the
    halo copies' energies refreshed from their owners after every sub-step."""

    def __init__(self, conduction, shared):
        self.conduction, self.shared = conduction, shared

    def apply(self, scheme, geo, m, u, dt):
        held = self.shared.held
        return self.conduction.apply(scheme, geo, m, u, dt, minimum=held.own_minimum, refresh=held.copies.refresh)
