"""Exact simplex geometry in D = 1, 2, 3 (numba kernels).

Every kernel takes vertex coordinates of shape (M, D+1, D). With the edge vectors e_k = x_k - x_0
(k = 1..D) the signed volume is det(E)/D! and its gradient with respect to x_k is the k-th cofactor row
of E divided by D!; the gradient with respect to x_0 is minus their sum (docs/dtfe.md §3). The same
cofactors divided by det(E) are the gradients of the barycentric coordinates used by the DTFE linear
interpolation (paper Eq. 5).
"""
import numpy as np
from numba import get_num_threads, njit, prange

_FACT = (1.0, 1.0, 2.0, 6.0)


@njit(cache=True, inline="always")
def _cofactors(x, cof):
    """Fill cof[1..D] with the cofactor rows of E = [x_k - x_0]; return det(E)."""
    d = x.shape[1]
    if d == 1:
        cof[1, 0] = 1.0
        return x[1, 0] - x[0, 0]
    if d == 2:
        ax = x[1, 0] - x[0, 0]
        ay = x[1, 1] - x[0, 1]
        bx = x[2, 0] - x[0, 0]
        by = x[2, 1] - x[0, 1]
        cof[1, 0] = by
        cof[1, 1] = -bx
        cof[2, 0] = -ay
        cof[2, 1] = ax
        return ax * by - ay * bx
    a0 = x[1, 0] - x[0, 0]
    a1 = x[1, 1] - x[0, 1]
    a2 = x[1, 2] - x[0, 2]
    b0 = x[2, 0] - x[0, 0]
    b1 = x[2, 1] - x[0, 1]
    b2 = x[2, 2] - x[0, 2]
    c0 = x[3, 0] - x[0, 0]
    c1 = x[3, 1] - x[0, 1]
    c2 = x[3, 2] - x[0, 2]
    # rows: b x c, c x a, a x b
    cof[1, 0] = b1 * c2 - b2 * c1
    cof[1, 1] = b2 * c0 - b0 * c2
    cof[1, 2] = b0 * c1 - b1 * c0
    cof[2, 0] = c1 * a2 - c2 * a1
    cof[2, 1] = c2 * a0 - c0 * a2
    cof[2, 2] = c0 * a1 - c1 * a0
    cof[3, 0] = a1 * b2 - a2 * b1
    cof[3, 1] = a2 * b0 - a0 * b2
    cof[3, 2] = a0 * b1 - a1 * b0
    return a0 * cof[1, 0] + a1 * cof[1, 1] + a2 * cof[1, 2]


@njit(cache=True, parallel=True)
def signed_volumes(vx):
    """Signed volumes det(E)/D! of simplices with vertex coordinates vx (M, D+1, D)."""
    m, k, d = vx.shape
    out = np.empty(m)
    fact = 1.0 if d == 1 else (2.0 if d == 2 else 6.0)
    for s in prange(m):
        cof = np.empty((k, d))
        out[s] = _cofactors(vx[s], cof) / fact
    return out


@njit(cache=True)
def simplex_volumes(vx):
    """Unsigned volumes of simplices with vertex coordinates vx (M, D+1, D)."""
    return np.abs(signed_volumes(vx))


@njit(cache=True, parallel=True)
def _signed_volumes_at(points, simplices, images, box):
    m, k = simplices.shape
    d = points.shape[1]
    periodic = box.shape[0] > 0
    fact = 1.0 if d == 1 else (2.0 if d == 2 else 6.0)
    out = np.empty(m)
    chunk = 4096
    for ch in prange((m + chunk - 1) // chunk):
        x = np.empty((k, d))
        cof = np.empty((k, d))
        for s in range(ch * chunk, min(m, (ch + 1) * chunk)):
            for a in range(k):
                for c in range(d):
                    x[a, c] = points[simplices[s, a], c] + (images[s, a, c] * box[c] if periodic else 0.0)
            out[s] = _cofactors(x, cof) / fact
    return out


def signed_volumes_at(points, simplices, images=None, box=None):
    """signed_volumes(simplex_points(points, simplices, images, box)), bitwise, without the (M, D+1, D) array
    of vertex coordinates."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    if box is None:
        return _signed_volumes_at(points, simplices, _NO_IMAGES, _NO_BOX)
    return _signed_volumes_at(points, simplices, images, np.asarray(box, dtype=np.float64))



@njit(cache=True, parallel=True)
def volume_gradients(vx):
    """Volumes V_m and gradients dV_m/dx_k of the unsigned volume for every vertex k.

    Returns (V (M,), grad (M, D+1, D)). Sum over vertices of grad is zero and
    sum_k x_k . grad_k = D V (docs/dtfe.md §3).
    """
    m, k, d = vx.shape
    vol = np.empty(m)
    grad = np.empty((m, k, d))
    fact = 1.0 if d == 1 else (2.0 if d == 2 else 6.0)
    for s in prange(m):
        cof = np.zeros((k, d))
        det = _cofactors(vx[s], cof)
        sgn = 1.0 if det >= 0.0 else -1.0
        vol[s] = abs(det) / fact
        for j in range(d):
            acc = 0.0
            for v in range(1, k):
                g = sgn * cof[v, j] / fact
                grad[s, v, j] = g
                acc += g
            grad[s, 0, j] = -acc
    return vol, grad


@njit(cache=True, inline="always")
def circumsphere(x, cof, cen):
    """Circumcentre (into cen (D,)) and circumradius of one simplex x (D+1, D), cof (D+1, D) workspace.

    Solves 2 e_k . (c - x_0) = |e_k|^2 with the cofactor inverse of E. A flat simplex gets an infinite
    radius, so it never passes a containment test.
    """
    return sphere_and_det(x, cof, cen)[0]


@njit(cache=True, inline="always")
def sphere_and_det(x, cof, cen):
    """:func:`circumsphere`: (circumradius, det E)."""
    k, d = x.shape
    det = _cofactors(x, cof)
    if det == 0.0:
        for j in range(d):
            cen[j] = x[0, j]
        return np.inf, det
    r2 = 0.0
    for j in range(d):
        acc = 0.0
        for v in range(1, k):
            e2 = 0.0
            for q in range(d):
                dq = x[v, q] - x[0, q]
                e2 += dq * dq
            acc += 0.5 * e2 * cof[v, j]
        off = acc / det
        cen[j] = x[0, j] + off
        r2 += off * off
    return np.sqrt(r2), det


@njit(cache=True)
def translate_sphere(positions, noise, box, parts, imgs, order, xs, cof, cen):
    """Circumsphere (centre into cen (D,), radius returned) of the periodic simplex with vertex particles
    parts (D+1,) at images imgs (D+1, D), any translate, computed from its translation-invariant representative:
    the vertices in (particle, image) order (into ``order``; order[0] is the reference vertex), at the
    connectivity coordinates positions + (image - image of the reference) box + noise (xs, cof: (D+1, D)
    workspace).

    Every translate of a simplex, in any frame (ghost images, a kinetic mesh, a rank's held points), gives the
    same bits, so the translate chosen from it, the one whose circumcentre is in the box, is chosen alike
    everywhere, even for a sliver whose circumcentre is ill-conditioned (docs/tessellation.md §1)."""
    k, d = xs.shape
    for a in range(k):  # insertion sort of the vertices by (particle, image)
        b = a - 1
        while b >= 0 and _vertex_after(parts, imgs, order[b], a, d):
            order[b + 1] = order[b]
            b -= 1
        order[b + 1] = a
    low = order[0]
    for a in range(k):
        o = order[a]
        for q in range(d):
            xs[a, q] = positions[parts[o], q] + (imgs[o, q] - imgs[low, q]) * box[q] + noise[parts[o], q]
    return circumsphere(xs, cof, cen)


@njit(cache=True, inline="always")
def _vertex_after(parts, imgs, a, b, d):
    """Does vertex a come after vertex b in (particle, image) order?"""
    if parts[a] != parts[b]:
        return parts[a] > parts[b]
    for q in range(d):
        if imgs[a, q] != imgs[b, q]:
            return imgs[a, q] > imgs[b, q]
    return False


@njit(cache=True, inline="always")
def translate_is_certain(x, cen, rad, det, box, lo=-np.inf, hi=np.inf):
    """Is the translate of simplex x (D+1, D) chosen by its circumcentre cen (:func:`sphere_and_det`: radius
    rad, det E) certainly the one :func:`translate_sphere` chooses? :func:`centre_is_certain` with the size
    |x_0| of the first vertex."""
    size = 0.0
    for q in range(x.shape[1]):
        size = max(size, abs(x[0, q]))
    return centre_is_certain(size, cen, rad, det, box, lo, hi)


@njit(cache=True, inline="always")
def centre_is_certain(size, cen, rad, det, box, lo=-np.inf, hi=np.inf):
    """:func:`translate_is_certain` for a simplex whose first vertex has coordinates of magnitude at most
    ``size``: True when cen is farther from every box face (and from the cuts lo, hi along x) than
    1e3 eps (size + rad) rad^D / |det E| (eps: the unit roundoff), a generous bound on the centre's rounding
    error, which grows as a simplex flattens."""
    d = cen.shape[0]
    det = abs(det)
    if det == 0.0 or not np.isfinite(rad):
        return False
    err = 1e3 * 1.1102230246251565e-16 * (size + rad) * rad * rad * (rad if d == 3 else 1.0) / det
    ok = abs(cen[0] - lo) > err and abs(cen[0] - hi) > err
    for q in range(d):
        ok = ok and abs(cen[q] - np.floor(cen[q] / box[q] + 0.5) * box[q]) > err
    return ok


@njit(cache=True, parallel=True)
def circumspheres(vx):
    """Circumcentres (M, D) and circumradii (M,) of simplices vx (M, D+1, D) (:func:`circumsphere`)."""
    m, k, d = vx.shape
    cen = np.empty((m, d))
    rad = np.empty(m)
    for s in prange(m):
        cof = np.zeros((k, d))
        rad[s] = circumsphere(vx[s], cof, cen[s])
    return cen, rad


@njit(cache=True, inline="always")
def _barycentric(x, p, cof, lam):
    """Barycentric coordinates of point p in simplex x; returns False for a flat simplex."""
    k, d = x.shape
    det = _cofactors(x, cof)
    if det == 0.0:
        return False
    s = 0.0
    for v in range(1, k):
        acc = 0.0
        for j in range(d):
            acc += cof[v, j] * (p[j] - x[0, j])
        lam[v] = acc / det
        s += lam[v]
    lam[0] = 1.0 - s
    return True


@njit(cache=True, parallel=True)
def locate_points(points, vpos, simplices, neighbors, start, tol):
    """Find the simplex containing each point by a visibility walk (Edelsbrunner), from a start simplex.

    Returns (simplex index (P,), barycentric coordinates (P, D+1)); index -1 means outside the hull.
    The walk steps across the face opposite the most negative barycentric coordinate. A walk that
    exceeds the number of simplices falls back to a scan over all simplices.
    """
    npts, d = points.shape
    ms, k = simplices.shape
    found = np.full(npts, -1, dtype=np.int64)
    bary = np.zeros((npts, k))
    for i in prange(npts):
        cof = np.zeros((k, d))
        lam = np.zeros(k)
        x = np.empty((k, d))
        p = points[i]
        s = start[i]
        steps = 0
        ok = False
        while steps <= ms:
            for v in range(k):
                for j in range(d):
                    x[v, j] = vpos[simplices[s, v], j]
            if _barycentric(x, p, cof, lam):
                worst = 0
                for v in range(1, k):
                    if lam[v] < lam[worst]:
                        worst = v
                if lam[worst] >= -tol:
                    ok = True
                    break
                nxt = neighbors[s, worst]
            else:
                nxt = neighbors[s, 0]
            if nxt < 0:
                break
            s = nxt
            steps += 1
        if not ok and steps > ms:
            for s2 in range(ms):
                for v in range(k):
                    for j in range(d):
                        x[v, j] = vpos[simplices[s2, v], j]
                if _barycentric(x, p, cof, lam):
                    lo = lam[0]
                    for v in range(1, k):
                        lo = min(lo, lam[v])
                    if lo >= -tol:
                        s = s2
                        ok = True
                        break
        if ok:
            found[i] = s
            for v in range(k):
                bary[i, v] = lam[v]
    return found, bary



@njit(cache=True, parallel=True)
def simplex_gradients(points, simplices, values):
    """Constant gradient inside every simplex of the linear interpolant of vertex values (paper Eq. 5).

    grad[m, c, j] = d f_c / d x_j = sum_{k>=1} (f_c[x_k] - f_c[x_0]) cof_k[j] / det(E), the cofactor rows of
    E = [x_k - x_0] over its determinant being the gradients of the barycentric coordinates (docs/dtfe.md
    §3); exact for linear fields. points (P, D), simplices (M, D+1) into points, values (P, C).
    Flat simplices get NaN.
    """
    m, k = simplices.shape
    d = points.shape[1]
    nc = values.shape[1]
    grad = np.empty((m, nc, d))
    for s in prange(m):
        x = np.empty((k, d))
        cof = np.zeros((k, d))
        for a in range(k):
            for j in range(d):
                x[a, j] = points[simplices[s, a], j]
        det = _cofactors(x, cof)
        base = simplices[s, 0]
        for c in range(nc):
            for j in range(d):
                acc = 0.0
                for a in range(1, k):
                    acc += (values[simplices[s, a], c] - values[base, c]) * cof[a, j]
                grad[s, c, j] = acc / det if det != 0.0 else np.nan
    return grad

# ------------------------------------------------------------------------------ sums over vertex stars

@njit(cache=True, parallel=True)
def bucket_order(bucket, n, threads):
    """Stable counting sort of the items 0..M-1 by bucket[item] in [0, n): (ptr (n+1,), order (M,)), the items
    of bucket i at order[ptr[i]:ptr[i+1]] in increasing order. Contiguous chunks of items, one per thread, are
    counted and placed in parallel; the result does not depend on the number of threads."""
    m = bucket.shape[0]
    chunks = max(1, min(threads, m // 65536))
    counts = np.zeros((chunks, n), dtype=np.int64)
    for c in prange(chunks):
        for f in range(m * c // chunks, m * (c + 1) // chunks):
            counts[c, bucket[f]] += 1
    ptr = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        total = ptr[i]
        for c in range(chunks):  # counts becomes the first position of chunk c's items of bucket i
            k = counts[c, i]
            counts[c, i] = total
            total += k
        ptr[i + 1] = total
    order = np.empty(m, dtype=np.int64)
    for c in prange(chunks):
        fill = counts[c]
        for f in range(m * c // chunks, m * (c + 1) // chunks):
            order[fill[bucket[f]]] = f
            fill[bucket[f]] += 1
    return ptr, order


def vertex_stars(simplices, n):
    """CSR lists of the (simplex, slot) entries of every vertex: entries of vertex i are
    idx[ptr[i]:ptr[i+1]], flat indices m*(D+1) + slot in increasing order (a counting sort)."""
    return bucket_order(np.ascontiguousarray(simplices).ravel(), n, get_num_threads())


@njit(cache=True, parallel=True)
def star_sum(ptr, idx, k, w):
    """out_i = sum over the simplices m around vertex i of w[m] (per-simplex scalars), summed in
    increasing simplex order (bitwise equal to np.bincount of the repeated weights)."""
    n = ptr.shape[0] - 1
    out = np.zeros(n)
    for i in prange(n):
        s = 0.0
        for a in range(ptr[i], ptr[i + 1]):
            s += w[idx[a] // k]
        out[i] = s
    return out


@njit(cache=True, parallel=True)
def star_sum_vectors(ptr, idx, coef, vec):
    """out_i = sum over the entries (m, slot) of vertex i of coef[m] * vec[m, slot] (vec (M, D+1, D))."""
    n = ptr.shape[0] - 1
    k = vec.shape[1]
    d = vec.shape[2]
    out = np.zeros((n, d))
    for i in prange(n):
        for a in range(ptr[i], ptr[i + 1]):
            m = idx[a] // k
            slot = idx[a] - m * k
            for c in range(d):
                out[i, c] += coef[m] * vec[m, slot, c]
    return out


# ------------------------------------------------------------------------------------ vertex gathers

@njit(cache=True, parallel=True)
def _gather_points(points, simplices, images, box):
    m, k = simplices.shape
    d = points.shape[1]
    periodic = box.shape[0] > 0
    vx = np.empty((m, k, d))
    for s in prange(m):
        for a in range(k):
            for c in range(d):
                vx[s, a, c] = points[simplices[s, a], c] + (images[s, a, c] * box[c] if periodic else 0.0)
    return vx


_NO_IMAGES = np.zeros((0, 0, 0), dtype=np.int8)
_NO_BOX = np.zeros(0)


def simplex_points(points, simplices, images=None, box=None):
    """Vertex coordinates (M, D+1, D) = points[simplices] (+ images * box: unwrapped periodic images)."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    if box is None:
        return _gather_points(points, simplices, _NO_IMAGES, _NO_BOX)
    return _gather_points(points, simplices, images, np.asarray(box, dtype=np.float64))


@njit(cache=True, parallel=True)
def volume_rates(gradients, simplices, v):
    """dV_m/dt = sum over the vertices k of simplex m of dV_m/dx_k . v_k (gradients (M, D+1, D))."""
    m, k, d = gradients.shape
    out = np.empty(m)
    for s in prange(m):
        acc = 0.0
        for a in range(k):
            i = simplices[s, a]
            for c in range(d):
                acc += gradients[s, a, c] * v[i, c]
        out[s] = acc
    return out


@njit(cache=True, parallel=True)
def simplex_sums(values, simplices):
    """Sum over the D+1 vertices of every simplex of per-particle values (N,)."""
    m, k = simplices.shape
    out = np.empty(m)
    for s in prange(m):
        acc = 0.0
        for a in range(k):
            acc += values[simplices[s, a]]
        out[s] = acc
    return out
