"""The Kelvin-Helmholtz set-up, the linear growth rate and McNally et al.'s mode amplitude
(dtfehydro.ics.kelvin_helmholtz, dtfehydro.analysis.kelvin_helmholtz; docs/multid.md §4)."""
import numpy as np
import pytest

from dtfehydro.analysis.kelvin_helmholtz import growth_rate, kh_history, linear_growth_rate, mode_amplitude
from dtfehydro.ics.kelvin_helmholtz import STRIP, WAVENUMBER, kelvin_helmholtz, seed_velocity
from dtfehydro.ics.lattices import equal_mass_two_density
from dtfehydro.io.snapshot import Snapshot


K = 4 * np.pi
GAMMA = 5.0 / 3.0


def _grid(n=512):
    g = (np.arange(n) + 0.5) / n
    X, Y = np.meshgrid(g, g, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel()])


def _nearest_interface_dist(y):
    return np.minimum(np.abs(y - 0.25), np.abs(y - 0.75))


def _vel(x, vy):
    v = np.zeros_like(x)
    v[:, 0] = 0.3  # irrelevant for the diagnostic
    v[:, 1] = vy
    return v


def _amp(x, v, volumes=None):
    return mode_amplitude(x, v, np.ones(len(x)) if volumes is None else volumes)


def test_constants_and_seed():
    """SWIFT's KelvinHelmholtz_2D seed: v_y = 0.1 sin(4 pi x) [sum of Gaussians at y = 0.25, 0.75],
    s = 0.05/sqrt(2)."""
    assert WAVENUMBER == K and tuple(STRIP) == (0.25, 0.75)
    x = np.array([[0.1, 0.5], [0.3, 0.1], [0.125, 0.25 + 1e-9], [0.125, 0.75], [0.0, 0.9]])
    s = 0.05 / np.sqrt(2)

    def g(y):
        return np.exp(-(y - 0.25) ** 2 / (2 * s ** 2)) + np.exp(-(y - 0.75) ** 2 / (2 * s ** 2))

    vy = seed_velocity(x)
    assert vy == pytest.approx(0.1 * np.sin(K * x[:, 0]) * g(x[:, 1]))
    assert vy[3] == pytest.approx(0.1 * (1 + np.exp(-0.25 / (2 * s * s))))
    assert seed_velocity(x, amplitude=0.3) == pytest.approx(3 * vy)


def test_initial_conditions():
    """Strip rho = 2, v_x = +0.5; outside rho = 1, v_x = -0.5; P = 2.5 from the nominal densities; equal
    masses; momentum (rho_strip - rho_outer) / 4 = 0.25 to the lattice's density error."""
    snap = kelvin_helmholtz(64, GAMMA)
    x, v = snap.positions, snap.velocities
    strip = (x[:, 1] >= 0.25) & (x[:, 1] < 0.75)
    assert np.ptp(snap.masses) == 0 and snap.masses.sum() == pytest.approx(1.5, rel=2e-3)
    assert np.all(v[strip, 0] == 0.5) and np.all(v[~strip, 0] == -0.5)
    assert np.allclose(v[:, 1], seed_velocity(x), rtol=0, atol=0)
    rho = np.where(strip, 2.0, 1.0)
    assert np.allclose((GAMMA - 1.0) * rho * snap.internal_energy, 2.5, rtol=1e-14)
    assert np.sum(snap.masses * v[:, 0]) == pytest.approx(0.25, rel=4e-3)
    assert snap.attrs["rho_strip"] == 2.0 and snap.attrs["rho_outer"] == 1.0 and snap.attrs["shear"] == 1.0


def test_growth_rate():
    """Chandrasekhar (1961) §101: sigma = k |dv| sqrt(rho1 rho2)/(rho1 + rho2) = 4 pi sqrt(2)/3 = 5.92."""
    s = linear_growth_rate(K, 1.0, 1.0, 2.0)
    assert s == pytest.approx(4 * np.pi * np.sqrt(2) / 3, rel=1e-14)
    assert s == pytest.approx(5.92, abs=5e-3) and 1 / s == pytest.approx(0.169, abs=5e-4)
    assert linear_growth_rate(K, -1.0, 2.0, 1.0) == s
    # equal densities: sigma = k |dv| / 2
    assert linear_growth_rate(2.0, 3.0, 1.0, 1.0) == pytest.approx(3.0)


def test_growth_rate_fit():
    """A pure exponential gives its rate; the fit stops at the end of the linear phase (M >= 0.3)."""
    t = np.arange(0.0, 1.0, 0.05)
    amp = 0.01 * np.exp(4.0 * t)
    rate, (t0, t1) = growth_rate(t, amp)
    assert rate == pytest.approx(4.0, rel=1e-10) and t1 - t0 == pytest.approx(0.15)
    # exponential growth that saturates: the steepest window before saturation
    sat = np.where(t < 0.5, 0.001 * np.exp(8.0 * t), 0.001 * np.exp(4.0) * (1 + 0.1 * (t - 0.5)))
    rate, (t0, t1) = growth_rate(t, sat)
    assert rate == pytest.approx(8.0, rel=1e-10) and t1 < 0.5


def test_history_recovers_the_linear_rate():
    """Snapshots whose v_y grows at the linear rate give rate_ratio = 1 and tau_KH = 1/sigma."""
    lat = equal_mass_two_density(64)
    sigma = linear_growth_rate(K, 1.0, 2.0, 1.0)
    snaps = []
    for t in np.arange(0.0, 0.5, 0.05):
        v = np.zeros_like(lat.pos)
        v[:, 1] = seed_velocity(lat.pos, amplitude=0.01 * np.exp(sigma * t))
        snaps.append(Snapshot.from_arrays(lat.pos, lat.mass, velocities=v, box=np.ones(2), time=t,
                                          density=lat.mass / lat.volume, gamma=GAMMA,
                                          attrs={"rho_strip": 2.0, "rho_outer": 1.0, "shear": 1.0}))
    h = kh_history(snaps)
    assert h["linear_rate"] == pytest.approx(sigma) and h["tau_kh"] == pytest.approx(1 / sigma)
    assert h["rate_ratio"] == pytest.approx(1.0, rel=1e-8)


def test_amplitude_eigenfunction_profile():
    """v_y = A sin(kx) exp(-k|y - y_I|) on a uniform grid: McNally's normalisation returns the e-weighted mean
    of the profile, int e^2 / int e = (1 + exp(-pi))/2 in the unit box."""
    x = _grid(512)
    A = 0.037
    e = np.exp(-K * _nearest_interface_dist(x[:, 1]))
    v = _vel(x, A * np.sin(K * x[:, 0]) * e)
    assert _amp(x, v) == pytest.approx(A * (1 + np.exp(-np.pi)) / 2, rel=1e-4)


def test_amplitude_uniform_profile():
    """v_y = A sin(kx) independent of y: M = A."""
    x = _grid(256)
    A = 0.02
    assert _amp(x, _vel(x, A * np.sin(K * x[:, 0]))) == pytest.approx(A, rel=1e-8)


def test_zero_and_phase():
    x = _grid(256)
    assert _amp(x, np.zeros_like(x)) == 0.0
    e = np.exp(-K * _nearest_interface_dist(x[:, 1]))
    amps = [_amp(x, _vel(x, 0.01 * np.sin(K * x[:, 0] + phi) * e)) for phi in (0.0, 0.4, np.pi / 2, 2.5)]
    assert np.ptp(amps) < 1e-10 * amps[0]
    # other wavelengths are rejected
    assert _amp(x, _vel(x, 0.01 * np.sin(2 * K * x[:, 0]) * e)) < 1e-12


def test_mirror_definition():
    """The nearest-interface weight is McNally's mirrored exp(-4 pi |y - 0.25|) (y < 0.5) and
    exp(-4 pi |(1 - y) - 0.25|) (y >= 0.5); M = 2 sqrt(s^2 + c^2)/d with volume weights."""
    x = _grid(64)
    y = x[:, 1]
    e_mc = np.where(y < 0.5, np.exp(-K * np.abs(y - 0.25)), np.exp(-K * np.abs((1 - y) - 0.25)))
    rng = np.random.default_rng(2)
    vy = rng.normal(size=len(x))
    w = rng.uniform(0.5, 1.5, len(x))
    s = np.sum(w * vy * np.sin(K * x[:, 0]) * e_mc)
    c = np.sum(w * vy * np.cos(K * x[:, 0]) * e_mc)
    d = np.sum(w * e_mc)
    assert _amp(x, _vel(x, vy), w) == pytest.approx(2 * np.sqrt((s / d) ** 2 + (c / d) ** 2), rel=1e-12)


def test_volume_weights_on_two_density_lattice():
    """On the equal-mass KH lattice the m/rho weights recover the continuum value of the diagnostic (the
    SWIFT seed: M(t = 0) = 0.04219); equal weights over-count the dense strip."""
    lat = equal_mass_two_density(128)
    v = _vel(lat.pos, seed_velocity(lat.pos))
    M_vol = _amp(lat.pos, v, lat.volume)
    xg = _grid(512)
    M_ref = _amp(xg, _vel(xg, seed_velocity(xg)))
    assert M_ref == pytest.approx(0.04219, rel=1e-3)
    assert M_vol == pytest.approx(M_ref, rel=1e-3)
    # a y-independent mode: A with any weights (every lattice row sums sin^2 to n/2)
    A = 0.05
    vu = _vel(lat.pos, A * np.sin(K * lat.pos[:, 0]))
    assert _amp(lat.pos, vu, lat.volume) == pytest.approx(A, rel=1e-10)
    # the mode in the strip only: the e-weights of the strip and the outside are equal, so the continuum
    # value is A/2; equal weights count the strip twice (4/3 of it)
    vs = _vel(lat.pos, np.where(lat.in_strip, A * np.sin(K * lat.pos[:, 0]), 0.0))
    assert _amp(lat.pos, vs, lat.volume) == pytest.approx(A / 2, rel=1e-3)
    assert _amp(lat.pos, vs) == pytest.approx(2 * A / 3, rel=1e-3)
