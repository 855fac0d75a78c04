"""The Gresho-Chan vortex: exact solution, set-up and AREPO's L1(v_phi) (dtfehydro.ics.gresho,
dtfehydro.analysis.gresho; docs/multid.md §2)."""
import numpy as np
import pytest

from dtfehydro.analysis.gresho import gresho_errors, measured_vphi, threshold
from dtfehydro.ics.gresho import azimuthal_velocity, gresho, offsets, pressure, velocities
from dtfehydro.ics.lattices import hexagonal_lattice
from dtfehydro.io.snapshot import Snapshot


GAMMA = 5.0 / 3.0


def _random_points(n=20000, dim=2, seed=0, box=None):
    box = np.ones(dim) if box is None else np.asarray(box)
    return np.random.default_rng(seed).uniform(0, 1, size=(n, dim)) * box


def _snap(x, v, t=0.0, bulk=0.0, volumes=None, box=None):
    """A snapshot whose volumes m/rho are ``volumes`` (default equal)."""
    box = np.ones(x.shape[1]) if box is None else box
    vol = np.ones(len(x)) if volumes is None else volumes
    return Snapshot.from_arrays(x, vol, velocities=v, box=box, time=t, density=np.ones(len(x)), gamma=GAMMA,
                                attrs={"bulk_velocity": bulk})


def _pressure_at(x, t=0.0, bulk=0.0, box=1.0):
    return pressure(np.hypot(*offsets(x, t, bulk, box).T))


def test_radial_balance_finite_difference():
    """dP/dr = rho v_phi^2 / r (rho = 1) away from the kinks at r = 0.2, 0.4."""
    h = 1e-6
    r = np.concatenate([np.linspace(0.01, 0.199, 200), np.linspace(0.201, 0.399, 200), np.linspace(0.401, 0.7, 100)])
    dP = (pressure(r + h) - pressure(r - h)) / (2 * h)
    assert np.max(np.abs(dP - azimuthal_velocity(r) ** 2 / r)) < 1e-8


def test_continuity():
    eps = 1e-13
    for r0 in (0.2, 0.4):
        r = np.array([r0 - eps, r0, r0 + eps])
        assert np.ptp(pressure(r)) < 1e-10
        assert np.ptp(azimuthal_velocity(r)) < 1e-10
    assert pressure(0.2) == pytest.approx(5.5, abs=1e-14)
    assert pressure(0.4) == pytest.approx(3 + 4 * np.log(2), abs=1e-14)
    assert pressure(0.0) == 5.0
    assert azimuthal_velocity(0.2) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("dim", [2, 3])
def test_zero_error_for_exact_field(dim):
    box = np.ones(2) if dim == 2 else np.array([1.0, 1.0, 0.1])
    x = _random_points(dim=dim, box=box)
    vol = np.random.default_rng(1).uniform(0.5, 1.5, len(x))
    for t, bulk in [(0.0, 0.0), (0.37, 0.8), (3.0, 3.0), (1.1, -1.3)]:
        v = velocities(x, t=t, bulk=bulk, box=box)
        assert v.shape == x.shape
        for w in (None, vol):
            res = gresho_errors(_snap(x, v, t, bulk, w, box))
            assert res["l1_vphi"] < 1e-14 and res["l1_vphi_particles"] < 1e-14
        # the opposite sense of rotation gives the full error 2 <|v_phi|>
        wrong = 2.0 * np.array([bulk] + [0.0] * (dim - 1)) - v
        res = gresho_errors(_snap(x, wrong, t, bulk, None, box))
        vp, _ = measured_vphi(x, v, t, bulk, box)
        assert res["l1_vphi_particles"] == pytest.approx(2 * np.mean(np.abs(vp)), rel=1e-12)
        assert (res["n_1d"] is None) == (dim == 3)


def test_velocity_directions_and_values():
    x = np.array([[0.6, 0.5], [0.5, 0.8], [0.5, 0.5], [0.95, 0.95]])
    v = velocities(x)
    # counter-clockwise (SWIFT): at +x of the centre the flow goes +y
    assert v[0] == pytest.approx([0.0, 0.5], abs=1e-14)
    # r = 0.3: v_phi = 0.5, direction -x at +y of the centre
    assert v[1] == pytest.approx([-0.5, 0.0], abs=1e-14)
    assert np.all(v[2] == 0) and np.all(v[3] == 0)


def test_galilean_shift_across_periodic_boundary():
    bulk, t = 0.3, 2.0  # centre at (1.1, 0.5) -> (0.1, 0.5)
    assert offsets(np.array([[0.1, 0.5]]), t, bulk) == pytest.approx(np.zeros((1, 2)), abs=1e-14)
    # x = 0.95 lies 0.15 to the left of the wrapped centre: v_phi(0.15) = 0.75, flow -y there
    x = np.array([[0.95, 0.5], [0.9, 0.7]])
    v = velocities(x, t=t, bulk=bulk)
    assert v[0] == pytest.approx([0.3, -0.75], abs=1e-13)
    # (0.9, 0.7): dx = -0.2 across the boundary, dy = 0.2, r = 0.2828 -> inside the vortex
    dx, dy = -0.2, 0.2
    r = np.hypot(dx, dy)
    vp = 2 - 5 * r
    assert v[1] == pytest.approx([0.3 - vp * dy / r, vp * dx / r], abs=1e-13)
    # translating the particles by bulk t (mod 1) and evaluating at t = 0 gives the same relative field
    xr = _random_points(5000, seed=3)
    x_t = np.mod(xr + np.array([bulk * t, 0.0]), 1.0)
    v0 = velocities(xr)
    vt = velocities(x_t, t=t, bulk=bulk)
    assert np.allclose(vt - [bulk, 0.0], v0, atol=1e-12)
    assert np.allclose(_pressure_at(x_t, t, bulk), _pressure_at(xr), atol=1e-12)
    assert gresho_errors(_snap(x_t, vt, t, bulk))["l1_vphi"] < 1e-13
    # ignoring the motion of the centre gives a large error
    assert gresho_errors(_snap(x_t, vt, 0.0, bulk))["l1_vphi"] > 0.05
    # a perturbed field: its L1 is unchanged by the boost (Galilean invariance of the measure)
    dv = np.random.default_rng(4).normal(0, 0.03, v0.shape)
    l1_static = gresho_errors(_snap(xr, v0 + dv))["l1_vphi"]
    l1_moving = gresho_errors(_snap(x_t, vt + dv, t, bulk))["l1_vphi"]
    assert l1_static > 0.01 and l1_moving == pytest.approx(l1_static, rel=1e-10)


def test_3d_slab_uses_first_two_coordinates():
    box = np.array([1.0, 1.0, 0.1])
    x2 = _random_points(1000, 2, seed=4)
    z = np.random.default_rng(5).uniform(0, 0.1, (1000, 1))
    x3 = np.hstack([x2, z])
    v3 = velocities(x3, bulk=0.1, t=0.5, box=box)
    v2 = velocities(x2, bulk=0.1, t=0.5)
    assert np.allclose(v3[:, :2], v2) and np.all(v3[:, 2] == 0)
    assert np.allclose(_pressure_at(x3, box=box), _pressure_at(x2))


def test_l1_definitions():
    x = _random_points(4000, seed=6)
    v = velocities(x)
    rng = np.random.default_rng(7)
    d = offsets(x)
    r = np.hypot(d[:, 0], d[:, 1])
    dv = rng.normal(0, 0.01, len(x))  # a purely azimuthal error of known size
    vpert = v + dv[:, None] * np.column_stack([-d[:, 1], d[:, 0]]) / r[:, None]
    vol = rng.uniform(0.5, 2.0, len(x))
    res = gresho_errors(_snap(x, vpert, volumes=vol))
    assert res["l1_vphi_particles"] == pytest.approx(np.mean(np.abs(dv)), rel=1e-10)
    assert res["l1_vphi"] == pytest.approx(np.sum(vol * np.abs(dv)) / np.sum(vol), rel=1e-10)
    # radial errors do not enter the v_phi metric
    vrad = v + 0.1 * d / r[:, None]
    assert gresho_errors(_snap(x, vrad))["l1_vphi"] < 1e-14


def _arepo_ring_positions(cells_per_dim=40, rng=None):
    """AREPO examples/gresho_2d/create.py: a central point and rings of radius i/40 with int(2 pi i) points
    from a random start angle, up to r = 0.71, cut to the unit box."""
    d = 1.0 / cells_per_dim
    pts = [np.zeros((1, 2))]
    i = 0
    while d * i <= 0.71:
        i += 1
        n = int(2.0 * np.pi * i)
        phi = rng.uniform(0.0, 2.0 * np.pi) + 2.0 * np.pi * np.arange(n) / n
        p = d * i * np.column_stack([np.sin(phi), np.cos(phi)])
        pts.append(p[np.all((p >= -0.5) & (p < 0.5), axis=1)])
    return np.concatenate(pts) + 0.5


def test_arepo_literal_equivalence_and_threshold():
    """AREPO's check.py at t = 3 with bulk 3 uses the fixed box centre and no wrap; the moving-centre,
    minimum-image measure agrees there (the sense of rotation is mirrored: ours turns counter-clockwise)."""
    rng = np.random.default_rng(11)
    x = _arepo_ring_positions(40, rng)
    assert 1590 <= len(x) <= 1610
    v = velocities(x, t=3.0, bulk=3.0)
    dx, dy = x[:, 0] - 0.5, x[:, 1] - 0.5
    r = np.hypot(dx, dy)
    nz = r > 0
    ref = np.zeros_like(x)
    ref[nz, 0] = -azimuthal_velocity(r[nz]) * dy[nz] / r[nz] + 3.0
    ref[nz, 1] = azimuthal_velocity(r[nz]) * dx[nz] / r[nz]
    ref[~nz, 0] = 3.0
    assert np.allclose(v, ref, atol=1e-12)
    vp = v + rng.normal(0, 0.02, v.shape)
    vol = rng.uniform(0.5, 1.5, len(x)) / len(x)
    res = gresho_errors(_snap(x, vp, 3.0, 3.0, vol))
    # the literal AREPO RotationVelocity (mirrored) with np.average
    rot = np.zeros(len(x))
    rot[nz] = (dx[nz] * vp[nz, 1] - dy[nz] * (vp[nz, 0] - 3.0)) / r[nz]
    assert res["l1_vphi"] == pytest.approx(np.average(np.abs(rot - azimuthal_velocity(r)), weights=vol), rel=1e-12)
    # threshold 0.03 (N_1D / 40)^-1.4 with N_1D = sqrt(N)
    assert threshold(40) == pytest.approx(0.03, rel=1e-14)
    assert threshold(80) == pytest.approx(0.03 * 2 ** -1.4, rel=1e-14)
    assert res["n_1d"] == pytest.approx(np.sqrt(len(x))) and res["arepo_threshold"] == pytest.approx(
        threshold(np.sqrt(len(x))), rel=1e-14)


def test_initial_conditions():
    """The set-up on a hexagonal lattice: equal masses of total 1, u = P/((gamma-1) rho) at rho = 1, the exact
    velocity with the bulk flow, and zero error at t = 0."""
    x = hexagonal_lattice(26).pos
    for bulk in (0.0, 1.0):
        snap = gresho(x, np.ones(2), GAMMA, bulk)
        assert snap.masses.sum() == pytest.approx(1.0, rel=1e-14) and np.ptp(snap.masses) == 0
        assert np.allclose(snap.internal_energy, _pressure_at(x) / (GAMMA - 1.0), rtol=1e-14)
        assert np.allclose(snap.velocities, velocities(x, bulk=bulk), rtol=0, atol=1e-15)
        assert snap.attrs["bulk_velocity"] == bulk
        snap.density = np.ones(len(x))
        res = gresho_errors(snap)
        assert res["l1_vphi"] < 1e-14 and res["density_scatter"] == 0.0
    # momentum: the vortex carries none of its own
    assert np.abs(gresho(x, np.ones(2), GAMMA).velocities.sum(axis=0)).max() < 1e-12
