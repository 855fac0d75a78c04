"""Unit conversions: the one place where physical quantities meet code units.

* :func:`to_code` parses config values such as ``"0.6 kpc"``, ``"15 Myr"``, ``"0.3 cm^-3"`` or ``"1e4 K"``
  (strings, :class:`astropy.units.Quantity` or plain numbers) into the code units of a
  :class:`~dtfehydro.snapshot.UnitSystem`; :func:`from_code` goes the other way.
* Gas conversions for neutral atomic gas (physics.md section 4):

      u = k T / ((gamma - 1) mu m_H)          specific internal energy <-> temperature
      rho = n_H m_H / X_H                     hydrogen-nucleus density <-> mass density

  with the mean mass per particle ``mu`` (in m_H), the adiabatic index ``gamma`` and the hydrogen mass
  fraction ``X_H`` as parameters.  The defaults describe neutral gas with n_He/n_H = 0.1 and
  m_He = 4 m_H: 1.4 m_H per H nucleus (X_H = 1/1.4) and mu = 1.4/1.1 = 1.2727.

Number densities and temperatures have no code unit: their code representation is cm^-3 and K, the units
the thermal physics (:mod:`dtfehydro.thermo`) works in.  Plain numbers (and unitless strings such as
``"1e4"``) are taken to be in code units already.
"""
from __future__ import annotations

import astropy.constants as const
import astropy.units as u
import numpy as np

from .snapshot import UnitSystem

__all__ = [
    "M_H", "K_B", "HELIUM_RATIO", "X_H", "MU_NEUTRAL", "GAMMA", "KINDS", "to_code", "from_code",
    "internal_energy_from_temperature", "temperature_from_internal_energy", "mass_density_from_nH",
    "nH_from_mass_density", "particle_mass",
]

#: Mass of the hydrogen atom, m_p + m_e [g].
M_H = float((const.m_p + const.m_e).cgs.value)
#: Boltzmann constant [erg/K].
K_B = float(const.k_B.cgs.value)

#: Default helium-to-hydrogen number ratio of neutral atomic gas.
HELIUM_RATIO = 0.1
#: Default hydrogen mass fraction, 1/(1 + 4 n_He/n_H) = 1/1.4 (1.4 m_H per H nucleus).
X_H = 1.0 / (1.0 + 4.0 * HELIUM_RATIO)
#: Default mean mass per particle of neutral gas in m_H, (1 + 4 y)/(1 + y) = 1.2727 for y = 0.1.
MU_NEUTRAL = (1.0 + 4.0 * HELIUM_RATIO) / (1.0 + HELIUM_RATIO)
#: Adiabatic index of atomic gas.
GAMMA = 5.0 / 3.0

#: Quantity kinds understood by :func:`to_code`, with an example unit for error messages.
KINDS = {
    "length": "kpc",
    "time": "Myr",
    "mass": "Msun",
    "velocity": "km/s",
    "density": "g cm^-3",
    "specific_energy": "erg/g",
    "energy": "erg",
    "pressure": "erg cm^-3",
    "number_density": "cm^-3",
    "temperature": "K",
    "dimensionless": "",
}


def _code_unit(kind: str, units: UnitSystem) -> u.UnitBase:
    """The astropy unit that equals one code unit of ``kind``."""
    scale = {
        "length": (units.length_cm, u.cm),
        "time": (units.time_s, u.s),
        "mass": (units.mass_g, u.g),
        "velocity": (units.velocity_cm_s, u.cm / u.s),
        "density": (units.density_cgs, u.g / u.cm**3),
        "specific_energy": (units.specific_energy_cgs, u.erg / u.g),
        "energy": (units.energy_cgs, u.erg),
        "pressure": (units.pressure_cgs, u.erg / u.cm**3),
        "number_density": (1.0, u.cm**-3),
        "temperature": (1.0, u.K),
        "dimensionless": (1.0, u.dimensionless_unscaled),
    }
    if kind not in scale:
        raise ValueError(f"unknown quantity kind {kind!r}; expected one of {', '.join(KINDS)}")
    factor, unit = scale[kind]
    return u.CompositeUnit(factor, [unit], [1])


def _article(noun: str) -> str:
    return ("an " if noun[:1] in "aeiou" else "a ") + noun


def _as_quantity(value, kind: str):
    """``value`` as a Quantity, or None for plain numbers (already in code units)."""
    if isinstance(value, u.Quantity):
        return value
    if isinstance(value, str):
        text = value.strip()
        try:
            return u.Quantity(text)
        except (TypeError, ValueError) as e:
            hint = f" such as '1 {KINDS[kind]}'" if KINDS.get(kind) else ""
            raise ValueError(f"cannot read {value!r} as {_article(kind.replace('_', ' '))}{hint}: {e}") from None
    return None


def to_code(value, kind: str, units: UnitSystem | None = None):
    """Convert ``value`` (str, Quantity or number) of the given ``kind`` to code units.

    Number densities come back in cm^-3 and temperatures in K.  Plain numbers and unitless strings
    pass through unchanged (they are taken to be code units already).  Incompatible units, such as
    ``"15 kpc"`` for a time, raise a ValueError that names the expected kind.
    """
    units = UnitSystem() if units is None else units
    target = _code_unit(kind, units)
    q = _as_quantity(value, kind)
    if q is None or q.unit == u.dimensionless_unscaled:
        out = np.asarray(value if q is None else q.value, dtype=float)
    else:
        try:
            out = q.to_value(target, equivalencies=u.temperature() if kind == "temperature" else [])
        except u.UnitConversionError:
            raise ValueError(
                f"{value!s} is {_article(str(q.unit.physical_type))}, not {_article(kind.replace('_', ' '))}; "
                f"give it in units such as '{KINDS[kind]}'") from None
    return float(out) if np.ndim(out) == 0 else np.asarray(out, dtype=float)


def from_code(value, kind: str, units: UnitSystem | None = None) -> u.Quantity:
    """Code-unit ``value`` of the given ``kind`` as an astropy Quantity in cgs (K for temperatures)."""
    q = np.asarray(value, dtype=float) * _code_unit(kind, UnitSystem() if units is None else units)
    return q.to(u.K) if kind == "temperature" else q.cgs


def internal_energy_from_temperature(T, *, mu: float = MU_NEUTRAL, gamma: float = GAMMA,
                                     units: UnitSystem | None = None):
    """Specific internal energy u = k T / ((gamma - 1) mu m_H) of gas at temperature T [K].

    Returned in erg/g, or in code units when ``units`` is given.
    """
    u_cgs = K_B * np.asarray(T, dtype=float) / ((gamma - 1.0) * mu * M_H)
    return u_cgs if units is None else u_cgs / units.specific_energy_cgs


def temperature_from_internal_energy(u_spec, *, mu: float = MU_NEUTRAL, gamma: float = GAMMA,
                                     units: UnitSystem | None = None):
    """Temperature T = (gamma - 1) mu m_H u / k [K]; ``u_spec`` in erg/g, or code units if ``units``."""
    u_cgs = np.asarray(u_spec, dtype=float) * (1.0 if units is None else units.specific_energy_cgs)
    return (gamma - 1.0) * mu * M_H * u_cgs / K_B


def mass_density_from_nH(n_H, *, X_H: float = X_H, units: UnitSystem | None = None):
    """Mass density rho = n_H m_H / X_H for n_H in cm^-3: g/cm^3, or code units if ``units``."""
    rho = np.asarray(n_H, dtype=float) * M_H / X_H
    return rho if units is None else rho / units.density_cgs


def nH_from_mass_density(rho, *, X_H: float = X_H, units: UnitSystem | None = None):
    """Hydrogen-nucleus density n_H = X_H rho / m_H [cm^-3]; ``rho`` in g/cm^3, or code units if ``units``."""
    rho_cgs = np.asarray(rho, dtype=float) * (1.0 if units is None else units.density_cgs)
    return X_H * rho_cgs / M_H


def particle_mass(n_H, box_length, n_particles: int, *, dim: int = 3, X_H: float = X_H,
                  units: UnitSystem | None = None) -> float:
    """Code-unit mass of each of ``n_particles`` equal-mass particles filling a box of uniform n_H.

    ``n_H`` and ``box_length`` accept anything :func:`to_code` does, e.g. ``"0.3 cm^-3"`` and ``"0.6 kpc"``;
    m = (m_H / X_H) n_H L^dim / N.
    """
    units = UnitSystem() if units is None else units
    n = to_code(n_H, "number_density", units)
    length_cm = to_code(box_length, "length", units) * units.length_cm
    return float(mass_density_from_nH(n, X_H=X_H) * length_cm**dim / n_particles / units.mass_g)
