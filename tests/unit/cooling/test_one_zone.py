"""Gas at fixed density (docs/cooling.md §13): the one-zone history against an independent ODE solution, and
the bistable range of the case study's preset, where the warm equilibrium at fixed density ends."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dtfehydro.config import load_config
from dtfehydro.cooling.equilibrium import bistable_range, equilibrium_temperature
from dtfehydro.cooling.factory import cooling_model
from dtfehydro.cooling.one_zone import temperature_history
from dtfehydro.cooling.rates import cooling_rate
from dtfehydro.units import K_B, M_H

MYR = 3.15576e13


@pytest.fixture(scope="module")
def preset():
    c = load_config("configs/ism_two_phase.yaml")["Cooling"]
    return cooling_model(c), c["mean_molecular_weight"], c["hydrogen_mass_fraction"]


def test_history_is_the_isochoric_ode(preset):
    """c_v dT/dt = -(n^2 Lambda - n Gamma) / rho, solved by scipy (Radau, rtol 1e-10) at two densities either
    side of the warm equilibrium's end: within 0.5 % at 5-30 Myr."""
    model, mu, x_h = preset
    c_v = K_B / ((5.0 / 3.0 - 1.0) * mu * M_H)
    times = np.array([5.0, 10.0, 20.0, 30.0]) * MYR
    for n in (0.29, 0.305):
        rho = n * M_H / x_h
        sol = solve_ivp(lambda t, T: -cooling_rate(n, T, model) / (rho * c_v), (0.0, times[-1]), [1.0e4],
                        method="Radau", t_eval=times, rtol=1e-10, atol=1e-6)
        T = temperature_history(n, times, model, mu=mu, gamma=5.0 / 3.0, X_H=x_h)[0]
        np.testing.assert_allclose(T, sol.y[0], rtol=5e-3)
    with pytest.raises(ValueError):
        temperature_history([0.3, -1.0], times, model)


def test_the_preset_box_sits_just_above_the_end_of_the_warm_equilibrium(preset):
    """Two stable equilibria at fixed density for 0.2411 < n_H < 0.2997 (warm and cold), one (cold) above; the
    case study's n_H = 0.3 lies 0.1 % above the edge, where the warm gas lingers: at 0.300 it is still above
    5000 K after 30 Myr, at 0.305 it has reached the cold branch by 15 Myr. The default models have none."""
    model, mu, x_h = preset
    low, high = bistable_range(model)
    assert low == pytest.approx(0.2411, rel=1e-3) and high == pytest.approx(0.29967, rel=1e-4)
    for n, warm, cold in ((0.999 * low, True, False), (1.001 * low, True, True), (0.999 * high, True, True),
                          (1.001 * high, False, True)):
        assert (equilibrium_temperature(n, model, "warm") > 5000.0) == warm
        assert (equilibrium_temperature(n, model, "cold") < 1000.0) == cold
    T = temperature_history([0.3, 0.305], np.array([15.0, 30.0]) * MYR, model, mu=mu, gamma=5.0 / 3.0, X_H=x_h)
    assert T[0, 1] > 5000.0 and T[1, 0] < 400.0
    assert bistable_range("dm72") is None and bistable_range("ki02") is None


def test_history_command(capsys):
    """`dtfehydro thermo history --config ... --json` prints one row per density; bad densities exit 2."""
    import json

    from dtfehydro.cli import main

    assert main(["thermo", "history", "--config", "configs/ism_two_phase.yaml", "--n-H", "0.3", "0.305",
                 "--times", "15", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["n_H"] for r in rows] == [0.3, 0.305] and rows[1]["T"][0] < 400.0 < 5000.0 < rows[0]["T"][0]
    assert main(["thermo", "history", "--n-H", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--n-H" in err[0]
