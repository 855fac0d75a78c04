"""Shared test helpers, and the session set-up: the tests spread over the cores (pytest-xdist, ``-n auto`` in
pyproject.toml) with one numba thread per worker, every numba kernel compiled into numba's cache first.

With several workers each compiles its share of the chains of :mod:`dtfehydro.precompile` before its first test
(the controller only clears a stale cache), so a worker whose chain ends first starts on the tests while the other
still compiles; xdist's work stealing then evens out the rest. Without workers the controller compiles them all,
on every core, before the tests."""
import numba
import numpy as np
import pytest

from dtfehydro import precompile
from dtfehydro.integrator import Integrator, State, conserved


_COMPILED = pytest.StashKey[list]()  # (worker, [(workload, seconds), ...]) of the workers that compiled


def _workers(config):
    """The number of xdist workers of this session (0 without xdist)."""
    if config.getoption("dist", "no") == "no":
        return 0
    return config.getoption("numprocesses", None) or 0


def pytest_configure(config):
    if hasattr(config, "workerinput"):  # an xdist worker: the workers share the cores
        numba.set_num_threads(1)
    elif _workers(config) > 1:  # the controlling process, before any worker starts
        precompile.clear_stale_kernels()
    elif not precompile.cache_is_current():
        precompile.compile_kernels()


#: Test files that move particles in 2D or 3D with the kinetic re-triangulation, whose kernels are the longest
#: chain to compile (precompile.CHAINS[0]); the tests of the other files can run while a worker compiles it.
_KINETIC = ("physics/test_conduction", "physics/test_dtfe_runs", "physics/test_ism", "physics/test_multid_runs",
            "regression/test_restart", "unit/bench/test_bench.py", "unit/distributed/", "unit/ics/test_particle_order",
            "unit/mesh/test_bowyer_watson", "unit/mesh/test_kinetic", "unit/mesh/test_tessellation",
            "unit/parallel/test_distributed_runs", "unit/parallel/test_parallel_serial", "unit/schemes/",
            "unit/test_integrator_cache")


def pytest_collection_modifyitems(config, items):
    """On the workers: the tests that need no kinetic kernels first in each half of the collection (xdist's work
    stealing starts each of two workers on a half), so that the worker whose chain is done first runs them while
    the other compiles the kinetic kernels, instead of compiling those too."""
    if not hasattr(config, "workerinput") or config.workerinput["workercount"] < 2:
        return
    kinetic = [any(path in item.nodeid for path in _KINETIC) for item in items]
    light = [item for item, k in zip(items, kinetic) if not k]
    heavy = [item for item, k in zip(items, kinetic) if k]
    first_light, first_heavy = len(light) // 2, len(items) // 2 - len(light) // 2
    items[:] = light[:first_light] + heavy[:first_heavy] + light[first_light:] + heavy[first_heavy:]


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels(request):
    """On worker k of n: compile the chains k, k + n, ... that are not current (before the worker's first test)."""
    config = request.config
    if not hasattr(config, "workerinput"):
        return
    first, step = int(config.workerinput["workerid"].lstrip("gw")), int(config.workerinput["workercount"])
    done = [precompile.compile_chain(k) for k in range(first, len(precompile.CHAINS), step)
            if not precompile.chain_is_current(k)]
    config.workeroutput["compiled"] = [item for chain in done for item in chain]


def pytest_testnodedown(node, error):
    compiled = getattr(node, "workeroutput", {}).get("compiled")
    if compiled:
        node.config.stash.setdefault(_COMPILED, []).append((node.gateway.id, compiled))


def pytest_terminal_summary(terminalreporter, config):
    for worker, compiled in config.stash.get(_COMPILED, []):
        total = sum(seconds for _, seconds in compiled)
        parts = ", ".join(f"{name} {seconds:.1f}" for name, seconds in compiled)
        terminalreporter.write_line(f"numba kernels compiled on {worker} before its first test: {total:.1f} s ({parts})")


@pytest.fixture
def shocked_box_run():
    """run(scheme, energy_tol): 20 CFL steps of 2000 random particles in a periodic unit cube with
    random Mach ~0.5 velocities (shocks everywhere), asserting in every step that the total energy is
    conserved to energy_tol and the momentum to round-off; returns the conserved quantities at the start
    and at the end."""
    def run(scheme, energy_tol):
        rng = np.random.default_rng(8)
        n, d = 2000, 3
        st = State(rng.random((n, d)), 0.5 * rng.standard_normal((n, d)), np.full(n, 1.0 / n),
                   rng.uniform(0.5, 2.0, n), np.arange(n, dtype=np.uint64), np.ones(d))
        integ = Integrator(scheme, cfl=0.3)
        c0 = conserved(st)
        for _ in range(20):
            integ.step(st, integ.timestep(st))
            c = conserved(st)
            assert abs(c["total"] / c0["total"] - 1.0) < energy_tol
            assert np.abs(c["momentum"] - c0["momentum"]).max() < 1e-14 * np.sqrt(2 * c0["kinetic"] * c0["mass"])
        return c0, c
    return run
