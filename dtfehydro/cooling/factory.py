"""The radiative source term of a run, from its ``Cooling`` config section (docs/cooling.md §10)."""
from ..parameters import Key, non_negative, positive
from ..units import MU_NEUTRAL, X_H
from .rates import DM72, KI02, MODELS
from .thermal_update import integrate_internal_energy


def _electron_fraction(v):
    return None if 0 <= v <= 1.2 else "must be in [0, 1.2]"


def _mass_fraction(v):
    return None if 0 < v <= 1 else "must be in (0, 1]"


#: Keys of the ``Cooling`` config section.
COOLING_PARAMETERS = {
    "model": Key(str, "none", choices=("none",) + tuple(MODELS),
                 doc="dm72: Dalgarno & McCray with ionization balance, PE and CR heating; ki02: Koyama & "
                     "Inutsuka 2002"),
    "G0": Key(float, 1.7, non_negative, doc="FUV field in Habing units (dm72)"),
    "cosmic_ray_ionization_rate": Key(float, 1.8e-17, non_negative, doc="zeta per H atom [s^-1] (dm72)"),
    "electron_fraction": Key(float, 0.0, _electron_fraction,
                             doc="dm72: prescribed x_e; 0 = from ionization balance (default)"),
    "photoelectric_efficiency": Key(str, "w95", choices=("w95", "constant"),
                                    doc="dm72: eps(psi, T) of Wolfire et al. 1995, or constant (Gerritsen & Icke "
                                        "1997, Fi's simple efficiency)"),
    "photoelectric_epsilon": Key(float, 0.05, positive, doc="dm72: the constant efficiency eps"),
    "minimal_temperature": Key(float, 10.0, positive, unit="temperature"),
    "mean_molecular_weight": Key(float, MU_NEUTRAL, positive, doc="mu in m_H (neutral gas, He/H = 0.1)"),
    "hydrogen_mass_fraction": Key(float, X_H, _mass_fraction),
}


def cooling_model(cooling):
    """The cooling model of a resolved ``Cooling`` section.

    Parameters
    ----------
    cooling : dict
        The section (``model``, ``G0``, ``cosmic_ray_ionization_rate``, ``electron_fraction``, ...).

    Returns
    -------
    DM72, KI02 or None
        None for ``model: none``.
    """
    if cooling["model"] == "none":
        return None
    if cooling["model"] == "ki02":
        return KI02()
    constant = cooling["photoelectric_efficiency"] == "constant"
    return DM72(G0=cooling["G0"], zeta=cooling["cosmic_ray_ionization_rate"],
                electron_fraction=cooling["electron_fraction"],
                pe_efficiency=cooling["photoelectric_epsilon"] if constant else 0.0)


def make_thermal(cooling, gamma, units):
    """The radiative source term the integrator calls, or None for adiabatic runs.

    Parameters
    ----------
    cooling : dict
        A resolved ``Cooling`` section.
    gamma : float
        Adiabatic index of the gas (``Hydro:adiabatic_index``).
    units : UnitSystem
        Code units.

    Returns
    -------
    callable or None
        ``thermal(u, rho, dt) -> (u_new, radiated, injected)``, specific energies in code units; the energy
        that lifts gas to the temperature floor counts as injected.
    """
    model = cooling_model(cooling)
    if model is None:
        return None
    gas = {"mu": cooling["mean_molecular_weight"], "gamma": gamma, "X_H": cooling["hydrogen_mass_fraction"]}

    def thermal(u, rho, dt):
        r = integrate_internal_energy(u, rho, dt, units, model, cooling["minimal_temperature"], **gas)
        return r.u, r.radiated, r.injected + r.floor

    return thermal
