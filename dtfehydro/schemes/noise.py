"""The noise control of the tessellation schemes (DTFE, VPH), behind their ``Hydro`` keys (docs/noise.md):
the shock switch of the viscosity, artificial conduction across the Voronoi faces and the centroidal
regularisation term. Each part is off when its key is 0 or false; all of them conserve momentum and total
energy exactly."""
import numpy as np

from .conduction import conduction_rate, conduction_signal_speed, laplacian
from .faces import normal_velocities
from .regularisation import shape_energy_rate, shape_forces, shape_weights
from .switches import CONDUCTION_SWITCH, VISCOSITY_SWITCH, ConductionSwitch, ShockSwitch


class NoiseControl:
    """Switches, conduction and regularisation of one scheme.

    Parameters
    ----------
    viscosity_switch : bool
        Scale the viscosity by the shock switch (:class:`~dtfehydro.schemes.switches.ShockSwitch`).
    viscosity_switch_min, viscosity_switch_decay : float
        Its floor and decay rate.
    conduction : float
        Maximum conduction coefficient alpha_D (0: no conduction; :mod:`dtfehydro.schemes.conduction`).
    conduction_switch : bool
        Evolve alpha_D per particle (:class:`~dtfehydro.schemes.switches.ConductionSwitch`).
    regularisation : float
        kappa of the centroidal term (0: none; :mod:`dtfehydro.schemes.regularisation`).
    """

    def __init__(self, viscosity_switch=False, viscosity_switch_min=0.0, viscosity_switch_decay=0.1,
                 conduction=0.0, conduction_switch=True, regularisation=0.0):
        self.shock = ShockSwitch(viscosity_switch_min, viscosity_switch_decay) if viscosity_switch else None
        self.conduct = ConductionSwitch(conduction, conduction_switch) if conduction > 0.0 else None
        self.kappa = float(regularisation)

    @property
    def needs_faces(self):
        """Conduction and regularisation work on the Voronoi faces."""
        return self.conduct is not None or self.kappa > 0.0

    def fields(self):
        """The per-particle fields of the switches that are on."""
        out = {}
        for part in (self.shock, self.conduct):
            if part is not None:
                out.update(part.fields())
        return out

    def update(self, div, geo, faces, c, u, aux, dt_previous):
        """Evolve the switches from the velocity divergence ``div`` (N,) and the Laplacian of u."""
        if self.shock is not None:
            self.shock.update(aux, div, geo.lengths, c, dt_previous)
        if self.conduct is not None:
            self.conduct.update(aux, laplacian(faces, u), u, geo.lengths, c, dt_previous)

    def _field(self, aux, name, n):
        """A switch's field from ``aux``, or its initial value where the caller keeps none (a force evaluation
        outside an integrator)."""
        if aux and name in aux:
            return aux[name]
        return np.full(n, self.fields()[name])

    def viscosity_factors(self, aux, n):
        """The shock switch f_i, or ones without it."""
        return self._field(aux, VISCOSITY_SWITCH, n) if self.shock is not None else np.ones(n)

    def terms(self, geo, faces, u, P, v, aux, w=None):
        """(extra forces or None, conduction heating or None, ShapeTerms or None) of one force evaluation at
        velocities v; w: the faces' normal relative velocities if already known."""
        heating = shape = F = None
        if self.conduct is not None:
            if w is None:
                w = normal_velocities(faces.ends, faces.separation, faces.distance,
                                      np.ascontiguousarray(v, dtype=np.float64))
            heating = conduction_rate(faces, geo.density, P, u, self._field(aux, CONDUCTION_SWITCH, len(u)), w)
        if self.kappa > 0.0:
            F, shape = shape_forces(faces, shape_weights(self.kappa, P, faces.volumes, faces.tess.dim))
        return F, heating, shape

    def energy_rate(self, faces, terms, v, out):
        """Add the conduction heating and the regularisation's work to the scheme's m du/dt ``out``."""
        if terms.heating is not None:
            out = out + terms.heating
        if terms.shape is not None:
            out = out + shape_energy_rate(faces, terms.shape, v)
        return out

    def signal_speed(self, geo, faces, P, v, masses, vsig):
        """The scheme's signal speeds vsig, raised where the explicit conduction needs a shorter step."""
        if self.conduct is None:
            return vsig
        w = normal_velocities(faces.ends, faces.separation, faces.distance, np.ascontiguousarray(v, dtype=np.float64))
        return np.maximum(vsig, conduction_signal_speed(faces, geo.density, P, masses, self.conduct.maximum, w,
                                                        geo.lengths))
