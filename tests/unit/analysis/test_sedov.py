"""The Sedov-Taylor similarity solution, its set-up and its errors (dtfehydro.ics.sedov_solution,
dtfehydro.analysis.sedov, dtfehydro.ics.sedov; docs/multid.md §3)."""
import numpy as np
import pytest
from scipy import integrate

from dtfehydro.ics import sedov_solution as sedov
from dtfehydro.analysis.sedov import sedov_errors
from dtfehydro.ics.sedov import sedov as sedov_ics
from dtfehydro.estimators.dtfe import dtfe_density
from dtfehydro.io.snapshot import Snapshot


CASES = [(5.0 / 3.0, 2), (5.0 / 3.0, 3), (1.4, 2), (1.4, 3), (5.0 / 3.0, 1), (1.4, 1), (1.2, 3), (2.5, 2)]


def test_xi0_literature_values():
    # docs/multid.md §3: xi0(5/3, 3D) = 1.15167
    assert sedov.xi0(5.0 / 3.0, 3) == pytest.approx(1.15167, abs=1e-4)
    # Landau & Lifshitz §106 quote 1.033 for gamma = 7/5; Kamm & Timmes (2007) / Kamm (2000) tabulate
    # alpha = 0.8511 -> xi0 = 1.03277
    assert sedov.xi0(1.4, 3) == pytest.approx(1.0328, abs=1e-4)
    assert sedov.energy_alpha(1.4, 3) == pytest.approx(0.8511, abs=2e-4)
    # cylindrical gamma = 1.4: alpha = 0.9840 (Kamm 2000, Kamm & Timmes 2007)
    assert sedov.energy_alpha(1.4, 2) == pytest.approx(0.9840, abs=2e-4)
    # planar gamma = 1.4: Kamm & Timmes' alpha = 0.5385 counts one side of the slab; E here is the total of
    # both sides, so alpha = 2 * 0.5385
    assert sedov.energy_alpha(1.4, 1) == pytest.approx(2 * 0.5385, abs=5e-4)
    # spherical gamma = 5/3: alpha = 0.4936
    assert sedov.energy_alpha(5.0 / 3.0, 3) == pytest.approx(0.4936, abs=2e-4)
    for g, d in CASES:
        assert sedov.energy_alpha(g, d) == pytest.approx(sedov.xi0(g, d) ** -(d + 2), rel=1e-14)


@pytest.mark.parametrize("gamma,dim", CASES)
def test_energy_integral(gamma, dim):
    """sigma_j int_0^R (rho v^2/2 + P/(gamma-1)) r^(j-1) dr = E to 1e-6."""
    E, rho0, t = 2.5, 1.3, 0.7
    R = float(sedov.shock_radius(t, E, rho0, gamma, dim))
    sig = {1: 2.0, 2: 2 * np.pi, 3: 4 * np.pi}[dim]

    def f(r):
        p = sedov.sedov_profile(np.array([r]), t, E, rho0, gamma, dim)
        e = 0.5 * p.rho * p.v ** 2 + p.P / (gamma - 1.0)
        return float(e[0]) * sig * r ** (dim - 1)

    val, _ = integrate.quad(f, 0.0, R, epsabs=0, epsrel=1e-10, limit=400, points=[0.5 * R, 0.9 * R, 0.99 * R])
    assert val == pytest.approx(E, rel=1e-6)


@pytest.mark.parametrize("gamma,dim", CASES)
def test_rankine_hugoniot(gamma, dim):
    """Strong-shock jump conditions at r = R, the ambient state just outside."""
    E, rho0, t = 1.0, 1.0, 1.0
    R = float(sedov.shock_radius(t, E, rho0, gamma, dim))
    Rd = float(sedov.shock_velocity(t, E, rho0, gamma, dim))
    assert Rd == pytest.approx(2.0 / (dim + 2) * R / t, rel=1e-14)
    p = sedov.sedov_profile(np.array([R, R * (1 + 1e-12)]), t, E, rho0, gamma, dim)
    g = gamma
    assert p.rho[0] == pytest.approx((g + 1) / (g - 1) * rho0, rel=1e-10)
    assert p.v[0] == pytest.approx(2 / (g + 1) * Rd, rel=1e-10)
    assert p.P[0] == pytest.approx(2 / (g + 1) * rho0 * Rd ** 2, rel=1e-10)
    assert p.rho[1] == rho0 and p.v[1] == 0 and p.P[1] == 0 and p.u[1] == 0
    rho2, v2, P2 = sedov.post_shock_state(t, E, rho0, gamma, dim)
    assert (rho2, v2, P2) == pytest.approx((p.rho[0], p.v[0], p.P[0]), rel=1e-10)


@pytest.mark.parametrize("gamma,dim", CASES)
def test_monotone_density_to_zero(gamma, dim):
    """Density rises monotonically from 0 at the centre; velocity 0 and pressure finite there."""
    E, rho0, t = 1.0, 1.0, 1.0
    R = float(sedov.shock_radius(t, E, rho0, gamma, dim))
    r = np.linspace(0, R, 20001)
    p = sedov.sedov_profile(r, t, E, rho0, gamma, dim)
    assert p.rho[0] == 0.0
    assert np.all(np.diff(p.rho) > 0)
    assert p.rho[1] < 1e-6 * p.rho[-1]
    assert p.v[0] == 0.0 and p.P[0] > 0 and np.isfinite(p.P[0])
    assert np.all(p.P > 0)
    p_small = sedov.sedov_profile(np.array([1e-9 * R]), t, E, rho0, gamma, dim)
    assert p_small.P[0] == pytest.approx(p.P[0], rel=1e-6)


@pytest.mark.parametrize("gamma,dim", CASES)
def test_similarity_odes(gamma, dim):
    """The profile satisfies the Euler equations in self-similar form.

    With lam = r/R, v = Rd lam V, c^2 = Rd^2 lam^2 Z, rho = rho0 G and ' = d/dln(lam): continuity
    (V-1) G'/G + V' + j V = 0, entropy -j + (V-1)(2 + Z'/Z + (1-gamma) G'/G) = 0, momentum
    -j V/2 + (V-1)(V + V') + Z/gamma (G'/G + Z'/Z + 2) = 0, and the energy integral
    Z = gamma (gamma-1)(1-V) V^2 / (2 (gamma V - 1)).
    """
    j = dim
    s = np.linspace(np.log(0.05), np.log(0.98), 200)
    h = 1e-5

    def fields(sv):
        lam = np.exp(sv)
        G, F, H = sedov.similarity_functions(lam, gamma, dim)
        V = F / lam
        Z = gamma * H / (G * lam ** 2)
        return np.log(G), V, np.log(Z)

    lg0, V0, lz0 = fields(s)
    lgp, Vp, lzp = fields(s + h)
    lgm, Vm, lzm = fields(s - h)
    dG = (lgp - lgm) / (2 * h)
    dV = (Vp - Vm) / (2 * h)
    dZ = (lzp - lzm) / (2 * h)
    Z = np.exp(lz0)
    cont = (V0 - 1) * dG + dV + j * V0
    ent = -j + (V0 - 1) * (2 + dZ + (1 - gamma) * dG)
    mom = -j * V0 / 2 + (V0 - 1) * (V0 + dV) + Z / gamma * (dG + dZ + 2)
    # the momentum residual is scaled by (1 + Z): Z grows towards the centre and multiplies the
    # finite-difference error there
    for res in (cont, ent, mom / (1 + Z)):
        assert np.max(np.abs(res)) < 1e-6
    lhs = Z * (gamma * V0 - 1)
    rhs = gamma * (gamma - 1) * (1 - V0) * V0 ** 2 / 2
    ok = gamma * V0 - 1 > 1e-6  # gamma V - 1 recovered from F/lam loses digits very near the centre
    assert ok.sum() > 20
    assert np.allclose(lhs[ok], rhs[ok], rtol=1e-8)


def test_scaling_and_shapes():
    g, d = 5.0 / 3.0, 2
    R1 = sedov.shock_radius(1.0, 1.0, 1.0, g, d)
    R2 = sedov.shock_radius(2.0, 3.0, 0.5, g, d)
    assert R2 / R1 == pytest.approx((3.0 * 4.0 / 0.5) ** 0.25, rel=1e-14)
    r = np.random.default_rng(1).uniform(0, 1.5, size=(7, 5))
    p = sedov.sedov_profile(r, 1.0, 1.0, 1.0, g, d)
    assert p.rho.shape == r.shape and p.P.dtype == np.float64
    # self-similarity: the profile at (t1, lam R(t1)) equals the one at (t2, lam R(t2)), v scaled by R/t
    t1, t2 = 0.3, 0.9
    Ra = sedov.shock_radius(t1, 1, 1, g, d)
    Rb = sedov.shock_radius(t2, 1, 1, g, d)
    lam = np.linspace(0.01, 1, 50)
    pa = sedov.sedov_profile(lam * Ra, t1, 1, 1, g, d)
    pb = sedov.sedov_profile(lam * Rb, t2, 1, 1, g, d)
    assert np.allclose(pa.rho, pb.rho, rtol=1e-12)
    assert np.allclose(pa.v * t1 / Ra, pb.v * t2 / Rb, rtol=1e-12)


def test_internal_energy_and_scalar_input():
    p = sedov.sedov_profile(np.linspace(0.01, 1.2, 100), 1.0, 1.0, 1.0, 1.4, 3)
    inside = p.rho > 1.0 + 1e-12
    assert np.allclose(p.u[inside], p.P[inside] / (0.4 * p.rho[inside]))
    q = sedov.sedov_profile(0.5, 1.0, 1.0, 1.0, 1.4, 3)
    assert np.ndim(q.rho) == 0 and q.u == pytest.approx(q.P / (0.4 * q.rho))


def test_bad_input():
    with pytest.raises(ValueError):
        sedov.xi0(2.0, 3)
    with pytest.raises(ValueError):
        sedov.xi0(1.4, 4)
    with pytest.raises(ValueError):
        sedov.sedov_profile([-0.1], 1.0, 1.0, 1.0, 1.4, 3)
    with pytest.raises(ValueError):
        sedov.sedov_profile([0.1], 0.0, 1.0, 1.0, 1.4, 3)


def test_initial_conditions_energy():
    """SWIFT's set-up: uniform mass, E shared by the n_inject particles nearest the centre, P0 elsewhere."""
    rng = np.random.default_rng(2)
    x = rng.random((4000, 3))
    gamma, E, P0 = 5.0 / 3.0, 1.0, 1e-6
    snap = sedov_ics(x, np.ones(3), gamma, energy=E, P0=P0, n_inject=15)
    m = snap.masses
    assert np.allclose(m, 1.0 / 4000) and m.sum() == pytest.approx(1.0, rel=1e-14)
    hot = snap.internal_energy > 1.0
    assert hot.sum() == 15
    r = np.linalg.norm(x - 0.5, axis=1)
    assert r[hot].max() < r[~hot].min()
    assert np.sum(m[hot] * snap.internal_energy[hot]) == pytest.approx(E, rel=1e-14)
    assert np.allclose(snap.internal_energy[~hot], P0 / ((gamma - 1.0) * 1.0), rtol=1e-14)
    assert snap.attrs["energy"] == E and snap.attrs["rho0"] == 1.0


def test_resolved_start_is_the_similarity_solution():
    """A start at t0 > 0: total energy E, the ambient particles untouched, the exact radial velocities, each
    moved particle at the radius of its mass coordinate, and the DTFE densities' shock within 2 % of R(t0)."""
    k = 28  # a slightly jittered lattice: a DTFE density without the scatter of random points
    x = (np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) / k
    x += 1e-3 / k * np.random.default_rng(4).standard_normal(x.shape)
    gamma, E, t0 = 5.0 / 3.0, 1.0, 0.03
    snap = sedov_ics(x, np.ones(3), gamma, energy=E, P0=1e-6, t0=t0)
    m = snap.masses
    total = np.sum(m * (snap.internal_energy + 0.5 * np.sum(snap.velocities ** 2, axis=1)))
    assert total == pytest.approx(E + 1.5e-6 * np.sum(m[snap.internal_energy < 1e-5]), rel=1e-12)
    R0 = float(sedov.shock_radius(t0, E, 1.0, gamma, 3))
    sep = snap.positions - 0.5
    r = np.linalg.norm(sep, axis=1)
    outside = np.linalg.norm(x - 0.5, axis=1) >= R0
    assert np.array_equal(snap.positions[outside], x[outside]) and not snap.velocities[outside].any()
    radial = np.sum(snap.velocities * sep, axis=1) / r
    exact = sedov.sedov_profile(r[~outside], t0, E, 1.0, gamma, 3)
    assert np.allclose(radial[~outside], exact.v, rtol=1e-12)
    assert snap.time == t0
    snap.density = dtfe_density(snap.positions, m, np.ones(3))
    assert abs(sedov_errors(snap)["shock_radius_error"]) < 0.02
    # each moved particle sits where the exact mass inside it equals the uniform mass inside where it was
    moved = np.flatnonzero(~outside)[::97]
    for i in moved:
        inner = integrate.quad(lambda q: 4.0 * np.pi * q * q * sedov.sedov_profile(np.array([q]), t0, E, 1.0, gamma,
                                                                                3).rho[0], 0.0, r[i], limit=200)[0]
        assert inner == pytest.approx(4.0 / 3.0 * np.pi * np.linalg.norm(x[i] - 0.5) ** 3, rel=1e-5, abs=1e-9)


def test_sedov_errors_on_the_exact_profile():
    """Particles carrying the exact density give the exact shock radius and a small profile L1."""
    gamma, E, t = 5.0 / 3.0, 1.0, 0.05
    rng = np.random.default_rng(3)
    x = rng.random((60000, 3))
    r = np.linalg.norm(x - 0.5, axis=1)
    rho = sedov.sedov_profile(r, t, E, 1.0, gamma, 3).rho
    snap = Snapshot.from_arrays(x, 1.0 / len(x), box=np.ones(3), time=t, density=rho, gamma=gamma,
                                attrs={"energy": E, "rho0": 1.0})
    res = sedov_errors(snap)
    # measured: R error -0.0012 (the bins are 2 % of R wide), L1 0.0024, peak 3.37 (the shell mean of the
    # steep post-shock profile over the outermost bin below R)
    assert res["shock_radius_exact"] == pytest.approx(0.3474, abs=1e-4)  # configs/sedov_3d.yaml
    assert abs(res["shock_radius_error"]) < 0.005
    assert res["l1_density_profile"] < 0.01
    assert res["peak_density_exact"] == pytest.approx(4.0) and 3.0 < res["peak_density"] < 4.0
    # a blast 10 % too large is measured as such, and fails the profile bound
    snap.positions = 0.5 + 1.1 * (x - 0.5)
    res = sedov_errors(snap)
    assert res["shock_radius_error"] == pytest.approx(0.1, abs=0.005) and res["l1_density_profile"] > 0.1
