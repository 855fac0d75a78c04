"""The cell-list k-NN search (dtfehydro.estimators.neighbours) against scipy's cKDTree, and the HK89 density
built on it against the cKDTree code path it replaced (kept here as the reference)."""
import numba
import numpy as np
import pytest
from scipy.spatial import cKDTree

from dtfehydro.estimators import neighbours
from dtfehydro.estimators.kernels import m4_kernel
from dtfehydro.estimators.neighbours import grid_cost, knn
from dtfehydro.estimators.sph import hk89_density, smoothing_lengths, sph_density


def ckdtree_knn(x, box, k):
    d, i = cKDTree(x, boxsize=box).query(x, k=k)
    return d.reshape(len(x), k), i.reshape(len(x), k)


def reference_hk89(pos, m, box, n):
    """hk89_density as it was with the cKDTree query (before the cell list), verbatim."""
    npart, dim = pos.shape
    tree = cKDTree(pos, boxsize=box)
    dist, idx = tree.query(pos, k=n + 1, workers=-1)
    h = 0.5 * (0.5 * (dist[:, n - 1] + dist[:, n]))
    dist, idx = dist[:, :n], idx[:, :n]
    w = m4_kernel(dist, h[:, None], dim)
    gather = (w * m[idx]).sum(axis=1)
    scatter = np.bincount(idx.ravel(), weights=(w * m[:, None]).ravel(), minlength=npart)
    return 0.5 * (gather + scatter), h, idx


def clustered(rng, n, dim, box=1.0):
    """Half uniform, half in three tight Gaussian clumps (density contrast ~ 1000 in 3D), wrapped."""
    centres = rng.random((3, dim))
    x = np.concatenate([rng.random((n - n // 2, dim)),
                        centres[rng.integers(0, 3, n // 2)] + 0.01 * rng.standard_normal((n // 2, dim))])
    x = np.mod(x, 1.0) * box
    x[x >= box] = 0.0
    return x


@pytest.fixture
def grid_only(monkeypatch):
    """Force the cell list even for clustered sets (no cKDTree fallback)."""
    monkeypatch.setattr(neighbours, "MAX_GRID_COST", np.inf)


CASES = [(1, 3000, 6), (2, 4000, 15), (3, 12000, 41), (3, 300, 41), (3, 42, 41), (2, 50, 15), (1, 8, 6),
         (3, 2000, 1)]


@pytest.mark.parametrize("dim,n,k", CASES)
@pytest.mark.parametrize("periodic", [False, True])
def test_knn_equals_ckdtree_bitwise(dim, n, k, periodic):
    """Same neighbours, same order, bitwise-equal distances (random points: no ties); small sets too, where
    a periodic axis has only a few cells, down to k = N."""
    rng = np.random.default_rng(7 * dim + n + periodic)
    box = np.array([1.0, 1.3, 0.9][:dim]) if periodic else None
    x = rng.random((n, dim)) * (box if periodic else 1.0)
    dist, idx = knn(x, box, k)
    d0, i0 = ckdtree_knn(x, box, k)
    assert dist.dtype == np.float64 and idx.dtype == np.int64
    assert np.array_equal(dist, d0) and np.array_equal(idx, i0)
    assert np.array_equal(idx[:, 0], np.arange(n))


@pytest.mark.parametrize("periodic", [False, True])
def test_knn_clustered_and_degenerate_sets(periodic, grid_only):
    """Clumps and voids (the outer shells of cells are searched), and a flat 3D set, on the grid."""
    rng = np.random.default_rng(3 + periodic)
    box = np.array([1.0, 2.0, 1.5]) if periodic else None
    x = clustered(rng, 6000, 3, 1.0 if box is None else box)
    assert grid_cost(x, box) > 50
    assert all(np.array_equal(a, b) for a, b in zip(knn(x, box, 41), ckdtree_knn(x, box, 41)))
    flat = rng.random((2000, 3))
    flat[:, 2] = 0.25
    box = np.ones(3) if periodic else None
    assert all(np.array_equal(a, b) for a, b in zip(knn(flat, box, 20), ckdtree_knn(flat, box, 20)))


def test_knn_falls_back_to_ckdtree_for_strong_clustering():
    rng = np.random.default_rng(5)
    x = clustered(rng, 6000, 3)
    assert grid_cost(x, np.ones(3)) > neighbours.MAX_GRID_COST
    assert all(np.array_equal(a, b) for a, b in zip(knn(x, np.ones(3), 41), ckdtree_knn(x, np.ones(3), 41)))


@pytest.mark.parametrize("clump", [False, True])
def test_knn_of_queried_particles_are_their_rows_of_the_full_query(clump):
    """The rows of a subset of the particles (a rank's own ones among its held ones) are the rows of the full
    query, bitwise, on the grid and on the cKDTree path of clustered sets."""
    rng = np.random.default_rng(17 + clump)
    box = np.array([1.0, 1.3, 0.9])
    x = clustered(rng, 6000, 3, box) if clump else rng.random((6000, 3)) * box
    assert (grid_cost(x, box) > neighbours.MAX_GRID_COST) == clump
    query = rng.random(len(x)) < 0.3
    for full, part in zip(knn(x, box, 41), knn(x, box, 41, query=query)):
        assert np.array_equal(part, full[query])


def test_knn_ties_are_broken_by_index():
    """On a perfect periodic lattice every row is the k smallest (r^2, j) in lexicographic order."""
    g = np.arange(6) + 0.5
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    box = np.full(3, 6.0)
    k = 33                                   # the 7-point shell ends at 7, the 19-point at 19, 27 at 27
    dist, idx = knn(x, box, k)
    d = x[:, None, :] - x[None, :, :]
    d = np.where(d < -3.0, d + 6.0, np.where(d > 3.0, d - 6.0, d))
    r2 = (d[..., 0] ** 2 + d[..., 1] ** 2) + d[..., 2] ** 2
    order = np.array([np.lexsort((np.arange(len(x)), row))[:k] for row in r2])
    assert np.array_equal(idx, order)
    assert np.array_equal(dist, np.sqrt(np.take_along_axis(r2, order, axis=1)))


def test_knn_independent_of_thread_count():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread only")
    rng = np.random.default_rng(11)
    x = rng.random((20000, 3))
    m = rng.uniform(0.5, 1.5, len(x))
    saved = numba.get_num_threads()
    results = []
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            results.append((knn(x, np.ones(3), 41), hk89_density(x, m, np.ones(3), 40)))
    finally:
        numba.set_num_threads(saved)
    (a, ra), (b, rb) = results
    assert all(np.array_equal(p, q) for p, q in zip(a, b))
    assert all(np.array_equal(p, q) for p, q in zip(ra, rb))


@pytest.mark.parametrize("dim,n", [(1, 2000), (2, 3000), (3, 8000)])
@pytest.mark.parametrize("periodic", [False, True])
def test_hk89_bitwise_equal_to_the_ckdtree_path(dim, n, periodic):
    """Densities, smoothing lengths and neighbour lists are bitwise those of the cKDTree code path."""
    rng = np.random.default_rng(100 + 10 * dim + periodic)
    box = np.array([1.0, 1.3, 0.9][:dim]) if periodic else None
    x = rng.random((n, dim)) * (box if periodic else 1.0)
    m = rng.uniform(0.5, 1.5, n)
    nn = {1: 5, 2: 14, 3: 40}[dim]
    rho, h, idx = hk89_density(x, m, box, nn)
    rho0, h0, idx0 = reference_hk89(x, m, box, nn)
    assert np.array_equal(rho, rho0) and np.array_equal(h, h0) and np.array_equal(idx, idx0)
    rho1, h1 = sph_density(x, m, box)
    assert np.array_equal(rho1, rho0) and np.array_equal(h1, h0)
    h2, tree = smoothing_lengths(x, box)
    assert np.array_equal(h2, h0) and tree.n == n


def test_hk89_clustered_bitwise_equal_to_the_ckdtree_path(grid_only):
    rng = np.random.default_rng(9)
    x = clustered(rng, 8000, 3)
    m = rng.uniform(0.5, 1.5, len(x))
    for got, ref in zip(hk89_density(x, m, np.ones(3), 40), reference_hk89(x, m, np.ones(3), 40)):
        assert np.array_equal(got, ref)
