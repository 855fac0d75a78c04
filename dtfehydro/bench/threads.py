"""Parallel efficiency of the periodic Delaunay build and of the DTFE density pipeline (``dtfehydro bench threads``):
the same points on one numba thread and on several, the two alternating, so that a drift of the machine's speed
hits both alike; medians over the repeats."""
import time

import numba
import numpy as np

from ..estimators.dtfe import dtfe_density
from ..mesh.tessellation import delaunay
from ..morton import morton_order
from ..threads import numba_threads


def _sig(seconds):
    """A time to 5 significant digits, so that ratios of the printed times agree with the printed ratios to 1e-4
    even at a few milliseconds."""
    return float(f"{seconds:.5g}")


def bench_threads(n, dim, repeat=5, seed=0, threads=None):
    """Seconds of the Bowyer-Watson triangulation (points in Morton order, as ``dtfe_density`` numbers them) and
    of the whole ``dtfe_density`` at n random periodic points, on 1 and on ``threads`` numba threads (default:
    all that numba has), alternating, ``repeat`` times; medians, speed-up and parallel efficiency
    (speed-up / threads) per stage, and the efficiency of each adjacent pair of runs."""
    threads = numba.config.NUMBA_NUM_THREADS if threads is None else int(threads)
    if threads < 2:
        raise ValueError(f"bench threads needs at least 2 numba threads, this process has {threads} "
                         "(set NUMBA_NUM_THREADS)")
    rng = np.random.default_rng(seed)
    box = np.ones(dim)
    x = rng.random((n, dim))
    m = np.full(n, 1.0 / n)
    xs = x[morton_order(x)]
    stages = {"triangulation, bowyer-watson": lambda: delaunay(xs, box, backend="bowyer-watson"),
              "DTFE density pipeline, dtfe_density": lambda: dtfe_density(x, m, box)}
    counts = (1, threads)
    seconds = {name: {k: [] for k in counts} for name in stages}
    for name, run in stages.items():
        run()  # compiled and warm before the timings
        for _ in range(repeat):
            for k in counts:
                with numba_threads(k):
                    t0 = time.perf_counter()
                    run()
                    seconds[name][k].append(time.perf_counter() - t0)
    rows = []
    for name, t in seconds.items():
        one, many = float(np.median(t[1])), float(np.median(t[threads]))
        rows.append({"stage": name, "1 thread [s]": [_sig(v) for v in t[1]],
                     f"{threads} threads [s]": [_sig(v) for v in t[threads]],
                     "median, 1 thread [s]": _sig(one), f"median, {threads} threads [s]": _sig(many),
                     "speed-up": round(one / many, 3), "efficiency": round(one / (threads * many), 3),
                     "efficiency of each pair": [round(a / (threads * b), 3) for a, b in zip(t[1], t[threads])]})
    return {"n": n, "dim": dim, "threads": threads, "repeat": repeat, "rows": rows}
