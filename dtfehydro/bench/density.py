"""Benchmark of the density pipelines: DTFE (both triangulation backends) and SPH, stage by stage, against
the plain-scipy baseline; the SPH density against in-process anchors (a plain scipy cKDTree k-NN query with
all cores, and pynbody's SPH density when pynbody is importable)."""
import time

import numba
import numpy as np
from scipy.spatial import Delaunay, cKDTree

from ..estimators.dtfe import contiguous_volumes, dtfe_density, dtfe_slice
from ..estimators.kernels import neighbour_number
from ..estimators.sph import smoothing_lengths, sph_density, sph_gather_density
from ..mesh.ghosts import ghost_images
from ..mesh.simplices import simplex_volumes
from ..mesh.tessellation import delaunay
from ..morton import morton_order
from ..timing import StageTimer


def baseline_density(x, box, margin=0.15):
    """The plain-scipy pipeline: ghost copies within 15% of the box, scipy Delaunay, np.add.at."""
    n, d = x.shape
    pts, orig, _ = ghost_images(x, box, margin * box)
    tri = Delaunay(pts)
    simp = tri.simplices
    vol = simplex_volumes(pts[simp])
    inside = np.all((pts[simp] >= 0) & (pts[simp] < box), axis=2)  # count simplices at their real vertices
    W = np.zeros(n)
    np.add.at(W, orig[simp][inside], np.broadcast_to(vol[:, None], simp.shape)[inside])
    return (d + 1) / n / W


def bench_density(n, dim, seed=0, npix=256, repeat=3):
    """Time every stage of the DTFE and SPH density pipelines at n random points; the whole DTFE pipeline
    (:func:`dtfe_density`) against the baseline, each the best of ``repeat``; the SPH density (best of ``repeat``,
    on 1 and on all numba threads) against the anchors of :func:`sph_anchors`."""
    rng = np.random.default_rng(seed)
    box = np.ones(dim)
    x = rng.random((n, dim))
    m = np.full(n, 1.0 / n)
    delaunay(rng.random((200, dim)), box)  # compile numba kernels outside the timings
    sph_density(rng.random((200, dim)), 1.0, box)
    t = StageTimer()
    spacing = (1.0 / n) ** (1.0 / dim)
    order = t("Morton order (dtfe_density numbers the points along the curve)", morton_order, x)
    xs = x[order]
    t("ghosts", ghost_images, xs, box, np.full(dim, 1.9 * spacing))
    tess_q = t("triangulation, qhull backend", delaunay, xs, box, backend="qhull")
    tess = t("triangulation, bowyer-watson", delaunay, xs, box, backend="bowyer-watson")
    vol_w = t("volumes W_i", contiguous_volumes, tess, xs)
    rho_s = t("densities", lambda: (dim + 1) * m[order] / vol_w)
    rho = np.empty(n)
    rho[order] = rho_s
    if dim >= 2:
        t("point-location mesh (on demand)", tess.location_mesh)
        t(f"slice interpolation {npix}x{npix}", dtfe_slice, xs, m[order], box, npix=npix, tess=tess, density=rho_s)
    t("SPH neighbour search", smoothing_lengths, x, box)
    t("SPH density", sph_density, x, m, box)
    pipeline, rho_p = _best(repeat, dtfe_density, x, m, box)
    baseline, rho_b = _best(repeat, baseline_density, x, box)
    assert np.array_equal(rho_p, rho)
    agree = float(np.max(np.abs(rho_b / rho - 1.0)))
    sph = sph_anchors(x, m, box, repeat)
    stages = {**t.stages, f"DTFE density pipeline, dtfe_density (best of {repeat})": pipeline,
              BASELINE: baseline, **sph["stages"]}
    return {"n": n, "dim": dim, "stages": stages, "summary": {**sph["summary"],
        "DTFE density pipeline [s]": round(pipeline, 3),
        "baseline [s]": round(baseline, 3),
        "speed-up vs baseline": round(baseline / pipeline, 2),
        "bowyer-watson vs qhull triangulation": round(t.stages["triangulation, qhull backend"]
                                                      / t.stages["triangulation, bowyer-watson"], 2),
        "backends identical": bool(np.array_equal(tess.simplices, tess_q.simplices)
                                   and np.array_equal(tess.images, tess_q.images)),
        "ghost margin [mean spacings]": round(tess.margin / spacing, 3),
        "points triangulated (with ghosts)": int(len(tess.location_mesh()[0])),
        "max |rho/rho_baseline - 1|": agree}}


BASELINE = "baseline (15% ghosts + scipy Delaunay + np.add.at)"


def sph_anchors(x, m, box, repeat=3):
    """Best-of-``repeat`` wall times, in one process, of the SPH density (:func:`sph_density`, HK89) on one numba
    thread and on all of them, of the gather density in pynbody's convention (:func:`sph_gather_density`), of
    a plain scipy ``cKDTree`` build + k = N query with all cores, and of pynbody's SPH density (``rho`` of a
    snapshot: its tree, smoothing lengths and density) with N neighbours when pynbody is importable (3D);
    the ratios of the SPH density time to the anchors; and the equality checks (the HK89 densities bitwise
    equal across thread counts, the gather density against pynbody's)."""
    n, dim = x.shape
    nn = neighbour_number(dim)
    threads = numba.get_num_threads()
    stages, summary = {}, {"SPH neighbours N": nn, "numba threads": threads}
    rho_by_threads = {}
    for th in sorted({1, threads}):
        numba.set_num_threads(th)
        try:
            sec, (rho_by_threads[th], _) = _best(repeat, sph_density, x, m, box)
        finally:
            numba.set_num_threads(threads)
        stages[f"SPH density, {th} numba thread{'s' if th > 1 else ''} (best of {repeat})"] = sec
    ours = stages[f"SPH density, {threads} numba thread{'s' if threads > 1 else ''} (best of {repeat})"]
    sec, (rho_gather, _) = _best(repeat, sph_gather_density, x, m, box)
    stages[f"SPH gather density, pynbody convention (best of {repeat})"] = sec
    key = f"anchor: scipy cKDTree build + k={nn} query, all cores (best of {repeat})"
    stages[key] = _best(repeat, lambda: cKDTree(x, boxsize=box).query(x, k=nn, workers=-1))[0]
    summary["SPH density / cKDTree k-NN query"] = round(ours / stages[key], 3)
    summary["SPH density bitwise equal on 1 and all threads"] = bool(
        all(np.array_equal(r, rho_by_threads[threads]) for r in rho_by_threads.values()))
    note, rho_pyn = _pynbody(x, m, box, nn, repeat)
    summary["pynbody"] = note
    if rho_pyn is not None:
        key = f"anchor: pynbody SPH density, {nn} neighbours (best of {repeat})"
        stages[key], rho = rho_pyn
        summary["SPH density / pynbody"] = round(ours / stages[key], 3)
        summary["max |rho_gather / rho_pynbody - 1|"] = float(np.max(np.abs(rho_gather / rho - 1.0)))
    return {"stages": stages, "summary": summary}


def _best(repeat, fn, *args):
    """(least wall time of ``repeat`` calls, the last result)."""
    best = np.inf
    for _ in range(max(1, int(repeat))):
        t0 = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best, out


def _pynbody(x, m, box, nn, repeat):
    """(note, None or ((seconds, rho))): pynbody's ``rho`` of a fresh snapshot, its threads as configured."""
    try:
        import pynbody
    except ImportError:
        return "not importable: anchor skipped", None
    if x.shape[1] != 3 or not np.all(box == box[0]):
        return f"pynbody {pynbody.__version__}: needs a cubic 3D box, anchor skipped", None
    sph_config = pynbody.config["sph"]
    saved = sph_config["smooth-particles"]
    sph_config["smooth-particles"] = nn

    def density():
        snap = pynbody.new(dm=len(x))
        snap["pos"] = x
        snap["mass"] = m
        snap.properties["boxsize"] = float(box[0])
        return np.asarray(snap["rho"], dtype=np.float64)

    try:
        result = _best(repeat, density)
    finally:
        sph_config["smooth-particles"] = saved
    return f"pynbody {pynbody.__version__}, {pynbody.config['number_of_threads']} threads", result
