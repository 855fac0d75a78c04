"""Interstellar runs in physical units: config quantities, the paper's set-up, the thermal energy budget."""
import numpy as np
import pytest
import yaml

from dtfehydro.analysis.phase import phase_summary
from dtfehydro.config import ConfigError, load_config
from dtfehydro.cooling.equilibrium import equilibrium_curve, equilibrium_temperature, two_phase
from dtfehydro.cooling.factory import cooling_model
from dtfehydro.cooling.rates import DM72, electron_fraction, gamma_heat
from dtfehydro.io.statistics import read_statistics
from dtfehydro.simulation.driver import Simulation
from dtfehydro.simulation.initial import initial_snapshot
from dtfehydro.units import temperature_from_internal_energy


SMALL = ["InitialConditions:parameters:glass_n:125", "InitialConditions:parameters:glass_tiles:2",
         "InitialConditions:parameters:glass_file:", "TimeIntegration:time_end:3 Myr", "Snapshots:delta_time:1 Myr",
         "Restarts:delta_time:0", "Statistics:delta_time:0"]


def test_paper_setup_in_code_units():
    """0.6 kpc, n_H = 0.3, 1e4 K, 64,000 particles: m = 1.4 m_H n_H L^3 / N = 35.05 Msun (docs/cooling.md §11)."""
    cfg = load_config("configs/ism_two_phase.yaml", ["InitialConditions:parameters:glass_n:1000",
                                                     "InitialConditions:parameters:glass_tiles:4",
                                                     "InitialConditions:parameters:glass_file:"])
    assert abs(cfg["TimeIntegration"]["time_end"] * 977.7922216807891 / 20.0 - 1) < 1e-9  # kpc/(km/s) = 977.79 Myr
    snap = initial_snapshot(cfg)
    assert len(snap) == 64000 and np.allclose(snap.box, 0.6)
    assert abs(snap.masses[0] * 1e10 / 35.05 - 1) < 1e-3
    temp = temperature_from_internal_energy(snap.internal_energy, mu=1.4 / 1.1, units=snap.units)
    assert np.allclose(temp, 1e4, rtol=1e-9)


@pytest.mark.parametrize("override, needle", [
    ("TimeIntegration:time_end:15 kpc", "not a time"),
    ("InitialConditions:parameters:n_H:0.3 K", "not a number density"),
    ("InitialConditions:parameters:box:1 Myr", "not a length"),
])
def test_incompatible_units_are_reported(override, needle):
    with pytest.raises(ConfigError, match=needle):
        load_config("configs/ism_two_phase.yaml", [override])


@pytest.mark.parametrize("scheme", ["sph", "dtfe"])
def test_cooling_run_energy_budget(tmp_path, scheme):
    """A small ISM box cools: E_kin + E_int + radiated - injected is conserved to round-off, momentum too,
    and the gas approaches T_eq(n_H = 0.3) of the dm72 model from 1e4 K."""
    cfg = load_config("configs/ism_two_phase.yaml", SMALL + [f"Hydro:scheme:{scheme}"])
    sim = Simulation(cfg, output_dir=str(tmp_path / scheme), progress=False)
    snaps = sim.run()
    st = read_statistics(tmp_path / scheme / "statistics.txt")
    budget = st["total_energy"] + st["radiated_energy"] - st["injected_energy"]
    assert np.abs(budget / budget[0] - 1).max() < 1e-12
    assert st["radiated_energy"][-1] > 0.3 * st["internal_energy"][0]
    mom = np.stack([st["momentum_x"], st["momentum_y"], st["momentum_z"]])
    assert np.abs(mom).max() < 1e-12 * st["mass"][0] * np.sqrt(2 * st["internal_energy"][0] / st["mass"][0])
    s = phase_summary(snaps[-1])
    t_eq = equilibrium_temperature(0.3, cooling_model(cfg["Cooling"]))
    assert t_eq < s["T_min"] and s["T_max"] < 8000  # cooled from 1e4 K towards T_eq(0.3) = 359 K


def test_ism_config_is_valid():
    """The case study's preset (x_e = 0.1, constant photoelectric efficiency 0.05, no cosmic rays; docs/cooling.md
    §7): heating 8.5e-26 exp[-(T/2e4)^2] erg/s per H, n_H = 0.3 thermally unstable, and a warm (>= 6000 K)
    and a cold (< 100 K) stable phase at a common pressure."""
    raw = yaml.safe_load(open("configs/ism_two_phase.yaml"))
    assert raw["Hydro"]["scheme"] == "sph" and raw["Cooling"]["model"] == "dm72"
    cfg = load_config("configs/ism_two_phase.yaml")
    assert cfg["Cooling"]["G0"] == 1.7 and cfg["Cooling"]["minimal_temperature"] == 10.0
    model = cooling_model(cfg["Cooling"])
    T = np.array([20.0, 300.0, 3000.0, 8000.0])
    assert np.allclose(gamma_heat(0.3, T, model), 8.5e-26 * np.exp(-(T / 2e4) ** 2), rtol=1e-12)
    assert np.allclose(electron_fraction(np.full(4, 0.3), T, model), 0.1)
    curve = equilibrium_curve(np.logspace(-2, 4, 241), model)
    low, high = curve.unstable_n_H
    assert low < 0.3 < high
    phases = two_phase(curve, 1000.0)
    assert phases["warm"][1] >= 6000.0 and phases["cold"][1] < 100.0
    assert cfg["Conduction"]["model"] == "neutral" and cfg["Conduction"]["kappa_floor"] == 2.5e9


def test_prescribed_electron_fraction_variant():
    """Cooling:electron_fraction prescribes x_e (constant-x_e DM72 curves): x_e = 0.05 keeps n_H = 0.3
    thermally unstable with a cooler equilibrium than the ionization-balance model."""
    model = DM72(electron_fraction=0.05)
    assert np.allclose(electron_fraction(np.array([0.3, 10.0]), np.array([8000.0, 100.0]), model), 0.05)
    low, high = equilibrium_curve(np.logspace(-2, 4, 121), model).unstable_n_H
    assert low < 0.3 < high
    assert equilibrium_temperature(0.3, model) < 0.5 * equilibrium_temperature(0.3, DM72())
    cfg = load_config("configs/ism_two_phase.yaml", ["Cooling:electron_fraction:0.05"])
    assert cfg["Cooling"]["electron_fraction"] == 0.05
