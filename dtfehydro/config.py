"""SWIFT-like YAML run configuration with a typed schema.

The sections are assembled from the layers that own them: ``Hydro`` from the registered schemes
(:data:`dtfehydro.schemes.HYDRO_PARAMETERS`), ``Cooling`` from :mod:`dtfehydro.cooling.factory` and the
``InitialConditions:parameters`` of each generator from :data:`dtfehydro.ics.generators.GENERATORS`; the
others are declared here. Every problem is collected and reported at once (:class:`ConfigError`, one line
per problem) before any work starts: unknown sections or keys (with a "did you mean"), missing required
keys, wrong types and impossible values (:mod:`dtfehydro.parameters`). ``-P Section:key:value`` overrides
are applied before validation.
"""
import copy

import yaml

from .cooling.conduction import CONDUCTION_PARAMETERS
from .cooling.factory import COOLING_PARAMETERS
from .ics.generators import GENERATORS
from .parameters import Key, non_negative, positive, suggest, validate_section
from .schemes import HYDRO_PARAMETERS
from .units import KM_S_CM_S, KPC_CM, MASS_1E10_MSUN_G, UnitSystem


class ConfigError(ValueError):
    """Invalid configuration; the message has one line per problem."""


def _cfl(v):
    return None if 0 < v <= 1 else "must be in (0, 1]"


SCHEMA = {
    "MetaData": {
        "run_name": Key(str, doc="name of the run; the default run directory is runs/<run_name>"),
    },
    "InternalUnitSystem": {
        "UnitMass_in_cgs": Key(float, MASS_1E10_MSUN_G, positive),
        "UnitLength_in_cgs": Key(float, KPC_CM, positive),
        "UnitVelocity_in_cgs": Key(float, KM_S_CM_S, positive),
        "UnitCurrent_in_cgs": Key(float, 1.0, positive),
        "UnitTemp_in_cgs": Key(float, 1.0, positive),
    },
    "TimeIntegration": {
        "time_begin": Key(float, 0.0, non_negative, unit="time"),
        "time_end": Key(float, check=positive, unit="time"),
        "CFL_condition": Key(float, 0.3, _cfl),
        "dt_min": Key(float, 1e-10, positive, unit="time"),
        "dt_max": Key(float, 1e30, positive, unit="time"),
    },
    "Hydro": HYDRO_PARAMETERS,
    "InitialConditions": {
        "file_name": Key(str, None, doc="snapshot file with the initial particles"),
        "generator": Key(str, None, doc="name of a built-in generator (instead of file_name)"),
        "parameters": Key(dict, {}, doc="the generator's parameters"),
    },
    "Snapshots": {
        "basename": Key(str, "snapshot"),
        "subdir": Key(str, "."),
        "time_first": Key(float, 0.0, non_negative, unit="time"),
        "delta_time": Key(float, check=positive, unit="time"),
    },
    "Statistics": {
        "delta_time": Key(float, 0.0, non_negative, doc="0: a line every step", unit="time"),
    },
    "Cooling": COOLING_PARAMETERS,
    "Conduction": CONDUCTION_PARAMETERS,
    "Restarts": {
        "enable": Key(bool, True, doc="write checkpoints"),
        "subdir": Key(str, "restart"),
        "basename": Key(str, "checkpoint"),
        "delta_time": Key(float, 0.0, non_negative, doc="simulation time between checkpoints (0: off)", unit="time"),
        "delta_hours": Key(float, 1.0, positive, doc="wall-clock hours between checkpoints"),
        "onexit": Key(bool, True, doc="write a checkpoint when the run ends"),
        "keep": Key(int, 2, positive, doc="number of checkpoints kept"),
    },
    "DomainDecomposition": {
        "cost": Key(str, "measured", choices=("measured", "particles"),
                    doc="runs on several ranks: what a particle costs when the key space is cut (measured: its "
                        "rank's step time per own particle, collectives left out; particles: 1 each)"),
        "trigger": Key(float, 0.1, non_negative,
                       doc="cut anew at a migration when the largest rank cost exceeds the mean by this fraction"),
    },
    "Analysis": {
        "sod_compare": Key(bool, False, doc="plot the final snapshot against the exact Sod solution"),
    },
}

REQUIRED_SECTIONS = ("MetaData", "TimeIntegration", "InitialConditions", "Snapshots")


def apply_overrides(raw, overrides):
    """Apply SWIFT-style ``Section:key:value`` overrides (value parsed as YAML).

    Nested keys are separated by further colons: ``InitialConditions:parameters:n:1600``.
    """
    raw = copy.deepcopy(raw)
    for item in overrides or ():
        parts = item.split(":")
        if len(parts) < 3 or not all(parts[:-1]):
            raise ConfigError(f"-P {item!r}: expected Section:key:value")
        *path, text = parts
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        node = raw
        for key in path[:-1]:
            node.setdefault(key, {})
            if node[key] is None:
                node[key] = {}
            if not isinstance(node[key], dict):
                raise ConfigError(f"-P {item!r}: '{key}' is not a mapping")
            node = node[key]
        node[path[-1]] = value
    return raw


def load_yaml(path):
    """Read a YAML file into a mapping; one-line ConfigError on failure."""
    try:
        with open(path) as fh:
            raw = yaml.safe_load(fh)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"{path}: malformed YAML{where}: {getattr(exc, 'problem', exc)}") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: the config must be a mapping of sections")
    return raw


def resolve(raw, generators):
    """Validate a raw config mapping; returns the fully resolved config (defaults filled in)."""
    errors = []
    cfg = {}
    for section in raw:
        if section not in SCHEMA:
            errors.append(f"unknown section '{section}'{suggest(str(section), SCHEMA)}")
    for section in REQUIRED_SECTIONS:
        if section not in raw:
            errors.append(f"missing required section '{section}'")
    us = cfg["InternalUnitSystem"] = validate_section(raw.get("InternalUnitSystem") or {},
                                                       SCHEMA["InternalUnitSystem"], "InternalUnitSystem", errors)
    units = UnitSystem.from_config(us) if all(isinstance(v, float) for v in us.values()) else None
    for section, schema in SCHEMA.items():
        if section != "InternalUnitSystem":
            cfg[section] = validate_section(raw.get(section) or {}, schema, section, errors, units)
    ti = cfg["TimeIntegration"]
    if all(isinstance(ti.get(k), float) for k in ("time_begin", "time_end")) and ti["time_end"] <= ti["time_begin"]:
        errors.append("TimeIntegration: time_end must be larger than time_begin")
    if all(isinstance(ti.get(k), float) for k in ("dt_min", "dt_max")) and ti["dt_min"] > ti["dt_max"]:
        errors.append("TimeIntegration: dt_min must not exceed dt_max")
    ic = cfg["InitialConditions"]
    if (ic.get("file_name") is None) == (ic.get("generator") is None) and "InitialConditions" in raw:
        errors.append("InitialConditions: give exactly one of 'file_name' or 'generator'")
    elif ic.get("generator") is not None:
        name = ic["generator"]
        if name not in generators:
            errors.append(f"InitialConditions:generator: unknown generator '{name}'{suggest(name, generators)}; "
                          f"available: {', '.join(sorted(generators))}")
        else:
            ic["parameters"] = validate_section(ic.get("parameters") or {}, generators[name].schema,
                                                f"InitialConditions:parameters ({name})", errors, units)
    if errors:
        raise ConfigError("\n".join(errors))
    return cfg


def load_config(path, overrides=(), generators=None):
    """Read, override and validate a YAML config.

    Parameters
    ----------
    path : str
        The YAML file.
    overrides : sequence of str
        ``Section:key:value`` overrides (nested keys: more colons).
    generators : dict, optional
        Initial-condition generators by name (default :data:`dtfehydro.ics.generators.GENERATORS`).

    Returns
    -------
    dict
        The resolved config: every section with every key, defaults filled in, values in code units;
        :class:`ConfigError` listing every problem otherwise.
    """
    return resolve(apply_overrides(load_yaml(path), overrides), GENERATORS if generators is None else generators)


def dump_config(cfg):
    """The resolved config as YAML text (written as used_parameters.yml)."""
    return yaml.safe_dump(cfg, sort_keys=False, default_flow_style=False)
