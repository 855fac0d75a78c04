"""The Voronoi (VPH) scheme: zero force under uniform pressure, exact -V grad P for a linear pressure,
exact conservation, and 1D identical to the DTFE scheme (docs/voronoi.md §3)."""
import numpy as np
import pytest

from dtfehydro.integrator import Integrator, State
from dtfehydro.schemes.dtfe import DTFEScheme
from dtfehydro.schemes.vph import VPHScheme


def _random_periodic(n, dim, seed):
    """VPH geometry of n random points in the periodic unit box."""
    x = np.random.default_rng(seed).random((n, dim))
    scheme = VPHScheme(5 / 3)
    return x, scheme, scheme.geometry(x, np.full(n, 1.0 / n), np.ones(dim))


@pytest.mark.parametrize("dim", [2, 3])
def test_zero_force_under_uniform_pressure(dim):
    n = 1500
    x, scheme, geo = _random_periodic(n, dim, 2)
    assert abs(np.sum(1.0 / n / geo.density) - 1.0) < 1e-12  # sum m/rho = V_box
    u = 2.0 / ((5 / 3 - 1.0) * geo.density)
    F, _ = scheme.forces(geo, u, np.zeros((n, dim)))
    assert np.abs(F).max() < 1e-12 * 2.0 * (1.0 / n) ** (1.0 - 1.0 / dim)


@pytest.mark.parametrize("dim", [2, 3])
def test_linear_pressure_gives_minus_volume_times_gradient(dim):
    n = 3000
    x, scheme, geo = _random_periodic(n, dim, 3)
    g = np.array([0.3, -0.2, 0.1])[:dim]
    u = (5.0 + x @ g) / ((5 / 3 - 1.0) * geo.density)
    F, _ = scheme.forces(geo, u, np.zeros((n, dim)))
    inner = np.all((x > 0.2) & (x < 0.8), axis=1)  # away from the periodic jump of the linear field
    scale = np.abs(g).max() * geo.volumes.mean()
    assert np.abs(F[inner] + geo.volumes[inner, None] * g).max() < 1e-9 * scale


@pytest.mark.parametrize("options", [{}, {"viscosity_switch": True, "conduction": 1.0, "regularisation": 0.1}])
def test_conservation_in_a_shocked_box(shocked_box_run, options):
    c0, c = shocked_box_run(VPHScheme(5 / 3, **options), 1e-13)
    assert c["internal"] > c0["internal"]  # the shocks heat the gas


def test_one_dimensional_vph_is_the_dtfe_scheme_without_viscosity():
    """In 1D the Voronoi cell is half the two gaps, W_i / 2: both schemes give the same inviscid forces."""
    rng = np.random.default_rng(4)
    n = 200
    x = np.sort(rng.random(n))[:, None]
    m = np.full(n, 1.0 / n)
    u = rng.uniform(1.0, 2.0, n)
    a, b = VPHScheme(1.4, 0.0, 0.0), DTFEScheme(1.4, 0.0, 0.0)
    ga, gb = a.geometry(x, m, np.ones(1)), b.geometry(x, m, np.ones(1))
    assert np.allclose(ga.density, gb.density, rtol=1e-13)
    v = np.zeros((n, 1))
    assert np.allclose(a.forces(ga, u, v)[0], b.forces(gb, u, v)[0], rtol=1e-12, atol=1e-14)


def test_kinetic_and_rebuilt_tessellations_give_the_same_run():
    rng = np.random.default_rng(7)
    n = 800

    def run(retri):
        st = State(rng_copy.random((n, 3)), 0.3 * rng_copy.standard_normal((n, 3)), np.full(n, 1.0 / n),
                   np.ones(n), np.arange(n, dtype=np.uint64), np.ones(3))
        integ = Integrator(VPHScheme(5 / 3, retriangulation=retri))
        for _ in range(5):
            integ.step(st, integ.timestep(st))
        return st.x, st.v, st.u

    rng_copy = np.random.default_rng(7)
    a = run("kinetic")
    rng_copy = np.random.default_rng(7)
    b = run("rebuild")
    assert all(np.array_equal(p, q) for p, q in zip(a, b))
    del rng
