"""Runs on two MPI ranks against the serial run (docs/parallel.md §8): ``mpiexec -n 2 dtfehydro run`` gives the
serial final positions, velocities, energies and statistics bitwise, for the DTFE and SPH schemes; a
checkpoint written on 2 ranks and one written on 1 rank are the same particles and continue to the same
result on the other rank count; a rank killed mid-run stops the run (no hang) and leaves a valid checkpoint;
a checkpoint of another code version is refused. Time-outs make a hang fail."""
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import dtfehydro
from dtfehydro.io import checkpoint as ckpt
from dtfehydro.io.snapshot import read_snapshot

pytest.importorskip("mpi4py", reason="mpi4py is not installed (pip install 'dtfehydro[mpi]')")
MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
pytestmark = pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec (pip install mpich)")
TIMEOUT = 300  # s; a run here takes 2-3 s with warm numba caches
CLI = [sys.executable, "-m", "dtfehydro.cli"]
#: The runs start in their own directories, so they are pointed at the package under test (and its numba cache),
#: not at another installed copy; one numba thread per rank, two ranks on two cores.
ENV = dict(os.environ, NUMBA_NUM_THREADS="1",
           PYTHONPATH=os.pathsep.join(filter(None, [os.path.dirname(os.path.dirname(dtfehydro.__file__)),
                                                    os.environ.get("PYTHONPATH")])))
CONFIG = """MetaData:
  run_name: ranks
TimeIntegration:
  time_end: 0.02
  dt_max: 0.004
Hydro:
  scheme: {scheme}
InitialConditions:
  generator: uniform
  parameters:
    dim: 3
    n: 3000
    seed: 3
Snapshots:
  time_first: 0.0
  delta_time: 1.0
"""


def _run(tmp_path, args, ranks=1, scheme="dtfe", timeout=TIMEOUT):
    config = tmp_path / f"{scheme}.yaml"
    config.write_text(CONFIG.format(scheme=scheme))
    cmd = ([MPIEXEC, "-n", str(ranks)] if ranks > 1 else []) + CLI + [a.replace("CONFIG", str(config)) for a in args]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=ENV, cwd=tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    return res


def _particles(path):
    s = read_snapshot(path)
    order = np.argsort(s.ids)
    return s.ids[order], s.positions[order], s.velocities[order], s.internal_energy[order]


def _assert_same(a, b):
    for x, y in zip(_particles(a), _particles(b)):
        assert np.array_equal(x, y)


@pytest.mark.parametrize("scheme", ["dtfe", "sph"])
def test_two_ranks_give_the_serial_run_bitwise(tmp_path, scheme):
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "one"], 1, scheme)
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "two"], 2, scheme)
    _assert_same(tmp_path / "one" / "snapshot_0001.hdf5", tmp_path / "two" / "snapshot_0001.0.hdf5")
    assert (tmp_path / "one" / "statistics.txt").read_text() == (tmp_path / "two" / "statistics.txt").read_text()
    steps = [[line.split()[:4] for line in (tmp_path / d / "timesteps.txt").read_text().splitlines()]
             for d in ("one", "two")]
    assert steps[0] == steps[1] and len(steps[0]) > 3  # dt and the number of simplices or pairs, step by step


def test_checkpoints_restart_on_the_other_rank_count(tmp_path):
    half = ["-P", "TimeIntegration:time_end:0.01"]
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "one"] + half, 1)
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "two"] + half, 2)
    one, = ckpt.checkpoint_files(tmp_path / "one" / "restart")
    two, = ckpt.checkpoint_files(tmp_path / "two" / "restart")
    assert two.endswith(".0.hdf5") and os.path.exists(two.replace(".0.hdf5", ".1.hdf5"))
    (s1, i1), (s2, i2) = ckpt.read_checkpoint(one), ckpt.read_checkpoint(two)
    for name in ("ids", "positions", "velocities", "internal_energy"):
        assert np.array_equal(getattr(s1, name), getattr(s2, name))
    assert {k: i1[k] for k in ("step", "time", "dt_previous")} == {k: i2[k] for k in ("step", "time", "dt_previous")}
    _run(tmp_path, ["restart", one, "--until", "0.02", "--output-dir", "one_on_two"], 2)
    _run(tmp_path, ["restart", two, "--until", "0.02", "--output-dir", "two_on_one"], 1)
    _assert_same(tmp_path / "one_on_two" / "snapshot_0002.0.hdf5", tmp_path / "two_on_one" / "snapshot_0002.hdf5")


def _parent(pid):
    with open(f"/proc/{pid}/stat") as f:
        return int(f.read().rsplit(")", 1)[1].split()[1])


def _rank_pids(mpiexec_pid):
    """Process ids of the ranks started by one mpiexec, by rank (PMI_RANK of their environment)."""
    out = {}
    for name in filter(str.isdigit, os.listdir("/proc")):
        pid = int(name)
        try:
            with open(f"/proc/{pid}/environ", "rb") as f:
                env = dict(e.split(b"=", 1) for e in f.read().split(b"\0") if b"=" in e)
            ancestors = [_parent(pid)]
            while ancestors[-1] > 1 and len(ancestors) < 4:
                ancestors.append(_parent(ancestors[-1]))
        except (OSError, ValueError):
            continue
        if b"PMI_RANK" in env and mpiexec_pid in ancestors:
            out[int(env[b"PMI_RANK"])] = pid
    return out


def test_a_killed_rank_stops_the_run_and_leaves_a_valid_checkpoint(tmp_path):
    config = tmp_path / "dtfe.yaml"
    config.write_text(CONFIG.format(scheme="dtfe"))
    cmd = [MPIEXEC, "-n", "2"] + CLI + ["run", str(config), "--output-dir", "run", "-P", "TimeIntegration:time_end:1",
                                        "-P", "Restarts:delta_time:0.004"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    restart = tmp_path / "run" / "restart"
    deadline = time.monotonic() + TIMEOUT
    while not (restart.is_dir() and len(ckpt.checkpoint_files(restart)) >= 2):
        assert proc.poll() is None and time.monotonic() < deadline, "the run ended before its second checkpoint"
        time.sleep(0.05)
    os.kill(_rank_pids(proc.pid)[1], signal.SIGKILL)
    out, err = proc.communicate(timeout=60)  # the other rank must not hang
    assert proc.returncode != 0
    assert "BAD TERMINATION" in out + err and "Killed (signal 9)" in out + err, out + err
    path, problems = ckpt.latest_valid(restart)
    snap, info = ckpt.read_checkpoint(path)
    assert len(snap) == 3000 and info["step"] >= 1


def test_a_checkpoint_of_another_code_version_is_refused(tmp_path):
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "two", "-P", "TimeIntegration:time_end:0.004"], 2)
    path, = ckpt.checkpoint_files(tmp_path / "two" / "restart")
    with h5py.File(path.replace(".0.hdf5", ".1.hdf5"), "r+") as f:
        f["Checkpoint"].attrs["code_version"] = "0.0.1"
    res = subprocess.run(CLI + ["restart", path, "--until", "0.01"], capture_output=True, text=True, timeout=TIMEOUT,
                         env=ENV, cwd=tmp_path)
    assert res.returncode == 2
    errors = [line for line in res.stderr.splitlines() if line.startswith("dtfehydro: error: ")]
    assert len(errors) == 1 and "written by dtfehydro 0.0.1, this is" in errors[0], res.stderr
