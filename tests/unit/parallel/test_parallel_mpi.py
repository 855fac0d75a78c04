"""Two MPI ranks against the serial code (``python -m dtfehydro.parallel.check`` under ``mpiexec -n 2``):
the union of the ranks' certified simplices is the serial tessellation (3D and 2D random sets, a 3D
lattice), DTFE and SPH densities bitwise equal, particles and ids conserved by migration, the cost balanced
and rebalanced, an ordered sum rank-count independent, and the multi-file snapshot read back. A hang fails
through the time-out."""
import json
import os
import shutil
import subprocess
import sys

import pytest

pytest.importorskip("mpi4py", reason="mpi4py is not installed (pip install 'dtfehydro[mpi]')")
MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
pytestmark = pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec (pip install mpich)")
TIMEOUT = 600  # s; about 5 s with warm numba caches, a cold cache compiles every kernel first


def _run(args, tmp_path):
    env = dict(os.environ, NUMBA_NUM_THREADS="1")  # two ranks on two cores
    cmd = [MPIEXEC, "-n", "2", sys.executable, "-m", "mpi4py", "-m", "dtfehydro.parallel.check",
           "--out", str(tmp_path)] + args
    return subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, env=env)


def test_two_ranks_equal_the_serial_code(tmp_path):
    res = _run([], tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["ranks"] == 2
    for case in ("random_3d", "random_2d", "lattice_3d"):
        assert summary[case]["imbalance"] < 1.01
        assert summary[case]["rounds"] <= 2
    # a 2-rank slab spans the period along two axes: no image shells there (1.68 held points per own particle;
    # 3.25 with them)
    assert summary["random_3d"]["halo_points_per_particle"] < 2.0
    for case in ("random_3d", "random_2d"):
        assert summary[case]["imbalance_after_move"] > 1.005 > summary[case]["imbalance_rebalanced"] - 0.005
    assert sorted(os.listdir(tmp_path / ".")) == ["snapshot_0000.0.hdf5", "snapshot_0000.1.hdf5", "summary.json"]


def test_more_ranks_than_particles_exits_2(tmp_path):
    res = _run(["--n", "1"], tmp_path)
    assert res.returncode == 2, res.stdout + res.stderr
    assert res.stderr.splitlines()[0] == "dtfehydro: error: 2 ranks for 1 particles: use at most 1 ranks"
