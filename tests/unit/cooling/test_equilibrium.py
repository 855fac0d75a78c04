"""Thermal equilibrium curves and the unstable range (docs/cooling.md §8)."""
import json

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from dtfehydro.analysis import equilibrium_plot
from dtfehydro.cooling import equilibrium, rates


def _ki02_teq_brentq(n):
    lam = lambda T: 1e7 * np.exp(-1.184e5 / (T + 1000)) + 1.4e-2 * np.sqrt(T) * np.exp(-92 / T)  # noqa: E731
    return brentq(lambda T: n * lam(T) - 1.0, 10, 4e4, xtol=1e-12, rtol=1e-14)


def test_ki02_equilibrium_temperatures():
    ref = {0.1: 7491.7, 0.3: 6723.8, 1: 5006.3, 3: 729.5, 10: 160.5, 30: 72.3, 100: 41.8, 1000: 22.0}
    T = equilibrium.equilibrium_temperature(list(ref), "ki02")
    np.testing.assert_allclose(T, list(ref.values()), rtol=1e-3)
    n = np.array(list(ref))
    np.testing.assert_allclose(rates.cooling_rate(n, T, "ki02"), 0.0, atol=1e-12 * 2e-26 * n.max())


def test_ki02_unstable_range_and_pressures():
    c = equilibrium.equilibrium_curve(model="ki02")
    low, high = c.unstable_n_H
    assert c.P_max_over_k == pytest.approx(5007, rel=5e-3)
    assert c.P_min_over_k == pytest.approx(1597, rel=5e-3)
    assert high == pytest.approx(8.68, rel=5e-3)
    # docs/cooling.md §11 quotes P_max at n = 0.995 and the range as (1.00, 8.68); the exact edge is 0.9936
    assert low == pytest.approx(0.995, rel=5e-3)
    assert low == pytest.approx(1.00, rel=7e-3)
    # independent check: extrema of n T_eq(n) from a plain brentq solve
    pmax = minimize_scalar(lambda ln: -np.exp(ln) * _ki02_teq_brentq(np.exp(ln)), bounds=(-0.5, 0.5),
                           method="bounded", options={"xatol": 1e-9})
    pmin = minimize_scalar(lambda ln: np.exp(ln) * _ki02_teq_brentq(np.exp(ln)), bounds=(1.5, 2.5),
                           method="bounded", options={"xatol": 1e-9})
    assert low == pytest.approx(np.exp(pmax.x), rel=1e-4)
    assert high == pytest.approx(np.exp(pmin.x), rel=1e-4)
    assert c.P_max_over_k == pytest.approx(-pmax.fun, rel=1e-8)
    assert c.P_min_over_k == pytest.approx(pmin.fun, rel=1e-8)
    # d ln P_eq / d ln n < 0 exactly inside (checked by finite differences of the solved curve)
    n = np.array([0.9, 0.99, 1.01, 3.0, 8.5, 8.9, 20.0])
    e = 1e-4
    dlnp = np.log((n * np.exp(e) * equilibrium.equilibrium_temperature(n * np.exp(e), "ki02"))
                  / (n * np.exp(-e) * equilibrium.equilibrium_temperature(n * np.exp(-e), "ki02"))) / (2 * e)
    np.testing.assert_array_equal(dlnp < 0, (n > low) & (n < high))


def test_dm72_puts_initial_density_inside_unstable_range():
    c = equilibrium.equilibrium_curve(model="dm72")
    low, high = c.unstable_n_H
    assert low < 0.3 < high
    assert c.P_min_over_k < 0.3 * equilibrium.equilibrium_temperature(0.3) < c.P_max_over_k


@pytest.mark.parametrize("model", ["dm72", "ki02"])
def test_equilibrium_summary_and_plot(model, tmp_path):
    s = equilibrium.equilibrium_summary(model)
    assert list(s) == ["n_H", "T_eq", "P_eq_over_k", "P_min_over_k", "P_max_over_k", "unstable_n_H", "two_phase",
                       "bistable_n_H"]
    assert s["n_H"][0] == pytest.approx(0.01) and s["n_H"][-1] == pytest.approx(1e4)
    assert len(s["n_H"]) == len(s["T_eq"]) == len(s["P_eq_over_k"])
    assert all(isinstance(v, float) for v in s["T_eq"])
    json.dumps(s, allow_nan=False)
    path = tmp_path / f"eq_{model}.png"
    fig = equilibrium_plot.plot_equilibrium(model, path)
    assert path.stat().st_size > 10000 and len(fig.axes) == 2


def test_two_phase_states_lie_on_the_stable_branches():
    """ki02 at P/k = 3000 (inside 1597 - 5007): a warm state below n_H = 0.99 and a cold one above 8.68, each
    an equilibrium (T = T_eq(n)) at that pressure (n T = 3000) to the interpolation error of the grid."""
    c = equilibrium.equilibrium_curve(np.logspace(-2, 4, 481), "ki02")
    phases = equilibrium.two_phase(c, 3000.0)
    for name, (n, T) in (("warm", phases["warm"]), ("cold", phases["cold"])):
        assert n * T == pytest.approx(3000.0, rel=1e-3)
        assert T == pytest.approx(float(equilibrium.equilibrium_temperature(n, "ki02")), rel=2e-3), name
    assert phases["warm"][0] < 0.99 and phases["cold"][0] > 8.68
    assert equilibrium.two_phase(c, 100.0)["cold"] is None          # below P_min only the warm phase exists
