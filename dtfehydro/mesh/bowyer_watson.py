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
from fractions import Fraction

import numpy as np
from numba import njit, objmode

from ..morton import morton_order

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
def _exact(p, ids):
    """Exact sign for the points p[ids] (first row the reference point), in object mode: the orientation for
    D + 1 points, the lifted in-sphere determinant for D + 2."""
    x = np.empty((ids.shape[0], p.shape[1]))
    for k in range(ids.shape[0]):
        x[k] = p[ids[k]]
    with objmode(s="int64"):
        s = _exact_sign(x, x.shape[0] == x.shape[1] + 2)
    return s


# ------------------------------------------------------------------------------------ filtered predicates

@njit(cache=True, inline="always")
def _vid(verts, t, k, j, e):
    return e if k == j else verts[t, k]


@njit(cache=True, inline="always")
def _det3(a0, a1, a2, b0, b1, b2, c0, c1, c2):
    return a0 * (b1 * c2 - b2 * c1) + a1 * (b2 * c0 - b0 * c2) + a2 * (b0 * c1 - b1 * c0)


@njit(cache=True, inline="always")
def _perm3(a0, a1, a2, b0, b1, b2, c0, c1, c2):
    """Permanent of |entries| of the 3x3 matrix with rows a, b, c (Shewchuk's error-bound scale)."""
    return (abs(a0) * (abs(b1 * c2) + abs(b2 * c1)) + abs(a1) * (abs(b2 * c0) + abs(b0 * c2))
            + abs(a2) * (abs(b0 * c1) + abs(b1 * c0)))


@njit(cache=True, inline="always")
def orient_filtered(p, i0, i1, i2, i3):
    """Sign of det[x_k - x_0] of the points p[i0], ..., p[iD] (i3 unused in 2D) when its floating-point
    value is certain, else 0.

    The filters use no call and no array of their own, so numba keeps no reference count on p when they
    are inlined into a loop; the hot loops call the exact fallback themselves, only when this returns 0."""
    if p.shape[1] == 2:
        ax, ay = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1]
        bx, by = p[i2, 0] - p[i0, 0], p[i2, 1] - p[i0, 1]
        det = ax * by - ay * bx
        bound = _O2_BOUND * (abs(ax * by) + abs(ay * bx))
    else:
        a0, a1, a2 = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1], p[i1, 2] - p[i0, 2]
        b0, b1, b2 = p[i2, 0] - p[i0, 0], p[i2, 1] - p[i0, 1], p[i2, 2] - p[i0, 2]
        c0, c1, c2 = p[i3, 0] - p[i0, 0], p[i3, 1] - p[i0, 1], p[i3, 2] - p[i0, 2]
        det = _det3(a0, a1, a2, b0, b1, b2, c0, c1, c2)
        bound = _O3_BOUND * _perm3(a0, a1, a2, b0, b1, b2, c0, c1, c2)
    return 1 if det > bound else (-1 if det < -bound else 0)


@njit(cache=True, inline="always")
def orient(p, i0, i1, i2, i3):
    """Sign of det[x_k - x_0] of the points p[i0], ..., p[iD] (i3 unused in 2D), exact.

    Inlined, and the ids cast to int64, so that every caller (int32 vertex ids, int64 indices, constants) reaches
    the one compiled signature of :func:`_orient_exact`: numba would compile one per mix of argument types, six of them
    in a fresh install's compilation."""
    return _orient_exact(p, np.int64(i0), np.int64(i1), np.int64(i2), np.int64(i3))


@njit(cache=True)
def _orient_exact(p, i0, i1, i2, i3):
    s = orient_filtered(p, i0, i1, i2, i3)
    if s == 0:
        if p.shape[1] == 2:
            s = _exact(p, np.array([i0, i1, i2], dtype=np.int64))
        else:
            s = _exact(p, np.array([i0, i1, i2, i3], dtype=np.int64))
    return s


@njit(cache=True, inline="always")
def in_sphere_filtered(p, e, v0, v1, v2, v3):
    """1 if p[e] lies strictly inside the circumsphere of the positively oriented simplex p[v0], ..., p[vD]
    (v3 unused in 2D), -1 if outside, 0 when the floating-point sign is uncertain (see orient_filtered).

    Two filters: a cheap bound from the largest coordinate differences (the permanent is at most
    12 M^2 mx my in 2D, 72 M^2 mx my mz in 3D, M = max(mx, my, mz)), then Shewchuk's bound from the
    permanent itself."""
    if p.shape[1] == 2:
        ax, ay = p[v0, 0] - p[e, 0], p[v0, 1] - p[e, 1]
        bx, by = p[v1, 0] - p[e, 0], p[v1, 1] - p[e, 1]
        cx, cy = p[v2, 0] - p[e, 0], p[v2, 1] - p[e, 1]
        al, bl, cl = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
        det = -_det3(ax, ay, al, bx, by, bl, cx, cy, cl)  # positive inside in 2D: the 3D sign from here
        mx = max(abs(ax), abs(bx), abs(cx))
        my = max(abs(ay), abs(by), abs(cy))
        mm = max(mx, my)
        bound = 2.0 * _IC_BOUND * 12.0 * mm * mm * mx * my
        if abs(det) <= bound:
            bound = _IC_BOUND * _perm3(ax, ay, al, bx, by, bl, cx, cy, cl)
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
    return 1 if det < -bound else (-1 if det > bound else 0)  # 3D: negative = inside


@njit(cache=True, inline="always")
def in_sphere(p, e, v0, v1, v2, v3):
    """True if p[e] lies strictly inside the circumsphere of the positively oriented simplex
    p[v0], ..., p[vD] (v3 unused in 2D), exact; one compiled signature, as :func:`orient`."""
    return _in_sphere_exact(p, np.int64(e), np.int64(v0), np.int64(v1), np.int64(v2), np.int64(v3))


@njit(cache=True)
def _in_sphere_exact(p, e, v0, v1, v2, v3):
    s = in_sphere_filtered(p, e, v0, v1, v2, v3)
    if s == 0:
        if p.shape[1] == 2:
            s = _exact(p, np.array([e, v0, v1, v2], dtype=np.int64))
        else:
            s = -_exact(p, np.array([e, v0, v1, v2, v3], dtype=np.int64))
    return s > 0


@njit(cache=True, inline="always")
def _face_ids(verts, t, j, e):
    """The vertex ids of simplex t with its vertex j replaced by point e (j = -1: the simplex itself);
    the fourth is 0 in 2D."""
    return (_vid(verts, t, 0, j, e), _vid(verts, t, 1, j, e), _vid(verts, t, 2, j, e),
            _vid(verts, t, 3, j, e) if verts.shape[1] == 4 else 0)


@njit(cache=True, inline="always")
def _orient(p, verts, t, j, e):
    """orient() of simplex t (vertex ids verts[t]), its vertex j replaced by point e (j = -1: the
    simplex itself). All simplices are kept positively oriented."""
    i0, i1, i2, i3 = _face_ids(verts, t, j, e)
    return orient(p, i0, i1, i2, i3)


# ----------------------------------------------------------------------------------------- the algorithm

# The triangulation under construction lives in flat arrays that the insertion loop indexes but never
# replaces, so numba keeps no reference counts on them inside the loop (when they travelled in tuples and
# were regrown in place, the counting took half the time). An insertion that would overflow an array stops
# the loop before it changes anything; insert_points enlarges that array and resumes.
#   verts, nbrs (slots, D+1): vertex ids and neighbours of every simplex slot (-1: none); stamp: the
#   insertion at which each slot was last tested; in_cavity: cavity marks; free: the stack of free slots.
#   cavity: one insertion's simplices; faces (F, 3): its boundary faces (simplex, slot) and the new simplex
#   on each; hkey, hval, hstamp: the open-addressing table of the faces through the inserted point.
_SHORT_CAVITY, _SHORT_FACES, _SHORT_SIMPLICES, _SHORT_TABLE = 0, 1, 2, 3


@njit(cache=True)
def _grow(a, cap):
    out = np.full((cap, a.shape[1]), -1, dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


@njit(cache=True)
def _doubled(a):
    """a followed by as many uninitialised entries."""
    return np.concatenate((a, np.empty(a.shape[0], dtype=a.dtype)))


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
            i0, i1, i2, i3 = _face_ids(verts, t, j, e)
            s = orient_filtered(p, i0, i1, i2, i3)
            if s == 0:
                s = orient(p, i0, i1, i2, i3)
            if s < 0:  # e lies beyond the face opposite vertex j
                t = nbrs[t, j]
                moved = True
                break
        steps += 1
        if not moved:
            return t


@njit(cache=True, inline="always")
def _unmark(in_cavity, cavity, ncav):
    for c in range(ncav):
        in_cavity[cavity[c]] = False


@njit(cache=True, inline="always")
def _cavity(p, verts, nbrs, stamp, in_cavity, cavity, faces, t, e, tag):
    """The simplices whose circumsphere holds point e (cavity[:ncav]), by a search over neighbours from
    simplex t, which contains it, and the cavity's boundary faces (faces[:nface, :2]). Returns (ncav, nface),
    or (-1, which array is short) with the marks undone."""
    k = p.shape[1] + 1
    ncav = 1
    cavity[0] = t
    in_cavity[t] = True
    stamp[t] = tag
    nface = 0
    h = 0
    while h < ncav:
        c = cavity[h]
        h += 1
        for j in range(k):
            o = nbrs[c, j]
            if o >= 0 and stamp[o] != tag:
                stamp[o] = tag
                v3 = verts[o, 3] if k == 4 else 0
                s = in_sphere_filtered(p, e, verts[o, 0], verts[o, 1], verts[o, 2], v3)
                if s == 0:
                    s = 1 if in_sphere(p, e, verts[o, 0], verts[o, 1], verts[o, 2], v3) else -1
                if s > 0:
                    if ncav == cavity.shape[0]:
                        _unmark(in_cavity, cavity, ncav)
                        return -1, _SHORT_CAVITY
                    in_cavity[o] = True
                    cavity[ncav] = o
                    ncav += 1
                    continue
            if o >= 0 and in_cavity[o]:
                continue
            if nface == faces.shape[0]:
                _unmark(in_cavity, cavity, ncav)
                return -1, _SHORT_FACES
            faces[nface, 0] = c
            faces[nface, 1] = j
            nface += 1
    return ncav, nface


@njit(cache=True, inline="always")
def _cone(verts, nbrs, stamp, free, faces, nface, ntet, nfree, e, tag):
    """The cone from point e over the cavity's boundary faces: one new simplex per face (faces[:, 2]), in a
    slot freed by an earlier insertion or appended, linked to the simplex outside the face. Returns
    (ntet, nfree)."""
    k = verts.shape[1]
    for b in range(nface):
        c, j = faces[b, 0], faces[b, 1]
        o = nbrs[c, j]
        if nfree > 0:
            nfree -= 1
            s = free[nfree]
        else:
            s = ntet
            ntet += 1
        faces[b, 2] = s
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
    return ntet, nfree


@njit(cache=True, inline="always")
def _free_cavity(in_cavity, free, cavity, ncav, nfree):
    """Push the cavity's slots on the free stack (as long as the slot arrays); returns nfree."""
    for c in range(ncav):
        in_cavity[cavity[c]] = False
        free[nfree] = cavity[c]
        nfree += 1
    return nfree


@njit(cache=True, inline="always")
def _link_cone(verts, nbrs, faces, nface, hkey, hval, hstamp, tag, big):
    """Link the new simplices to each other across their faces through the inserted point, matched in the
    face table by the face's other D-1 vertices."""
    k = verts.shape[1]
    d = k - 1
    hsize = hkey.shape[0]
    for b in range(nface):
        s = faces[b, 2]
        j = faces[b, 1]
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
def _insert_run(p, order, start, verts, nbrs, stamp, in_cavity, free, cavity, faces, hkey, hval, hstamp, state):
    """Insert p[order[start:]] until done or an array is short; state = (slots used, free slots, the
    simplex the next walk starts from, last tag), updated. Returns (points inserted, short array or -1)."""
    d = p.shape[1]
    n = p.shape[0] - (d + 1)
    ntet, nfree, last, tag = state[0], state[1], state[2], state[3]
    big = np.int64(p.shape[0])
    short = -1
    it = start
    while it < n:
        e = order[it]
        tag += 1
        t = _locate(p, verts, nbrs, last, e)
        ncav, nface = _cavity(p, verts, nbrs, stamp, in_cavity, cavity, faces, t, e, tag)
        if ncav < 0:
            short = nface
            break
        more_slots = ntet + max(nface - nfree, 0) > verts.shape[0]
        if more_slots or 2 * d * nface > hkey.shape[0]:  # the table holds the D faces through e per new simplex
            _unmark(in_cavity, cavity, ncav)
            short = _SHORT_SIMPLICES if more_slots else _SHORT_TABLE
            break
        ntet, nfree = _cone(verts, nbrs, stamp, free, faces, nface, ntet, nfree, e, tag)
        nfree = _free_cavity(in_cavity, free, cavity, ncav, nfree)
        _link_cone(verts, nbrs, faces, nface, hkey, hval, hstamp, tag, big)
        last = faces[0, 2]
        it += 1
    state[0], state[1], state[2], state[3] = ntet, nfree, last, tag
    return it, short


@njit(cache=True, nogil=True)
def insert_points(p, order):
    """Bowyer-Watson insertion of the points p[order] into the initial simplex formed by the last D+1 rows
    of p. Returns (verts, nbrs, alive) of every simplex slot used; dead slots were freed by later cavities."""
    d = p.shape[1]
    n = p.shape[0] - (d + 1)
    k = d + 1
    cap = 8 * n + 64 if d == 3 else 3 * n + 64
    verts = np.full((cap, k), -1, dtype=np.int32)
    nbrs = np.full((cap, k), -1, dtype=np.int32)
    stamp = np.zeros(cap, dtype=np.int64)
    in_cavity = np.zeros(cap, dtype=np.bool_)
    free = np.empty(cap, dtype=np.int64)
    for j in range(k):
        verts[0, j] = n + j
    if _orient(p, verts, 0, -1, 0) < 0:
        verts[0, 0], verts[0, 1] = verts[0, 1], verts[0, 0]
    cavity = np.empty(256, dtype=np.int64)
    faces = np.empty((512, 3), dtype=np.int64)
    hkey, hval, hstamp = np.empty(4096, dtype=np.int64), np.empty(4096, dtype=np.int64), np.zeros(4096, dtype=np.int64)
    state = np.array([1, 0, 0, 0], dtype=np.int64)
    done = np.int64(0)  # not the literal 0: _insert_run is compiled for one type of start
    while done < n:
        done, short = _insert_run(p, order, done, verts, nbrs, stamp, in_cavity, free, cavity, faces,
                                  hkey, hval, hstamp, state)
        if short == _SHORT_CAVITY:  # the work arrays' contents are not kept: the insertion starts again
            cavity = np.empty(2 * cavity.shape[0], dtype=np.int64)
        elif short == _SHORT_FACES:
            faces = np.empty((2 * faces.shape[0], 3), dtype=np.int64)
        elif short == _SHORT_SIMPLICES:
            cap = 2 * verts.shape[0]
            verts, nbrs = _grow(verts, cap), _grow(nbrs, cap)
            stamp = np.concatenate((stamp, np.zeros(cap - stamp.shape[0], dtype=np.int64)))
            in_cavity = np.concatenate((in_cavity, np.zeros(cap - in_cavity.shape[0], dtype=np.bool_)))
            free = _doubled(free)
        elif short == _SHORT_TABLE:
            hsize = 2 * hkey.shape[0]
            hkey, hval, hstamp = np.empty(hsize, dtype=np.int64), np.empty(hsize, dtype=np.int64), np.zeros(hsize, dtype=np.int64)
    ntet, nfree = state[0], state[1]
    alive = np.ones(ntet, dtype=np.bool_)
    for f in range(nfree):
        alive[free[f]] = False
    return verts[:ntet], nbrs[:ntet], alive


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
        real = alive[t]
        for j in range(k):
            real = real and verts[t, j] < n
        if real:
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
