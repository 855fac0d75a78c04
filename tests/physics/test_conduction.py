"""Thermal conduction (docs/cooling.md §12): the discrete operator against the analytic Laplacian, exact
conservation, the decay of a sine mode against exp(-D k^2 t), the maximum principle and the Field length."""
import numpy as np
import pytest

from dtfehydro.config import load_config
from dtfehydro.cooling.conduction import (ThermalConduction, conductivity, field_length, make_conduction,
                                          pair_exchange)
from dtfehydro.cooling.rates import DM72
from dtfehydro.schemes.dtfe import DTFEScheme
from dtfehydro.schemes.sph import SPHScheme
from dtfehydro.schemes.vph import VPHScheme
from dtfehydro.units import K_B, M_H, UnitSystem

SCHEMES = {"dtfe": DTFEScheme, "sph": SPHScheme, "vph": VPHScheme}
#: relative L2 error of the operator on a jittered 16^3 lattice: two-point face fluxes and Brookshaw's SPH form
OPERATOR_TOL = {"dtfe": 0.04, "sph": 0.08, "vph": 0.04}
K = 2.0 * np.pi


def jittered_lattice(n=16, seed=1):
    rng = np.random.default_rng(seed)
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return (x + rng.normal(0.0, 0.02 / n, x.shape)) % 1.0


@pytest.mark.parametrize("name", SCHEMES)
def test_exchange_is_the_laplacian_and_conserves_energy(name):
    """du/dt = (chi/rho) lap u for u = 1 + 0.1 sin(2 pi x), rho = 1, and sum_i m_i du_i/dt = 0 to round-off."""
    x = jittered_lattice()
    n = len(x)
    m = np.full(n, 1.0 / n)
    scheme = SCHEMES[name](5.0 / 3.0)
    geo = scheme.geometry(x, m, np.ones(3))
    u = 1.0 + 0.1 * np.sin(K * x[:, 0])
    chi = np.full(n, 0.3)
    rate, stiffness = pair_exchange(*scheme.conductances(geo), chi, u)
    exact = -0.3 * K**2 * 0.1 * np.sin(K * x[:, 0])
    err = np.sqrt(np.mean((rate / m - exact) ** 2) / np.mean(exact**2))
    assert err < OPERATOR_TOL[name]
    assert abs(rate.sum()) < 1e-13 * np.abs(rate).sum()
    assert np.all(stiffness > 0)
    # a constant field exchanges nothing
    assert np.abs(pair_exchange(*scheme.conductances(geo), chi, np.ones(n))[0]).max() < 1e-12 * np.abs(rate).max()
    i, j, _ = scheme.conductances(geo)
    assert np.all(i != j) and len(set(zip(np.minimum(i, j), np.maximum(i, j)))) == len(i)   # each pair once


@pytest.mark.parametrize("name", ["dtfe", "sph"])
def test_sine_mode_decays_at_the_diffusion_rate(name):
    """Sub-stepped explicit conduction: amplitude ratio exp(-D k^2 t), D = chi/rho, within 5 %, the same for one
    long step and many short ones; no new extrema (every update a convex combination)."""
    x = jittered_lattice()
    n = len(x)
    m = np.full(n, 1.0 / n)
    scheme = SCHEMES[name](5.0 / 3.0)
    geo = scheme.geometry(x, m, np.ones(3))
    units = UnitSystem(1.0, 1.0, 1.0)
    gamma, mu = 5.0 / 3.0, 1.0
    kappa = 0.05 * K_B / ((gamma - 1.0) * mu * M_H)     # chi = 0.05 in these units
    cond = ThermalConduction(0.0, kappa, gamma, mu, units)
    u0 = 1.0 + 0.1 * np.sin(K * x[:, 0])
    assert np.allclose(cond.chi(u0), 0.05, rtol=1e-12)
    t = 0.5
    assert cond.substeps(scheme, geo, m, u0, t) > 20
    u = cond.apply(scheme, geo, m, u0, t)
    assert u.min() >= u0.min() and u.max() <= u0.max()
    amp = 2.0 * np.mean((u - 1.0) * np.sin(K * x[:, 0])) / 0.1
    assert amp == pytest.approx(np.exp(-0.05 * K**2 * t), rel=0.05)
    assert np.sum(m * u) == pytest.approx(np.sum(m * u0), rel=1e-14)
    steps = u0
    for _ in range(10):
        steps = cond.apply(scheme, geo, m, steps, t / 10)
    assert np.abs(steps - u).max() < 0.02 * 0.1


def test_conductivity_law_and_field_length():
    """kappa = max(2.5e3 T^1/2, floor); lambda_F = sqrt(kappa T / (n^2 Lambda)) scales as kappa^1/2."""
    assert conductivity(1e4) == pytest.approx(2.5e5)
    assert conductivity(1e4, kappa_floor=1e9) == 1e9
    model = DM72(electron_fraction=0.1, zeta=0.0, pe_efficiency=0.05)
    lf = field_length(0.3, 5000.0, model, 1e10)
    assert field_length(0.3, 5000.0, model, 4e10) == pytest.approx(2 * lf)
    assert 3.0e19 < lf < 6.0e19       # ~15 pc: the 64,000-particle spacing of the paper's box


def test_config_section():
    cfg = load_config("configs/ism_two_phase.yaml")
    assert make_conduction({**cfg["Conduction"], "model": "none"}, 5 / 3, 1.27, UnitSystem()) is None
    cond = make_conduction({**cfg["Conduction"], "model": "neutral"}, 5 / 3, 1.27, UnitSystem())
    assert isinstance(cond, ThermalConduction)


@pytest.mark.parametrize("T_hot", [5.0e3, 1.0e13])
def test_substeps_are_the_pair_sums_recomputed_every_substep(T_hot):
    """``apply`` against the plain loop (chi and its harmonic means recomputed in every sub-step, fluxes summed by
    np.bincount), bitwise: with every kappa at its floor (T <= 5000 K, where chi is kept between sub-steps) and
    with hot particles whose kappa_0 T^1/2 exceeds the floor (T up to 1e13 K, where it is recomputed)."""
    x = jittered_lattice(n=8)
    n = len(x)
    m = np.full(n, 1.0 / n)
    scheme = DTFEScheme(5.0 / 3.0)
    geo = scheme.geometry(x, m, np.ones(3))
    units = UnitSystem(1.0, 1.0, 1.0)
    cond = ThermalConduction(2.5e3, 2.5e9, 5.0 / 3.0, 1.27, units)
    T = np.where(x[:, 0] < 0.5, 100.0, T_hot) * (1.0 + 0.1 * np.sin(K * x[:, 1]))
    u0 = T / cond._T_per_u
    dt = 20.0 * float(np.min(m / pair_exchange(*scheme.conductances(geo), cond.chi(u0), u0)[1]))
    assert cond.substeps(scheme, geo, m, u0, dt) > 5
    i, j, G = scheme.conductances(geo)
    u = u0
    steps = cond.substeps(scheme, geo, m, u0, dt)
    for _ in range(steps):
        chi = cond.chi(u)
        coef = G * np.divide(2.0 * chi[i] * chi[j], chi[i] + chi[j], out=np.zeros(len(i)), where=chi[i] + chi[j] > 0)
        flux = coef * (u[j] - u[i])
        u = u + (np.bincount(i, weights=flux, minlength=n) + np.bincount(j, weights=-flux, minlength=n)) * (
            (dt / steps) / m)
    assert cond._at_floor(u0) == (T_hot < 1e12)
    np.testing.assert_array_equal(cond.apply(scheme, geo, m, u0, dt), u)
