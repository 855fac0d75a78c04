"""The numba thread count: a block run on a given number of threads, and how many threads a run uses."""
from contextlib import contextmanager

import numba

#: Particles per numba thread: a run of n particles uses at most max(1, n // PARTICLES_PER_THREAD) threads. Small
#: parallel regions do not pay, and while another process also uses a core each region waits for the thread
#: scheduled there. configs/sod_1d.yaml (1,600 particles): 5.5-6.7 s on 1 thread and 5.3-8.0 s on 2 on an idle
#: 2-core machine, but 700 s on 2 threads and 4.6 s on 1 with the other core busy; the bits are the same.
PARTICLES_PER_THREAD = 10_000


def run_threads(n, available):
    """The numba threads a run of n particles (on this process) uses, of the ``available`` ones."""
    return max(1, min(int(available), int(n) // PARTICLES_PER_THREAD))


@contextmanager
def numba_threads(k):
    """Run the block on k numba threads; the count the process had is restored after it (and yielded)."""
    before = numba.get_num_threads()
    numba.set_num_threads(k)
    try:
        yield before
    finally:
        numba.set_num_threads(before)
