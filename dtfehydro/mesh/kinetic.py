"""Kinetic re-triangulation of periodic 2D and 3D Delaunay tessellations between steps (paper Sect. 5).

In a time step every particle moves a small fraction of its spacing and only a few per cent of the
simplices change, so :class:`KineticMesh` updates the previous step's periodic simplices (vertex
particles, their image offsets and the neighbour across every face) instead of building new ones
(docs/tessellation.md §3). In 2D the simplices are triangles and their faces edges; the code and its
names speak of tetrahedra, and every kernel serves both dimensions (D = ``points.shape[1]``):

1. *scan* (parallel): the orientation of every tetrahedron and the in-sphere test of every face at the
   new positions;
2. *inverted tetrahedra* (a particle crossed a face): one particle of each, the one that moved most
   against the others, is removed at its *old* position, where the tessellation is Delaunay. The
   hole left by its star is refilled with the Delaunay tetrahedra of the hole's particles that lie
   inside it (a local Bowyer-Watson and a flood fill from the hole's faces); refilled tetrahedra that
   invert at the new positions have a particle removed in turn;
3. *Lawson flips* (2-3 and 3-2 in 3D, 2-2 in 2D) at the new positions until every face is locally
   Delaunay;
4. the removed particles are inserted back at their new positions: the tetrahedra whose circumsphere
   holds one of them are refilled the same way.

The result is certified: every tetrahedron created is positively oriented and every face it has is
locally Delaunay (the others passed the scan), and the volumes tile the box; by Delaunay's lemma it is
then the Delaunay tessellation. The predicates are exact (:mod:`dtfehydro.mesh.bowyer_watson`) and act on
the same perturbed connectivity coordinates as :func:`dtfehydro.mesh.tessellation.delaunay`. Whatever
cannot be certified (a face no flip can repair, a hole that cannot be refilled, a full buffer) makes
``update`` return None and the caller rebuilds. The tessellation comes out in the canonical order of
:func:`~dtfehydro.mesh.tessellation.delaunay` (kept sorted by merging the changed simplices into the
previous order), so a kinetic step gives bitwise the same result as a rebuild.

The numba kernels take the tetrahedra as one :data:`TetMesh` (a named tuple of arrays).
"""
from collections import namedtuple

import numpy as np
from numba import njit, prange

from ..morton import morton_order
from .bowyer_watson import in_sphere, insert_points, orient, with_initial_simplex
from .simplices import simplex_points, translate_is_certain, translate_sphere

_CHUNK = 4096     # tetrahedra per parallel work item
_NONE = np.empty(0, dtype=np.int64)
_OFF = 16         # bias of a packed image offset (5 bits per component)

#: The periodic tetrahedra (triangles in 2D) at connectivity coordinates ``points`` (N, D) in a box of sides
#: ``box`` (D,). Per slot: ``vertex`` (cap, D+1) int32 particle of each vertex, ``offset`` (cap, D+1, 3) int8
#: its image in box units (the third component 0 in 2D), ``neighbour`` (cap, D+1) int32 the tetrahedron across
#: the face opposite each vertex; a face is encoded as 4 * slot + vertex in both dimensions;
#: ``alive`` and ``created`` (during this update) flags; ``free`` the stack of freed slots and ``meta`` =
#: [slots in use, free count]. Parallel kernels take the fields they write out of the tuple before their
#: prange loop: numba drops writes made through ``mesh.<field>[...]`` inside a prange body.
TetMesh = namedtuple("TetMesh", ["points", "box", "vertex", "offset", "neighbour", "alive", "created", "free",
                                 "meta"])
#: Scratch arrays of one flip: local points (ids, image offsets), the new and the removed tetrahedra, the
#: frame translations of the removed ones, their outer faces (mask, tetrahedron, slot), new slots, signs.
FlipWork = namedtuple("FlipWork", ["lid", "loff", "new", "removed", "shift", "outer", "slots", "signs"])


@njit(cache=True, inline="always")
def _scratch(mesh):
    """Coordinate rows of one tetrahedron and one more point (D + 2 rows)."""
    return np.empty((mesh.points.shape[1] + 2, mesh.points.shape[1]))


# ------------------------------------------------------------------------------------------ helpers

@njit(cache=True, inline="always")
def _put(q, r, points, box, v, o0, o1, o2):
    """Row r of the scratch array q: point v at image offset (o0, o1, o2)."""
    q[r, 0] = points[v, 0] + o0 * box[0]
    q[r, 1] = points[v, 1] + o1 * box[1]
    if q.shape[1] == 3:
        q[r, 2] = points[v, 2] + o2 * box[2]


@njit(cache=True, inline="always")
def _put_tet(q, mesh, t):
    """Rows 0-D of q: the vertices of tetrahedron t."""
    for a in range(mesh.vertex.shape[1]):
        _put(q, a, mesh.points, mesh.box, mesh.vertex[t, a], mesh.offset[t, a, 0], mesh.offset[t, a, 1],
             mesh.offset[t, a, 2])


@njit(cache=True, inline="always")
def _slot(nbr, u, t):
    """The slot of tetrahedron u whose face it shares with t (nbr: the neighbour array)."""
    for k in range(nbr.shape[1]):
        if nbr[u, k] == t:
            return k
    return -1


@njit(cache=True, inline="always")
def _shift(mesh, t, j, u, dl):
    """dl = the image translation taking tetrahedron u's offsets into t's frame (u across t's face j)."""
    nv = mesh.vertex.shape[1]
    a = (j + 1) % nv
    v = mesh.vertex[t, a]
    for b in range(nv):
        if mesh.vertex[u, b] == v:
            for c in range(3):
                dl[c] = mesh.offset[t, a, c] - mesh.offset[u, b, c]
            return


@njit(cache=True, inline="always")
def _put_far(q, mesh, t, j, dl):
    """Row D+1 of q: the vertex of t's neighbour across face j that is not on the face, in t's frame."""
    u = mesh.neighbour[t, j]
    k = _slot(mesh.neighbour, u, t)
    _shift(mesh, t, j, u, dl)
    off = mesh.offset
    _put(q, mesh.vertex.shape[1], mesh.points, mesh.box, mesh.vertex[u, k], off[u, k, 0] + dl[0], off[u, k, 1] + dl[1],
         off[u, k, 2] + dl[2])


@njit(cache=True, inline="always")
def _face_bad(mesh, t, j, q, dl):
    """Is the face of t opposite slot j not locally Delaunay (the far vertex of the neighbour strictly
    inside t's circumsphere)?"""
    _put_tet(q, mesh, t)
    _put_far(q, mesh, t, j, dl)
    return in_sphere(q, mesh.vertex.shape[1], 0, 1, 2, 3)


@njit(cache=True, inline="always")
def _pack(o0, o1, o2):
    return ((o0 + _OFF) << 10) | ((o1 + _OFF) << 5) | (o2 + _OFF)


@njit(cache=True, inline="always")
def _pkey(v, o0, o1, o2):
    """Integer key of particle v at image offset (o0, o1, o2)."""
    return (np.int64(v) << 15) | _pack(o0, o1, o2)


@njit(cache=True)
def _take(mesh):
    """A free tetrahedron slot; -1 when the buffer is full."""
    meta = mesh.meta
    if meta[1] > 0:
        meta[1] -= 1
        return mesh.free[meta[1]]
    if meta[0] == mesh.alive.shape[0]:
        return -1
    meta[0] += 1
    return meta[0] - 1


@njit(cache=True, inline="always")
def _store(mesh, g, lid, loff, verts):
    """Slot g becomes the new tetrahedron over the local points verts (ids lid, image offsets loff)."""
    mesh.alive[g] = True
    mesh.created[g] = True
    for a in range(mesh.vertex.shape[1]):
        mesh.vertex[g, a] = lid[verts[a]]
        for c in range(3):
            mesh.offset[g, a, c] = loff[verts[a], c]


@njit(cache=True, inline="always")
def _release(mesh, t):
    mesh.alive[t] = False
    mesh.free[mesh.meta[1]] = t
    mesh.meta[1] += 1


# ---------------------------------------------------------------------------------- building, scan

@njit(cache=True)
def _face_of(vertex, offset, t, j):
    """(a, b, c, rel): vertex ids a < b < c of the face of t opposite slot j and the image offsets of b
    and c relative to a, packed; in 2D (a, b, -1, rel) of the edge a < b."""
    if vertex.shape[1] == 3:
        s0, s1 = (j + 1) % 3, (j + 2) % 3
        if vertex[t, s0] > vertex[t, s1]:
            s0, s1 = s1, s0
        o = offset
        rb = _pack(o[t, s1, 0] - o[t, s0, 0], o[t, s1, 1] - o[t, s0, 1], 0)
        return vertex[t, s0], vertex[t, s1], -1, rb
    s0, s1, s2 = (j + 1) & 3, (j + 2) & 3, (j + 3) & 3
    if vertex[t, s0] > vertex[t, s1]:
        s0, s1 = s1, s0
    if vertex[t, s1] > vertex[t, s2]:
        s1, s2 = s2, s1
    if vertex[t, s0] > vertex[t, s1]:
        s0, s1 = s1, s0
    o = offset
    rb = _pack(o[t, s1, 0] - o[t, s0, 0], o[t, s1, 1] - o[t, s0, 1], o[t, s1, 2] - o[t, s0, 2])
    rc = _pack(o[t, s2, 0] - o[t, s0, 0], o[t, s2, 1] - o[t, s0, 1], o[t, s2, 2] - o[t, s0, 2])
    return vertex[t, s0], vertex[t, s1], vertex[t, s2], (rb << 15) | rc


@njit(cache=True, parallel=True)
def _link(vertex, offset, n):
    """Neighbour of every tetrahedron across every face, by matching faces bucketed by their lowest
    particle; ok is False unless every face has exactly one partner and no tetrahedron repeats a
    particle or a neighbour."""
    m, nv = vertex.shape
    fa = np.zeros((m, 4), dtype=np.int64)
    fb = np.zeros((m, 4), dtype=np.int64)
    fc = np.zeros((m, 4), dtype=np.int64)
    fr = np.zeros((m, 4), dtype=np.int64)
    for t in prange(m):
        for j in range(nv):
            fa[t, j], fb[t, j], fc[t, j], fr[t, j] = _face_of(vertex, offset, np.int64(t), j)  # one signature
    ptr = np.zeros(n + 1, dtype=np.int64)
    for t in range(m):
        for j in range(nv):
            ptr[fa[t, j] + 1] += 1
    for v in range(n):
        ptr[v + 1] += ptr[v]
    fill = ptr[:-1].copy()
    faces = np.empty(nv * m, dtype=np.int64)
    for t in range(m):
        for j in range(nv):
            faces[fill[fa[t, j]]] = 4 * t + j
            fill[fa[t, j]] += 1
    nbr = np.full((m, nv), -1, dtype=np.int32)
    bad = np.zeros(n, dtype=np.bool_)
    for v in prange(n):
        for x in range(ptr[v], ptr[v + 1]):
            f = faces[x]
            t, j = f // 4, f % 4
            hits = 0
            for y in range(ptr[v], ptr[v + 1]):
                g = faces[y]
                if g != f and fb[g // 4, g % 4] == fb[t, j] and fc[g // 4, g % 4] == fc[t, j] \
                        and fr[g // 4, g % 4] == fr[t, j]:
                    nbr[t, j] = g // 4
                    hits += 1
            if hits != 1:
                bad[v] = True
    ok = not bad.any()
    for t in range(m):
        for a in range(nv):
            for b in range(a):
                if vertex[t, a] == vertex[t, b] or nbr[t, a] == nbr[t, b]:
                    ok = False
    return nbr, ok


@njit(cache=True, parallel=True)
def _orient_all(points, box, vertex, offset):
    """Make every tetrahedron positively oriented (swap slots 0 and 1 where it is not)."""
    m, nv = vertex.shape
    for c in prange((m + _CHUNK - 1) // _CHUNK):
        q = np.empty((nv + 1, nv - 1))
        for t in range(c * _CHUNK, min(m, (c + 1) * _CHUNK)):
            for a in range(nv):
                _put(q, a, points, box, vertex[t, a], offset[t, a, 0], offset[t, a, 1], offset[t, a, 2])
            if orient(q, 0, 1, 2, 3) < 0:
                vertex[t, 0], vertex[t, 1] = vertex[t, 1], vertex[t, 0]
                for k in range(3):
                    offset[t, 0, k], offset[t, 1, k] = offset[t, 1, k], offset[t, 0, k]


@njit(cache=True, parallel=True)
def _move(mesh, ntet, s):
    """Carry the image offsets over a wrap of the particles: particle v moved by -s[v] boxes."""
    vertex, offset, alive = mesh.vertex, mesh.offset, mesh.alive  # (prange bodies must not write via mesh.)
    nv, d = vertex.shape[1], s.shape[1]
    for t in prange(ntet):
        if alive[t]:
            for a in range(nv):
                v = vertex[t, a]
                for k in range(d):
                    if s[v, k] != 0:  # most particles did not wrap: leave their offsets untouched
                        offset[t, a, k] += s[v, k]


@njit(cache=True, parallel=True)
def _scan(mesh, ntet, inverted, bad):
    """Orientation of every tetrahedron and in-sphere test of every face (once) at the mesh's points."""
    nv = mesh.vertex.shape[1]
    for c in prange((ntet + _CHUNK - 1) // _CHUNK):
        q = _scratch(mesh)
        dl = np.zeros(3, dtype=np.int64)
        for t in range(c * _CHUNK, min(ntet, (c + 1) * _CHUNK)):
            inverted[t] = False
            for j in range(4):
                bad[t, j] = False
            if not mesh.alive[t]:
                continue
            _put_tet(q, mesh, t)
            inverted[t] = orient(q, 0, 1, 2, 3) <= 0
            for j in range(nv):
                if mesh.neighbour[t, j] > t:
                    _put_far(q, mesh, t, j, dl)
                    bad[t, j] = in_sphere(q, nv, 0, 1, 2, 3)


# -------------------------------------------------------------------------------------------- flips

@njit(cache=True)
def _workspace():
    """The :data:`FlipWork` arrays of one flip."""
    return FlipWork(np.empty(5, np.int64), np.empty((5, 3), np.int64), np.empty((3, 4), np.int64),
                    np.empty(3, np.int64), np.zeros((3, 3), np.int64), np.empty((12, 3), np.int64),
                    np.empty(3, np.int64), np.empty(3, np.int64))


@njit(cache=True)
def _outer_faces(mesh, nrem, ws):
    """The faces of the removed tetrahedra ws.removed[:nrem] that are not shared among them: (mask of
    their local points, outer tetrahedron, its slot) in ws.outer; returns their number."""
    lid, loff, rem, rdl, ofc = ws.lid, ws.loff, ws.removed, ws.shift, ws.outer
    vertex, offset, nbr = mesh.vertex, mesh.offset, mesh.neighbour
    nv = vertex.shape[1]
    nout = 0
    for r in range(nrem):
        tr = rem[r]
        bits = 0  # local point of each slot of tr, 3 bits per slot
        for s in range(nv):
            for i in range(nv + 1):
                if lid[i] == vertex[tr, s] and loff[i, 0] == offset[tr, s, 0] + rdl[r, 0] \
                        and loff[i, 1] == offset[tr, s, 1] + rdl[r, 1] and loff[i, 2] == offset[tr, s, 2] + rdl[r, 2]:
                    bits |= i << (3 * s)
        for s in range(nv):
            o = nbr[tr, s]
            inner = False
            for r2 in range(nrem):
                inner = inner or rem[r2] == o
            if inner:
                continue
            mask = 0
            for s2 in range(nv):
                if s2 != s:
                    mask |= 1 << ((bits >> (3 * s2)) & 7)
            ofc[nout, 0], ofc[nout, 1], ofc[nout, 2] = mask, o, _slot(nbr, o, tr)
            nout += 1
    return nout


@njit(cache=True)
def _replace(mesh, nrem, nnew, ws, stack, nst):
    """Replace the tetrahedra ws.removed[:nrem] (their offsets translated by ws.shift into the local frame)
    by the positively oriented tetrahedra ws.new[:nnew] over the local points (ws.lid, ws.loff); link them
    to each other and to the outer neighbours of the removed ones, and push their outer faces on the flip
    stack. Returns the new stack size, or -1 if the stack or the buffer is full."""
    new, ofc, slots, nbr = ws.new, ws.outer, ws.slots, mesh.neighbour
    nv = mesh.vertex.shape[1]
    nout = _outer_faces(mesh, nrem, ws)
    for r in range(nrem):
        _release(mesh, ws.removed[r])
    for i in range(nnew):
        g = _take(mesh)
        if g < 0:
            return -1
        slots[i] = g
        _store(mesh, g, ws.lid, ws.loff, new[i])
    masks = np.empty((3, 4), dtype=np.int64)
    for i in range(nnew):
        for a in range(nv):
            masks[i, a] = _mask(new, i, a, nv)
    for i in range(nnew):
        g = slots[i]
        for a in range(nv):
            mask = masks[i, a]
            linked = False
            for i2 in range(nnew):
                for a2 in range(nv):
                    if i2 != i and not linked and masks[i2, a2] == mask:
                        nbr[g, a] = slots[i2]
                        linked = True
            for f in range(nout):
                if not linked and ofc[f, 0] == mask:
                    nbr[g, a] = ofc[f, 1]
                    nbr[ofc[f, 1], ofc[f, 2]] = g
                    linked = True
                    if nst == stack.shape[0]:
                        return -1
                    stack[nst] = 4 * g + a
                    nst += 1
            if not linked:
                return -1
    return nst


@njit(cache=True, inline="always")
def _mask(new, i, a, nv):
    """Bit mask of the local points of the face of new tetrahedron i (nv vertices) opposite its slot a."""
    m = 0
    for b in range(nv):
        if b != a:
            m |= 1 << new[i, b]
    return m


@njit(cache=True, inline="always")
def _same(mesh, u, b, dl, lid, loff, i):
    """Is slot b of tetrahedron u (offsets translated by dl) the local point i?"""
    off = mesh.offset
    return (mesh.vertex[u, b] == lid[i] and off[u, b, 0] + dl[0] == loff[i, 0] and off[u, b, 1] + dl[1] == loff[i, 1]
            and off[u, b, 2] + dl[2] == loff[i, 2])


@njit(cache=True)
def _flip_points(mesh, t, j, u, q, ws):
    """The D + 2 local points of the flip of face j of t with its neighbour u: the face's D vertices (0 to
    D-1), t's vertex opposite it (D) and u's (D+1), in t's frame (ids and offsets in ws, coordinates in q)."""
    lid, loff, dl = ws.lid, ws.loff, ws.shift[1]
    nv = mesh.vertex.shape[1]
    d = nv - 1
    k = _slot(mesh.neighbour, u, t)
    _shift(mesh, t, j, u, dl)
    for i in range(d):
        s = (j + 1 + i) % nv
        lid[i] = mesh.vertex[t, s]
        for c in range(3):
            loff[i, c] = mesh.offset[t, s, c]
    lid[d] = mesh.vertex[t, j]
    lid[d + 1] = mesh.vertex[u, k]
    for c in range(3):
        loff[d, c] = mesh.offset[t, j, c]
        loff[d + 1, c] = mesh.offset[u, k, c] + dl[c]
    for i in range(d + 2):
        _put(q, i, mesh.points, mesh.box, lid[i], loff[i, 0], loff[i, 1], loff[i, 2])


@njit(cache=True)
def _plan_32(mesh, t, j, u, ws):
    """Set up the 3-2 flip of face j of t: the segment between the far vertices passes beside the face's
    edge x-y (sg of the odd one out), which must be shared by exactly three tetrahedra t, u and w = (x, y,
    3, 4). Fills ws.removed[2] and ws.new[:2]; False if the edge has a higher degree (blocked)."""
    lid, loff, new, rem, rdl, sg, nbr = ws.lid, ws.loff, ws.new, ws.removed, ws.shift, ws.signs, mesh.neighbour
    dl = rdl[1]
    odd = 0
    for e in range(3):
        if sg[e] != sg[(e + 1) % 3] and sg[e] != sg[(e + 2) % 3]:
            odd = e
    x, y, z = odd, (odd + 1) % 3, (odd + 2) % 3
    # edge x-y has degree 3 if t's and u's neighbours opposite z are one tetrahedron (x, y, 3, 4)
    sz = (j + 1 + z) & 3
    w = nbr[t, sz]
    uz = -1
    for b in range(4):
        if _same(mesh, u, b, dl, lid, loff, z):
            uz = b
    if uz < 0 or nbr[u, uz] != w:
        return False
    dlw = rdl[2]
    _shift(mesh, t, sz, w, dlw)
    for b in range(4):  # w must be (x, y, 3, 4) in this frame
        if not (_same(mesh, w, b, dlw, lid, loff, x) or _same(mesh, w, b, dlw, lid, loff, y)
                or _same(mesh, w, b, dlw, lid, loff, 3) or _same(mesh, w, b, dlw, lid, loff, 4)):
            return False
    rem[2] = w
    new[0, 0], new[0, 1], new[0, 2], new[0, 3] = z, 3, 4, x
    new[1, 0], new[1, 1], new[1, 2], new[1, 3] = z, 3, 4, y
    return True


@njit(cache=True)
def _try_flip(mesh, t, j, stack, nst, q, ws):
    """Flip the non-locally-Delaunay face j of t: 2-3 if the segment between the two far vertices
    crosses the face, 3-2 if it passes beside one edge shared by exactly three tetrahedra; in 2D the 2-2
    flip of the edge, if the segment between the far vertices crosses it.
    Returns (status, stack size): status 1 flipped, 0 blocked (for now), -1 buffer full."""
    new, rem, sg = ws.new, ws.removed, ws.signs
    u = mesh.neighbour[t, j]
    _flip_points(mesh, t, j, u, q, ws)
    rem[0], rem[1] = t, u
    if mesh.vertex.shape[1] == 3:  # 2D: edge 0-1, far vertices 2 (t) and 3 (u): the 2-2 flip if 2-3 crosses it
        if orient(q, 2, 3, 0, 0) * orient(q, 2, 3, 1, 0) >= 0:
            return 0, nst
        nrem, nnew = 2, 2
        for e in range(2):
            new[e, 0], new[e, 1], new[e, 2] = 2, 3, e
    else:
        for e in range(3):  # side of the segment 3-4 on which edge (e, e+1) of the face passes
            sg[e] = orient(q, 3, 4, e, (e + 1) % 3)
        if sg[0] == 0 or sg[1] == 0 or sg[2] == 0:
            return 0, nst
        if sg[0] == sg[1] and sg[1] == sg[2]:  # 2-3
            nrem, nnew = 2, 3
            for e in range(3):
                new[e, 0], new[e, 1], new[e, 2], new[e, 3] = 3, 4, e, (e + 1) % 3
        else:
            if not _plan_32(mesh, t, j, u, ws):
                return 0, nst
            nrem, nnew = 3, 2
    for i in range(nnew):
        s = orient(q, new[i, 0], new[i, 1], new[i, 2], new[i, 3])
        if s == 0:
            return 0, nst
        if s < 0:
            new[i, 0], new[i, 1] = new[i, 1], new[i, 0]
    nst = _replace(mesh, nrem, nnew, ws, stack, nst)
    return (1 if nst >= 0 else -1), nst


@njit(cache=True)
def _flips(mesh, stack, nst):
    """Lawson flips from the faces on the stack until none is left; blocked faces are retried while
    other flips make progress. Returns (number of flips, faces still blocked), (-1, -1) if a buffer
    filled up."""
    q = _scratch(mesh)
    dl = np.zeros(3, dtype=np.int64)
    ws = _workspace()
    blocked = np.empty(64, dtype=np.int64)
    nflips = 0
    while True:
        nb = 0
        progress = False
        while nst > 0:
            nst -= 1
            f = stack[nst]
            t, j = f // 4, f % 4
            if not mesh.alive[t] or not _face_bad(mesh, t, j, q, dl):
                continue
            status, nst = _try_flip(mesh, t, j, stack, nst, q, ws)
            if status < 0:
                return -1, -1
            if status == 0:
                if nb == blocked.shape[0]:
                    blocked = np.concatenate((blocked, np.empty(nb, dtype=np.int64)))
                blocked[nb] = f
                nb += 1
            else:
                nflips += 1
                progress = True
        if nb == 0 or not progress:
            return nflips, nb
        if nb > stack.shape[0]:
            return -1, -1
        stack[:nb] = blocked[:nb]
        nst = nb


# ------------------------------------------------------------------------- refilling a set of holes

@njit(cache=True)
def _refill(mesh, hole, pos, excl, add_ids, add_ref, stack, nst):
    """Replace the tetrahedra `hole` by the Delaunay tetrahedra of their particles that lie inside the
    hole, at the mesh's points, component by component; without the particles marked in excl (removal),
    with the particles add_ids, each inside the hole tetrahedron add_ref (insertion).

    The faces on the hole's boundary must be faces of that local Delaunay tessellation (a local
    Bowyer-Watson with a far initial simplex); the inside is found by a flood fill from them and must
    have the hole's volume. The new tetrahedra's faces are pushed on the flip stack. pos is scratch
    (-1 everywhere, as it is left). Returns (ok, stack size)."""
    for i in range(hole.shape[0]):
        pos[hole[i]] = i
    ok, nst = _refill_components(mesh, hole, pos, excl, add_ids, add_ref, stack, nst)
    for i in range(hole.shape[0]):
        pos[hole[i]] = -1
    return ok, nst


@njit(cache=True)
def _refill_components(mesh, hole, pos, excl, add_ids, add_ref, stack, nst):
    """:func:`_refill` of each connected component of the hole in turn (pos[t]: index of t in hole)."""
    nh = hole.shape[0]
    tau = np.zeros((nh, 3), dtype=np.int64)   # translation of each hole tetrahedron into its component's frame
    comp_of = np.full(nh, -1, dtype=np.int64)
    comp = np.empty(nh, dtype=np.int64)
    ncomp = np.int64(0)  # not the literal 0: numba would compile the callees once more for Literal[int](0)
    for seed in range(nh):
        if comp_of[seed] >= 0:
            continue
        nc = _component(mesh, hole, pos, seed, ncomp, comp_of, tau, comp)
        if nc < 0:
            return False, nst  # the component wraps around the box
        keys, lid, loff, pts = _local_points(mesh, comp[:nc], pos, tau, excl, add_ids, add_ref, comp_of, ncomp)
        ncomp += 1
        ok, nst = _refill_component(mesh, comp[:nc], pos, tau, keys, lid, loff, pts, stack, nst)
        if not ok:
            return False, nst
    return True, nst


@njit(cache=True)
def _component(mesh, hole, pos, seed, ncomp, comp_of, tau, comp):
    """The connected component of hole[seed] (numbered ncomp) into comp, each tetrahedron with its
    translation tau into the component frame; returns its size, -1 if it wraps around the box."""
    dl = np.zeros(3, dtype=np.int64)
    nc = 1
    comp[0] = hole[seed]
    comp_of[seed] = ncomp
    h = 0
    while h < nc:
        t = comp[h]
        pt = pos[t]
        h += 1
        for j in range(mesh.vertex.shape[1]):
            u = mesh.neighbour[t, j]
            pu = pos[u]
            if pu < 0:
                continue
            _shift(mesh, t, j, u, dl)
            if comp_of[pu] >= 0:
                for c in range(3):
                    if tau[pu, c] != tau[pt, c] + dl[c]:
                        return -1
                continue
            comp_of[pu] = ncomp
            for c in range(3):
                tau[pu, c] = tau[pt, c] + dl[c]
            comp[nc] = u
            nc += 1
    return nc


@njit(cache=True)
def _local_points(mesh, comp, pos, tau, excl, add_ids, add_ref, comp_of, ncomp):
    """The particles of component ncomp at their images in its frame, without those marked in excl, with
    the added particles whose tetrahedron add_ref lies in it: (sorted keys, particle ids, image offsets,
    coordinates), one row per local point."""
    vertex, offset, points, box = mesh.vertex, mesh.offset, mesh.points, mesh.box
    nv, d = vertex.shape[1], points.shape[1]
    keys = np.empty(nv * comp.shape[0] + add_ids.shape[0], dtype=np.int64)
    nk = 0
    for i in range(comp.shape[0]):
        t = comp[i]
        pt = pos[t]
        for a in range(nv):
            if not excl[vertex[t, a]]:
                keys[nk] = _pkey(vertex[t, a], offset[t, a, 0] + tau[pt, 0], offset[t, a, 1] + tau[pt, 1],
                                 offset[t, a, 2] + tau[pt, 2])
                nk += 1
    for i in range(add_ids.shape[0]):
        t = add_ref[i]
        if comp_of[pos[t]] == ncomp:
            e = add_ids[i]
            o = np.zeros(3, dtype=np.int64)
            for c in range(d):  # the image of e nearest to the tetrahedron
                o[c] = np.int64(np.round((points[vertex[t, 0], c] + offset[t, 0, c] * box[c] - points[e, c])
                                         / box[c])) + tau[pos[t], c]
            keys[nk] = _pkey(e, o[0], o[1], o[2])
            nk += 1
    keys = np.unique(keys[:nk])
    nl = keys.shape[0]
    lid = keys >> 15
    loff = np.empty((nl, 3), dtype=np.int64)
    pts = np.empty((nl, d))
    for i in range(nl):
        loff[i, 0] = ((keys[i] >> 10) & 31) - _OFF
        loff[i, 1] = ((keys[i] >> 5) & 31) - _OFF
        loff[i, 2] = (keys[i] & 31) - _OFF
        for c in range(d):
            pts[i, c] = points[lid[i], c] + loff[i, c] * box[c]
    return keys, lid, loff, pts


@njit(cache=True)
def _refill_component(mesh, comp, pos, tau, keys, lid, loff, pts, stack, nst):
    """Refill one component from the local Delaunay tessellation of its points: match its boundary faces,
    flood-fill the inside, check the volume, commit. Returns (ok, stack size)."""
    nl = keys.shape[0]
    lv, ln, lalive = insert_points(with_initial_simplex(pts), np.arange(nl))
    nlt = lv.shape[0]
    fkey, fid = _local_faces(lv, lalive, nl)
    inside = np.zeros(nlt, dtype=np.bool_)
    link_t = np.full((nlt, 4), -1, dtype=np.int64)  # outer tetrahedron across a boundary face
    link_k = np.full((nlt, 4), -1, dtype=np.int64)
    queue = np.empty(nlt, dtype=np.int64)
    nq, vol_hole, ok = _boundary_links(mesh, comp, pos, tau, keys, pts, lv, fkey, fid, inside, link_t, link_k,
                                       queue)
    if not ok:
        return False, nst
    nq, ok = _flood_fill(lv, ln, nl, link_t, inside, queue, nq)
    if not ok:
        return False, nst  # leaked out of the hole
    if abs(_local_volume(pts, lv, queue[:nq]) - vol_hole) > 1e-10 * abs(vol_hole):
        return False, nst
    return _commit(mesh, comp, queue[:nq], lid, loff, lv, ln, link_t, link_k, stack, nst)


@njit(cache=True)
def _local_faces(lv, lalive, nl):
    """Faces of the local tessellation's real tetrahedra (no vertex of the initial simplex), sorted by
    their vertices: (keys, 4 * tetrahedron + slot)."""
    nlt = lv.shape[0]
    fkey = np.empty(4 * nlt, dtype=np.int64)
    fid = np.empty(4 * nlt, dtype=np.int64)
    nf = 0
    for s in range(nlt):
        if not lalive[s] or lv[s].max() >= nl:
            continue
        for a in range(lv.shape[1]):
            fkey[nf] = _face_key(lv, s, a, nl)
            fid[nf] = 4 * s + a
            nf += 1
    order = np.argsort(fkey[:nf])
    return fkey[:nf][order], fid[:nf][order]


@njit(cache=True)
def _boundary_links(mesh, comp, pos, tau, keys, pts, lv, fkey, fid, inside, link_t, link_k, queue):
    """For every face on the component's boundary, the local tetrahedron inside it (the one on the far
    side from the outer tetrahedron's opposite vertex): linked to the outer tetrahedron (link_t, link_k)
    and queued. Returns (number queued, hole volume, ok); not ok if a face is not in the local
    tessellation."""
    vertex, offset, nbr = mesh.vertex, mesh.offset, mesh.neighbour
    nv = vertex.shape[1]
    nl = keys.shape[0]
    q = _scratch(mesh)
    dl = np.zeros(3, dtype=np.int64)
    zero = np.zeros(3)
    nq = 0
    vol_hole = 0.0
    for i in range(comp.shape[0]):
        t = comp[i]
        pt = pos[t]
        _put_tet(q, mesh, t)
        vol_hole += _volume(q)
        for j in range(nv):
            o = nbr[t, j]
            if pos[o] >= 0:
                continue
            li = np.zeros(3, dtype=np.int64)
            for m in range(nv - 1):
                s = (j + 1 + m) % nv
                kk = _pkey(vertex[t, s], offset[t, s, 0] + tau[pt, 0], offset[t, s, 1] + tau[pt, 1],
                           offset[t, s, 2] + tau[pt, 2])
                li[m] = np.searchsorted(keys, kk)
                if li[m] >= nl or keys[li[m]] != kk:
                    return nq, vol_hole, False
            key = _triple(li[0], li[1], li[2], nl) if nv == 4 else _pair(li[0], li[1], nl)
            ko = _slot(nbr, o, t)
            _shift(mesh, t, j, o, dl)
            found = -1
            x0 = np.searchsorted(fkey, key)
            for x in range(x0, min(x0 + 2, fkey.shape[0])):
                if fkey[x] != key:
                    break
                s, a = fid[x] // 4, fid[x] % 4
                for r in range(nv):
                    _put(q, r, pts, zero, lv[s, r], 0, 0, 0)
                _put(q, a, mesh.points, mesh.box, vertex[o, ko], offset[o, ko, 0] + dl[0] + tau[pt, 0],
                     offset[o, ko, 1] + dl[1] + tau[pt, 1], offset[o, ko, 2] + dl[2] + tau[pt, 2])
                if orient(q, 0, 1, 2, 3) < 0:  # the outer tetrahedron's far vertex is across the face
                    found = x
            if found < 0:
                return nq, vol_hole, False
            s, a = fid[found] // 4, fid[found] % 4
            link_t[s, a] = o
            link_k[s, a] = ko
            if not inside[s]:
                inside[s] = True
                queue[nq] = s
                nq += 1
    return nq, vol_hole, True


@njit(cache=True)
def _flood_fill(lv, ln, nl, link_t, inside, queue, nq):
    """Queue every local tetrahedron reachable from the queued ones without crossing the boundary;
    returns (number queued, ok), not ok if the fill reaches a tetrahedron of the initial simplex."""
    h = 0
    while h < nq:
        s = queue[h]
        h += 1
        for a in range(lv.shape[1]):
            if link_t[s, a] >= 0:
                continue
            o = ln[s, a]
            if o < 0 or lv[o].max() >= nl:
                return nq, False
            if not inside[o]:
                inside[o] = True
                queue[nq] = o
                nq += 1
    return nq, True


@njit(cache=True)
def _local_volume(pts, lv, tets):
    """Summed volume of the local tetrahedra tets."""
    q = np.empty((lv.shape[1] + 1, pts.shape[1]))
    zero = np.zeros(3)
    vol = 0.0
    for i in range(tets.shape[0]):
        for r in range(lv.shape[1]):
            _put(q, r, pts, zero, lv[tets[i], r], 0, 0, 0)
        vol += _volume(q)
    return vol


@njit(cache=True)
def _commit(mesh, comp, fill, lid, loff, lv, ln, link_t, link_k, stack, nst):
    """The component's tetrahedra out, the local tetrahedra fill in, linked to each other and across the
    boundary, their faces pushed on the flip stack. Returns (ok, stack size)."""
    nbr = mesh.neighbour
    for i in range(comp.shape[0]):
        _release(mesh, comp[i])
    gslot = np.full(lv.shape[0], -1, dtype=np.int64)
    for i in range(fill.shape[0]):
        g = _take(mesh)
        if g < 0:
            return False, nst
        gslot[fill[i]] = g
    for i in range(fill.shape[0]):
        s = fill[i]
        g = gslot[s]
        _store(mesh, g, lid, loff, lv[s])
        for a in range(lv.shape[1]):
            if link_t[s, a] >= 0:
                nbr[g, a] = link_t[s, a]
                nbr[link_t[s, a], link_k[s, a]] = g
            else:
                nbr[g, a] = gslot[ln[s, a]]
            if nst == stack.shape[0]:
                return False, nst
            stack[nst] = 4 * g + a
            nst += 1
    return True, nst


@njit(cache=True, inline="always")
def _face_key(lv, s, a, n):
    """Key of the face of local tetrahedron s opposite its slot a (vertices in [0, n))."""
    if lv.shape[1] == 3:
        return _pair(lv[s, (a + 1) % 3], lv[s, (a + 2) % 3], n)
    return _triple(lv[s, (a + 1) & 3], lv[s, (a + 2) & 3], lv[s, (a + 3) & 3], n)


@njit(cache=True, inline="always")
def _pair(a, b, n):
    """Key of the unordered pair {a, b} of integers in [0, n)."""
    return min(a, b) * n + max(a, b)


@njit(cache=True, inline="always")
def _triple(a, b, c, n):
    """Key of the unordered triple {a, b, c} of integers in [0, n)."""
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return (a * n + b) * n + c


@njit(cache=True, inline="always")
def _volume(q):
    """Signed volume (area in 2D) of the simplex in rows 0-D of q."""
    if q.shape[1] == 2:
        return 0.5 * ((q[1, 0] - q[0, 0]) * (q[2, 1] - q[0, 1]) - (q[1, 1] - q[0, 1]) * (q[2, 0] - q[0, 0]))
    a0, a1, a2 = q[1, 0] - q[0, 0], q[1, 1] - q[0, 1], q[1, 2] - q[0, 2]
    b0, b1, b2 = q[2, 0] - q[0, 0], q[2, 1] - q[0, 1], q[2, 2] - q[0, 2]
    c0, c1, c2 = q[3, 0] - q[0, 0], q[3, 1] - q[0, 1], q[3, 2] - q[0, 2]
    return (a0 * (b1 * c2 - b2 * c1) + a1 * (b2 * c0 - b0 * c2) + a2 * (b0 * c1 - b1 * c0)) / 6.0


# ------------------------------------------------------------------------------ removal, insertion

@njit(cache=True)
def _stars(mesh, ntet, hot, hint):
    """The tetrahedra with a particle marked in hot; hint[v] of each hot particle v becomes a particle
    next to it that is not hot, a place to start looking for v later."""
    vertex = mesh.vertex
    nv = vertex.shape[1]
    hole = np.empty(ntet, dtype=np.int64)
    nh = 0
    for t in range(ntet):
        if not mesh.alive[t]:
            continue
        found = False
        for a in range(nv):
            if hot[vertex[t, a]]:
                found = True
                for b in range(nv):
                    if not hot[vertex[t, b]]:
                        hint[vertex[t, a]] = vertex[t, b]
        if found:
            hole[nh] = t
            nh += 1
    return hole[:nh]


@njit(cache=True)
def _walk(mesh, t, e, q):
    """The tetrahedron holding the image of particle e nearest to it, by a visibility walk from t; -1 if
    the walk does not end."""
    nv = mesh.vertex.shape[1]
    for step in range(100000):
        _put_tet(q, mesh, t)
        _near(q, mesh, e)
        moved = False
        for j in range(nv):  # e (row nv) beyond the face opposite slot j?
            if orient(q, nv if j == 0 else 0, nv if j == 1 else 1, nv if j == 2 else 2, nv if j == 3 else 3) < 0:
                t = mesh.neighbour[t, j]
                moved = True
                break
        if not moved:
            return t
    return -1


@njit(cache=True)
def _grow_zone(mesh, t, e, tag, q, visit, inzone, zone, nz, frontier):
    """Add to the zone the tetrahedra in conflict with particle e (circumsphere holding it), by a
    breadth-first search from t, which contains it. Returns (zone, its size, frontier scratch)."""
    nv = mesh.vertex.shape[1]
    visit[t] = tag
    if not inzone[t]:
        inzone[t] = True
        zone, nz = _append(zone, nz, t)
    frontier[0] = t
    nf, h = 1, 0
    while h < nf:
        c = frontier[h]
        h += 1
        for j in range(nv):
            o = mesh.neighbour[c, j]
            if visit[o] == tag:
                continue
            visit[o] = tag
            _put_tet(q, mesh, o)
            _near(q, mesh, e)
            if in_sphere(q, nv, 0, 1, 2, 3):
                if not inzone[o]:
                    inzone[o] = True
                    zone, nz = _append(zone, nz, o)
                frontier, nf = _append(frontier, nf, o)
    return zone, nz, frontier


@njit(cache=True)
def _conflict_zone(mesh, ntet, ids, hint, removed):
    """The tetrahedra whose circumsphere holds one of the particles ids (not in the tessellation), and
    the tetrahedron containing each (-1 if it could not be found)."""
    vtet = np.full(mesh.points.shape[0], -1, dtype=np.int64)
    for t in range(ntet):
        if mesh.alive[t]:
            for a in range(mesh.vertex.shape[1]):
                vtet[mesh.vertex[t, a]] = t
    visit = np.zeros(ntet, dtype=np.int64)
    inzone = np.zeros(ntet, dtype=np.bool_)
    ref = np.full(ids.shape[0], -1, dtype=np.int64)
    q = _scratch(mesh)
    zone = np.empty(64, dtype=np.int64)
    frontier = np.empty(64, dtype=np.int64)
    nz = np.int64(0)  # not the literal 0 (see _refill_components)
    for i in range(ids.shape[0]):
        e = ids[i]
        g = hint[e]
        while g >= 0 and removed[g]:
            g = hint[g]
        if g < 0:
            return ref, zone[:0]
        t = _walk(mesh, vtet[g], e, q)
        if t < 0:
            return ref, zone[:0]
        ref[i] = t
        zone, nz, frontier = _grow_zone(mesh, t, e, i + 1, q, visit, inzone, zone, nz, frontier)
    return ref, zone[:nz]


@njit(cache=True, inline="always")
def _append(arr, n, x):
    if n == arr.shape[0]:
        arr = np.concatenate((arr, np.empty(n, dtype=arr.dtype)))
    arr[n] = x
    return arr, n + 1


@njit(cache=True, inline="always")
def _near(q, mesh, e):
    """Row D+1 of q: the image of particle e nearest to row 0."""
    points, box = mesh.points, mesh.box
    r = points.shape[1] + 1
    for c in range(points.shape[1]):
        q[r, c] = points[e, c] + np.round((q[0, c] - points[e, c]) / box[c]) * box[c]


@njit(cache=True)
def _inverted(mesh, tets):
    """Which of the given tetrahedra are not positively oriented at the mesh's points."""
    q = _scratch(mesh)
    out = np.zeros(tets.shape[0], dtype=np.bool_)
    for i in range(tets.shape[0]):
        _put_tet(q, mesh, tets[i])
        out[i] = orient(q, 0, 1, 2, 3) <= 0
    return out


@njit(cache=True, parallel=True)
def _certify(mesh, tets):
    """Number of the given tetrahedra that are not positively oriented or have a face that is not
    locally Delaunay or not linked back."""
    nbr, alive = mesh.neighbour, mesh.alive
    nbad = 0
    for c in prange((tets.shape[0] + _CHUNK - 1) // _CHUNK):
        q = _scratch(mesh)
        dl = np.zeros(3, dtype=np.int64)
        for i in range(c * _CHUNK, min(tets.shape[0], (c + 1) * _CHUNK)):
            t = tets[i]
            if not alive[t]:
                continue
            _put_tet(q, mesh, t)
            ok = orient(q, 0, 1, 2, 3) > 0
            for j in range(mesh.vertex.shape[1]):
                u = nbr[t, j]
                ok = ok and u >= 0 and alive[u] and _slot(nbr, u, t) >= 0 and not _face_bad(mesh, t, j, q, dl)
            if not ok:
                nbad += 1
    return nbad


# -------------------------------------------------------------------------------- canonical output

@njit(cache=True, inline="always")
def _circumcentre(q):
    """(circumcentre relative to row 0 (third component 0 in 2D), det E) of the simplex in rows 0-D of q."""
    if q.shape[1] == 2:
        a0, a1 = q[1, 0] - q[0, 0], q[1, 1] - q[0, 1]
        b0, b1 = q[2, 0] - q[0, 0], q[2, 1] - q[0, 1]
        aa, bb = a0 * a0 + a1 * a1, b0 * b0 + b1 * b1
        det = a0 * b1 - a1 * b0
        return (b1 * aa - a1 * bb) / (2.0 * det), (a0 * bb - b0 * aa) / (2.0 * det), 0.0, det
    a0, a1, a2 = q[1, 0] - q[0, 0], q[1, 1] - q[0, 1], q[1, 2] - q[0, 2]
    b0, b1, b2 = q[2, 0] - q[0, 0], q[2, 1] - q[0, 1], q[2, 2] - q[0, 2]
    d0, d1, d2 = q[3, 0] - q[0, 0], q[3, 1] - q[0, 1], q[3, 2] - q[0, 2]
    aa, bb, dd = a0 * a0 + a1 * a1 + a2 * a2, b0 * b0 + b1 * b1 + b2 * b2, d0 * d0 + d1 * d1 + d2 * d2
    e0, e1, e2 = b1 * d2 - b2 * d1, b2 * d0 - b0 * d2, b0 * d1 - b1 * d0  # b x d
    f0, f1, f2 = d1 * a2 - d2 * a1, d2 * a0 - d0 * a2, d0 * a1 - d1 * a0  # d x a
    g0, g1, g2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0  # a x b
    det = a0 * e0 + a1 * e1 + a2 * e2
    return ((aa * e0 + bb * f0 + dd * g0) / (2.0 * det), (aa * e1 + bb * f1 + dd * g1) / (2.0 * det),
            (aa * e2 + bb * f2 + dd * g2) / (2.0 * det), det)


@njit(cache=True, parallel=True)
def _canonical(mesh, ntet, x, noise):
    """For every tetrahedron: the translate with its circumcentre in the box (offsets rewritten to it), the
    circumcentre that of its representative from the positions x and the connectivity perturbation noise
    (:func:`~dtfehydro.mesh.simplices.translate_sphere`, as a rebuild chooses) unless the one at the mesh's
    points certainly gives the same translate; its vertices sorted by
    (particle, image) key and the packed sort keys (hi, lo); the summed volume, the largest circumradius and
    whether every image is within one box."""
    vertex, offset, box, alive = mesh.vertex, mesh.offset, mesh.box, mesh.alive
    nv, d = vertex.shape[1], mesh.points.shape[1]
    hi = np.zeros(ntet, dtype=np.int64)
    lo = np.zeros(ntet, dtype=np.int64)
    within = np.zeros((ntet, 4), dtype=np.int8)
    nch = (ntet + _CHUNK - 1) // _CHUNK
    vol = np.zeros(nch)
    rmax = np.zeros(nch)
    okc = np.ones(nch, dtype=np.bool_)
    for c in prange(nch):
        key = np.empty(4, dtype=np.int64)
        xs, cof, cen = np.empty((nv, d)), np.zeros((nv, d)), np.empty(d)
        parts, imgs, order = np.empty(nv, dtype=np.int64), np.empty((nv, d), dtype=np.int64), np.empty(nv, dtype=np.int64)
        for t in range(c * _CHUNK, min(ntet, (c + 1) * _CHUNK)):
            if not alive[t]:
                continue
            _put_tet(xs, mesh, t)
            r0, r1, r2, det = _circumcentre(xs)
            vol[c] += det / (6.0 if d == 3 else 2.0)
            rad = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
            for k in range(d):
                cen[k] = xs[0, k] + (r0 if k == 0 else r1 if k == 1 else r2)
            base = -1  # the mesh frame's circumcentre decides, or (base >= 0) the representative's
            if not translate_is_certain(xs, cen, rad, det, box):
                for m in range(nv):
                    parts[m] = vertex[t, m]
                    for k in range(d):
                        imgs[m, k] = offset[t, m, k]
                rad = translate_sphere(x, noise, box, parts, imgs, order, xs, cof, cen)
                base = order[0]
            rmax[c] = max(rmax[c], rad)
            for k in range(d):
                sh = np.int64(np.floor(cen[k] / box[k])) + (offset[t, base, k] if base >= 0 else 0)
                for m in range(nv):
                    offset[t, m, k] -= sh
            _sort_keys(vertex, offset, t, nv, key, within, hi, lo, okc, c)
    return hi, lo, within, vol.sum(), rmax.max(), okc.all()


@njit(cache=True, inline="always")
def _sort_keys(vertex, offset, t, nv, key, within, hi, lo, okc, c):
    """The (particle, image) keys of tetrahedron t's vertices, sorted (``within``: their order), packed into the
    sort keys (hi, lo); okc[c] false if an image is beyond one box."""
    for m in range(nv):
        code = 0
        for k in range(3):  # (in 2D the third digit is that of offset 0, which keeps the order)
            okc[c] = okc[c] and -1 <= offset[t, m, k] <= 1
            code = code * 3 + offset[t, m, k] + 1
        key[m] = np.int64(vertex[t, m]) * 27 + code
        within[t, m] = m
    for m in range(1, nv):  # insertion sort of the D+1 keys
        kv, wv = key[m], within[t, m]
        b = m - 1
        while b >= 0 and key[b] > kv:
            key[b + 1] = key[b]
            within[t, b + 1] = within[t, b]
            b -= 1
        key[b + 1] = kv
        within[t, b + 1] = wv
    hi[t] = (key[0] << 32) | key[1]
    lo[t] = (key[2] << 32) | (key[3] if nv == 4 else 0)


@njit(cache=True)
def _merge(a, b, hi, lo):
    """Merge two lists of tetrahedra, each sorted by the keys (hi, lo)."""
    out = np.empty(a.shape[0] + b.shape[0], dtype=np.int64)
    i = j = 0
    for k in range(out.shape[0]):
        if j == b.shape[0] or (i < a.shape[0] and (hi[a[i]] < hi[b[j]] or (hi[a[i]] == hi[b[j]] and lo[a[i]] < lo[b[j]]))):
            out[k] = a[i]
            i += 1
        else:
            out[k] = b[j]
            j += 1
    return out


@njit(cache=True, parallel=True)
def _emit(mesh, within, order):
    """Simplices and images of the tetrahedra in ``order``, vertices in their sorted order ``within``."""
    vertex, offset = mesh.vertex, mesh.offset
    m, nv, d = order.shape[0], vertex.shape[1], mesh.points.shape[1]
    simp = np.empty((m, nv), dtype=np.int64)
    images = np.empty((m, nv, d), dtype=np.int8)
    for i in prange(m):
        t = order[i]
        for a in range(nv):
            w = within[t, a]
            simp[i, a] = vertex[t, w]
            for k in range(d):
                images[i, a, k] = offset[t, w, k]
    return simp, images


@njit(cache=True, parallel=True)
def _survivors(order, alive, created, hi, lo, old_hi, old_lo):
    """Mask of the tetrahedra of the previous order still there with unchanged keys."""
    keep = np.zeros(alive.shape[0], dtype=np.bool_)
    for i in prange(order.shape[0]):
        t = order[i]
        keep[t] = alive[t] and not created[t] and hi[t] == old_hi[t] and lo[t] == old_lo[t]
    return keep


# -------------------------------------------------------------------------------------- the class

class KineticMesh:
    """The periodic 2D or 3D Delaunay tessellation of the last positions, kept up to date by :meth:`update`.

    Build it with :meth:`from_tessellation` from a tessellation of
    :func:`dtfehydro.mesh.tessellation.delaunay` (None if the box is too small for it: a tetrahedron
    reaching its own periodic image). ``mesh`` is the :data:`TetMesh` at the last connectivity
    coordinates x + noise (``noise``: the connectivity perturbation, the same at every step); ``stats``
    counts the work of the last update.
    """

    def __init__(self, x, box, noise, vertex, offset, neighbour, order, slack=1.3):
        m, nv = vertex.shape
        cap = int(slack * m) + 1024
        self.box = box
        self.n = len(x)
        self.x = x.copy()
        self.noise = noise
        self.mesh = TetMesh(x + noise, box, np.full((cap, nv), -1, dtype=np.int32), np.zeros((cap, nv, 3), dtype=np.int8),
                            np.full((cap, nv), -1, dtype=np.int32), np.zeros(cap, dtype=np.bool_),
                            np.zeros(cap, dtype=np.bool_), np.empty(cap, dtype=np.int64),
                            np.array([m, 0], dtype=np.int64))
        self.mesh.vertex[:m], self.mesh.offset[:m], self.mesh.neighbour[:m] = vertex, offset, neighbour
        self.mesh.alive[:m] = True
        self.pos = np.full(cap, -1, dtype=np.int64)  # scratch of _refill
        self.order = order  # the slots in canonical order
        self.hi, self.lo, *_ = _canonical(self.mesh, m, self.x, noise)
        self.hi = np.concatenate([self.hi, np.zeros(cap - m, dtype=np.int64)])
        self.lo = np.concatenate([self.lo, np.zeros(cap - m, dtype=np.int64)])
        self.stats = {}

    @classmethod
    def from_tessellation(cls, tess, x, noise):
        """The kinetic mesh of a periodic 2D or 3D tessellation of particles x (connectivity perturbation
        `noise`), or None when the tessellation cannot be tracked (D = 1, open set, tiny box)."""
        if tess.dim not in (2, 3) or tess.box is None or tess.margin_needed >= 0.25 * tess.box.min():
            return None
        perturbed = x + noise
        # slots in Morton order of the tetrahedra, so that neighbours are close in memory
        slot_of = morton_order(simplex_points(perturbed, tess.simplices, tess.images, tess.box).mean(axis=1))
        vertex = tess.simplices[slot_of].astype(np.int32)
        offset = np.zeros((len(vertex), tess.dim + 1, 3), dtype=np.int8)  # third component 0 in 2D
        offset[:, :, :tess.dim] = tess.images[slot_of]
        _orient_all(perturbed, tess.box, vertex, offset)
        neighbour, ok = _link(vertex, offset, tess.n)
        return cls(x, tess.box, noise, vertex, offset, neighbour, np.argsort(slot_of)) if ok else None

    def update(self, x):
        """Move the particles to x (connectivity coordinates x + noise) and repair the tessellation.

        Returns (simplices, images, largest circumradius) in canonical order, or None if the result could
        not be certified (the mesh is then unusable and the caller rebuilds)."""
        L = self.box
        s = np.rint((self.x - x) / L).astype(np.int8)  # boxes each particle was wrapped by
        ntet = int(self.mesh.meta[0])
        _move(self.mesh, ntet, s)
        self.mesh.created[:] = False
        previous = self.mesh.points
        self.mesh = self.mesh._replace(points=x + self.noise)
        inverted = np.empty(ntet, dtype=np.bool_)
        bad = np.empty((ntet, 4), dtype=np.bool_)
        _scan(self.mesh, ntet, inverted, bad)
        self.stack = np.empty(max(8 * int(bad.sum()), ntet // 2) + 4096, dtype=np.int64)
        self.stats = {"inverted": int(inverted.sum())}
        old = previous - s * L if self.stats["inverted"] else None  # previous coordinates, current frame
        self.x = x.copy()
        removed, hint, nst = self._remove(np.flatnonzero(inverted), old)
        if removed is None:
            return None
        faces = np.flatnonzero(bad.ravel())
        faces = faces[self.mesh.alive[faces // 4]]
        if nst + len(faces) > len(self.stack):
            return None
        self.stack[nst:nst + len(faces)] = faces
        nflips, blocked = _flips(self.mesh, self.stack, nst + len(faces))
        self.stats.update(flips=nflips, blocked=blocked, removed=int(removed.sum()))
        if nflips < 0 or blocked or not self._insert(removed, hint):
            return None
        ntet = int(self.mesh.meta[0])
        new = np.flatnonzero(self.mesh.created[:ntet] & self.mesh.alive[:ntet])
        self.stats["created"] = len(new)
        if _certify(self.mesh, new):
            return None
        return self._canonical_output()

    def _remove(self, inverted, old):
        """Remove, at the old positions, one particle of every inverted tetrahedron (the one that moved
        most against the others), then of every refilled tetrahedron that inverts at the new positions.
        Returns (removed mask, hints, stack size), (None, None, 0) on failure."""
        removed = np.zeros(self.n, dtype=np.bool_)
        hint = np.full(self.n, -1, dtype=np.int64)
        nst = 0
        at_old = self.mesh._replace(points=old) if old is not None else None
        for _ in range(16):
            if not len(inverted):
                return removed, hint, nst
            ids = self.mesh.vertex[inverted]
            dv = self.mesh.points[ids] - old[ids]
            culprit = ids[np.arange(len(ids)), np.argmax(np.sum((dv - dv.mean(axis=1, keepdims=True))**2, axis=2), axis=1)]
            hot = np.zeros(self.n, dtype=np.bool_)
            hot[culprit] = True
            hole = _stars(self.mesh, int(self.mesh.meta[0]), hot, hint)
            ok, nst = _refill(at_old, hole, self.pos, hot, _NONE, _NONE, self.stack, nst)
            if not ok:
                return None, None, 0
            removed |= hot
            ntet = int(self.mesh.meta[0])
            new = np.flatnonzero(self.mesh.created[:ntet] & self.mesh.alive[:ntet])
            inverted = new[_inverted(self.mesh, new)]
        return None, None, 0

    def _insert(self, removed, hint):
        """Insert the removed particles back at the new positions; False on failure."""
        if not removed.any():
            return True
        ids = np.flatnonzero(removed)
        ref, zone = _conflict_zone(self.mesh, int(self.mesh.meta[0]), ids, hint, removed)
        if (ref < 0).any():
            return False
        ok, _ = _refill(self.mesh, zone, self.pos, np.zeros(self.n, dtype=np.bool_), ids, ref, self.stack, 0)
        return ok

    def _canonical_output(self):
        L = self.box
        mesh = self.mesh
        ntet = int(mesh.meta[0])
        alive, created = mesh.alive[:ntet], mesh.created[:ntet]
        hi, lo, within, vol, rmax, ok = _canonical(mesh, ntet, self.x, self.noise)
        if not ok or abs(vol - float(np.prod(L))) > 1e-9 * float(np.prod(L)) or rmax >= 0.25 * L.min():
            return None
        keep = _survivors(self.order, alive, created, hi, lo, self.hi, self.lo)
        kept = self.order[keep[self.order]]  # still sorted
        rest = np.flatnonzero(alive & ~keep)
        rest = rest[np.lexsort((lo[rest], hi[rest]))]
        self.order = _merge(kept, rest, hi, lo)
        self.hi[:ntet], self.lo[:ntet] = hi, lo
        self.stats["reordered"] = len(rest)
        simp, images = _emit(mesh, within, self.order)
        return simp, images, rmax
