"""Incremental Bowyer-Watson Delaunay triangulation in D = 2, 3 (numba), a faster backend than Qhull.

Points are inserted in Morton (Z-curve) order into a triangulation that starts from one large simplex.
Each point is located by a visibility walk from the last simplex created, the simplices whose
circumsphere contains it (the cavity) are found by a search over neighbours, and the cavity is
re-triangulated as the cone from the point to its boundary faces (Bowyer 1981; Watson 1981).

The geometric predicates (orientation, in-sphere) are evaluated in floating point and accepted when
the determinant exceeds an error bound (a cheap bound from the largest coordinate differences, then
Shewchuk's (1997) bound from the permanent); otherwise the sign is recomputed exactly from the binary
values of the coordinates with rational arithmetic, so the combinatorics are exact for any input.
A point exactly on a circumsphere does not conflict (a valid weak Delaunay triangulation).

``triangulate(points)`` returns ``(simplices, neighbors)`` like scipy's Qhull wrapper (neighbour k lies
opposite vertex k, -1 on the outer boundary). Simplices with a vertex of the initial simplex are dropped,
so near the convex hull the result can miss hull simplices whose circumsphere reaches the far vertices;
every simplex whose circumsphere is small compared with the set (all that the periodic ghost scheme of
:mod:`dtfehydro.mesh.tessellation` keeps) is exactly Qhull's.
"""
from collections import namedtuple
from fractions import Fraction

import numpy as np
from numba import njit, objmode, prange

_EPS = np.finfo(np.float64).eps / 2.0  # Shewchuk's epsilon (half an ulp of 1)
_O2_BOUND = (3.0 + 16.0 * _EPS) * _EPS
_O3_BOUND = (7.0 + 56.0 * _EPS) * _EPS
_IC_BOUND = (10.0 + 96.0 * _EPS) * _EPS
_IS_BOUND = (16.0 + 224.0 * _EPS) * _EPS
_FAR = 50.0  # the initial simplex's inradius in units of the set's extent


# ------------------------------------------------------------------------------------- exact predicates

def _det(rows):
    """Exact determinant of a small square matrix of Fractions (Gaussian elimination)."""
    a = [list(r) for r in rows]
    n, det = len(a), Fraction(1)
    for c in range(n):
        piv = next((r for r in range(c, n) if a[r][c] != 0), None)
        if piv is None:
            return Fraction(0)
        if piv != c:
            a[c], a[piv] = a[piv], a[c]
            det = -det
        det *= a[c][c]
        for r in range(c + 1, n):
            f = a[r][c] / a[c][c]
            for k in range(c, n):
                a[r][k] -= f * a[c][k]
    return det


def _exact_sign(x, lifted):
    """Sign of the orientation (lifted=False) or lifted in-sphere determinant of rows x[1:] - x[0]."""
    v = [[Fraction(float(c)) for c in row] for row in x]
    rows = [[a - b for a, b in zip(r, v[0])] for r in v[1:]]
    if lifted:
        rows = [r + [sum(c * c for c in r)] for r in rows]
    d = _det(rows)
    return int(d > 0) - int(d < 0)


@njit(cache=True)
def _exact(p, ids, lifted):
    """Exact sign for the points p[ids] (first row the reference point), in object mode."""
    x = np.empty((ids.shape[0], p.shape[1]))
    for k in range(ids.shape[0]):
        x[k] = p[ids[k]]
    with objmode(s="int64"):
        s = _exact_sign(x, lifted)
    return s


# ------------------------------------------------------------------------------------ filtered predicates

@njit(cache=True, inline="always")
def _vid(verts, t, k, j, e):
    return e if k == j else verts[t, k]


@njit(cache=True)
def orient(p, i0, i1, i2, i3):
    """Sign of det[x_k - x_0] of the points p[i0], ..., p[iD] (i3 unused in 2D)."""
    d = p.shape[1]
    if d == 2:
        ax, ay = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1]
        bx, by = p[i2, 0] - p[i0, 0], p[i2, 1] - p[i0, 1]
        det = ax * by - ay * bx
        bound = _O2_BOUND * (abs(ax * by) + abs(ay * bx))
        if det > bound:
            return 1
        if det < -bound:
            return -1
        return _exact(p, np.array([i0, i1, i2]), False)
    a0, a1, a2 = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1], p[i1, 2] - p[i0, 2]
    b0, b1, b2 = p[i2, 0] - p[i0, 0], p[i2, 1] - p[i0, 1], p[i2, 2] - p[i0, 2]
    c0, c1, c2 = p[i3, 0] - p[i0, 0], p[i3, 1] - p[i0, 1], p[i3, 2] - p[i0, 2]
    det = a0 * (b1 * c2 - b2 * c1) + a1 * (b2 * c0 - b0 * c2) + a2 * (b0 * c1 - b1 * c0)
    bound = _O3_BOUND * (abs(a0) * (abs(b1 * c2) + abs(b2 * c1)) + abs(a1) * (abs(b2 * c0) + abs(b0 * c2))
                         + abs(a2) * (abs(b0 * c1) + abs(b1 * c0)))
    if det > bound:
        return 1
    if det < -bound:
        return -1
    return _exact(p, np.array([i0, i1, i2, i3]), False)


@njit(cache=True, inline="always")
def _orient(p, verts, t, j, e):
    """orient() of simplex t (vertex ids verts[t]), its vertex j replaced by point e (j = -1: the
    simplex itself). All simplices are kept positively oriented."""
    i3 = _vid(verts, t, 3, j, e) if p.shape[1] == 3 else 0
    return orient(p, _vid(verts, t, 0, j, e), _vid(verts, t, 1, j, e), _vid(verts, t, 2, j, e), i3)


@njit(cache=True, inline="always")
def _det3(a0, a1, a2, b0, b1, b2, c0, c1, c2):
    return a0 * (b1 * c2 - b2 * c1) + a1 * (b2 * c0 - b0 * c2) + a2 * (b0 * c1 - b1 * c0)


@njit(cache=True, inline="always")
def _perm3(a0, a1, a2, b0, b1, b2, c0, c1, c2):
    """Permanent of |entries| of the 3x3 matrix with rows a, b, c (Shewchuk's error-bound scale)."""
    return (abs(a0) * (abs(b1 * c2) + abs(b2 * c1)) + abs(a1) * (abs(b2 * c0) + abs(b0 * c2))
            + abs(a2) * (abs(b0 * c1) + abs(b1 * c0)))


@njit(cache=True, inline="always")
def _conflict(p, verts, t, e):
    """in_sphere() of point e and the simplex t (vertex ids verts[t])."""
    return in_sphere(p, e, verts[t, 0], verts[t, 1], verts[t, 2], verts[t, 3] if p.shape[1] == 3 else 0)


@njit(cache=True)
def in_sphere(p, e, v0, v1, v2, v3):
    """True if p[e] lies strictly inside the circumsphere of the positively oriented simplex
    p[v0], ..., p[vD] (v3 unused in 2D).

    Two filters before the exact sign: a cheap bound from the largest coordinate differences (the
    permanent is at most 12 M^2 mx my in 2D, 72 M^2 mx my mz in 3D, M = max(mx, my, mz)), then
    Shewchuk's bound from the permanent itself.
    """
    d = p.shape[1]
    if d == 2:
        ax, ay = p[v0, 0] - p[e, 0], p[v0, 1] - p[e, 1]
        bx, by = p[v1, 0] - p[e, 0], p[v1, 1] - p[e, 1]
        cx, cy = p[v2, 0] - p[e, 0], p[v2, 1] - p[e, 1]
        al, bl, cl = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
        det = _det3(ax, ay, al, bx, by, bl, cx, cy, cl)
        mx = max(abs(ax), abs(bx), abs(cx))
        my = max(abs(ay), abs(by), abs(cy))
        mm = max(mx, my)
        bound = 2.0 * _IC_BOUND * 12.0 * mm * mm * mx * my
        if abs(det) <= bound:
            bound = _IC_BOUND * _perm3(ax, ay, al, bx, by, bl, cx, cy, cl)
        if det > bound:  # 2D: positive = inside
            return True
        if det < -bound:
            return False
        ids = np.array([e, v0, v1, v2])
    else:
        ax, ay, az = p[v0, 0] - p[e, 0], p[v0, 1] - p[e, 1], p[v0, 2] - p[e, 2]
        bx, by, bz = p[v1, 0] - p[e, 0], p[v1, 1] - p[e, 1], p[v1, 2] - p[e, 2]
        cx, cy, cz = p[v2, 0] - p[e, 0], p[v2, 1] - p[e, 1], p[v2, 2] - p[e, 2]
        dx, dy, dz = p[v3, 0] - p[e, 0], p[v3, 1] - p[e, 1], p[v3, 2] - p[e, 2]
        al = ax * ax + ay * ay + az * az
        bl = bx * bx + by * by + bz * bz
        cl = cx * cx + cy * cy + cz * cz
        dl = dx * dx + dy * dy + dz * dz
        # expansion along the lifted column; the cyclic minors carry signs -, +, -, +
        det = (-al * _det3(bx, by, bz, cx, cy, cz, dx, dy, dz) + bl * _det3(cx, cy, cz, dx, dy, dz, ax, ay, az)
               - cl * _det3(dx, dy, dz, ax, ay, az, bx, by, bz) + dl * _det3(ax, ay, az, bx, by, bz, cx, cy, cz))
        mx = max(abs(ax), abs(bx), abs(cx), abs(dx))
        my = max(abs(ay), abs(by), abs(cy), abs(dy))
        mz = max(abs(az), abs(bz), abs(cz), abs(dz))
        mm = max(mx, my, mz)
        bound = 2.0 * _IS_BOUND * 72.0 * mm * mm * mx * my * mz
        if abs(det) <= bound:
            bound = _IS_BOUND * (al * _perm3(bx, by, bz, cx, cy, cz, dx, dy, dz)
                                 + bl * _perm3(cx, cy, cz, dx, dy, dz, ax, ay, az)
                                 + cl * _perm3(dx, dy, dz, ax, ay, az, bx, by, bz)
                                 + dl * _perm3(ax, ay, az, bx, by, bz, cx, cy, cz))
        if det < -bound:  # 3D: negative = inside
            return True
        if det > bound:
            return False
        ids = np.array([e, v0, v1, v2, v3])
    return _exact(p, ids, True) * (1 if d == 2 else -1) > 0


# ----------------------------------------------------------------------------------------- the algorithm

def morton_order(points):
    """Order of points along a Z-order curve: spatially coherent insertion (and faster Qhull builds)."""
    lo = points.min(axis=0)
    span = max(float(np.ptp(points, axis=0).max()), 1e-300)
    bits = 21 if points.shape[1] == 3 else 31
    q = ((points - lo) / span * (2**bits - 1)).astype(np.uint64)
    return np.argsort(_morton_keys(q, bits), kind="stable")


@njit(cache=True, parallel=True)
def _morton_keys(q, bits):
    """The bits of the integer coordinates q (N, D) interleaved, highest bit and first axis first."""
    n, d = q.shape
    key = np.zeros(n, dtype=np.uint64)
    one = np.uint64(1)
    for i in prange(n):
        kv = np.uint64(0)
        for b in range(bits - 1, -1, -1):
            for c in range(d):
                kv = (kv << one) | ((q[i, c] >> np.uint64(b)) & one)
        key[i] = kv
    return key


# The triangulation under construction: vertex ids and neighbours of every simplex slot (-1: none), the
# insertion at which each slot was last tested, cavity marks and the stack of free slots.
Triangulation = namedtuple("Triangulation", ["verts", "nbrs", "stamp", "in_cavity", "free"])
# One insertion's cavity: its simplices, its boundary faces (simplex, slot) and the new simplex on each face.
Cavity = namedtuple("Cavity", ["simplices", "face_simplex", "face_slot", "new"])
# Open-addressing hash table of the faces through the inserted point: key, simplex * (D+1) + slot, stamp.
FaceTable = namedtuple("FaceTable", ["key", "value", "stamp"])


@njit(cache=True)
def _grow(a, cap):
    out = np.full((cap, a.shape[1]), -1, dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


@njit(cache=True, inline="always")
def _doubled(a):
    """a followed by as many uninitialised entries."""
    return np.concatenate((a, np.empty(a.shape[0], dtype=a.dtype)))


@njit(cache=True)
def _initial_triangulation(p, n):
    """Storage for the insertion of n points, holding the positively oriented initial simplex p[n:]."""
    d = p.shape[1]
    k = d + 1
    cap = 8 * n + 64 if d == 3 else 3 * n + 64
    tri = Triangulation(np.full((cap, k), -1, dtype=np.int32), np.full((cap, k), -1, dtype=np.int32),
                        np.zeros(cap, dtype=np.int64), np.zeros(cap, dtype=np.bool_), np.empty(cap, dtype=np.int64))
    for j in range(k):
        tri.verts[0, j] = n + j
    if _orient(p, tri.verts, 0, -1, 0) < 0:
        tri.verts[0, 0], tri.verts[0, 1] = tri.verts[0, 1], tri.verts[0, 0]
    return tri


@njit(cache=True, inline="always")
def _locate(p, verts, nbrs, t, e):
    """The simplex containing point e, by a visibility walk from simplex t (the first face tested rotates
    with the step, so the walk cannot cycle)."""
    k = p.shape[1] + 1
    steps = 0
    while True:
        moved = False
        for jj in range(k):
            j = (jj + steps) % k
            if _orient(p, verts, t, j, e) < 0:  # e lies beyond the face opposite vertex j
                t = nbrs[t, j]
                moved = True
                break
        steps += 1
        if not moved:
            return t


@njit(cache=True, inline="always")
def _cavity(p, tri, cav, t, e, tag):
    """The simplices whose circumsphere holds point e, by a search over neighbours from simplex t, which
    contains it, and the cavity's boundary faces. Returns (cavity work arrays, size, boundary faces)."""
    verts, nbrs, stamp, in_cavity = tri.verts, tri.nbrs, tri.stamp, tri.in_cavity
    simplices, face_simplex, face_slot, new = cav
    k = p.shape[1] + 1
    ncav = 1
    simplices[0] = t
    in_cavity[t] = True
    stamp[t] = tag
    nface = 0
    h = 0
    while h < ncav:
        c = simplices[h]
        h += 1
        for j in range(k):
            o = nbrs[c, j]
            if o >= 0 and stamp[o] != tag:
                stamp[o] = tag
                if _conflict(p, verts, o, e):
                    in_cavity[o] = True
                    if ncav == simplices.shape[0]:
                        simplices = _doubled(simplices)
                    simplices[ncav] = o
                    ncav += 1
                    continue
            if o >= 0 and in_cavity[o]:
                continue
            if nface == face_simplex.shape[0]:
                face_simplex, face_slot, new = _doubled(face_simplex), _doubled(face_slot), _doubled(new)
            face_simplex[nface] = c
            face_slot[nface] = j
            nface += 1
    return Cavity(simplices, face_simplex, face_slot, new), ncav, nface


@njit(cache=True, inline="always")
def _room_for(table, entries):
    """A face table with more than ``entries`` slots (a power of two): ``table``, or a new empty one."""
    hsize = table.key.shape[0]
    if entries <= hsize:
        return table
    hsize = 2 * hsize
    while entries > hsize:
        hsize *= 2
    return FaceTable(np.empty(hsize, dtype=np.int64), np.empty(hsize, dtype=np.int64), np.zeros(hsize, dtype=np.int64))


@njit(cache=True, inline="always")
def _cone(tri, cav, nface, ntet, nfree, e, tag):
    """The cone from point e over the cavity's boundary faces: one new simplex per face, in a slot freed by an
    earlier insertion or appended, linked to the simplex outside the face. Returns (tri, ntet, nfree)."""
    verts, nbrs, stamp, in_cavity, free = tri
    k = verts.shape[1]
    for b in range(nface):
        c, j = cav.face_simplex[b], cav.face_slot[b]
        o = nbrs[c, j]
        if nfree > 0:
            nfree -= 1
            s = free[nfree]
        else:
            if ntet == verts.shape[0]:
                newcap = 2 * verts.shape[0]
                verts = _grow(verts, newcap)
                nbrs = _grow(nbrs, newcap)
                stamp = np.concatenate((stamp, np.zeros(newcap - stamp.shape[0], dtype=np.int64)))
                in_cavity = np.concatenate((in_cavity, np.zeros(newcap - in_cavity.shape[0], dtype=np.bool_)))
            s = ntet
            ntet += 1
        cav.new[b] = s
        for q in range(k):
            verts[s, q] = verts[c, q]
            nbrs[s, q] = -1
        verts[s, j] = e
        nbrs[s, j] = o
        stamp[s] = tag
        if o >= 0:
            for q in range(k):
                if nbrs[o, q] == c:
                    nbrs[o, q] = s
                    break
    return Triangulation(verts, nbrs, stamp, in_cavity, free), ntet, nfree


@njit(cache=True, inline="always")
def _free_cavity(tri, cav, ncav, nfree):
    """Push the cavity's slots on the free stack; returns (tri, nfree)."""
    free, in_cavity, simplices = tri.free, tri.in_cavity, cav.simplices
    for c in range(ncav):
        in_cavity[simplices[c]] = False
        if nfree == free.shape[0]:
            free = _doubled(free)
        free[nfree] = simplices[c]
        nfree += 1
    return Triangulation(tri.verts, tri.nbrs, tri.stamp, in_cavity, free), nfree


@njit(cache=True, inline="always")
def _link_cone(tri, cav, nface, table, tag, big):
    """Link the new simplices to each other across their faces through the inserted point, matched in the
    face table by the face's other D-1 vertices."""
    verts, nbrs = tri.verts, tri.nbrs
    hkey, hval, hstamp = table
    k = verts.shape[1]
    d = k - 1
    hsize = hkey.shape[0]
    for b in range(nface):
        s = cav.new[b]
        j = cav.face_slot[b]
        for q in range(k):
            if q == j:
                continue
            if d == 3:
                u = -1
                w = -1
                for r in range(k):
                    if r != j and r != q:
                        if u < 0:
                            u = verts[s, r]
                        else:
                            w = verts[s, r]
                key = min(u, w) * big + max(u, w)
            else:
                key = verts[s, 3 - j - q]
            slot = (key * 2654435761) & (hsize - 1)
            while hstamp[slot] == tag and hkey[slot] != key:
                slot = (slot + 1) & (hsize - 1)
            if hstamp[slot] == tag:
                other = hval[slot]
                so, qo = other // k, other % k
                nbrs[s, q] = so
                nbrs[so, qo] = s
            else:
                hstamp[slot] = tag
                hkey[slot] = key
                hval[slot] = s * k + q


@njit(cache=True, nogil=True)
def insert_points(p, order):
    """Bowyer-Watson insertion of the points p[order] into the initial simplex formed by the last D+1 rows
    of p. Returns (verts, nbrs, alive) of every simplex slot used; dead slots were freed by later cavities."""
    d = p.shape[1]
    n = p.shape[0] - (d + 1)
    tri = _initial_triangulation(p, n)
    cav = Cavity(np.empty(256, dtype=np.int64), np.empty(512, dtype=np.int64), np.empty(512, dtype=np.int64),
                 np.empty(512, dtype=np.int64))
    table = FaceTable(np.empty(4096, dtype=np.int64), np.empty(4096, dtype=np.int64), np.zeros(4096, dtype=np.int64))
    ntet, nfree, last = 1, 0, 0
    big = np.int64(p.shape[0])
    for it in range(n):
        e = order[it]
        tag = it + 1
        t = _locate(p, tri.verts, tri.nbrs, last, e)
        cav, ncav, nface = _cavity(p, tri, cav, t, e, tag)
        table = _room_for(table, 2 * d * nface)  # the D faces through e of every new simplex
        tri, ntet, nfree = _cone(tri, cav, nface, ntet, nfree, e, tag)
        tri, nfree = _free_cavity(tri, cav, ncav, nfree)
        _link_cone(tri, cav, nface, table, tag, big)
        last = cav.new[0]
    alive = np.ones(ntet, dtype=np.bool_)
    for f in range(nfree):
        alive[tri.free[f]] = False
    return tri.verts[:ntet], tri.nbrs[:ntet], alive


@njit(cache=True, nogil=True)
def with_initial_simplex(p):
    """The points p (N, D) followed by the D+1 vertices of the initial simplex: a triangle or regular
    tetrahedron of inradius _FAR times the extent of p, centred on it."""
    n, d = p.shape
    centre = np.empty(d)
    extent = 1e-300
    for c in range(d):
        lo, hi = p[:, c].min(), p[:, c].max()
        centre[c] = 0.5 * (lo + hi)
        extent = max(extent, hi - lo)
    if d == 2:
        far = np.array([[0.0, 2.0], [-np.sqrt(3.0), -1.0], [np.sqrt(3.0), -1.0]])
    else:
        far = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]) * np.sqrt(3.0)
    out = np.empty((n + d + 1, d))
    out[:n] = p
    for k in range(d + 1):
        for c in range(d):
            out[n + k, c] = centre[c] + _FAR * extent * far[k, c]
    return out


def triangulate(points, order=None):
    """Delaunay triangulation of points (N, D), D = 2 or 3: (simplices (M, D+1), neighbors (M, D+1)),
    int64, neighbour k opposite vertex k and -1 where there is none (scipy.spatial.Delaunay layout).
    ``order`` is the insertion order (default: Morton order)."""
    p = np.ascontiguousarray(points, dtype=np.float64)
    n, d = p.shape
    if d not in (2, 3):
        raise ValueError(f"Bowyer-Watson backend supports D = 2, 3, got D = {d}")
    p = with_initial_simplex(p)
    if len(p) >= 2**31 // 8:
        raise ValueError(f"too many points for the Bowyer-Watson backend ({n})")
    verts, nbrs, alive = insert_points(p, morton_order(p[:n]) if order is None else np.asarray(order, np.int64))
    return _compact(verts, nbrs, alive, n)


@njit(cache=True, nogil=True)
def _compact(verts, nbrs, alive, n):
    """The live simplices without a vertex of the initial simplex, renumbered, as int64 (simplices, neighbours),
    -1 for a neighbour that was dropped."""
    k = verts.shape[1]
    new_id = np.full(verts.shape[0], -1, dtype=np.int64)
    m = 0
    for t in range(verts.shape[0]):
        if alive[t] and verts[t].max() < n:
            new_id[t] = m
            m += 1
    simp = np.empty((m, k), dtype=np.int64)
    out = np.empty((m, k), dtype=np.int64)
    for t in range(verts.shape[0]):
        s = new_id[t]
        if s >= 0:
            for j in range(k):
                simp[s, j] = verts[t, j]
                out[s, j] = -1 if nbrs[t, j] < 0 else new_id[nbrs[t, j]]
    return simp, out
