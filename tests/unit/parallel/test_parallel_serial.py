"""The distributed machinery in one process (docs/parallel.md): keys, cuts, perturbation rows, ordered sums,
and the one-rank path against the serial tessellation and densities. The 2-rank runs are in
test_parallel_mpi.py."""
import itertools
import subprocess
import sys

import numpy as np
import pytest

from dtfehydro.estimators.dtfe import dtfe_density
from dtfehydro.estimators.sph import sph_density
from dtfehydro.mesh.ghosts import perturbation
from dtfehydro.mesh.tessellation import delaunay
from dtfehydro.parallel.cells import Region
from dtfehydro.parallel.comm import SerialComm, world
from dtfehydro.parallel.decomposition import check_rank_count, decompose, imbalance
from dtfehydro.parallel.dtfe import distributed_dtfe_density
from dtfehydro.parallel.keys import cell_coords, interleave, key_range, morton_keys
from dtfehydro.parallel.migration import distribute
from dtfehydro.parallel.noise import perturbation_rows
from dtfehydro.parallel.reductions import index_sum, ordered_sum
from dtfehydro.parallel.sph import distributed_sph_density
from dtfehydro.parallel.tessellation import REACH, _serial_keys, distributed_delaunay, moved_tessellation


class AllParticlesHere(SerialComm):
    """R pretended ranks whose particles are all in this process: the global sums are the local ones, so
    the cuts are those R real ranks would find."""

    def __init__(self, size):
        self.size = size


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_cells_are_key_ranges(dim):
    x = np.random.default_rng(dim).random((500, dim)) * 2.0
    keys = morton_keys(x, np.full(dim, 2.0))
    for level in (1, 3, 5):
        first, end = key_range(interleave(cell_coords(x, np.full(dim, 2.0), level), level), level, dim)
        assert np.all((first <= keys) & (keys < end)) and np.all(end > 0)


@pytest.mark.parametrize("ranks", [2, 3, 8])
def test_cuts_balance_the_cost(ranks):
    x = np.random.default_rng(ranks).random((6000, 3))
    keys = morton_keys(x, np.ones(3))
    weights = 1.0 + 9.0 * x[:, 0] ** 2  # a cost that varies tenfold
    dec = decompose(keys, weights, 3, AllParticlesHere(ranks))
    assert dec.size == ranks and np.all(np.diff(dec.cuts) > 0)
    assert imbalance(keys, weights, dec, AllParticlesHere(ranks)) < 1.01
    assert imbalance(keys, np.ones(6000), dec, AllParticlesHere(ranks)) > 1.2  # the cut follows the cost


def test_too_many_ranks_is_a_one_line_error():
    with pytest.raises(ValueError, match="^4 ranks for 3 particles: use at most 3 ranks$"):
        check_rank_count(3, AllParticlesHere(4))


def test_perturbation_rows_are_the_serial_rows():
    box = np.array([1.0, 2.0, 0.5])
    ids = np.random.default_rng(2).choice(10007, 2500, replace=False)
    assert np.array_equal(perturbation_rows(ids, 10007, box), perturbation(10007, box)[ids])


def test_ordered_sum_ignores_where_the_particles_are():
    rng = np.random.default_rng(4)
    v, ids = rng.standard_normal((5000, 2)), rng.permutation(5000)
    total = ordered_sum(v, ids, SerialComm())
    assert np.array_equal(total, ordered_sum(v[::-1], ids[::-1], SerialComm()))
    assert np.allclose(total, v.sum(axis=0), rtol=1e-12)


def test_the_serial_index_sum_is_the_ordered_sum():
    rng = np.random.default_rng(6)
    v = rng.standard_normal(5000) * rng.uniform(1.0, 1e6, 5000)
    ids = np.arange(5000)
    assert index_sum(v) == ordered_sum(v, ids, SerialComm()) == ordered_sum(v[::-1], ids[::-1], SerialComm())
    assert index_sum(v) != float(np.sum(v)) and np.isclose(index_sum(v), np.sum(v), rtol=1e-12)
    assert index_sum(v[:0]) == 0.0
    held = np.ones(5000, dtype=bool)  # blocks 0 and 3 whole, 1, 2 and 4 partly here (summed by their rank b mod R)
    held[rng.choice(np.arange(1024, 3072), 700, replace=False)] = False
    held[4500:] = False
    assert ordered_sum(v[held], ids[held], SerialComm()) == index_sum(np.where(held, v, 0.0))


@pytest.mark.parametrize("dim", [2, 3])
def test_one_rank_is_the_serial_code(dim):
    rng = np.random.default_rng(dim)
    box = np.array([1.0, 1.5, 0.7][:dim])
    x, m = rng.random((1500, dim)) * box, rng.uniform(0.5, 1.5, 1500)
    comm = SerialComm()
    parts, dec = distribute({"ids": np.arange(1500), "positions": x, "masses": m}, box, comm)
    rho, tess = distributed_dtfe_density(parts, box, dec, comm)
    ser = delaunay(x, box)
    simp, img = tess.global_simplices(tess.owned)
    assert np.array_equal(simp, ser.simplices) and np.array_equal(img, ser.images)
    assert tess.points == 1500  # one rank spans every period: each particle held once, no image copies
    assert np.array_equal(rho, dtfe_density(x, m, box, tess=ser)[parts["ids"]])
    rho_sph, h, _ = distributed_sph_density(parts, box, dec, comm)
    rho_s, h_s = sph_density(x, m, box)
    assert np.array_equal(h, h_s[parts["ids"]]) and np.array_equal(rho_sph, rho_s[parts["ids"]])


@pytest.mark.parametrize("images", [True, False, "periodic"])
def test_held_boxes_from_the_summed_table(images):
    """Box coverage by the summed table against a check of every cell: with images (Delaunay halos), wrapped
    (SPH halos: a slab wrapping around the first axis, a random set, every cell) and with images but periodic
    along the last axis (a Delaunay region spanning that period: a slab, a random set)."""
    rng = np.random.default_rng(3)
    for dim in (2, 3):
        g = 1 << 3
        periodic = np.arange(dim) == dim - 1 if images == "periodic" else np.zeros(dim, dtype=bool)
        for kind in ("slab", "random", "all"):
            if (images is True and kind != "random") or (images == "periodic" and kind == "all"):
                continue
            cells = {"slab": lambda: np.array(list(itertools.product([g - 2, g - 1, 0, 1], *[range(g)] * (dim - 1)))),
                     "random": lambda: rng.integers(-3 if images else 0, g + 3 if images else g,
                                                    size=(60 * dim**2, dim)),
                     "all": lambda: np.array(list(itertools.product(*[range(g)] * dim)))}[kind]()
            region = Region(np.ones(dim), 3, images=bool(images))
            region.make_periodic(periodic)
            region.add(np.unique(region.encode(cells)))
            held = set(map(tuple, region.coords(region.codes)))
            lo = rng.integers(-g - 1, 2 * g, size=(3000, dim))
            lo[:1000] = region.coords(region.codes)[rng.integers(0, len(region.codes), 1000)]  # at held cells
            hi = lo + rng.integers(0, 3, size=lo.shape)
            wrapped = periodic | (not images)
            brute = [all(tuple(np.where(wrapped, np.mod(c, g), c)) in held
                         for c in itertools.product(*map(range, a, b + 1))) for a, b in zip(lo, hi)]
            got = region.boxes_held(lo, hi)
            assert got.sum() > 50 and np.array_equal(got, brute), (dim, kind)


@pytest.mark.parametrize("images", [True, False, "periodic"])
def test_covers_is_boxes_held_of_the_ball_boxes(images):
    """The one-pass ball test (Region.covers) equals boxes_held of the clipped ball_boxes: random held cells,
    a slab spanning the other axes and every cell, balls around held and random places of every size up to two boxes,
    a third of them reaching exactly to a cell face."""
    rng = np.random.default_rng(4)
    for dim in (2, 3):
        g = 8
        for kind in ("random", "slab", "all"):
            region = Region(np.ones(dim), 3, images=bool(images))
            region.make_periodic(np.arange(dim) > 0 if images == "periodic" else np.zeros(dim, dtype=bool))
            first, end = (-3, g + 3) if images else (0, g)
            cells = {"random": lambda: rng.integers(first, end, ((3 if images else 1) * g**dim // 2, dim)),
                     "slab": lambda: np.array(list(itertools.product([g - 2, g - 1, 0, 1], *[range(g)] * (dim - 1)))),
                     "all": lambda: np.array(list(itertools.product(*[range(first, end)] * dim)))}[kind]()
            region.add(np.unique(region.encode(cells)))
            centres = rng.uniform(-1.2, 2.2, (6000, dim))
            centres[:3000] = (region.coords(region.codes)[rng.integers(0, len(region.codes), 3000)] + 0.5) / g
            radii = np.concatenate([rng.uniform(0, 0.15, 4000), rng.uniform(0, 2, 2000)])
            radii[::3] = np.ceil(centres[::3, 0] * g) / g - centres[::3, 0]  # to the next face along x
            lo, hi = region.ball_boxes(centres, radii)
            expect = region.boxes_held(lo, region._clipped(lo, hi))
            assert expect.sum() > 300 and (kind == "all" or expect.sum() < 5700), (dim, kind)
            assert np.array_equal(region.covers(centres, radii), expect), (dim, kind)


def test_the_held_tessellation_follows_the_particles_kinetically():
    """One rank: the held set of distributed_delaunay, moved four times (drifting across the real box's and
    the local box's faces), keeps giving the serial simplices, by kinetic updates."""
    rng = np.random.default_rng(5)
    n, box = 2000, np.ones(3)
    x = rng.random((n, 3))
    comm = SerialComm()
    parts, dec = distribute({"ids": np.arange(n), "positions": x}, box, comm)
    tess = distributed_delaunay(parts, box, dec, comm, reach=REACH[3] + 3.0)
    spacing = n ** (-1.0 / 3.0)
    drift = np.array([0.37, 0.21, -0.11]) * spacing
    for step in range(1, 5):
        y = (x + step * drift + 0.05 * spacing * rng.standard_normal((n, 3))) % 1.0
        tess = moved_tessellation(tess, y[tess.ids], comm)
        ser = delaunay(y, box)
        simp, img = tess.global_simplices(tess.owned)
        assert np.array_equal(simp, ser.simplices) and np.array_equal(img, ser.images)
    assert tess.mesh.tessellator.counts["kinetic"] == 4 and tess.mesh._wrap.any()


def test_a_serial_run_never_imports_mpi4py():
    code = ("import sys, dtfehydro.parallel.check as c; from dtfehydro.parallel.comm import world; "
            "assert type(world()).__name__ == 'SerialComm'; assert 'mpi4py' not in sys.modules")
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("PMI_RANK", "OMPI_COMM_WORLD_RANK",
                                                                          "PMIX_RANK", "DTFEHYDRO_MPI")}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=120)
    assert type(world(use_mpi=False)).__name__ == "SerialComm"


@pytest.mark.parametrize("dim", [2, 3])
def test_the_circumcentre_translate_is_the_representative_one(dim):
    """The serial translate of every real simplex of a held set, given at a random translate (images shifted
    by -1..1 boxes), taken from its circumcentre there where that is certain, equals the one found from its
    translation-invariant representative (forced for every simplex by det E = 0) and the one of the
    unshifted simplex."""
    rng = np.random.default_rng(11 + dim)
    n, box = 3000, np.array([1.0, 1.3, 0.8][:dim])
    x = rng.random((n, dim)) * box
    comm = SerialComm()
    parts, dec = distribute({"ids": np.arange(n), "positions": x}, box, comm)
    tess = distributed_delaunay(parts, box, dec, comm)
    mesh = tess.mesh
    simp, foreign = mesh.tessellate(tess.positions)
    rows = np.flatnonzero(~foreign)
    cen, rad, det = mesh.spheres(rows)
    img = mesh.vertex_images(rows)
    shift = rng.integers(-1, 2, size=(len(rows), dim))
    cases = [(img, (cen, rad, det)), (img + shift[:, None, :].astype(np.int8), (cen + shift * box, rad, det)),
             (img + shift[:, None, :].astype(np.int8), (cen + shift * box, rad, np.zeros_like(det)))]
    got = [_serial_keys(simp[rows], mesh.held, i, tess.positions, mesh.particle_noise, box, spheres)
           for i, spheres in cases]
    assert not any(wide for _, wide in got)
    assert np.array_equal(got[1][0], got[0][0]) and np.array_equal(got[2][0], got[0][0])
