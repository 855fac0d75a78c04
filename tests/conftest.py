"""Shared test helpers, and the session set-up: numba kernels compiled first on every core, then the tests spread
over the cores (pytest-xdist, ``-n auto`` in pyproject.toml) with one numba thread per worker."""
import numba
import numpy as np
import pytest

from dtfehydro.integrator import Integrator, State, conserved
from dtfehydro.precompile import cache_is_current, compile_kernels


def pytest_configure(config):
    if hasattr(config, "workerinput"):  # an xdist worker: the workers share the cores
        numba.set_num_threads(1)
    elif not cache_is_current():  # the controlling process, before any worker starts
        compile_kernels()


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
