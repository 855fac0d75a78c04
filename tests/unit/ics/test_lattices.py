"""Periodic hexagonal and equal-mass two-density lattices (dtfehydro.ics.lattices; docs/multid.md §1)."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from dtfehydro.ics.lattices import equal_mass_two_density, hexagonal_lattice, nearest_good_nx


def _neighbour_distances(pos, box, k=7):
    tree = cKDTree(pos, boxsize=box)
    d, _ = tree.query(pos, k=k)
    return d[:, 1:]


def test_exact_mode_is_perfect_and_periodic():
    """mode='exact': 6 neighbours at exactly the spacing everywhere, across the periodic seams too."""
    lat = hexagonal_lattice(20, box=(1.0, 1.0), mode="exact")
    assert lat.n_y % 2 == 0 and lat.stretch == 1.0
    assert lat.box[1] == pytest.approx(lat.n_y * np.sqrt(3) / 2 / 20)
    assert lat.pos.shape == (20 * lat.n_y, 2)
    d = _neighbour_distances(lat.pos, lat.box)
    assert np.allclose(d, lat.spacing, rtol=1e-12)
    assert np.all(lat.pos >= 0) and np.all(lat.pos < np.array(lat.box))


def test_stretch_mode_unit_box():
    lat = hexagonal_lattice(26, box=(1.0, 1.0))
    assert lat.n_y == 30 and lat.box == (1.0, 1.0)
    assert abs(lat.stretch - 1) < 1e-3
    d = _neighbour_distances(lat.pos, lat.box)
    a, s = lat.spacing, lat.stretch
    # 2 neighbours along the row at a, 4 at a sqrt(1/4 + 3 s^2 / 4)
    d_diag = a * np.sqrt(0.25 + 0.75 * s ** 2)
    assert np.allclose(np.sort(d, axis=1)[:, :2], min(a, d_diag), rtol=1e-10)
    assert np.allclose(np.sort(d, axis=1)[:, 4:], max(a, d_diag), rtol=1e-10)
    # uniform number density
    assert len(lat.pos) == 26 * 30


@pytest.mark.parametrize("n_x, n_y, stretch", [(16, 18, 0.0264), (32, 36, 0.0264), (64, 74, -0.0013),
                                               (128, 148, -0.0013)])
def test_stretch_in_the_unit_square(n_x, n_y, stretch):
    """docs/multid.md §1: the rows are stretched by 2.6 % for n_x = 32, < 0.2 % for 64 and 128 (the Gresho
    set-up accepts up to 3 %)."""
    lat = hexagonal_lattice(n_x, rtol=0.03)
    assert lat.n_y == n_y and lat.stretch - 1 == pytest.approx(stretch, abs=1e-4)
    assert lat.pos.shape == (n_x * n_y, 2)


def test_stretch_mode_refuses_misfit():
    with pytest.raises(ValueError, match="does not fit"):
        hexagonal_lattice(13, box=(1.0, 1.0))
    with pytest.raises(ValueError):
        hexagonal_lattice(10, n_y=7)
    good = nearest_good_nx(13)
    assert 26 in good
    for n in good:
        hexagonal_lattice(n)  # no error


def test_jitter_deterministic_and_small():
    a = hexagonal_lattice(26, jitter=0.01, seed=3)
    b = hexagonal_lattice(26, jitter=0.01, seed=3)
    c = hexagonal_lattice(26, jitter=0.01, seed=4)
    p = hexagonal_lattice(26)
    assert np.array_equal(a.pos, b.pos) and not np.array_equal(a.pos, c.pos)
    dd = a.pos - p.pos
    dd -= np.round(dd)
    assert np.max(np.abs(dd)) <= 0.01 * p.spacing + 1e-15
    assert np.all(a.pos >= 0) and np.all(a.pos < 1)


@pytest.mark.parametrize("n, rows", [(64, (37, 91, 52)), (128, (75, 181, 106))])
def test_equal_mass_two_density(n, rows):
    """Equal masses, spacings in the ratio sqrt(rho2/rho1), the outer density exact, the strip's within 2e-3,
    whole rows half a row spacing inside each region."""
    out = equal_mass_two_density(n)
    info = out.info
    pos = out.pos
    assert (info["rows1"], info["n2"], info["rows2"]) == rows
    assert len(pos) == info["N"] == info["N1"] + info["N2"] == n * rows[0] + rows[1] * rows[2]
    assert np.isscalar(out.mass) or np.ndim(out.mass) == 0
    # spacings differ by ~sqrt(rho2/rho1)
    assert info["a1"] / info["a2"] == pytest.approx(np.sqrt(2), rel=0.02)
    # strip membership by position
    y = pos[:, 1]
    assert np.array_equal(out.in_strip, (y >= 0.25) & (y < 0.75))
    # achieved densities
    assert info["rho1_achieved"] == pytest.approx(1.0, rel=1e-12)
    assert abs(info["rho2_rel_error"]) < 2e-3
    assert out.mass * info["N2"] / 0.5 == pytest.approx(info["rho2_achieved"])
    # total mass = rho1 * 0.5 + rho2_achieved * 0.5, volumes sum to box area
    assert out.mass * len(pos) == pytest.approx(0.5 + 0.5 * info["rho2_achieved"])
    assert out.volume.sum() == pytest.approx(1.0, rel=2e-3)
    # inside each region the local spacing is the lattice one; no particle
    # pair across the interfaces is closer than ~0.7 of the small spacing
    d = _neighbour_distances(pos, (1.0, 1.0), k=2)[:, 0]
    assert d.min() > 0.7 * info["a2"]
    # number density (mass density) per region from counts in bands
    for lo, hi, rho in ((0.3, 0.7, 2.0), (0.8, 0.95, 1.0), (0.05, 0.2, 1.0)):
        sel = (y >= lo) & (y < hi)
        est = out.mass * sel.sum() / (hi - lo)
        assert est == pytest.approx(rho, rel=0.06)
    # deterministic jitter keeps the membership
    j = equal_mass_two_density(n, jitter=0.02, seed=1)
    j2 = equal_mass_two_density(n, jitter=0.02, seed=1)
    assert np.array_equal(j.pos, j2.pos)
    assert j.info["N"] == info["N"]


def test_two_density_bad_input():
    with pytest.raises(ValueError):
        equal_mass_two_density(64, strip=(0.8, 0.2))
