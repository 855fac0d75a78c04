"""DTFE fields on grids (estimators/grids.py; docs/grids.md) and the comparison methods (estimators/assignment.py)."""
import numba
import numpy as np
import pytest

from dtfehydro.estimators.assignment import assign_grid, sph_grid
from dtfehydro.estimators.grids import FIELDS, dtfe_grid, grid_geometry, velocity_derivatives

ALL = FIELDS


def _linear(d, n=1500, seed=3):
    rng = np.random.default_rng(seed)
    x = rng.random((n, d))
    a, b = rng.standard_normal((d, d)), rng.standard_normal(d)
    g, c = rng.standard_normal(d), rng.standard_normal()
    return x, a, b, g, c


def _exact(a):
    """velocity_gradient, divergence, vorticity (curl), shear of v = A x + b, written out by hand."""
    d = len(a)
    theta = np.trace(a)
    curl = (np.array([a[2, 1] - a[1, 2], a[0, 2] - a[2, 0], a[1, 0] - a[0, 1]]) if d == 3 else a[1, 0] - a[0, 1])
    return {"velocity_gradient": a, "divergence": theta, "vorticity": curl,
            "shear": 0.5 * (a + a.T) - theta / d * np.eye(d)}


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("d", [2, 3])
def test_linear_velocity_is_exact(d, periodic):
    """v = A x + b and a linear scalar: velocity, gradient, divergence (tr A), vorticity, shear and the scalar
    equal the analytic values to <= 1e-10 inside the hull (periodic: in a region away from the box faces,
    where the linear field of the particles is continuous)."""
    x, a, b, g, c = _linear(d)
    region = [0.25, 0.75] * d if periodic else [0.15, 0.85] * d
    out = dtfe_grid(x, 1.0, 1.0 if periodic else None, (7, 6, 5)[:d], velocities=x @ a.T + b, region=region,
                    fields=ALL, scalars={"s": x @ g + c})
    pts = grid_geometry(d, (7, 6, 5)[:d], region=region).points()
    dims = (7, 6, 5)[:d]
    assert np.max(np.abs(out["velocity"] - (pts @ a.T + b).reshape(dims + (d,)))) <= 1e-10
    assert np.max(np.abs(out["s"] - (pts @ g + c).reshape(dims))) <= 1e-10
    for name, want in _exact(a).items():
        assert out[name].shape == dims + np.shape(want), name
        assert np.max(np.abs(out[name] - want)) <= 1e-10, name
    assert out["density"].shape == dims and np.all(out["density"] > 0)


def test_outside_the_hull_is_nan_and_derivatives_identities():
    x, a, b, _, _ = _linear(3, n=400)
    out = dtfe_grid(x, 1.0, None, 6, velocities=x @ a.T + b, region=[-0.5, 1.5] * 3, fields=("density", "shear"))
    corner = out["density"][0, 0, 0]
    assert np.isnan(corner) and np.isnan(out["shear"][0, 0, 0]).all()
    assert np.isfinite(out["density"][2:4, 2:4, 2:4]).all()
    rng = np.random.default_rng(0)
    grad = rng.standard_normal((5, 3, 3))
    der = velocity_derivatives(grad)
    sh = der["shear"]
    assert np.allclose(np.trace(sh, axis1=-2, axis2=-1), 0, atol=1e-14) and np.allclose(sh, np.swapaxes(sh, 1, 2))
    spin = 0.5 * (grad - np.swapaxes(grad, 1, 2))
    assert np.allclose(sh + der["divergence"][:, None, None] / 3 * np.eye(3) + spin, grad, atol=1e-14)
    assert np.allclose(der["vorticity"][:, 2], 2 * spin[:, 1, 0])


@pytest.mark.parametrize("d", [2, 3])
def test_cell_average_of_a_linear_density_is_the_cell_mean(d):
    """Averaging S samples per cell of a linear field f = c + g.x: the cell mean is f at the centre, and
    the Monte Carlo error per cell has the standard deviation sigma = (sum_k (g_k h_k)^2 / 12 / S)^1/2; every
    cell is within 6 sigma and the rms error over the cells is sigma within 25%."""
    x, _, _, g, c = _linear(d, n=1500 if d == 2 else 3000)
    samples, n = 16, (16 if d == 2 else 8)
    region = [0.2, 0.8] * d
    out = dtfe_grid(x, 1.0, None, n, region=region, average=True, samples=samples, density=x @ g + c)
    geom = grid_geometry(d, n, region=region)
    err = out["density"].ravel() - (geom.points() @ g + c)
    sigma = np.sqrt(np.sum((g * geom.cell) ** 2) / 12.0 / samples)
    assert np.max(np.abs(err)) < 6 * sigma
    assert 0.75 < np.sqrt(np.mean(err**2)) / sigma < 1.25


def test_cell_averages_are_deterministic():
    """Same inputs give bitwise-identical averages (and TSC grids), also on one thread; another seed gives
    other samples."""
    x, a, b, _, _ = _linear(3, n=1000)
    kw = dict(velocities=x @ a.T + b + np.sin(7 * x), fields=ALL, average=True, samples=3)
    one = dtfe_grid(x, 1.0, 1.0, 6, **kw)
    again = dtfe_grid(x, 1.0, 1.0, 6, **kw)
    tsc = assign_grid(x, 1.0, 1.0, 6, scheme="tsc")["density"]
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        serial = dtfe_grid(x, 1.0, 1.0, 6, **kw)
        assert np.array_equal(assign_grid(x, 1.0, 1.0, 6, scheme="tsc")["density"], tsc)
    finally:
        numba.set_num_threads(threads)
    for name in one:
        assert np.array_equal(one[name], again[name]) and np.array_equal(one[name], serial[name]), name
    assert not np.array_equal(one["velocity"], dtfe_grid(x, 1.0, 1.0, 6, seed=1, **kw)["velocity"])


@pytest.mark.parametrize("d", [2, 3])
def test_mass_on_periodic_grids(d):
    """The DTFE field integrates to the total mass (exactly only in the limit of fine sampling): within 2 %
    at the cell centres and with cell averages; NGP, CIC and TSC assign the mass (and momentum) to round-off."""
    rng = np.random.default_rng(4)
    npart = 2000
    x, m, v = rng.random((npart, d)), rng.uniform(0.5, 1.5, npart), rng.standard_normal((npart, d))
    n = 48 if d == 2 else 16
    for average in (False, True):
        rho = dtfe_grid(x, m, 1.0, n, average=average, samples=4)["density"]
        assert abs(rho.mean() / m.sum() - 1.0) < 0.02
    for scheme in ("ngp", "cic", "tsc"):
        out = assign_grid(x, m, 1.0, n, velocities=v, fields=("density", "velocity"), scheme=scheme)
        assert abs(out["density"].sum() / n**d / m.sum() - 1.0) < 1e-13
        mom = np.nansum(out["velocity"] * out["density"][..., None], axis=tuple(range(d))) / n**d
        assert np.allclose(mom, (m[:, None] * v).sum(axis=0), rtol=0, atol=1e-11 * np.abs(m[:, None] * v).sum())


def test_assignment_regions_periodic_images_and_constant_velocity():
    """A sub-region of a periodic box gets the same cells as the whole-box grid (clouds reach across the box
    faces); tiny grids wrap every image; a uniform velocity is reproduced exactly by CIC, TSC and SPH."""
    rng = np.random.default_rng(5)
    x, m = rng.random((1500, 3)), rng.uniform(0.5, 1.5, 1500)
    full = assign_grid(x, m, 1.0, 10, scheme="tsc")["density"]
    part = assign_grid(x, m, 1.0, (9, 10, 2), region=[0.1, 1.0, 0.0, 1.0, 0.8, 1.0], scheme="tsc")["density"]
    assert np.allclose(part, full[1:, :, 8:], rtol=1e-12)
    for n in (1, 2):
        assert abs(assign_grid(x, m, 1.0, n, scheme="tsc")["density"].sum() / n**3 / m.sum() - 1) < 1e-14
    v = np.tile([0.3, -1.2, 2.0], (1500, 1))
    for out in (assign_grid(x, m, 1.0, 6, velocities=v, fields=("velocity",), scheme="cic"),
                sph_grid(x, m, 1.0, 6, velocities=v, fields=("density", "velocity"))):
        assert np.allclose(out["velocity"], [0.3, -1.2, 2.0], rtol=1e-12, atol=0)
    sph = sph_grid(x, m, 1.0, 12)["density"]
    assert abs(sph.mean() / m.sum() - 1.0) < 0.05


@pytest.mark.parametrize("call, match", [
    (lambda x: dtfe_grid(x, 1.0, 1.0, 4, velocities=np.zeros((len(x), 2)), fields=("velocity",)), "shape"),
    (lambda x: dtfe_grid(x, 1.0, 1.0, 4, region=[0.5, 1.5, 0, 1, 0, 1]), "outside the periodic box"),
    (lambda x: dtfe_grid(x, 1.0, 1.0, 4, fields=("density", "vorticty")), "unknown field"),
    (lambda x: dtfe_grid(x, 1.0, 1.0, 0), "n must be"),
    (lambda x: dtfe_grid(x, 1.0, 1.0, 4, fields=("shear",)), "need velocities"),
    (lambda x: dtfe_grid(x, 1.0, 1.0, 4, scalars={"density": x[:, 0]}), "scalar name"),
    (lambda x: dtfe_grid(x, 1.0, 1.0, 4, region=[0.5, 0.2, 0, 1, 0, 1]), "empty"),
    (lambda x: dtfe_grid(x, 1.0, 1.0, 4, average=True, samples=0), "samples"),
    (lambda x: assign_grid(x, 1.0, 1.0, 4, scheme="pcs"), "unknown assignment scheme"),
])
def test_bad_inputs(call, match):
    x = np.random.default_rng(0).random((200, 3))
    with pytest.raises(ValueError, match=match):
        call(x)
