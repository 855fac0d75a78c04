"""The numba thread count of a run: one thread per PARTICLES_PER_THREAD particles at most, restored afterwards."""
import numba
import pytest
import yaml

from dtfehydro.config import load_config
from dtfehydro.simulation.driver import Simulation
from dtfehydro.threads import PARTICLES_PER_THREAD, numba_threads, run_threads


def test_threads_follow_the_particle_number():
    assert run_threads(1600, 2) == 1
    assert run_threads(0, 2) == 1
    assert run_threads(2 * PARTICLES_PER_THREAD - 1, 4) == 1
    assert run_threads(2 * PARTICLES_PER_THREAD, 4) == 2
    assert run_threads(100 * PARTICLES_PER_THREAD, 4) == 4
    assert run_threads(100 * PARTICLES_PER_THREAD, 1) == 1


def _run(tmp_path, name):
    cfg = {"MetaData": {"run_name": name}, "TimeIntegration": {"time_end": 0.02},
           "Hydro": {"scheme": "dtfe", "adiabatic_index": 1.4},
           "InitialConditions": {"generator": "sod_1d", "parameters": {"n": 200}},
           "Snapshots": {"delta_time": 0.02}}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    sim = Simulation(load_config(str(path)), output_dir=str(tmp_path / name), progress=False)
    sim.run()


def test_a_small_run_uses_one_thread_and_restores_the_count(tmp_path):
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread on this machine")
    with numba_threads(2):
        _run(tmp_path, "small")
        assert numba.get_num_threads() == 2
    assert "numba threads: 1 of 2" in (tmp_path / "small" / "run.log").read_text()
