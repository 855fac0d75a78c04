"""The interface between the integrator and a hydro scheme (docs/dtfe.md §4, docs/sph.md §4).

The integrator (:mod:`dtfehydro.integrator`) calls, per step, ``geometry`` at the new positions, ``forces``
and ``internal_energy_rate`` in each half kick and ``signal_speed`` for the time step; the driver also asks
for ``pressure`` and ``support_radius`` when it writes a snapshot. It never looks inside the geometry,
which only has to provide ``density`` (N,), ``lengths`` (N,), the per-particle length of the time-step
criterion, and ``n_elements``, the number of simplices or pairs (reported per step).

A scheme declares its config keys in ``parameters``; they appear flat in the ``Hydro`` section (accepted
whichever scheme runs) and are passed to the constructor under the same names.
"""
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from .eos import IdealGas


class ForceTerms(NamedTuple):
    """What :meth:`HydroScheme.forces` hands to :meth:`HydroScheme.internal_energy_rate`, so that the energy
    equation uses exactly the terms of the momentum equation (and the pair conserves energy)."""

    pressure: np.ndarray   #: pressure term per particle (DTFE, VPH: P_i; SPH: P_i / rho_i^2)
    viscosity: np.ndarray  #: artificial-viscosity term (DTFE: q_m per simplex; VPH: q per face; SPH: Pi_ij)
    heating: np.ndarray | None = None  #: velocity-independent m_i du_i/dt (artificial conduction), or None
    shape: object = None   #: the regularisation's frozen weights and faces (docs/noise.md §3), or None
    friction: object = None  #: the residual viscosity's per-piece frictions (docs/noise.md §7), or None
    offset: np.ndarray | None = None  #: the pressure forces on the volume offsets (docs/noise.md §9), or None


class HydroScheme(ABC):
    """A particle hydro scheme on an ideal gas.

    Parameters
    ----------
    gamma : float
        Adiabatic index of the gas.
    """

    #: Name in the config (``Hydro:scheme``) and in snapshots.
    name = ""
    #: The scheme's own ``Hydro`` config keys, ``{name: dtfehydro.parameters.Key}``.
    parameters = {}

    def __init__(self, gamma):
        self.eos = IdealGas(gamma)

    @classmethod
    def from_config(cls, hydro):
        """The scheme of a resolved ``Hydro`` config section (``adiabatic_index`` and its ``parameters``)."""
        return cls(hydro["adiabatic_index"], **{key: hydro[key] for key in cls.parameters})

    @property
    def gamma(self):
        """Adiabatic index."""
        return self.eos.gamma

    @abstractmethod
    def geometry(self, x, m, box):
        """Everything the scheme derives from the positions alone, once per step.

        Parameters
        ----------
        x : ndarray (N, D)
            Positions (inside ``box`` if periodic).
        m : ndarray (N,)
            Masses.
        box : ndarray (D,) or None
            Periodic box sides; None for an open set.

        Returns
        -------
        geometry
            An object with at least ``density`` (N,), ``lengths`` (N,) and ``n_elements``.
        """

    @abstractmethod
    def forces(self, geo, u, v, aux=None):
        """Forces m_i dv_i/dt on the particles.

        Parameters
        ----------
        geo : geometry
            From :meth:`geometry`.
        u : ndarray (N,)
            Specific internal energies.
        v : ndarray (N, D)
            Velocities for the viscosity.
        aux : dict, optional
            The per-particle fields of :meth:`auxiliary_fields` (``State.aux``); None or empty for none.

        Returns
        -------
        F : ndarray (N, D)
            The forces.
        terms : ForceTerms
            The pressure and viscosity terms, for :meth:`internal_energy_rate`.
        """

    @abstractmethod
    def internal_energy_rate(self, geo, terms, v):
        """Adiabatic (PdV) plus viscous heating m_i du_i/dt that matches the forces.

        Parameters
        ----------
        geo : geometry
            From :meth:`geometry`.
        terms : ForceTerms
            From :meth:`forces`.
        v : ndarray (N, D)
            Velocities at which the rate is evaluated (the integrator passes the kick-averaged ones).

        Returns
        -------
        ndarray (N,)
            m_i du_i/dt.
        """

    @abstractmethod
    def signal_speed(self, geo, u, v, aux=None):
        """Per-particle signal speed v_sig,i of the time-step criterion dt = C min_i l_i / v_sig,i.

        Parameters
        ----------
        geo : geometry
            From :meth:`geometry`.
        u : ndarray (N,)
            Specific internal energies.
        v : ndarray (N, D)
            Velocities.
        aux : dict, optional
            The per-particle fields of :meth:`auxiliary_fields` (a switched viscosity needs a shorter step only
            where it is on).

        Returns
        -------
        ndarray (N,)
            Signal speeds.
        """

    @abstractmethod
    def support_radius(self, geo, m):
        """The ``SmoothingLength`` written to snapshots: a kernel support radius H (docs/snapshots.md §3).

        Parameters
        ----------
        geo : geometry
            From :meth:`geometry`.
        m : ndarray (N,)
            Masses.

        Returns
        -------
        ndarray (N,)
            H per particle.
        """

    def conductances(self, geo):
        """The neighbour pairs of thermal conduction and their geometric conductances (docs/cooling.md §12):
        div(kappa grad T) becomes m_i du_i/dt = sum_j G_ij chi_ij (u_j - u_i) over these pairs.

        Parameters
        ----------
        geo : geometry
            From :meth:`geometry`.

        Returns
        -------
        i, j : ndarray (P,) int64
            Every pair once.
        G : ndarray (P,)
            G_ij.
        """
        raise NotImplementedError(f"the {self.name} scheme has no thermal conduction")

    def auxiliary_fields(self):
        """Per-particle fields the scheme evolves from step to step, ``{snapshot dataset name: initial value}``
        (written to snapshots and checkpoints, so restarts continue them exactly). None by default.

        Returns
        -------
        dict
        """
        return {}

    def update_auxiliary(self, geo, u, v, aux, dt_previous):
        """Evolve the fields of :meth:`auxiliary_fields` in place, once at the start of every step.

        Parameters
        ----------
        geo : geometry
            From :meth:`geometry` at the step's start.
        u : ndarray (N,)
            Specific internal energies.
        v : ndarray (N, D)
            Velocities.
        aux : dict
            The fields, updated in place.
        dt_previous : float
            The previous step's dt (0 before the first step).
        """

    def topology_changed(self, geo_old, geo_new, x_old, x_moved, m, u, aux=None):
        """u after the drift from ``x_old`` (geometry ``geo_old``) to ``x_moved`` (unwrapped; ``geo_new`` at the
        wrapped positions): a scheme whose volumes jump when its tessellation changes may remap u there.
        Unchanged by default.

        Returns
        -------
        ndarray (N,)
            The specific internal energies to continue with.
        """
        return u

    def pressure(self, geo, u):
        """Pressure P_i = (gamma - 1) rho_i u_i at the scheme's densities.

        Parameters
        ----------
        geo : geometry
            From :meth:`geometry`.
        u : ndarray (N,)
            Specific internal energies.

        Returns
        -------
        ndarray (N,)
            Pressures.
        """
        return self.eos.pressure(geo.density, u)

    def sound_speed(self, geo, u):
        """Sound speed c_i = sqrt(gamma (gamma - 1) u_i).

        Parameters
        ----------
        geo : geometry
            From :meth:`geometry` (unused by the ideal gas; kept for schemes with other equations of state).
        u : ndarray (N,)
            Specific internal energies.

        Returns
        -------
        ndarray (N,)
            Sound speeds.
        """
        return self.eos.sound_speed(u)
