"""Noise control of the tessellation schemes (docs/noise.md): the regularisation is the exact gradient of
its energy, conduction conserves energy and smooths u, the residual viscosity leaves linear flows alone and
damps noise exactly conservatively, the shock switch fires ahead of shocks and decays, the DTFE flip remap
conserves energy and keeps pressures, the flip offsets set the time step through the effective volumes, and
everything together conserves exactly."""
import numpy as np
import pytest

from dtfehydro.ics.lattices import hexagonal_lattice
from dtfehydro.integrator import Integrator, State, conserved
from dtfehydro.mesh.tessellation import delaunay
from dtfehydro.mesh.voronoi import VoronoiFaces
from dtfehydro.schemes.conduction import conduction_rate, conduction_signal_speed
from dtfehydro.schemes.dtfe import DTFEScheme
from dtfehydro.schemes.faces import normal_velocities
from dtfehydro.schemes.regularisation import shape_forces, shape_measure
from dtfehydro.schemes.residual_viscosity import particle_gradients, residual_forces, residual_heating
from dtfehydro.schemes.switches import DIVERGENCE_PREVIOUS, VISCOSITY_SWITCH, ShockSwitch
from dtfehydro.schemes.vph import VPHScheme

ALL_ON = {"viscosity_switch": True, "conduction": 1.0, "regularisation": 0.1}


@pytest.mark.parametrize("dim", [2, 3])
def test_regularisation_force_is_the_gradient_of_its_energy(dim):
    rng = np.random.default_rng(4)
    n = 200
    x = rng.random((n, dim))
    box = np.ones(dim)
    w = rng.uniform(0.5, 2.0, n)

    def energy(pos):
        return float(np.sum(w * shape_measure(VoronoiFaces.of(delaunay(pos, box), pos))))

    F, _ = shape_forces(VoronoiFaces.of(delaunay(x, box), x), w)
    assert np.abs(F.sum(axis=0)).max() < 1e-14 * np.abs(F).max() * n  # momentum
    h = 1e-6
    for i in rng.choice(n, 4, replace=False):
        for c in range(dim):
            xp, xm = x.copy(), x.copy()
            xp[i, c] += h
            xm[i, c] -= h
            fd = -(energy(xp) - energy(xm)) / (2.0 * h)
            assert abs(fd - F[i, c]) < 1e-6 * np.abs(F).mean()


def test_regularisation_vanishes_on_a_hexagonal_lattice():
    """Every cell of a hexagonal lattice is a centrally symmetric hexagon around its particle."""
    x = hexagonal_lattice(32, (1.0, 1.0), rtol=0.03).pos
    F, _ = shape_forces(VoronoiFaces.of(delaunay(x, np.ones(2)), x), np.ones(len(x)))
    assert np.abs(F).max() < 1e-12 * (1.0 / len(x)) ** 0.5


def test_conduction_conserves_energy_and_cools_a_hot_particle():
    rng = np.random.default_rng(5)
    n = 500
    x = rng.random((n, 3))
    faces = VoronoiFaces.of(delaunay(x, np.ones(3)), x)
    m = np.full(n, 1.0 / n)
    rho = m / faces.volumes
    u = np.ones(n)
    u[7] = 3.0
    P = (2.0 / 3.0) * rho * u
    w = normal_velocities(faces.ends, faces.separation, faces.distance, np.zeros((n, 3)))
    rate = conduction_rate(faces, rho, P, u, np.ones(n), w)
    assert abs(rate.sum()) < 1e-13 * np.abs(rate).max()
    assert rate[7] < 0.0 and np.all(rate[np.arange(n) != 7] >= 0.0)
    assert np.abs(conduction_rate(faces, rho, P, np.ones(n), np.ones(n), w)).max() == 0.0


def _jittered_lattice(rng, k, dim, jitter=0.3):
    """A periodic k^dim lattice in the unit box, each point moved by up to jitter spacings per axis."""
    grid = (np.stack(np.meshgrid(*[np.arange(k)] * dim, indexing="ij"), -1).reshape(-1, dim) + 0.5) / k
    return np.mod(grid + rng.uniform(-jitter, jitter, grid.shape) / k, 1.0)


def _residual_setup(dim, seed):
    rng = np.random.default_rng(seed)
    n = 3000
    x = rng.random((n, dim))
    scheme = DTFEScheme(5 / 3, residual_viscosity=0.1)
    geo = scheme.geometry(x, np.full(n, 1.0 / n), np.ones(dim))
    return rng, x, geo


@pytest.mark.parametrize("dim", [2, 3])
def test_residual_viscosity_leaves_a_linear_flow_alone(dim):
    """docs/noise.md §7: the particle gradients of a linear field v = A x are exact, so Delta_ij = 0 and the
    friction vanishes (away from the periodic seam, where A x is not periodic)."""
    rng, x, geo = _residual_setup(dim, 3 + dim)
    A = rng.standard_normal((dim, dim))
    v = x @ A.T + rng.standard_normal(dim)
    deep = np.all((x > 0.3) & (x < 0.7), axis=1)
    assert deep.sum() > 100
    assert np.abs(particle_gradients(geo, v)[deep] - A).max() < 1e-12
    F, _ = residual_forces(geo.faces, geo.density, np.ones(len(x)), v, particle_gradients(geo, v), 0.1)
    scale = np.abs(A).max() * 0.1 * np.mean(geo.W)  # rho c A |Delta| ~ (1/l^D) l^(D-1) |A| l
    assert np.abs(F[deep]).max() < 1e-12 * scale
    uniform = np.tile(rng.standard_normal(dim), (len(x), 1))
    F_uniform, _ = residual_forces(geo.faces, geo.density, np.ones(len(x)), uniform,
                                   particle_gradients(geo, uniform), 0.1)
    assert np.abs(F_uniform).max() < 1e-15


@pytest.mark.parametrize("dim", [2, 3])
def test_balsara_factor_is_one_in_compression_and_zero_in_shear(dim):
    """docs/noise.md §11: for v = A x the particle gradients are exact (away from the periodic seam), so the
    factor is |tr A| / (|tr A| + |curl A| + 1e-4 c/l): 1 for a uniform compression, 0 for a rigid rotation,
    and in between for their sum; q_m of a compressing simplex is scaled by the mean factor of its vertices."""
    rng, x, geo = _residual_setup(dim, 21 + dim)
    scheme = DTFEScheme(5 / 3)
    deep = np.all((x > 0.3) & (x < 0.7), axis=1)
    u = np.full(len(x), 1e-12)  # a cold gas: the 1e-4 c/l floor is negligible
    c = scheme.sound_speed(geo, u)
    rotation = np.zeros((dim, dim))
    rotation[0, 1], rotation[1, 0] = -1.0, 1.0
    for A, expected in ((-np.eye(dim), 1.0), (rotation, 0.0), (-np.eye(dim) + 0.5 * dim * rotation, 1.0 / 2.0)):
        v = x @ A.T
        B = scheme.balsara_factors(geo, c, particle_gradients(geo, v))
        assert np.abs(B[deep] - expected).max() < 1e-6
    v = x @ (-np.eye(dim) + 0.5 * dim * rotation).T
    q_off = DTFEScheme(5 / 3, balsara_switch=False).viscous_pressure(geo, u, v)
    q_on = scheme.viscous_pressure(geo, u, v, scheme.balsara_factors(geo, c, particle_gradients(geo, v)))
    inner = np.all(deep[geo.tess.simplices], axis=1) & (q_off > 0.0)
    assert inner.sum() > 50 and np.abs(q_on[inner] / q_off[inner] - 0.5).max() < 1e-6


@pytest.mark.parametrize("dim", [2, 3])
def test_residual_viscosity_damps_noise_conservatively(dim):
    """Random velocities: the forces sum to zero (momentum), their power is negative (damping), and the
    heating books exactly that power as internal energy (total energy)."""
    rng, x, geo = _residual_setup(dim, 11 + dim)
    n = len(x)
    v = 0.1 * rng.standard_normal((n, dim))
    c = rng.uniform(0.5, 2.0, n)
    F, f = residual_forces(geo.faces, geo.density, c, v, particle_gradients(geo, v), 0.1)
    power = float(np.sum(F * v))
    heat = residual_heating(geo.faces, f, v)
    assert np.abs(F.sum(axis=0)).max() < 1e-14 * np.abs(F).sum()
    assert power < 0.0
    assert abs(power + heat.sum()) < 1e-13 * np.abs(heat).sum()


def test_shock_switch_fires_in_a_growing_compression_and_decays():
    sw = ShockSwitch(minimum=0.05, decay=0.1)
    aux = {k: np.full(3, v) for k, v in sw.fields().items()}
    lengths, c = np.ones(3), np.ones(3)
    sw.update(aux, np.array([-1.0, 0.0, 1.0]), lengths, c, 0.0)  # no history yet
    assert np.allclose(aux[VISCOSITY_SWITCH], 0.05)
    sw.update(aux, np.array([-5.0, 0.0, 2.0]), lengths, c, 0.1)  # div falls by 40 per unit time at particle 0
    f = aux[VISCOSITY_SWITCH]
    assert f[0] > 0.9 and np.allclose(f[1:], 0.05)
    for _ in range(600):  # steady flow: the switch decays at 0.1 c/l, six e-foldings in t = 60 l/c
        sw.update(aux, aux[DIVERGENCE_PREVIOUS], lengths, c, 0.1)
    assert 0.05 <= aux[VISCOSITY_SWITCH][0] < 0.06


def test_flip_remap_keeps_energy_and_pressure():
    rng = np.random.default_rng(6)
    n = 2000
    x0 = rng.random((n, 3))
    m = np.full(n, 1.0 / n)
    scheme = DTFEScheme(5 / 3, flip_remap=1.0, flip_relaxation=0.0)
    geo0 = scheme.geometry(x0, m, np.ones(3))
    moved = x0 + 0.02 * rng.standard_normal((n, 3)) * n ** (-1 / 3)
    x1 = np.mod(moved, 1.0)
    geo1 = scheme.geometry(x1, m, np.ones(3))
    u = rng.uniform(1.0, 2.0, n)
    u1 = scheme.topology_changed(geo0, geo1, x0, moved, m, u)
    assert abs(np.sum(m * u1) / np.sum(m * u) - 1.0) < 1e-14
    changed = u1 != u
    assert 0 < changed.sum() < n
    # the changed particles keep their pressure at the old topology up to the common factor (1 + eps)
    tess = geo0.tess
    from dtfehydro.mesh.simplices import signed_volumes
    sign = np.sign(signed_volumes(tess.vertex_coordinates(x0)))
    w_old = tess.star_sum(signed_volumes(tess.vertex_coordinates(moved)) * sign)
    ratio = (geo1.W / w_old)[changed]
    p_old = u[changed] / w_old[changed]
    p_new = u1[changed] / geo1.W[changed]
    keep = (ratio > 0.5) & (ratio < 2.0)
    assert np.allclose(p_new[keep] / p_old[keep], p_new[keep][0] / p_old[keep][0], rtol=1e-12)
    assert abs(p_new[keep][0] / p_old[keep][0] - 1.0) < 1e-2


@pytest.mark.parametrize("scheme", [DTFEScheme(5 / 3, flip_remap=1.0, offset_force=1.0, **ALL_ON),
                                    VPHScheme(5 / 3, **ALL_ON)])
def test_everything_on_conserves_energy_and_momentum(shocked_box_run, scheme):
    shocked_box_run(scheme, 1e-13)


def test_switch_fields_travel_with_the_state():
    rng = np.random.default_rng(9)
    n = 500
    st = State(rng.random((n, 2)), 0.2 * rng.standard_normal((n, 2)), np.full(n, 1.0 / n), np.ones(n),
               np.arange(n, dtype=np.uint64), np.ones(2))
    integ = Integrator(DTFEScheme(5 / 3, **ALL_ON))
    c0 = conserved(st)
    for _ in range(5):
        integ.step(st, integ.timestep(st))
    assert set(st.aux) == {"ViscositySwitch", "VelocityDivergencePrevious", "ConductionSwitch", "VolumeOffset"}
    assert st.dt_previous > 0.0 and np.all((st.aux["ViscositySwitch"] >= 0) & (st.aux["ViscositySwitch"] <= 1))
    assert abs(conserved(st)["total"] / c0["total"] - 1.0) < 1e-13


def test_flip_relaxation_keeps_the_density_continuous_and_the_volume_exact():
    """docs/noise.md §4: at a re-triangulation the offset takes the jump of W_i, so W_i + (D+1) delta_i is the
    star volume of the old simplices at the moved positions; sum_i m_i/rho_i = V holds to round-off; the
    default DTFE scheme conserves energy and momentum; the paper's scheme (relaxation off) has no offsets."""
    from dtfehydro.mesh.simplices import signed_volumes
    from dtfehydro.periodic import wrap
    from dtfehydro.schemes.dtfe import OFFSET_BOUNDS, VOLUME_OFFSET

    rng = np.random.default_rng(8)
    n, d = 2000, 3
    st = State(rng.random((n, d)), 0.5 * rng.standard_normal((n, d)), np.full(n, 1.0 / n),
               rng.uniform(0.5, 2.0, n), np.arange(n, dtype=np.uint64), np.ones(d))
    scheme = DTFEScheme(5 / 3)
    assert scheme.flip_relaxation == 300.0 and "VolumeOffset" not in DTFEScheme(5 / 3, flip_relaxation=0.0).auxiliary_fields()
    integ = Integrator(scheme, cfl=0.3)
    c0 = conserved(st)
    for _ in range(10):
        integ.step(st, integ.timestep(st))
    c = conserved(st)
    assert abs(c["total"] / c0["total"] - 1.0) < 1e-13
    assert np.abs(c["momentum"] - c0["momentum"]).max() < 1e-14 * np.sqrt(2 * c0["kinetic"] * c0["mass"])
    geo = integ.prepare(st)
    delta = st.aux[VOLUME_OFFSET]
    assert np.abs(delta).max() > 1e-3 * geo.W.mean()  # flips happened and left offsets
    # within the bounds (in units of W/(D+1)), up to the tiny share of the clipped excess handed back to everyone
    lo, hi = OFFSET_BOUNDS
    assert np.all(delta >= lo * (1 + 1e-6) * geo.W / (d + 1)) and np.all(delta <= hi * (1 + 1e-6) * geo.W / (d + 1))
    assert abs(np.sum(delta)) < 1e-14 * geo.W.sum()
    assert np.sum(st.m / geo.density) == pytest.approx(1.0, rel=1e-12)
    # one drift by hand: the effective volume is continuous where the bound does not act
    dt = integ.timestep(st)
    before = delta.copy()
    moved = st.x + st.v * dt
    geo2 = scheme.geometry(wrap(moved, st.box), st.m, st.box)
    scheme.topology_changed(geo, geo2, st.x, moved, st.m, st.u, st.aux)
    tess = geo.tess
    orientation = np.sign(signed_volumes(tess.vertex_coordinates(st.x)))
    w_moved = tess.star_sum(signed_volumes(tess.vertex_coordinates(moved)) * orientation)
    changed = np.abs(geo2.W / w_moved - 1.0) > 1e-10
    assert changed.sum() > 10
    effective = geo2.W + (d + 1) * st.aux[VOLUME_OFFSET]
    raw = before - (geo2.W - w_moved) / (d + 1)  # the offset before the bound
    inside = (raw > lo * geo2.W / (d + 1)) & (raw < hi * geo2.W / (d + 1))
    assert inside.mean() > 0.9
    # ... up to the excess of the clipped ones, shared in proportion to W: one common factor
    share = (effective - (w_moved + (d + 1) * before))[inside] / geo2.W[inside]
    assert np.ptp(share) < 1e-12 and abs(share[0]) < 1e-2
    assert np.allclose(geo2.density, (d + 1) * st.m / effective, rtol=1e-12)

    # the time step sees the effective volumes (docs/noise.md §8): the lengths are their sides
    assert np.allclose(geo2.lengths, (effective / (d + 1)) ** (1 / d), rtol=1e-12)


def test_compression_relaxes_the_offsets_where_the_flow_converges():
    """docs/noise.md §4: with ``flip_relaxation_compression`` k the offsets of converging particles relax at
    c_i/(tau l_i) + k |div v_i|, those of expanding ones as without it; sum_i delta_i stays zero."""
    from dtfehydro.schemes.dtfe import VOLUME_OFFSET

    rng = np.random.default_rng(5)
    k, d = 11, 3
    x = _jittered_lattice(rng, k, d)
    n = len(x)
    m, u = np.full(n, 1.0 / n), np.ones(n)
    v = np.zeros((n, d))
    v[:, 0] = 0.3 * np.sin(2 * np.pi * x[:, 0])  # converging around x = 0.5, expanding around x = 0
    relaxed = {}
    for kc in (0.0, 2.0):
        scheme = DTFEScheme(5 / 3, flip_relaxation_compression=kc, flip_relaxation_target="star")
        geo = scheme.geometry(x, m, np.ones(d))
        aux = {name: np.full(n, value) for name, value in scheme.auxiliary_fields().items()}
        offsets = 0.1 * geo.W / (d + 1) * rng.choice([-1.0, 1.0], n)
        aux[VOLUME_OFFSET] = offsets - geo.W * offsets.sum() / geo.W.sum()
        start = aux[VOLUME_OFFSET].copy()
        scheme.update_auxiliary(geo, u, v, aux, 0.05)
        assert abs(aux[VOLUME_OFFSET].sum()) < 1e-14 * geo.W.sum()
        relaxed[kc] = aux[VOLUME_OFFSET] / start
        div = scheme.velocity_divergence(geo, v)
    converging, expanding = div < -0.5, div > 0.5
    assert converging.sum() > 100 and expanding.sum() > 100
    # the extra factor exp(-k |div| dt) (0.83-0.95 here), up to the common share that keeps the sum zero
    assert np.allclose(relaxed[2.0][converging], relaxed[0.0][converging] * np.exp(-2.0 * -div[converging] * 0.05),
                       rtol=5e-3)
    assert np.allclose(relaxed[2.0][expanding], relaxed[0.0][expanding], rtol=5e-3)
    assert np.median(relaxed[2.0][converging]) < np.median(relaxed[0.0][converging]) - 0.05


@pytest.mark.parametrize("dim", [2, 3])
def test_voronoi_target_relaxes_the_effective_volumes_to_the_voronoi_cells(dim):
    """docs/noise.md §10: with ``flip_relaxation_target: voronoi`` the offsets relax to V_i - W_i/(D+1), so over
    many relaxation times the densities become the Voronoi densities m_i/V_i (with the star target the DTFE
    densities (D+1) m_i/W_i); one step moves the offsets towards the target by the relaxation factor, and
    sum_i delta_i stays zero, so sum_i m_i/rho_i is the box volume."""
    from dtfehydro.schemes.dtfe import VOLUME_OFFSET

    rng = np.random.default_rng(8)
    k = 24 if dim == 2 else 8
    x = _jittered_lattice(rng, k, dim, 0.35)
    n = len(x)
    m, u, v = np.full(n, 1.0 / n), np.ones(n), np.zeros((n, dim))
    densities = {}
    for target in ("star", "voronoi"):
        scheme = DTFEScheme(5 / 3, flip_relaxation_target=target)
        geo = scheme.geometry(x, m, np.ones(dim))
        W, V = geo.W.copy(), geo.faces.volumes
        aux = {name: np.full(n, value) for name, value in scheme.auxiliary_fields().items()}
        offsets = 0.2 * W / (dim + 1) * rng.uniform(-1.0, 1.0, n)
        aux[VOLUME_OFFSET] = start = offsets - W * offsets.sum() / W.sum()
        goal = V - W / (dim + 1) if target == "voronoi" else np.zeros(n)
        scheme._offset_density(geo, aux)
        rate = scheme.sound_speed(geo, u) / (scheme.flip_relaxation * geo.lengths)
        scheme.update_auxiliary(geo, u, v, aux, 1.0)
        moved = (start - goal) * np.expm1(-rate)
        assert np.allclose(aux[VOLUME_OFFSET], start + moved - W * moved.sum() / W.sum(), rtol=1e-12, atol=0)
        for _ in range(40):  # dt = 100: at least 100 relaxation times
            scheme.update_auxiliary(geo, u, v, aux, 100.0)
        assert abs(aux[VOLUME_OFFSET].sum()) < 1e-14 * W.sum()
        assert np.sum(m / geo.density) == pytest.approx(1.0, rel=1e-13)
        densities[target] = geo.density
    assert np.allclose(densities["star"], (dim + 1) * m / W, rtol=1e-12)
    assert np.allclose(densities["voronoi"], m / V, rtol=1e-12)
    assert np.std(m / V - (dim + 1) * m / W) > 0.02 * np.mean(m / V)  # the two really differ here


@pytest.mark.parametrize("dim", [2, 3])
def test_offset_force_gives_a_particle_the_pressure_force_of_its_effective_volume(dim):
    """docs/noise.md §9: at the same pressures, a particle's acceleration times its density, -grad P, does not
    depend on how its effective volume is split between the star W_i and the offset delta_i when
    ``offset_force`` is 1 (without it, it is off by 1/(1 + eps_i)); the term keeps momentum exact, fades in
    compressions, vanishes under a uniform pressure, and its heating is Galilean invariant and gives back its
    work exactly."""
    from dtfehydro.schemes.dtfe import VOLUME_OFFSET
    from dtfehydro.schemes.offset_force import COMPRESSION_CUT, compression_weights, offset_heating

    rng = np.random.default_rng(21)
    k = 40 if dim == 2 else 12
    x = _jittered_lattice(rng, k, dim)
    n = len(x)
    m, v, box = np.full(n, 1.0 / n), np.zeros((n, dim)), np.ones(dim)
    pressure = 1.0 + 0.2 * np.sin(2 * np.pi * x[:, 0])

    def grad_p_estimate(alpha, eps):
        scheme = DTFEScheme(5 / 3, offset_force=alpha, conduction=0.0, residual_viscosity=0.0)
        geo = scheme.geometry(x, m, box)
        aux = {name: np.full(n, value) for name, value in scheme.auxiliary_fields().items()}
        aux[VOLUME_OFFSET] = eps * geo.W / (dim + 1)
        scheme.update_auxiliary(geo, np.ones(n), v, aux, 0.0)  # applies the offsets to the densities
        u = pressure / ((5 / 3 - 1.0) * geo.density)
        F, terms = scheme.forces(geo, u, v, aux)
        return F * (geo.density / m)[:, None], F, terms, geo, u, scheme, aux

    eps = rng.uniform(-0.4, 0.4, n)
    eps -= np.average(eps, weights=np.ones(n))  # any offsets; their sum is made zero by the scheme
    ref = grad_p_estimate(0.0, np.zeros(n))[0]
    scale = np.abs(ref).max()
    with_term, F, terms, geo, u, _, _ = grad_p_estimate(1.0, eps)
    without = grad_p_estimate(0.0, eps)[0]
    err_with = np.abs(with_term - ref).max() / scale
    err_without = np.abs(without - ref).max() / scale
    assert err_with < 0.02 and err_without > 0.3  # measured 0.004 / 0.002 and 0.66 (2D / 3D); the rest of
    # err_with is the momentum correction, a sum of noise over the box (~ eps / sqrt(N))
    assert np.abs(F.sum(axis=0)).max() < 1e-13 * np.abs(F).sum()
    # its work is given back exactly, and the booking does not change under a boost
    w = rng.standard_normal((n, dim))
    heat = offset_heating(geo, terms.offset, w, terms.pressure)
    assert abs(heat.sum() + np.sum(terms.offset * w)) < 1e-13 * np.abs(terms.offset * w).sum()
    boosted = offset_heating(geo, terms.offset, w + 3.0, terms.pressure)
    assert np.allclose(boosted, heat, rtol=0, atol=1e-11 * np.abs(heat).max())
    # the term fades in compressions: w = c / (c + K l max(0, -div v)), 1 where nothing is compressed
    w = compression_weights(np.ones(3), np.full(3, 0.1), np.array([1.0, 0.0, -1.0]))
    assert np.allclose(w, [1.0, 1.0, 1.0 / (1.0 + 0.1 * COMPRESSION_CUT)], rtol=1e-15)
    assert compression_weights(np.zeros(1), np.ones(1), np.zeros(1))[0] == 1.0  # cold and at rest: no 0/0
    # uniform pressure: no force with the offsets and the term (the paper's zero-force property)
    pressure[:] = 1.0
    assert np.abs(grad_p_estimate(1.0, eps)[1]).max() < 1e-12 * scale * m[0]


def test_time_step_of_effective_volumes_ignores_the_raw_stars():
    """docs/noise.md §8: offsets that make every effective volume V/N give every particle the length (V/N)^(1/D)
    and the time step of that uniform medium, however irregular the raw stars W_i; the conduction's stability
    limit divides by the particle masses, so with equal u (no conduction flux) the step does not depend on W_i."""
    from dtfehydro.schemes.dtfe import VOLUME_OFFSET

    rng = np.random.default_rng(12)
    k, d = 11, 3
    x = _jittered_lattice(rng, k, d)  # offsets stay within their bounds
    n = len(x)
    m, u, v = np.full(n, 1.0 / n), np.ones(n), np.zeros((n, d))
    scheme = DTFEScheme(5 / 3)
    geo = scheme.geometry(x, m, np.ones(d))
    aux = {VOLUME_OFFSET: (d + 1) / n / (d + 1) - geo.W / (d + 1)}  # W_i + (D+1) delta_i = (D+1) V/N
    scheme._offset_density(geo, aux)
    assert np.ptp(geo.W) > 0.5 * geo.W.mean()  # irregular stars
    assert np.allclose(geo.lengths, (1.0 / n) ** (1 / d), rtol=1e-12)
    vsig = scheme.signal_speed(geo, u, v, aux)
    c = scheme.sound_speed(geo, u)
    assert np.allclose(vsig, c * (1.0 + scheme.C1), rtol=1e-12)  # at rest, equal pressures: the sound speed only
    # moving: the conduction's limit l_i K_i / 2 with K_i its conductance over the particle mass m_i
    v = 1.0 * rng.standard_normal((n, d))
    w = normal_velocities(geo.faces.ends, geo.faces.separation, geo.faces.distance, v)
    alpha = scheme.noise.conduct.maximum
    limit = conduction_signal_speed(geo.faces, geo.density, scheme.pressure(geo, u), m, alpha, w, geo.lengths)
    div = scheme.velocity_divergence(geo, v)
    hydro = c * (1.0 + scheme.C1) + 2.0 * scheme.C2 * geo.lengths * np.maximum(-div, 0.0)
    assert np.mean(limit > hydro) > 0.1  # the conduction sets part of the step
    assert np.allclose(scheme.signal_speed(geo, u, v, aux), np.maximum(hydro, limit), rtol=1e-12)


def test_regularisation_force_on_a_relaxed_glass():
    """docs/noise.md §3: on a glass relaxed with the DTFE pressure forces (not a centroidal tessellation) the
    regularisation force is linear in kappa, about 0.25 kappa of the pressure-force scale P (V/N)^(2/3) (rms;
    measured 0.247 kappa on 512 and 0.259 kappa on 8,000 particles), while the Eq. 9 force is zero to
    round-off: below the 1e-3 of that scale only for kappa < 0.004, which is why it is off by default."""
    from dtfehydro.ics.glass import make_glass

    x = make_glass(512, 3, seed=0)[0].positions
    n = len(x)
    m = np.full(n, 1.0 / n)
    scale = 1.0 * (1.0 / n) ** (2.0 / 3.0)
    rms = {}
    for kappa in (0.0, 0.01, 0.1):
        scheme = DTFEScheme(5 / 3, conduction=0.0, flip_relaxation=0.0, regularisation=kappa)
        geo = scheme.geometry(x, m, np.ones(3))
        F, _ = scheme.forces(geo, 1.0 / ((2.0 / 3.0) * geo.density), np.zeros_like(x))
        rms[kappa] = np.sqrt(np.mean(np.sum(F**2, axis=1))) / scale
    assert rms[0.0] < 1e-12
    assert rms[0.1] == pytest.approx(10.0 * rms[0.01], rel=1e-6)
    assert 0.1 < rms[0.1] / 0.1 < 0.5
