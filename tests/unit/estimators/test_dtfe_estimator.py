"""DTFE densities and the interpolated field (paper Eqs. 4-5; docs/dtfe.md §1-2)."""
import numpy as np
import pytest

from dtfehydro import dtfe_density, dtfe_field, dtfe_interpolate, dtfe_slice
from dtfehydro.estimators.grids import dtfe_grid


@pytest.mark.parametrize("d", [1, 2, 3])
def test_interpolation_reproduces_linear_functions(d):
    """dtfe_interpolate (Eq. 5) is exact for linear functions inside the hull (<= 1e-12)."""
    rng = np.random.default_rng(11)
    x = rng.random((2000, d))
    g, c = rng.standard_normal(d), rng.standard_normal()
    f = x @ g + c
    pts = 0.1 + 0.8 * rng.random((5000, d))
    out = dtfe_interpolate(x, f, pts)
    assert np.all(np.isfinite(out))
    assert np.max(np.abs(out - (pts @ g + c))) < 1e-12 * max(1.0, np.abs(f).max())
    # at the particles the interpolant equals the values; outside the hull it is NaN
    assert np.allclose(dtfe_interpolate(x, f, x[:50]), f[:50], rtol=0, atol=1e-12)
    assert np.isnan(dtfe_interpolate(x, f, np.full((1, d), 2.0))).all()


def test_field_matches_density_at_particles_and_periodic_wrap():
    rng = np.random.default_rng(5)
    x = rng.random((2000, 3))
    rho = dtfe_density(x, 1.0, 1.0)
    assert np.allclose(dtfe_field(x, 1.0, x[:100], 1.0), rho[:100], rtol=1e-10)
    p = rng.random((50, 3))
    assert np.allclose(dtfe_field(x, 1.0, p, 1.0), dtfe_field(x, 1.0, p + np.array([1.0, -2.0, 3.0]), 1.0))


def test_slice_and_grid_conserve_mass():
    """The mean of the interpolated field over a periodic box equals the mean density (within noise)."""
    rng = np.random.default_rng(2)
    x = rng.random((4000, 2))
    img, extent = dtfe_slice(x, 1.0 / 4000, 1.0, npix=128)
    assert img.shape == (128, 128) and extent == (0.0, 1.0, 0.0, 1.0)
    assert abs(img.mean() - 1.0) < 0.02
    grid = dtfe_grid(rng.random((3000, 3)), 1.0 / 3000, 1.0, 24)["density"]
    assert grid.shape == (24, 24, 24) and abs(grid.mean() - 1.0) < 0.03


@pytest.mark.parametrize("bad, match", [
    (np.zeros((0, 3)), "empty"),
    (np.array([[0.1, 0.2, np.nan], [0.3, 0.3, 0.3], [0.5, 0.1, 0.9], [0.2, 0.8, 0.4]]), "NaN"),
    (np.array([[0.1, 0.2, 0.3]] * 2 + [[0.5, 0.5, 0.5], [0.9, 0.1, 0.4], [0.2, 0.7, 0.1]]), "duplicate"),
    (np.array([[0.1, 0.2, 1.3], [0.3, 0.3, 0.3], [0.5, 0.1, 0.9], [0.2, 0.8, 0.4]]), "outside"),
    (np.zeros((5, 4)), "shape"),
])
def test_bad_inputs(bad, match):
    with pytest.raises(ValueError, match=match):
        dtfe_density(bad, 1.0, 1.0)
