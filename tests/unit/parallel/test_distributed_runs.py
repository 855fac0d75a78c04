"""Runs on two MPI ranks against the serial run (docs/parallel.md §8): ``mpiexec -n 2 dtfehydro run`` gives the
serial final positions, velocities, energies and statistics bitwise, for the DTFE, SPH and VPH schemes (and
DTFE's flip remap, thermal conduction, 1D SPH); a
checkpoint written on 2 ranks and one written on 1 rank are the same particles and continue to the same
result on the other rank count; a rank killed mid-run stops the run (no hang) and leaves a valid checkpoint;
a checkpoint of another code version is refused. Time-outs make a hang fail."""
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import dtfehydro
from dtfehydro.ics.glass import glass_positions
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


def _assert_same_run(one, two):
    """Final particles, statistics, and dt and simplex (or pair) counts step by step, of a 1- and a 2-rank run."""
    _assert_same(one / "snapshot_0001.hdf5", two / "snapshot_0001.0.hdf5")
    assert (one / "statistics.txt").read_text() == (two / "statistics.txt").read_text()
    steps = [[line.split()[:4] for line in (d / "timesteps.txt").read_text().splitlines()] for d in (one, two)]
    assert steps[0] == steps[1] and len(steps[0]) > 3


def test_dtfe_on_two_ranks_is_the_serial_run_and_restarts_on_the_other_rank_count(tmp_path):
    """1 and 2 ranks to t = 0.02 with a checkpoint past t = 0.01: the runs are bitwise equal, so are the two
    mid-run checkpoints; the 1-rank checkpoint continued on 2 ranks and the 2-rank one on 1 rank both end bitwise on the
    uninterrupted run; a checkpoint file of another code version is refused (exit 2, one line)."""
    mid = ["-P", "Restarts:delta_time:0.01", "-P", "Restarts:keep:5"]
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "one"] + mid, 1)
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "two"] + mid, 2)
    _assert_same_run(tmp_path / "one", tmp_path / "two")
    (_, one), (_, two) = (ckpt.checkpoint_files(tmp_path / d / "restart") for d in ("one", "two"))  # mid-run, final
    assert two.endswith(".0.hdf5") and os.path.exists(two.replace(".0.hdf5", ".1.hdf5"))
    (s1, i1), (s2, i2) = ckpt.read_checkpoint(one), ckpt.read_checkpoint(two)
    for name in ("ids", "positions", "velocities", "internal_energy"):
        assert np.array_equal(getattr(s1, name), getattr(s2, name))
    assert {k: i1[k] for k in ("step", "time", "dt_previous")} == {k: i2[k] for k in ("step", "time", "dt_previous")}
    _run(tmp_path, ["restart", one, "--until", "0.02", "--output-dir", "one_on_two"], 2)
    _run(tmp_path, ["restart", two, "--until", "0.02", "--output-dir", "two_on_one"], 1)
    _assert_same(tmp_path / "one_on_two" / "snapshot_0001.0.hdf5", tmp_path / "two_on_one" / "snapshot_0001.hdf5")
    _assert_same(tmp_path / "one" / "snapshot_0001.hdf5", tmp_path / "two_on_one" / "snapshot_0001.hdf5")

    with h5py.File(two.replace(".0.hdf5", ".1.hdf5"), "r+") as f:
        f["Checkpoint"].attrs["code_version"] = "0.0.1"
    res = subprocess.run(CLI + ["restart", two, "--until", "0.02"], capture_output=True, text=True, timeout=TIMEOUT,
                         env=ENV, cwd=tmp_path)
    assert res.returncode == 2
    errors = [line for line in res.stderr.splitlines() if line.startswith("dtfehydro: error: ")]
    assert len(errors) == 1 and "written by dtfehydro 0.0.1, this is" in errors[0], res.stderr


#: The pressure-keeping remap at flips, alone: a flow (u uniform, so the DTFE pressures differ) that flips.
REMAP = ["-P", "Hydro:flip_remap:1.0", "-P", "Hydro:flip_relaxation:0", "-P",
         "InitialConditions:parameters:thermal:specific_energy"]


@pytest.mark.parametrize("scheme,options", [("sph", []), ("vph", []), ("dtfe", REMAP)])
def test_the_other_schemes_and_options_on_two_ranks_are_the_serial_run(tmp_path, scheme, options):
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "one"] + options, 1, scheme)
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "two"] + options, 2, scheme)
    _assert_same_run(tmp_path / "one", tmp_path / "two")


#: The runs' config as a line: 300 random points, uniform u (so they move).
LINE = ["-P", "InitialConditions:parameters:dim:1", "-P", "InitialConditions:parameters:n:300",
        "-P", "InitialConditions:parameters:thermal:specific_energy"]


@pytest.mark.parametrize("scheme", ["sph", "dtfe", "vph"])
def test_in_one_dimension_every_scheme_on_two_ranks_is_the_serial_run(tmp_path, scheme):
    """300 random points in a periodic line, on 1 and 2 ranks, bitwise the same run. With seed 3 the segment
    across the box's end has its midpoint beyond the box, so the distributed set must keep the serial 1D
    translate (the left end in the box), not the circumcentre's."""
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "one"] + LINE, 1, scheme)
    _run(tmp_path, ["run", "CONFIG", "--output-dir", "two"] + LINE, 2, scheme)
    _assert_same_run(tmp_path / "one", tmp_path / "two")


def test_open_boundaries_on_two_ranks_say_why_not(tmp_path):
    """Initial conditions without a box run serially (SPH) but stop on 2 ranks with one line and exit code 2."""
    from dtfehydro.io.snapshot import Snapshot, write_snapshot
    write_snapshot(tmp_path / "open.hdf5", Snapshot.from_arrays(np.random.default_rng(1).random((500, 3)), 1.0 / 500,
                                                                internal_energy=np.ones(500), box=None))
    config = tmp_path / "open.yaml"
    config.write_text("MetaData:\n  run_name: open\nTimeIntegration:\n  time_end: 0.01\nHydro:\n  scheme: sph\n"
                      "InitialConditions:\n  file_name: open.hdf5\nSnapshots:\n  delta_time: 1.0\n")
    _run(tmp_path, ["run", str(config), "--output-dir", "one"], 1)
    res = subprocess.run([MPIEXEC, "-n", "2"] + CLI + ["run", str(config), "--output-dir", "two"],
                         capture_output=True, text=True, timeout=TIMEOUT, env=ENV, cwd=tmp_path)
    assert res.returncode == 2
    assert res.stderr.splitlines() == ["dtfehydro: error: a run on more than one rank needs a periodic box, and "
                                       "these initial conditions have none (run it on one rank)"], res.stderr


ISM = ["-P", "InitialConditions:parameters:glass_n:1500", "-P", "InitialConditions:parameters:glass_tiles:1",
       "-P", "TimeIntegration:time_end:1 Myr",
       "-P", "Snapshots:delta_time:1 Myr", "-P", "Statistics:delta_time:0.25 Myr", "-P", "Restarts:delta_time:10 Myr",
       "-P", "Conduction:kappa_floor:4e10"]


@pytest.fixture(scope="module")
def ism_glass(tmp_path_factory):
    """A 1500-particle glass file, relaxed once for every run of the module."""
    path = str(tmp_path_factory.mktemp("glass") / "glass_3d_1500.hdf5")
    glass_positions(1500, 3, 0, path)
    return path


@pytest.mark.parametrize("scheme", ["sph", "dtfe"])
def test_the_case_study_with_conduction_on_two_ranks_is_the_serial_run(tmp_path, scheme, ism_glass):
    """configs/ism_two_phase.yaml (DM72 cooling, photoelectric heating, thermal conduction), 1500 particles to
    1 Myr: 2 ranks give the serial run bitwise. The conductivity floor 4e10 makes three conduction sub-steps per
    half step (with the config's 2.5e9 there is one), so the refresh of the halo energies between sub-steps is
    tested: without it the 2-rank DTFE temperatures differ by up to 9 K after 2 Myr."""
    config = str(pathlib.Path(__file__).resolve().parents[3] / "configs" / "ism_two_phase.yaml")
    args = ["run", config, "-P", f"Hydro:scheme:{scheme}",
            "-P", f"InitialConditions:parameters:glass_file:{ism_glass}"] + ISM
    _run(tmp_path, args + ["--output-dir", "one"], 1)
    _run(tmp_path, args + ["--output-dir", "two"], 2)
    _assert_same_run(tmp_path / "one", tmp_path / "two")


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


MEASURED_COST = """
import sys
import numpy as np
from dtfehydro.bench.flows import random_flow
from dtfehydro.distributed.integrator import DistributedIntegrator
from dtfehydro.integrator import State
from dtfehydro.parallel.comm import world
from dtfehydro.schemes import SCHEMES
comm = world()
flow, half = random_flow(4000, 3, seed=1), slice(2000 * comm.rank, 2000 * (comm.rank + 1))
state = State(flow.x[half], flow.v[half], flow.m[half], flow.u[half], flow.ids[half], flow.box)
integ = DistributedIntegrator(SCHEMES["sph"](5.0 / 3.0), comm, cost=sys.argv[1])
integ.step(state, integ.timestep(state))
first = len(state.ids)
integ._busy = 3.0 if comm.rank == 1 else 1.0  # rank 1 took three times as long per particle
integ._local = None                            # so the next step migrates
integ.step(state, integ.timestep(state))
counts = comm.allgather((first, len(state.ids)))
if comm.rank == 0:
    print(*(n for pair in counts for n in pair))
"""


@pytest.mark.parametrize("cost", ["measured", "particles"])
def test_a_migration_cuts_by_the_measured_cost(tmp_path, cost):
    """With measured costs, the particles of a rank whose steps took three times as long per particle cost three
    times as much at the next migration: the new cut gives rank 0 its 2000 and a third of rank 1's (equal
    cost: 2000 + 3 k = 3 (2000 - k)); by particle number both keep 2000."""
    script = tmp_path / "cost.py"
    script.write_text(MEASURED_COST)
    res = subprocess.run([MPIEXEC, "-n", "2", sys.executable, str(script), cost], capture_output=True, text=True,
                         timeout=TIMEOUT, env=ENV, cwd=tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    first0, then0, first1, then1 = map(int, res.stdout.split())
    assert first0 == first1 == 2000
    expect = {"measured": (2667, 1333), "particles": (2000, 2000)}[cost]
    assert abs(then0 - expect[0]) <= 3 and abs(then1 - expect[1]) <= 3, res.stdout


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
