"""Voronoi cells from the Delaunay pieces: volumes, centroids and face moments against scipy's Voronoi
(Qhull), and the divergence-theorem identities between the moments (docs/voronoi.md §1-2)."""
import numpy as np
import pytest
from scipy.spatial import ConvexHull, Voronoi

from dtfehydro.mesh.tessellation import delaunay
from dtfehydro.mesh.voronoi import EDGES, VoronoiFaces


def _periodic_voronoi(x):
    """scipy Voronoi of the 3^D periodic copies, and the offset of the central copy."""
    n, d = x.shape
    shifts = np.stack(np.meshgrid(*[[-1, 0, 1]] * d, indexing="ij"), -1).reshape(-1, d)
    big = (x[None] + shifts[:, None]).reshape(-1, d)
    return Voronoi(big), big, int(np.flatnonzero((shifts == 0).all(1))[0]) * n


@pytest.mark.parametrize("dim", [2, 3])
def test_volumes_and_centroids_match_qhull(dim):
    rng = np.random.default_rng(3)
    x = rng.random((150, dim))
    faces = VoronoiFaces.of(delaunay(x, np.ones(dim)), x)
    vor, _, k0 = _periodic_voronoi(x)
    vol = np.empty(len(x))
    cen = np.empty_like(x)
    for i in range(len(x)):
        pts = vor.vertices[vor.regions[vor.point_region[k0 + i]]]
        hull = ConvexHull(pts)
        vol[i] = hull.volume
        tri = pts[hull.simplices]  # a fan from the hull's mean point gives the centroid
        apex = pts.mean(axis=0)
        simp = np.concatenate([np.broadcast_to(apex, (len(tri), 1, dim)), tri], axis=1)
        w = np.abs(np.linalg.det(simp[:, 1:] - simp[:, :1]))
        cen[i] = (w[:, None] * simp.mean(axis=1)).sum(0) / w.sum()
    assert abs(faces.volumes.sum() - 1.0) < 1e-12
    assert np.abs(faces.volumes / vol - 1.0).max() < 1e-10
    offsets = faces.centroid_offsets() / faces.volumes[:, None]
    assert np.abs(offsets - (cen - x)).max() < 1e-9


def test_face_moments_match_qhull_polygons():
    """Per-face area, first, second and third moments (summed over the pieces of an edge) equal the moments
    of scipy's ridge polygons, integrated on a different triangulation (a fan)."""
    rng = np.random.default_rng(5)
    x = rng.random((120, 3))
    tess = delaunay(x, np.ones(3))
    faces = VoronoiFaces.of(tess, x)
    acc = {}
    for s in range(len(tess.simplices)):
        for e in range(6):
            key = (int(faces.ends[s, e, 0]), tuple(np.round(faces.separation[s, e], 9)))
            a = acc.setdefault(key, [0.0, np.zeros(3), 0.0, np.zeros(3)])
            a[0] += faces.area[s, e]
            a[1] += faces.first[s, e]
            a[2] += faces.second[s, e]
            a[3] += faces.third[s, e]
    vor, big, k0 = _periodic_voronoi(x)
    ridges = {}
    for (pa, pb), rv in zip(vor.ridge_points, vor.ridge_vertices):
        ridges[(pa, pb)] = ridges[(pb, pa)] = rv
    checked = 0
    for (i, sep), (area, first, second, third) in list(acc.items())[:200]:
        sep = np.array(sep)
        j = int(np.argmin(np.linalg.norm(big - (x[i] + sep), axis=1)))
        poly = vor.vertices[ridges[(k0 + i, j)]]
        mid = x[i] + 0.5 * sep
        e = sep / np.linalg.norm(sep)
        u = poly[0] - poly.mean(0)
        u /= np.linalg.norm(u)
        ang = np.arctan2((poly - poly.mean(0)) @ np.cross(e, u), (poly - poly.mean(0)) @ u)
        poly = poly[np.argsort(ang)] - mid
        ref = np.zeros(8)
        for k in range(1, len(poly) - 1):  # exact moments of each fan triangle (degree-3 rule inside)
            p, q, r = poly[0], poly[k], poly[k + 1]
            A = 0.5 * np.linalg.norm(np.cross(q - p, r - p))
            pts = [(p + q + r) / 3] + [0.6 * a + 0.2 * (b + c) for a, b, c in ((p, q, r), (q, r, p), (r, p, q))]
            wts = [-27 / 48, 25 / 48, 25 / 48, 25 / 48]
            ref[0] += A
            ref[1:4] += A * (p + q + r) / 3
            ref[4] += A / 6 * (p @ p + q @ q + r @ r + p @ q + q @ r + r @ p)
            ref[5:8] += A * sum(w * (y @ y) * y for w, y in zip(wts, pts))
        L = np.linalg.norm(sep)
        assert abs(area - ref[0]) < 1e-8 * ref[0]
        assert np.abs(first - ref[1:4]).max() < 1e-7 * ref[0] * L
        assert abs(second - ref[4]) < 1e-7 * ref[0] * L**2
        assert np.abs(third - ref[5:8]).max() < 1e-6 * ref[0] * L**3
        checked += 1
    assert checked > 150


@pytest.mark.parametrize("dim", [2, 3])
def test_divergence_identity_of_the_second_moment(dim):
    """sum_j e_ij int_face |x - x_i|^2 dA = 2 int_V (x - x_i) dV = 2 V_i (s_i - x_i)."""
    rng = np.random.default_rng(6)
    x = rng.random((300, dim))
    faces = VoronoiFaces.of(delaunay(x, np.ones(dim)), x)
    s = faces.second + 0.25 * faces.distance**2 * faces.area
    e = faces.unit
    lhs = faces.sum(s[:, :, None] * e, -s[:, :, None] * e)
    assert np.abs(lhs - 2.0 * faces.centroid_offsets()).max() < 1e-12 * np.abs(lhs).max()


def test_one_dimensional_cells_are_half_gaps():
    x = np.sort(np.random.default_rng(1).random(50))[:, None]
    faces = VoronoiFaces.of(delaunay(x, np.ones(1)), x)
    gaps = np.diff(np.concatenate([x[-1:, 0] - 1.0, x[:, 0], x[:1, 0] + 1.0]))
    assert np.allclose(faces.volumes, 0.5 * (gaps[:-1] + gaps[1:]), rtol=1e-12, atol=0)
    assert EDGES[1].shape == (1, 4)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_face_arrays_have_one_layout_in_every_dimension(dim):
    """The per-edge arrays the face kernels take are C-contiguous whatever D, so each kernel is compiled once;
    in 1D every face is the unit point between two neighbours, without the 2D/3D kernel."""
    x = np.random.default_rng(dim).random((60, dim))
    faces = VoronoiFaces.of(delaunay(x, np.ones(dim)), x)
    for a in (faces.ends, faces.area, faces.first, faces.separation, faces.distance):
        assert a.flags.c_contiguous and a.dtype in (np.int64, np.float64)
    if dim == 1:
        assert np.all(faces.area == 1.0) and not faces.first.any() and not faces.third.any()
