"""The distributed step on one rank (``SerialComm``: no MPI needed) is the serial run, bitwise, for both schemes:
held sets, halo refreshes, the moved geometry and the serial-order sums go through the same code as on R ranks."""
import numpy as np
import pytest

from dtfehydro.config import load_config
from dtfehydro.parallel.comm import SerialComm
from dtfehydro.simulation.distributed import DistributedSimulation
from dtfehydro.simulation.driver import Simulation

CONFIG = """MetaData:
  run_name: one_rank
TimeIntegration:
  time_end: 0.012
  dt_max: 0.004
InitialConditions:
  generator: uniform
  parameters:
    dim: 3
    n: 1500
    seed: 5
Snapshots:
  time_first: 0.0
  delta_time: 1.0
Restarts:
  enable: false
"""


@pytest.mark.parametrize("scheme", ["dtfe", "sph"])
def test_one_rank_of_the_distributed_run_is_the_serial_run(tmp_path, scheme):
    (tmp_path / "c.yaml").write_text(CONFIG)
    cfg = load_config(str(tmp_path / "c.yaml"), [f"Hydro:scheme:{scheme}"])
    serial = Simulation(cfg, output_dir=str(tmp_path / "serial"), progress=False)
    serial.run()
    one = DistributedSimulation(cfg, output_dir=str(tmp_path / "one"), progress=False, comm=SerialComm())
    one.run()
    order = np.argsort(one.state.ids)
    assert one.state.step == serial.state.step >= 3
    for name in ("x", "v", "u"):
        assert np.array_equal(getattr(one.state, name)[order], getattr(serial.state, name))
    assert (tmp_path / "one" / "statistics.txt").read_text() == (tmp_path / "serial" / "statistics.txt").read_text()
