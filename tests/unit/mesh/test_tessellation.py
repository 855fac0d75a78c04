"""Delaunay tessellations, open and periodic (docs/tessellation.md): validity, volume identities, degenerate sets, backends, parallel slabs."""
import itertools

import numpy as np
import pytest
from scipy.spatial import Delaunay, cKDTree

from dtfehydro import delaunay, dtfe_density, dtfe_interpolate
from dtfehydro.ics.glass import make_glass
from dtfehydro.mesh.simplices import circumspheres


def _clustered(rng, n, d):
    """Points in a few tight Gaussian clumps plus a uniform background (contrast ~1e3)."""
    centres = rng.random((5, d))
    k = rng.integers(0, 6, n)
    x = rng.random((n, d))
    clump = k < 5
    x[clump] = centres[k[clump]] + 0.02 * rng.standard_normal((clump.sum(), d))
    return np.mod(x, 1.0)


def _sets(d):
    rng = np.random.default_rng(10 + d)
    n = {1: 3000, 2: 3000, 3: 3000}[d]
    glass, _ = make_glass(500 if d > 1 else 200, d, seed=d, max_steps=30)
    return {"random": rng.random((n, d)), "clustered": _clustered(rng, n, d), "glass": glass.positions}


@pytest.mark.parametrize("d", [1, 2, 3])
def test_volume_identity(d):
    """sum_i m_i / rho_i = V_box to 1e-12 (each simplex is counted D+1 times, docs/dtfe.md §1)."""
    rng = np.random.default_rng(d)
    for name, x in _sets(d).items():
        for box in (1.0, np.array([1.0, 0.7, 1.3][:d]) if d > 1 else 1.0):
            xb = x * box
            m = rng.uniform(0.5, 2.0, len(x))
            rho = dtfe_density(xb, m, box)
            vbox = float(np.prod(np.broadcast_to(box, (d,))))
            assert abs(np.sum(m / rho) / vbox - 1.0) < 1e-12, name


@pytest.mark.parametrize("d", [2, 3])
def test_periodic_simplices_are_delaunay(d):
    """Every kept simplex has an empty circumsphere w.r.t. all periodic images (brute force)."""
    rng = np.random.default_rng(3)
    x = _clustered(rng, 300, d)
    tess = delaunay(x, 1.0)
    vx = tess.vertex_coordinates(x)
    cen, rad = circumspheres(vx)
    shifts = np.array(list(itertools.product((-1, 0, 1), repeat=d)), dtype=float)
    images = (x[None, :, :] + shifts[:, None, :]).reshape(-1, d)
    nearest, _ = cKDTree(images).query(cen)  # the closest of all 3^D images of every particle
    assert np.all(nearest >= rad * (1 - 1e-9))
    # and the set equals the real-particle part of a brute-force 3^D tiling
    tri = Delaunay(images)
    orig = np.tile(np.arange(len(x)), len(shifts))
    c2, _ = circumspheres(images[tri.simplices])
    inbox = np.all((c2 >= 0) & (c2 < 1), axis=1)
    brute = {tuple(sorted(s)) for s in orig[tri.simplices[inbox]]}
    ours = {tuple(sorted(s)) for s in tess.simplices}
    assert ours == brute


@pytest.mark.parametrize("d", [1, 2, 3])
def test_translation_invariance(d):
    """Translating every particle by a random vector modulo the box leaves rho unchanged (1e-10)."""
    rng = np.random.default_rng(7)
    glass, _ = make_glass(400, d, seed=1, max_steps=20) if d > 1 else (None, None)
    x = rng.random((1000, d)) if d == 1 else glass.positions
    m = rng.uniform(0.5, 2.0, len(x))
    rho = dtfe_density(x, m, 1.0)
    for _ in range(3):
        y = np.mod(x + rng.random(d), 1.0)
        y[y >= 1.0] = 0.0
        assert np.max(np.abs(dtfe_density(y, m, 1.0) / rho - 1.0)) < 1e-10


def test_lattice_is_handled_consistently():
    """Co-spherical lattices: a valid tessellation (volume identity exact, every particle a vertex)."""
    g = (np.arange(8) + 0.5) / 8
    for d in (2, 3):
        x = np.stack(np.meshgrid(*[g] * d, indexing="ij"), -1).reshape(-1, d)
        rho = dtfe_density(x, 1.0, 1.0)
        assert abs(np.sum(1.0 / rho) - 1.0) < 1e-12
        # particles on the box boundary and circumcentres on it (lattice at integer positions)
        y = np.stack(np.meshgrid(*[np.arange(8) / 8] * d, indexing="ij"), -1).reshape(-1, d)
        assert abs(np.sum(1.0 / dtfe_density(y, 1.0, 1.0)) - 1.0) < 1e-12


def test_open_set_hull_and_volume():
    rng = np.random.default_rng(4)
    x = rng.random((1500, 3))
    tess = delaunay(x)
    from dtfehydro.mesh.simplices import simplex_volumes

    vol = simplex_volumes(tess.vertex_coordinates(x)).sum()
    from scipy.spatial import ConvexHull

    assert abs(vol / ConvexHull(x).volume - 1.0) < 1e-12


def test_bad_masses_and_degenerate_open_sets():
    rng = np.random.default_rng(0)
    x = rng.random((20, 2))
    with pytest.raises(ValueError, match="masses"):
        dtfe_density(x, np.ones(19))
    with pytest.raises(ValueError, match="positive"):
        dtfe_density(x, -np.ones(20))
    line = np.stack([np.linspace(0, 1, 10), np.linspace(0, 2, 10)], axis=1)
    with pytest.raises(ValueError, match="collinear or coplanar"):
        dtfe_density(line, 1.0)
    plane = np.concatenate([rng.random((30, 2)), np.zeros((30, 1))], axis=1)
    with pytest.raises(ValueError, match="collinear or coplanar"):
        dtfe_density(plane, 1.0)


@pytest.mark.parametrize("d", [2, 3])
def test_backends_give_identical_tessellations(d):
    """Bowyer-Watson and Qhull: the same simplices and images, bitwise, on random, clustered, glass sets
    in a non-cubic box."""
    box = np.array([1.0, 0.7, 1.3][:d])
    for name, x in _sets(d).items():
        bw = delaunay(x * box, box, backend="bowyer-watson")
        qh = delaunay(x * box, box, backend="qhull")
        assert np.array_equal(bw.simplices, qh.simplices), name
        assert np.array_equal(bw.images, qh.images), name


def test_unknown_backend_and_open_bowyer_watson_are_rejected():
    x = np.random.default_rng(0).random((50, 3))
    with pytest.raises(ValueError, match="unknown tessellation backend"):
        delaunay(x, np.ones(3), backend="cgal")
    with pytest.raises(ValueError, match="periodic box"):
        delaunay(x, None, backend="bowyer-watson")


@pytest.mark.parametrize("d", [2, 3])
def test_parallel_slabs_give_the_same_tessellation(d, monkeypatch):
    """Slabs triangulated on separate threads assemble into exactly the one-piece tessellation, and the
    point-location mesh built on demand interpolates like Qhull's."""
    from dtfehydro.mesh import tessellation

    monkeypatch.setattr(tessellation, "_SLAB_MIN_POINTS", 100)
    monkeypatch.setattr(tessellation, "get_num_threads", lambda: 3)
    box = np.array([1.0, 0.7, 1.3][:d])
    for name, x in _sets(d).items():
        split = delaunay(x * box, box, backend="bowyer-watson")
        assert split._location is None, name  # it was assembled from slabs
        qh = delaunay(x * box, box, backend="qhull")
        assert np.array_equal(split.simplices, qh.simplices), name
        assert np.array_equal(split.images, qh.images), name
    q = np.random.default_rng(5).random((200, d)) * box
    f = np.random.default_rng(6).random(len(x))
    assert np.allclose(dtfe_interpolate(x * box, f, q, box, tess=split), dtfe_interpolate(x * box, f, q, box, tess=qh),
                       rtol=1e-12, atol=1e-12)
