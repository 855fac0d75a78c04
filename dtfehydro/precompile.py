"""Compile every numba kernel ahead of a run, on several cores at once (``dtfehydro compile``).

A fresh install has an empty numba cache, so the first run of each code path compiles its kernels one after the
other on one core (about 4 minutes in all, on this project's 2-core reference machine). :func:`compile_kernels` instead runs small workloads that call the
kernels with the argument types of real runs, in chains of workloads, one process per chain; numba's on-disk
cache (``cache=True``) then serves every later process. The results of the
workloads are discarded: compiling is all they are for.
"""
import hashlib
import os
import pathlib
import platform
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from multiprocessing import get_context

import numba
import numpy as np

from .analysis.structures import find_structures
from .bench.flows import random_flow
from .bench.kinetic import compile_kinetic
from .cooling.conduction import ThermalConduction
from .cooling.equilibrium import equilibrium_summary
from .cooling.factory import COOLING_PARAMETERS, make_thermal
from .cooling.rates import cooling_rate, pe_efficiency
from .estimators.assignment import assign_grid, sph_grid
from .estimators.dtfe import dtfe_density, dtfe_field
from .estimators.grids import dtfe_grid
from .estimators.sph import sph_density, sph_gather_density
from .integrator import Integrator
from .parallel import check
from .parallel.comm import SerialComm
from .schemes import SCHEMES
from .units import GAMMA_ATOMIC, UnitSystem

_N = {1: 64, 2: 300, 3: 600}  # particles per workload: enough for flips, ghosts and neighbour cells


#: Hydro options that switch on kernels of their own (the default noise control, the paper's scheme, the rest).
_DTFE_OPTIONS = ({},
                 {"flip_relaxation": 0.0, "conduction": 0.0, "residual_viscosity": 0.0, "balsara_switch": False},
                 {"viscosity_switch": True, "regularisation": 0.1, "flip_remap": 1.0})


def _scheme(name, **options):
    return SCHEMES[name](GAMMA_ATOMIC, **options)


def _steps(scheme, dim, nsteps=3, conduction=None):
    """A few KDK steps of a scheme on a random periodic flow (every kernel of a step, flips included)."""
    state = random_flow(_N[dim], dim, seed=dim)
    integ = Integrator(scheme, conduction=conduction)
    for _ in range(nsteps):
        integ.step(state, integ.timestep(state))


def _flows():
    return [random_flow(_N[dim], dim, seed=10 + dim) for dim in (1, 2, 3)]


def _dtfe_densities():
    """Tessellations (open and periodic) and DTFE densities."""
    for state in _flows():
        dtfe_density(state.x, state.m, None)
        dtfe_density(state.x, state.m, state.box)


def _dtfe_fields():
    """The Eq. 5 field at points and fields on grids (point location in the tessellation)."""
    for state in _flows():
        x, m, box = state.x, state.m, state.box
        dtfe_field(x, m, x[:5] * 0.99, box)
        if state.x.shape[1] > 1:
            dtfe_grid(x, m, box, 8, velocities=state.v,
                      fields=("density", "velocity", "divergence", "vorticity", "shear"))
            dtfe_grid(x, m, box, 8, average=True, samples=2)


def _sph_and_cooling():
    """SPH densities and steps in 1-3D, mass assignment on grids, the cooling models and their equilibria."""
    for state in _flows():
        x, m, box = state.x, state.m, state.box
        sph_density(x, m, box)
        sph_gather_density(x, m, box)
        if state.x.shape[1] > 1:
            for method in ("ngp", "cic", "tsc"):
                assign_grid(x, m, box, 8, scheme=method, velocities=state.v, fields=("density", "velocity"))
            sph_grid(x, m, box, 8, velocities=state.v, fields=("density", "velocity"))
        _steps(_scheme("sph"), state.x.shape[1])
        _steps(_scheme("sph", balsara_switch=True, viscosity_switch=True), state.x.shape[1])
    units = UnitSystem()
    cooling = {k: key.default for k, key in COOLING_PARAMETERS.items()}
    for model in ("dm72", "ki02"):
        make_thermal({**cooling, "model": model}, 5.0 / 3.0, units)(np.full(8, 1e-3), np.full(8, 1e-2), 1e-3)
        equilibrium_summary(model)
        cooling_rate(np.full(4, 0.3), np.full(4, 1e3), model)
    pe_efficiency(np.full(4, 1e3), np.full(4, 1e3))


def _dtfe_and_vph_steps():
    """DTFE steps with every option (rebuilding the tessellation), VPH steps, thermal conduction, structures."""
    for dim in (1, 2, 3):
        for options in _DTFE_OPTIONS:
            _steps(_scheme("dtfe", retriangulation="rebuild", **options), dim)
        _steps(_scheme("vph", retriangulation="rebuild"), dim)
    for dim in (2, 3):
        _steps(_scheme("vph", retriangulation="rebuild", viscosity_switch=False, conduction=0.0,
                       regularisation=0.1), dim)
    conduction = ThermalConduction(2.5e3, 1e9, 5.0 / 3.0, 1.27, UnitSystem())
    for state in _flows():
        for scheme in (_scheme("dtfe", retriangulation="rebuild"), _scheme("sph")):  # the kinetic kernels: _kinetic
            _steps(scheme, state.x.shape[1], nsteps=1, conduction=conduction)
        if state.x.shape[1] > 1:
            rho = dtfe_density(state.x, state.m, state.box)
            find_structures(state.x, state.m, rho / rho.mean(), state.box, threshold=1.5)


def _kinetic():
    """The kinetic updates of the periodic tessellation (the same kernels in 2D and 3D)."""
    compile_kinetic()


def _distributed():
    """The kernels of the distributed decomposition, halos and reductions (on one rank)."""
    with tempfile.TemporaryDirectory() as out:
        check.run(600, out, SerialComm())


#: Chains of workloads: each chain runs in a process of its own (of :func:`compile_kernels`, or a test worker:
#: tests/conftest.py), its workloads one after the other, the chains at the same time. A workload loads from
#: numba's cache what an earlier one of either chain compiled, so the heavy shared kernels (the triangulation, the
#: SPH neighbours) come first. The first chain is the longest path: the kinetic kernels call the triangulation's.
#: From an empty cache on the reference machine one process takes 239 s (126 s for the first chain, then 112 s for
#: what the second adds), the two side by side 120-165 s. Holding the second chain's tessellation workloads back
#: until the first chain has compiled the triangulation, so that no kernel is compiled twice, was no faster
#: (124 s against 120 s). numba compiles a kernel once per signature, and a call from compiled code with a constant
#: argument (``f(q, 0, 1, 2, 3)``, or a counter that starts at the literal 0) has a signature of its own
#: (Literal[int]), as has an int32 id where other callers pass int64: keep one signature per kernel (the exact
#: predicates of bowyer_watson cast their ids; the first chain compiled orient() six times, 9 s in all).
CHAINS = ((_dtfe_densities, _kinetic), (_sph_and_cooling, _dtfe_fields, _dtfe_and_vph_steps, _distributed))


_PACKAGE = pathlib.Path(__file__).resolve().parent


def _stamp_path(chain):
    """Where the compilation of ``CHAINS[chain]`` on the current sources is recorded: numba's cache directory of
    the package, a file per chain (the chains may run in different processes)."""
    root = pathlib.Path(os.environ.get("NUMBA_CACHE_DIR") or _PACKAGE / "__pycache__")
    return root / f"dtfehydro-compiled-{chain}.txt"


def _source_hash():
    """SHA-256 of the package's sources, numba, numpy and Python versions (what the cached kernels depend on)."""
    h = hashlib.sha256(f"{numba.__version__} {np.__version__} {platform.python_version()}".encode())
    for path in sorted(_PACKAGE.rglob("*.py")):
        h.update(str(path.relative_to(_PACKAGE)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _cache_files():
    """numba's cache files (.nbi, .nbc) of the package's kernels: in its __pycache__ directories, or under
    NUMBA_CACHE_DIR in the directories numba names after the package's source directories (name_hash)."""
    root = os.environ.get("NUMBA_CACHE_DIR")
    if not root:
        return [*_PACKAGE.rglob("__pycache__/*.nbi"), *_PACKAGE.rglob("__pycache__/*.nbc")]
    names = {_PACKAGE.name} | {p.parent.name for p in _PACKAGE.rglob("*.py")}
    return [f for pattern in ("*/*.nbi", "*/*.nbc") for f in pathlib.Path(root).glob(pattern)
            if f.parent.name.rsplit("_", 1)[0] in names]


def chain_is_current(chain, source_hash=None):
    """True when ``CHAINS[chain]`` was compiled to the end on the current sources (``source_hash``: their
    :func:`_source_hash`, if the caller has it)."""
    try:
        return _stamp_path(chain).read_text().strip() == (source_hash or _source_hash())
    except OSError:
        return False


def cache_is_current():
    """True when every chain was compiled to the end on the current sources (nothing left to compile)."""
    source_hash = _source_hash()
    return all(chain_is_current(k, source_hash) for k in range(len(CHAINS)))


def clear_stale_kernels():
    """Unless every chain is current, delete the package's cached kernels and the chains' records: numba checks
    only a kernel's own file, so after a change anywhere in the package a kernel that inlines a function of
    another file would keep the old code."""
    if cache_is_current():
        return
    for path in [*_cache_files(), *(_stamp_path(k) for k in range(len(CHAINS)))]:
        try:
            path.unlink(missing_ok=True)
        except OSError:  # a read-only install
            pass


def compile_chain(chain):
    """Run the workloads of ``CHAINS[chain]`` in this process and record the chain as compiled; returns
    ``[(workload, seconds), ...]``. Call :func:`clear_stale_kernels` once before the first chain."""
    done = []
    for workload in CHAINS[chain]:
        t0 = time.perf_counter()
        workload()
        done.append((workload.__name__.strip("_"), time.perf_counter() - t0))
    try:
        _stamp_path(chain).parent.mkdir(parents=True, exist_ok=True)
        _stamp_path(chain).write_text(_source_hash() + "\n")
    except OSError:  # a read-only install: the kernels are cached (or not) where numba could write them
        pass
    return done


def compile_kernels(jobs=None, progress=None):
    """Compile the kernels of the :data:`CHAINS` of workloads into numba's cache, ``jobs`` processes at a time
    (``jobs=1``: in this process).

    Parameters
    ----------
    jobs : int, optional
        Worker processes (default: the number of CPUs, at most the number of chains).
    progress : callable, optional
        Called as ``progress(workload, seconds)`` when a chain is done, for each of its workloads.

    Returns
    -------
    dict
        Seconds per workload.
    """
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(CHAINS)))
    clear_stale_kernels()
    done = {}
    with ProcessPoolExecutor(jobs, mp_context=get_context("spawn")) if jobs > 1 else nullcontext() as pool:
        for chain in (pool.map if pool else map)(compile_chain, range(len(CHAINS))):
            for name, seconds in chain:
                done[name] = seconds
                if progress is not None:
                    progress(name, seconds)
    return done


if __name__ == "__main__":  # pragma: no cover - python -m dtfehydro.precompile
    t0 = time.perf_counter()
    compile_kernels(progress=lambda n, s: print(f"{n}: {s:.1f} s", flush=True))
    print(f"total {time.perf_counter() - t0:.1f} s")
