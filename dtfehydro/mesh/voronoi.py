"""Voronoi cells of a Delaunay tessellation, built from per-simplex pieces (docs/voronoi.md).

The Voronoi face dual to a Delaunay edge (i, j) is the union, over the simplices around the edge, of one
planar piece per simplex: in 3D the quadrilateral (edge midpoint M, circumcentre of the face ijk,
circumcentre C of the simplex, circumcentre of the face ijl), in 2D the segment from M to C, in 1D the
point M. A piece is signed (negative where the circumcentre lies beyond the edge's side of the simplex),
so the pieces of an edge always add up to its face. Everything here is a per-(simplex, edge) array,
accumulated per particle over its Delaunay star in a fixed order (:func:`face_sums`), so no list of unique
edges is ever built and the sums are deterministic.

Per piece :func:`voronoi_pieces` returns its signed area a (length in 2D, 1 in 1D) and, about the edge
midpoint M with y = x - M, the moments int y dA, int |y|^2 dA and int |y|^2 y dA (exact, the piece
being a union of triangles). From them, with d = |x_j - x_i| and e the unit vector from i to j:

* cell volumes        V_i = sum_j A_ij d_ij / (2 D)                      (pyramids on the faces)
* centroid offsets    V_i (s_i - x_i) = sum_j d/(2(D+1)) (A d/2 e + int y dA)
* volume gradients    dV_i/dx_j = A_ij (e/2 - c_ij/d),  c_ij = (int y dA)/A  (the face centroid offset)
"""
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

#: Edges of a simplex by vertex slot: (first end, second end, the other slots), per dimension.
EDGES = {
    1: np.array([[0, 1, -1, -1]], dtype=np.int64),
    2: np.array([[0, 1, 2, -1], [0, 2, 1, -1], [1, 2, 0, -1]], dtype=np.int64),
    3: np.array([[0, 1, 2, 3], [0, 2, 3, 1], [0, 3, 1, 2], [1, 2, 0, 3], [1, 3, 2, 0], [2, 3, 0, 1]],
                dtype=np.int64),
}


def _slot_edges(edges, k):
    """(edge, end) of every edge at each slot: (D+1, D, 2), end 0 for the first end of the edge."""
    out = np.empty((k, k - 1, 2), dtype=np.int64)
    fill = np.zeros(k, dtype=np.int64)
    for e, (i, j, _, _) in enumerate(edges):
        for end, slot in enumerate((i, j)):
            out[slot, fill[slot]] = (e, end)
            fill[slot] += 1
    return out


#: For each vertex slot of a simplex, the edges at it and which end of them it is.
SLOT_EDGES = {d: _slot_edges(EDGES[d], d + 1) for d in EDGES}


# ---------------------------------------------------------------------------------------- circumcentres

@njit(cache=True, inline="always")
def _triangle_circumcentre(a, b, c, out):
    """Circumcentre of the triangle abc in 3D: a + (|w|^2 (n x u) + |u|^2 (w x n)) / (2 |n|^2)."""
    u0, u1, u2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    w0, w1, w2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    n0, n1, n2 = u1 * w2 - u2 * w1, u2 * w0 - u0 * w2, u0 * w1 - u1 * w0
    uu = u0 * u0 + u1 * u1 + u2 * u2
    ww = w0 * w0 + w1 * w1 + w2 * w2
    f = 0.5 / (n0 * n0 + n1 * n1 + n2 * n2)
    out[0] = a[0] + f * (ww * (n1 * u2 - n2 * u1) + uu * (w1 * n2 - w2 * n1))
    out[1] = a[1] + f * (ww * (n2 * u0 - n0 * u2) + uu * (w2 * n0 - w0 * n2))
    out[2] = a[2] + f * (ww * (n0 * u1 - n1 * u0) + uu * (w0 * n1 - w1 * n0))


@njit(cache=True, inline="always")
def _simplex_circumcentre(x, out):
    """Circumcentre of a triangle (2D) or tetrahedron (3D) with vertex rows x."""
    d = x.shape[1]
    if d == 2:
        ax, ay = x[1, 0] - x[0, 0], x[1, 1] - x[0, 1]
        bx, by = x[2, 0] - x[0, 0], x[2, 1] - x[0, 1]
        f = 0.5 / (ax * by - ay * bx)
        aa = ax * ax + ay * ay
        bb = bx * bx + by * by
        out[0] = x[0, 0] + f * (by * aa - ay * bb)
        out[1] = x[0, 1] + f * (ax * bb - bx * aa)
        return
    a0, a1, a2 = x[1, 0] - x[0, 0], x[1, 1] - x[0, 1], x[1, 2] - x[0, 2]
    b0, b1, b2 = x[2, 0] - x[0, 0], x[2, 1] - x[0, 1], x[2, 2] - x[0, 2]
    c0, c1, c2 = x[3, 0] - x[0, 0], x[3, 1] - x[0, 1], x[3, 2] - x[0, 2]
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    aa = a0 * a0 + a1 * a1 + a2 * a2
    bb = b0 * b0 + b1 * b1 + b2 * b2
    cc = c0 * c0 + c1 * c1 + c2 * c2
    f = 0.5 / det
    out[0] = x[0, 0] + f * (aa * (b1 * c2 - b2 * c1) + bb * (c1 * a2 - c2 * a1) + cc * (a1 * b2 - a2 * b1))
    out[1] = x[0, 1] + f * (aa * (b2 * c0 - b0 * c2) + bb * (c2 * a0 - c0 * a2) + cc * (a2 * b0 - a0 * b2))
    out[2] = x[0, 2] + f * (aa * (b0 * c1 - b1 * c0) + bb * (c0 * a1 - c1 * a0) + cc * (a0 * b1 - a1 * b0))


# ------------------------------------------------------------------------------------ moments of pieces

@njit(cache=True, inline="always")
def _add_triangle(area, p, q, r, first, second, third):
    """Add the moments of the triangle (p, q, r) (3D coordinates about M) with signed area `area`:
    int y dA, int |y|^2 dA and int |y|^2 y dA, the cubic one by a rule exact for cubic polynomials
    (weight -27/48 at the centroid, 25/48 at (0.6, 0.2, 0.2) and its permutations)."""
    pp = qq = rr = pq = qr = rp = 0.0
    for c in range(3):
        pp += p[c] * p[c]
        qq += q[c] * q[c]
        rr += r[c] * r[c]
        pq += p[c] * q[c]
        qr += q[c] * r[c]
        rp += r[c] * p[c]
    second[0] += area * (pp + qq + rr + pq + qr + rp) / 6.0
    # |y|^2 at the centroid g and at the three points 0.6 a + 0.2 (b + c) = g + 0.4 (a - g) ... in closed form
    g2 = (pp + qq + rr + 2.0 * (pq + qr + rp)) / 9.0
    wp = 0.36 * pp + 0.04 * (qq + rr) + 0.24 * (pq + rp) + 0.08 * qr
    wq = 0.36 * qq + 0.04 * (pp + rr) + 0.24 * (pq + qr) + 0.08 * rp
    wr = 0.36 * rr + 0.04 * (pp + qq) + 0.24 * (qr + rp) + 0.08 * pq
    for c in range(3):
        g = (p[c] + q[c] + r[c]) / 3.0
        first[c] += area * g
        third[c] += area * (-27.0 / 48.0 * g2 * g + 25.0 / 48.0 * (
            wp * (0.6 * p[c] + 0.2 * (q[c] + r[c])) + wq * (0.6 * q[c] + 0.2 * (p[c] + r[c]))
            + wr * (0.6 * r[c] + 0.2 * (p[c] + q[c]))))


@njit(cache=True, inline="always")
def _pieces_2d(x, cen, edges, area, first, second, third):
    """2D pieces of one triangle: the segment from the edge midpoint M to the circumcentre, signed by the
    side of the third vertex."""
    for e in range(edges.shape[0]):
        i, j, o = edges[e, 0], edges[e, 1], edges[e, 2]
        mx, my = 0.5 * (x[i, 0] + x[j, 0]), 0.5 * (x[i, 1] + x[j, 1])
        el = np.sqrt((x[j, 0] - x[i, 0]) ** 2 + (x[j, 1] - x[i, 1]) ** 2)
        nx, ny = -(x[j, 1] - x[i, 1]) / el, (x[j, 0] - x[i, 0]) / el
        cx, cy = cen[0] - mx, cen[1] - my
        length = cx * nx + cy * ny
        if (x[o, 0] - mx) * nx + (x[o, 1] - my) * ny < 0.0:
            length = -length
        c2 = cx * cx + cy * cy
        area[e] = length
        first[e, 0] = 0.5 * length * cx
        first[e, 1] = 0.5 * length * cy
        second[e] = length * c2 / 3.0
        third[e, 0] = 0.25 * length * c2 * cx
        third[e, 1] = 0.25 * length * c2 * cy


@njit(cache=True, inline="always")
def _pieces_3d(x, cen, edges, area, first, second, third, higher):
    """3D pieces of one tetrahedron: the triangles (M, F1, C) and (M, C, F2), F the circumcentres of the two
    faces at the edge, signed by the orientation of (i, j, o1, o2)."""
    faces = np.empty((4, 3))  # circumcentre of the face opposite each vertex
    for o in range(4):
        _triangle_circumcentre(x[(o + 1) % 4], x[(o + 2) % 4], x[(o + 3) % 4], faces[o])
    p = np.zeros(3)
    q = np.empty(3)
    r = np.empty(3)
    acc = np.zeros(1)
    for e in range(edges.shape[0]):
        i, j, o1, o2 = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        el = np.sqrt((x[j, 0] - x[i, 0]) ** 2 + (x[j, 1] - x[i, 1]) ** 2 + (x[j, 2] - x[i, 2]) ** 2)
        sig = 0.0
        for c in range(3):
            c1, c2 = (c + 1) % 3, (c + 2) % 3
            sig += (x[j, c] - x[i, c]) * ((x[o1, c1] - x[i, c1]) * (x[o2, c2] - x[i, c2])
                                          - (x[o1, c2] - x[i, c2]) * (x[o2, c1] - x[i, c1]))
        sg = 0.5 / el if sig > 0.0 else -0.5 / el
        for c in range(3):
            r[c] = cen[c] - 0.5 * (x[i, c] + x[j, c])
        acc[0] = 0.0
        for t in range(2):
            f = faces[o2] if t == 0 else faces[o1]  # the face (i, j, o1), then (i, j, o2)
            tri = 0.0
            for c in range(3):
                q[c] = f[c] - 0.5 * (x[i, c] + x[j, c])
            for c in range(3):
                c1, c2 = (c + 1) % 3, (c + 2) % 3
                tri += (x[j, c] - x[i, c]) * (q[c1] * r[c2] - q[c2] * r[c1])
            tri *= sg if t == 0 else -sg  # 1/2 (F - M) x (C - M) . e, reversed for the second triangle
            area[e] += tri
            if higher:
                _add_triangle(tri, p, q, r, first[e], acc, third[e])
            else:
                for c in range(3):
                    first[e, c] += tri * (q[c] + r[c]) / 3.0
        second[e] = acc[0]


def voronoi_pieces(vx, edges, higher=True):
    """Signed Voronoi face pieces of every simplex edge.

    Parameters
    ----------
    vx : ndarray (M, D+1, D)
        Unwrapped vertex coordinates of the simplices.
    edges : ndarray (E, 4)
        :data:`EDGES` of the dimension.
    higher : bool
        Also compute the second and third moments (else they are zero; 3D only saves work).

    Returns
    -------
    area : ndarray (M, E)
        Signed piece areas (lengths in 2D, 1 in 1D).
    first : ndarray (M, E, D)
        int y dA over the piece, y = x - M.
    second : ndarray (M, E)
        int |y|^2 dA.
    third : ndarray (M, E, D)
        int |y|^2 y dA.
    """
    m, k, d = vx.shape
    if d == 1:  # the face of a segment is its midpoint (no kernel to compile for 1D runs)
        ne = edges.shape[0]
        return np.ones((m, ne)), np.zeros((m, ne, 1)), np.zeros((m, ne)), np.zeros((m, ne, 1))
    return _voronoi_pieces(vx, edges, higher)


@njit(cache=True, parallel=True)
def _voronoi_pieces(vx, edges, higher):
    """:func:`voronoi_pieces` in 2D and 3D."""
    m, k, d = vx.shape
    ne = edges.shape[0]
    area = np.zeros((m, ne))
    first = np.zeros((m, ne, d))
    second = np.zeros((m, ne))
    third = np.zeros((m, ne, d))
    for s in prange(m):
        cen = np.empty(d)
        _simplex_circumcentre(vx[s], cen)
        if d == 2:
            _pieces_2d(vx[s], cen, edges, area[s], first[s], second[s], third[s])
        else:
            _pieces_3d(vx[s], cen, edges, area[s], first[s], second[s], third[s], higher)
    return area, first, second, third


@njit(cache=True, parallel=True)
def edge_separations(vx, edges):
    """x_j - x_i for every simplex edge (M, E, D) and its length (M, E)."""
    m, k, d = vx.shape
    ne = edges.shape[0]
    sep = np.empty((m, ne, d))
    dist = np.empty((m, ne))
    for s in prange(m):
        for e in range(ne):
            acc = 0.0
            for c in range(d):
                dx = vx[s, edges[e, 1], c] - vx[s, edges[e, 0], c]
                sep[s, e, c] = dx
                acc += dx * dx
            dist[s, e] = np.sqrt(acc)
    return sep, dist


@njit(cache=True, parallel=True)
def face_sums(ptr, idx, slot_edges, on_first, on_second):
    """out_i = sum over the simplex edges at particle i of on_first (where i is the edge's first end) or
    on_second (its second end); per-(simplex, edge) inputs (M, E, C), output (N, C), summed in a fixed
    order (the particle's star entries, then its edges in each)."""
    n = ptr.shape[0] - 1
    k = slot_edges.shape[0]
    c = on_first.shape[2]
    out = np.zeros((n, c))
    for i in prange(n):
        for a in range(ptr[i], ptr[i + 1]):
            s = idx[a] // k
            slot = idx[a] - s * k
            for b in range(slot_edges.shape[1]):
                e = slot_edges[slot, b, 0]
                src = on_first if slot_edges[slot, b, 1] == 0 else on_second
                for q in range(c):
                    out[i, q] += src[s, e, q]
    return out


@dataclass
class VoronoiFaces:
    """The Voronoi cells of a tessellation as per-(simplex, edge) face pieces (module docstring).

    Attributes
    ----------
    tess : Tessellation
    ends : ndarray (M, E, 2)
        Particle indices of the two ends of every simplex edge.
    area, first, second, third : ndarrays
        The piece moments of :func:`voronoi_pieces`.
    separation : ndarray (M, E, D)
        x_j - x_i (unwrapped).
    distance : ndarray (M, E)
        |x_j - x_i|.
    volumes : ndarray (N,)
        Voronoi cell volumes.
    """

    tess: object
    ends: np.ndarray
    area: np.ndarray
    first: np.ndarray
    second: np.ndarray
    third: np.ndarray
    separation: np.ndarray
    distance: np.ndarray
    volumes: np.ndarray = None

    @classmethod
    def of(cls, tess, positions, moments=True):
        """Faces of the tessellation ``tess`` of ``positions`` (``moments``: also the second and third)."""
        d = tess.dim
        vx = tess.vertex_coordinates(positions)
        area, first, second, third = voronoi_pieces(vx, EDGES[d], moments)
        sep, dist = edge_separations(vx, EDGES[d])
        ends = np.ascontiguousarray(tess.simplices[:, EDGES[d][:, :2]])  # one kernel signature for every D
        faces = cls(tess, ends, area, first, second, third, sep, dist)
        half = area * dist / (2.0 * d)
        faces.volumes = faces.sum(half, half)
        return faces

    @property
    def unit(self):
        """Unit vectors e from the first to the second end of every edge (M, E, D)."""
        return self.separation / self.distance[:, :, None]

    def sum(self, on_first, on_second):
        """Per-particle sums of per-(simplex, edge) values (M, E) or (M, E, C) at the two edge ends."""
        ptr, idx = self.tess.stars()
        scalar = on_first.ndim == 2
        a = np.ascontiguousarray(on_first[:, :, None] if scalar else on_first, dtype=np.float64)
        b = np.ascontiguousarray(on_second[:, :, None] if scalar else on_second, dtype=np.float64)
        out = face_sums(ptr, idx, SLOT_EDGES[self.tess.dim], a, b)
        return out[:, 0] if scalar else out

    def centroid_offsets(self):
        """V_i (s_i - x_i), s_i the centroid of Voronoi cell i (N, D)."""
        d = self.tess.dim
        f = (self.distance / (2.0 * (d + 1)))[:, :, None]
        half = (0.5 * self.area * self.distance)[:, :, None] * self.unit
        return self.sum(f * (half + self.first), f * (self.first - half))
