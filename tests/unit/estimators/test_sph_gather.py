"""The gather SPH density in pynbody's convention (dtfehydro.estimators.sph.sph_gather_density)."""
import numpy as np
import pytest

from dtfehydro.estimators.kernels import m4_kernel
from dtfehydro.estimators.sph import sph_gather_density


def pair_distances(x, box=None):
    d = x[:, None, :] - x[None, :, :]
    if box is not None:
        d -= box * np.round(d / box)
    return np.sqrt(np.sum(d * d, axis=-1))


@pytest.mark.parametrize("dim,n", [(1, 300), (2, 400), (3, 500)])
@pytest.mark.parametrize("periodic", [False, True])
def test_gather_density_matches_brute_force(dim, n, periodic):
    """h_i = (distance to the N-th nearest, i itself first) / 2 and rho_i = sum_j m_j W(r_ij, h_i)."""
    rng = np.random.default_rng(20 + dim + periodic)
    box = np.array([1.0, 1.2, 0.8][:dim]) if periodic else None
    x = rng.random((n, dim)) * (box if periodic else 1.0)
    m = rng.uniform(0.5, 1.5, n)
    nn = {1: 5, 2: 14, 3: 32}[dim]
    rho, h = sph_gather_density(x, m, box, n_neighbours=nn)
    r = pair_distances(x, box)
    np.testing.assert_allclose(h, 0.5 * np.sort(r, axis=1)[:, nn - 1], rtol=1e-14)
    np.testing.assert_allclose(rho, m4_kernel(r, h[:, None], dim) @ m, rtol=1e-12)
    assert np.all(np.sum(r <= 2 * h[:, None], axis=1) == nn)


def test_gather_density_errors():
    with pytest.raises(ValueError, match="at least n_neighbours"):
        sph_gather_density(np.random.default_rng(0).random((10, 3)), 1.0, n_neighbours=11)
    with pytest.raises(ValueError, match="half the periodic box"):
        sph_gather_density(np.random.default_rng(0).random((50, 3)), 1.0, box=1.0, n_neighbours=40)


def test_gather_density_equals_pynbody():
    """pynbody's ``rho`` (its kd-tree, 0.5 x the distance to the N-th neighbour, cubic spline) to round-off."""
    pynbody = pytest.importorskip("pynbody")
    rng = np.random.default_rng(1)
    x = rng.random((8000, 3))
    m = rng.uniform(0.5, 1.5, len(x))
    sph = pynbody.config["sph"]
    saved = sph["smooth-particles"]
    sph["smooth-particles"] = 40
    try:
        snap = pynbody.new(dm=len(x))
        snap["pos"] = x
        snap["mass"] = m
        snap.properties["boxsize"] = 1.0
        rho_p, h_p = np.asarray(snap["rho"]), np.asarray(snap["smooth"])
    finally:
        sph["smooth-particles"] = saved
    rho, h = sph_gather_density(x, m, np.ones(3), n_neighbours=40)
    assert np.max(np.abs(h / h_p - 1)) < 1e-13
    assert np.max(np.abs(rho / rho_p - 1)) < 1e-10
