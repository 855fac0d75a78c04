"""The Bowyer-Watson backend against Qhull, and its exact predicates."""
import numpy as np
import pytest
from numba import njit
from scipy.spatial import ConvexHull, Delaunay

from dtfehydro.mesh.bowyer_watson import (_in_sphere_exact, _orient, _orient_exact, in_sphere, in_sphere_filtered, orient,
                                          orient_filtered, triangulate)
from dtfehydro.mesh.simplices import circumspheres, simplex_volumes


def _as_set(simplices):
    return set(map(tuple, np.sort(simplices, axis=1)))


@pytest.mark.parametrize("dim", [2, 3])
def test_open_set_interior_matches_qhull(dim):
    """Every simplex is Qhull's; all of Qhull's away from the hull are present; neighbours are mutual."""
    x = np.random.default_rng(dim).random((4000, dim))
    simp, nbrs = triangulate(x)
    qhull = Delaunay(x, qhull_options="Qbb Qc Qz Q12")
    ours, theirs = _as_set(simp), _as_set(qhull.simplices)
    assert ours <= theirs
    cen, rad = circumspheres(x[qhull.simplices])
    inner = np.all((cen - rad[:, None] > 0.05) & (cen + rad[:, None] < 0.95), axis=1)
    assert inner.sum() > 0.4 * len(qhull.simplices)
    assert _as_set(qhull.simplices[inner]) <= ours
    assert len(theirs - ours) < 0.02 * len(theirs)  # only hull simplices are missing
    for k in range(dim + 1):
        has = nbrs[:, k] >= 0
        back = nbrs[nbrs[has, k]]
        assert np.all(np.any(back == np.flatnonzero(has)[:, None], axis=1))
        shared = np.delete(simp[has], k, axis=1)
        for j in range(dim):
            assert np.all(np.any(simp[nbrs[has, k]] == shared[:, j:j + 1], axis=1))


@pytest.mark.parametrize("dim", [2, 3])
def test_degenerate_lattice_is_exact(dim):
    """Co-spherical points (a lattice, no perturbation) need the exact fallback: the result must still be
    a Delaunay triangulation tiling the lattice's cube with positive volumes."""
    k = 7 if dim == 3 else 12
    g = np.stack(np.meshgrid(*[np.arange(float(k))] * dim, indexing="ij"), -1).reshape(-1, dim)
    simp, _ = triangulate(g)
    vol = simplex_volumes(g[simp])
    assert vol.min() > 0.0
    assert vol.sum() == pytest.approx((k - 1) ** dim, rel=1e-13)
    cen, rad = circumspheres(g[simp])
    d2 = ((g[None, :, :] - cen[:, None, :]) ** 2).sum(axis=2)
    assert np.all(d2 >= rad[:, None] ** 2 * (1 - 1e-12))


@pytest.mark.parametrize("dim", [2, 3])
def test_one_insertion_that_overflows_every_work_array(dim):
    """The centre of points on a sphere, inserted last, conflicts with every simplex: its cavity, boundary
    faces and face table outgrow their first sizes, the loop stops and resumes, and the result is the cone
    from the centre over the convex hull."""
    n = 3000 if dim == 2 else 600  # more than 512 hull faces (3D: co-spherical, so exact arithmetic throughout)
    v = np.random.default_rng(7).standard_normal((n, dim))
    v /= np.linalg.norm(v, axis=1)[:, None]
    simp, _ = triangulate(np.vstack([v, np.zeros((1, dim))]), order=np.arange(n + 1))
    assert _as_set(simp) == {tuple(sorted([*f, n])) for f in ConvexHull(v).simplices}


@pytest.mark.parametrize("dim", [2, 3])
def test_float_filters_are_never_wrong(dim):
    """The filtered predicates of the hot loops answer 0 (undecided) or the exact sign: on a lattice (every
    in-sphere test degenerate or clear-cut) and on points a few ulps off it. The filters run as Python (the
    same float64 arithmetic, no compilation for this test); the exact predicates compiled."""
    rng = np.random.default_rng(dim)
    g = np.stack(np.meshgrid(*[np.arange(3.0)] * dim, indexing="ij"), -1).reshape(-1, dim)
    for p in (g, g + rng.integers(-2, 3, g.shape) * 2.0**-52):
        ids = np.array([rng.choice(len(p), dim + 2, replace=False) for _ in range(800)])
        undecided = 0
        for e, *v in ids:
            v3 = v[3] if dim == 3 else 0
            o, o_f = orient(p, *v[:3], v3), orient_filtered.py_func(p, *v[:3], v3)
            assert o_f in (0, o)
            if o > 0:
                s, s_f = in_sphere(p, e, *v[:3], v3), in_sphere_filtered.py_func(p, e, *v[:3], v3)
                assert s_f == 0 or (s_f > 0) == s
                undecided += s_f == 0
        assert undecided > 0  # the exact fallback was exercised


def test_the_exact_predicates_compile_one_signature():
    """Callers with int32 vertex ids, int64 indices and constants reach one compiled kernel of each predicate
    (numba compiles a kernel once per mix of argument types: six times for orient() before)."""
    @njit
    def mixed(p, verts):
        return (orient(p, verts[0], verts[1], verts[2], 3) + orient(p, 0, 1, 2, 3)
                + in_sphere(p, 4, verts[0], verts[1], verts[2], np.int64(3)) + in_sphere(p, 4, 0, 1, 2, 3))

    mixed(np.random.default_rng(0).random((5, 3)), np.arange(3, dtype=np.int32))
    assert len(_orient_exact.signatures) == 1 and len(_in_sphere_exact.signatures) == 1


def test_predicates_are_exact_near_degeneracy():
    """The in-sphere test of a point on, just inside and just outside a circumsphere (below the float
    filter) and the orientation of a point just off a plane."""
    tet = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    eps = 2.0**-50
    probes = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0 - eps], [1.0, 1.0, 1.0 + eps],
                       [0.3, 0.3, eps * 1e-3], [0.3, 0.3, -eps * 1e-3], [0.3, 0.3, 0.0]])
    p = np.concatenate([tet, probes])
    v = np.arange(4)[None, :]
    assert _orient(p, v, 0, -1, 0) == 1
    assert [in_sphere(p, 4 + i, 0, 1, 2, 3) for i in range(3)] == [False, True, False]
    # vertex 3 replaced by a point above / below / on the plane z = 0 of the other three
    assert [_orient(p, v, 0, 3, 7 + i) for i in range(3)] == [1, -1, 0]
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 1.0 - eps], [1.0, 1.0 + eps]])
    v = np.arange(3)[None, :]
    assert _orient(tri, v, 0, -1, 0) == 1
    assert [in_sphere(tri, i, 0, 1, 2, 0) for i in (3, 4, 5)] == [False, True, False]
