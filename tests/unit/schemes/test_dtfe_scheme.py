"""The DTFE scheme (paper Sect. 4): forces, energy equation, viscosity (docs/dtfe.md §4, docs/viscosity.md §1)."""
import numpy as np
import pytest

from dtfehydro.integrator import Integrator, State
from dtfehydro.schemes.dtfe import DTFEScheme


GAMMA = 5.0 / 3.0


def _uniform_pressure(d, n, seed, P0=1.0):
    rng = np.random.default_rng(seed)
    x = rng.random((n, d))
    m = np.full(n, 1.0 / n)
    scheme = DTFEScheme(GAMMA)
    geo = scheme.geometry(x, m, np.ones(d))
    u = P0 / ((GAMMA - 1.0) * geo.density)
    return scheme, geo, State(x, np.zeros((n, d)), m, u, np.arange(n, dtype=np.uint64), np.ones(d))


@pytest.mark.parametrize("d", [2, 3])
def test_zero_force_under_uniform_pressure(d):
    """Random periodic points, uniform P: max |a_i| <= 1e-12 of P (V/N)^((D-1)/D) / m (paper Sect. 4)."""
    n = 3000
    scheme, geo, st = _uniform_pressure(d, n, seed=d)
    F, _ = scheme.forces(geo, st.u, st.v)
    scale = 1.0 * (1.0 / n) ** ((d - 1) / d) / st.m[0]
    assert np.max(np.abs(F / st.m[:, None])) / scale <= 1e-12
    # and 50 steps of the paper's scheme keep every velocity at that level. (Not with conduction: it exists to
    # smooth u across contacts, so a uniform-P state with non-uniform u is, by design, not left at rest; nor with
    # flip relaxation, whose offsets relax to the Voronoi cells and so move the pressures, docs/noise.md §10.)
    integ = Integrator(DTFEScheme(GAMMA, conduction=0.0, flip_relaxation=0.0, residual_viscosity=0.0,
                                  balsara_switch=False), cfl=0.3)
    for _ in range(50):
        integ.step(st, integ.timestep(st))
    vscale = scale * st.t
    assert np.max(np.abs(st.v)) <= 1e-12 * vscale


@pytest.mark.parametrize("d", [2, 3])
def test_linear_pressure_force_is_exact(d):
    """P = P0 + g.x: the force on every interior particle is -g W_i/(D+1) to 1e-12 (docs/dtfe.md §4)."""
    rng = np.random.default_rng(20 + d)
    n = 2000
    x = rng.random((n, d))
    m = rng.uniform(0.5, 1.5, n)
    g = rng.standard_normal(d)
    scheme = DTFEScheme(GAMMA)
    geo = scheme.geometry(x, m, None)
    P = 3.0 + x @ g
    u = P / ((GAMMA - 1.0) * geo.density)
    F, _ = scheme.forces(geo, u, np.zeros((n, d)))
    # interior: every simplex of the star is inside the hull, i.e. not touching a hull particle
    from scipy.spatial import ConvexHull

    hull = np.zeros(n, bool)
    hull[ConvexHull(x).vertices] = True
    touches = np.zeros(n, bool)
    star_hull = hull[geo.tess.simplices].any(axis=1)
    touches[geo.tess.simplices[star_hull].ravel()] = True
    inner = ~touches
    expect = -g[None, :] * geo.W[:, None] / (d + 1)
    err = np.abs(F[inner] - expect[inner]).max() / np.abs(expect[inner]).max()
    assert inner.sum() > n // 2 and err <= 1e-12
    assert np.abs(F.sum(axis=0)).max() <= 1e-13 * np.abs(F).max() * n


def test_viscosity_properties():
    """q_m vanishes for uniform expansion and rigid motion; viscous heating is never negative."""
    rng = np.random.default_rng(1)
    n, d = 1500, 3
    x = 0.2 + 0.6 * rng.random((n, d))
    m = np.full(n, 1.0 / n)
    scheme = DTFEScheme(GAMMA, viscosity_C1=0.5, viscosity_C2=2.0)
    geo = scheme.geometry(x, m, None)
    u = np.ones(n)
    expansion = 0.7 * (x - 0.5)
    omega = np.array([0.3, -1.1, 0.5])
    rigid = np.cross(omega, x - 0.5) + np.array([1.0, 2.0, -0.5])
    assert np.all(scheme.viscous_pressure(geo, u, expansion) == 0.0)
    assert np.max(scheme.viscous_pressure(geo, u, rigid)) <= 1e-12
    compression = -expansion
    q = scheme.viscous_pressure(geo, u, compression)
    assert np.all(q > 0)
    # heating by the viscous part alone: -q dV/dt/(D+1) >= 0 per vertex, for a random velocity field
    v = rng.standard_normal((n, d))
    q = scheme.viscous_pressure(geo, u, v)
    _, work = scheme.forces(geo, u, v)
    heat_total = scheme.internal_energy_rate(geo, work, v)
    heat_ideal = scheme.internal_energy_rate(geo, work._replace(viscosity=np.zeros_like(q)), v)
    assert np.all(heat_total - heat_ideal >= -1e-14 * np.abs(heat_total).max())
    assert np.any(heat_total - heat_ideal > 0)


@pytest.mark.parametrize("d", [2, 3])
def test_continuous_energy_and_momentum_balance(d):
    """sum_i F_i . v_i + sum_i m_i du_i/dt = 0 and sum_i F_i = 0 for random states (exact in continuous time)."""
    rng = np.random.default_rng(30 + d)
    n = 1500
    x = rng.random((n, d))
    m = rng.uniform(0.5, 1.5, n) / n
    v = rng.standard_normal((n, d))
    u = rng.uniform(0.5, 2.0, n)
    scheme = DTFEScheme(GAMMA, 0.5, 2.0)
    geo = scheme.geometry(x, m, np.ones(d))
    F, work = scheme.forces(geo, u, v)
    heat = scheme.internal_energy_rate(geo, work, v)
    assert abs(np.sum(F * v) + heat.sum()) <= 1e-13 * np.sum(np.abs(F * v))
    assert np.abs(F.sum(axis=0)).max() <= 1e-14 * np.abs(F).sum()
