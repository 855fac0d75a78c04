"""Hydro schemes behind one interface (:class:`~dtfehydro.schemes.base.HydroScheme`); the integrator drives
any of them and ``Hydro:scheme`` picks one.

A new scheme is a new module here (a HydroScheme subclass with its ``name`` and ``parameters``) and one
entry in :data:`SCHEMES`; its keys join the ``Hydro`` section of the config (:data:`HYDRO_PARAMETERS`).
"""
from ..parameters import Key
from ..units import GAMMA_ATOMIC
from .dtfe import DTFEScheme
from .sph import SPHScheme
from .vph import VPHScheme

#: The registered schemes by config name.
SCHEMES = {scheme.name: scheme for scheme in (DTFEScheme, SPHScheme, VPHScheme)}


def _gamma(v):
    return None if v > 1 else "must be > 1"


def _hydro_parameters():
    """The ``Hydro`` config section: the scheme's name and the adiabatic index, then every scheme's keys."""
    keys = {"scheme": Key(str, "dtfe", choices=tuple(SCHEMES)),
            "adiabatic_index": Key(float, GAMMA_ATOMIC, _gamma)}
    for scheme in SCHEMES.values():
        for name, key in scheme.parameters.items():
            if keys.setdefault(name, key) != key:
                raise ValueError(f"Hydro:{name} is declared differently by two schemes")
    return keys


#: Keys of the ``Hydro`` config section, accepted for every scheme.
HYDRO_PARAMETERS = _hydro_parameters()


def make_scheme(hydro):
    """The hydro scheme of a resolved ``Hydro`` config section.

    Parameters
    ----------
    hydro : dict
        The section, with ``scheme``, ``adiabatic_index`` and the scheme's own keys.

    Returns
    -------
    HydroScheme
        An instance of ``SCHEMES[hydro["scheme"]]``.
    """
    if hydro["scheme"] not in SCHEMES:
        raise ValueError(f"unknown hydro scheme '{hydro['scheme']}'")
    return SCHEMES[hydro["scheme"]].from_config(hydro)
