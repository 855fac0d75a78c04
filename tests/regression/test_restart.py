"""Checkpoints and exact restart: a restarted run is the same run, and kills never lose a checkpoint."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from dtfehydro.config import load_config
from dtfehydro.io import checkpoint as ckpt
from dtfehydro.io.snapshot import read_snapshot
from dtfehydro.schemes import SCHEMES
from dtfehydro.schemes.dtfe import VOLUME_OFFSET
from dtfehydro.simulation.driver import Simulation


CFG = {
    "MetaData": {"run_name": "restart_test"},
    "TimeIntegration": {"time_end": 0.04, "CFL_condition": 0.3},
    "Hydro": {"adiabatic_index": 1.4},
    "InitialConditions": {"generator": "sod_1d", "parameters": {"n": 100}},
    "Snapshots": {"delta_time": 0.02},
    "Restarts": {"delta_time": 0.005, "keep": 50},
}


def _config(tmp_path, scheme, **over):
    cfg = yaml.safe_load(yaml.safe_dump(CFG))
    cfg["Hydro"]["scheme"] = scheme
    for section, values in over.items():
        cfg.setdefault(section, {}).update(values)
    path = tmp_path / f"{scheme}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


def _same(a, b):
    sa, sb = read_snapshot(a), read_snapshot(b)
    return (sa.time == sb.time and np.array_equal(sa.positions, sb.positions)
            and np.array_equal(sa.velocities, sb.velocities)
            and np.array_equal(sa.internal_energy, sb.internal_energy) and np.array_equal(sa.density, sb.density))


def _cli(*args, env=None):
    """A run in a process of its own, on one numba thread (the test workers share the cores)."""
    return subprocess.Popen([sys.executable, "-m", "dtfehydro.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(env or os.environ, NUMBA_NUM_THREADS="1"))


def _steps_done(run_dir):
    path = run_dir / "timesteps.txt"
    if not path.exists():
        return 0
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    return int(lines[-1].split()[0]) if lines else 0


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_restart_is_bitwise_identical(tmp_path, scheme):
    """2N steps == N steps + restart + N steps, from a mid-run checkpoint, in every scheme."""
    path = _config(tmp_path, scheme)
    full = Simulation(load_config(path), output_dir=str(tmp_path / "full"), progress=False)
    full.run()
    files = ckpt.checkpoint_files(tmp_path / "full" / "restart")
    assert len(files) >= 4
    middle = files[len(files) // 2]
    sim = Simulation.from_checkpoint(middle, output_dir=str(tmp_path / "again"), progress=False)
    assert 0 < sim.state.step < full.state.step
    sim.run()
    assert sim.state.step == full.state.step
    assert _same(tmp_path / "full" / "snapshot_0002.hdf5", tmp_path / "again" / "snapshot_0002.hdf5")
    stats_full = (tmp_path / "full" / "statistics.txt").read_text().splitlines()
    stats_again = (tmp_path / "again" / "statistics.txt").read_text().splitlines()
    assert stats_again[-1] == stats_full[-1]


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_end_at_snapshot_time_then_continue(tmp_path, scheme):
    """A run that ends at a snapshot time and is continued with restart --until equals one straight run."""
    path = _config(tmp_path, scheme)
    straight = Simulation(load_config(path), output_dir=str(tmp_path / "straight"), progress=False)
    straight.run()
    short = Simulation(load_config(path, ["TimeIntegration:time_end:0.02"]), output_dir=str(tmp_path / "split"),
                       progress=False)
    short.run()
    last = ckpt.checkpoint_files(tmp_path / "split" / "restart")[0]
    cont = Simulation.from_checkpoint(last, until=0.04, progress=False)
    assert cont.dir == str(tmp_path / "split")
    cont.run()
    assert _same(tmp_path / "straight" / "snapshot_0002.hdf5", tmp_path / "split" / "snapshot_0002.hdf5")


def test_corrupt_checkpoint_is_detected_and_skipped(tmp_path):
    path = _config(tmp_path, "dtfe")
    Simulation(load_config(path), output_dir=str(tmp_path / "r"), progress=False).run()
    files = ckpt.checkpoint_files(tmp_path / "r" / "restart")
    with open(files[0], "r+b") as fh:  # flip bytes inside the coordinates
        fh.seek(os.path.getsize(files[0]) // 2)
        fh.write(b"\x13\x37" * 64)
    with pytest.raises(ckpt.CheckpointError):
        ckpt.read_checkpoint(files[0])
    good, problems = ckpt.latest_valid(tmp_path / "r" / "restart")
    assert good == files[1] and len(problems) == 1
    out = subprocess.run([sys.executable, "-m", "dtfehydro.cli", "restart", str(files[0])], capture_output=True,
                         text=True)
    assert out.returncode == 2 and f"newest valid checkpoint is {files[1]}" in out.stderr
    os.truncate(files[1], 1000)
    good, problems = ckpt.latest_valid(tmp_path / "r" / "restart")
    assert good == files[2] and len(problems) == 2


def test_sigkill_always_leaves_a_valid_checkpoint(tmp_path):
    """Kill -9 at random moments, also during checkpoint writes (a test hook slows every write): the
    latest valid checkpoint always restarts to the same final state as an uninterrupted run."""
    path = _config(tmp_path, "dtfe", InitialConditions={"generator": "sod_1d", "parameters": {"n": 400}},
                   Restarts={"delta_time": 0.002, "keep": 3}, TimeIntegration={"time_end": 0.05},
                   Snapshots={"delta_time": 0.025})
    ref = Simulation(load_config(path), output_dir=str(tmp_path / "ref"), progress=False)
    ref.run()
    env = dict(os.environ, DTFEHYDRO_TEST_WRITE_DELAY="0.1")
    rng = np.random.default_rng(1)
    run_dir = tmp_path / "killed"
    for kill in range(2):
        proc = _cli("run", path, "--output-dir", str(run_dir), *(["--restart"] if kill else []), env=env)
        # let the run make progress past its last checkpoint, then kill it at a random moment
        start = _steps_done(run_dir)
        while _steps_done(run_dir) < start + 10 or not list((run_dir / "restart").glob("*.hdf5")):
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.02)
        time.sleep(float(rng.uniform(0.0, 0.2)))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        ckpt.latest_valid(run_dir / "restart")  # raises if no checkpoint is valid
    # a kill that certainly lands inside a checkpoint write: the hook holds the write for 30 s
    before, _ = ckpt.latest_valid(run_dir / "restart")
    for stale in (run_dir / "restart").glob("*.tmp"):  # left by a kill above: wait for this run's own write
        stale.unlink()
    proc = _cli("run", path, "--output-dir", str(run_dir), "--restart",
                env=dict(os.environ, DTFEHYDRO_TEST_WRITE_DELAY="30"))
    while not list((run_dir / "restart").glob("*.tmp")):
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    after, _ = ckpt.latest_valid(run_dir / "restart")
    assert after == before  # the half-written file never replaced a complete checkpoint
    proc = _cli("run", path, "--output-dir", str(run_dir), "--restart")
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert _same(tmp_path / "ref" / "snapshot_0002.hdf5", run_dir / "snapshot_0002.hdf5")


def test_sigterm_writes_checkpoint_and_exits_cleanly(tmp_path):
    path = _config(tmp_path, "dtfe", InitialConditions={"generator": "sod_1d", "parameters": {"n": 2000}},
                   Restarts={"delta_time": 0.0})
    proc = _cli("run", path, "--output-dir", str(tmp_path / "t"))
    while not (tmp_path / "t" / "snapshot_0000.hdf5").exists():
        time.sleep(0.1)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM" in err and "Traceback" not in err
    ck, problems = ckpt.latest_valid(tmp_path / "t" / "restart")
    assert not problems and ckpt.read_checkpoint(ck)[1]["reason"] == "SIGTERM"


def test_time_step_collapse_stops_cleanly_with_checkpoint(tmp_path):
    """dt below dt_min: a clear error naming both, and a checkpoint of the state (never a hang)."""
    from dtfehydro.io import checkpoint as ckpt

    cfg = load_config("configs/sod_1d.yaml", ["InitialConditions:parameters:n:100", "TimeIntegration:dt_min:1e-2",
                                              "TimeIntegration:dt_max:1e-1"])
    sim = Simulation(cfg, output_dir=str(tmp_path / "c"), progress=False)
    with pytest.raises(RuntimeError, match="fell below dt_min"):
        sim.run()
    path, _ = ckpt.latest_valid(tmp_path / "c" / "restart")
    assert ckpt.read_checkpoint(path)[1]["reason"].startswith("failed: time step")


@pytest.mark.parametrize("scheme", ["dtfe", "vph", "sph"])
def test_restart_continues_the_switches_exactly(tmp_path, scheme):
    """With the shock switch, conduction, regularisation and (DTFE) the flip offsets (their per-particle fields
    live in the checkpoint) a restarted 2D shear flow equals the uninterrupted one bitwise."""
    noise = {"viscosity_switch": True} if scheme == "sph" else {
        "viscosity_switch": True, "conduction": 0.5, "regularisation": 0.05, "flip_remap": 0.5 if scheme == "dtfe" else 0.0}
    path = _config(tmp_path, scheme, Hydro={"adiabatic_index": 5 / 3, **noise},
                   InitialConditions={"generator": "kelvin_helmholtz", "parameters": {"n": 24}},
                   TimeIntegration={"time_end": 0.02}, Snapshots={"delta_time": 0.01},
                   Restarts={"delta_time": 0.004, "keep": 50})
    full = Simulation(load_config(path), output_dir=str(tmp_path / "full"), progress=False)
    full.run()
    middle = ckpt.checkpoint_files(tmp_path / "full" / "restart")[2]
    sim = Simulation.from_checkpoint(middle, output_dir=str(tmp_path / "again"), progress=False)
    assert sim.state.aux and 0.0 < sim.state.dt_previous
    if scheme == "dtfe":  # the shear flips the tessellation, so the offsets (and the lengths they set) are live
        assert np.count_nonzero(sim.state.aux[VOLUME_OFFSET]) > len(sim.state.m) // 2
    sim.run()
    assert _same(tmp_path / "full" / "snapshot_0002.hdf5", tmp_path / "again" / "snapshot_0002.hdf5")
    a, b = read_snapshot(tmp_path / "full" / "snapshot_0002.hdf5"), read_snapshot(tmp_path / "again" / "snapshot_0002.hdf5")
    assert all(np.array_equal(a.extra[k], b.extra[k]) for k in sim.state.aux)


def test_extending_a_run_whose_end_is_a_rounded_snapshot_time(tmp_path):
    """time_end 0.3 with snapshots every 0.1: the schedule's third snapshot time is 3 x 0.1 = 0.30000000000000004,
    one rounding step past the end. ``restart --until`` must not take a step to it (a step of 6e-17, below
    dt_min): that snapshot was written at the end of the first run, and the continued run writes the next one."""
    path = _config(tmp_path, "sph", TimeIntegration={"time_end": 0.3}, Snapshots={"delta_time": 0.1},
                   Restarts={"delta_time": 0.0})
    Simulation(load_config(path), output_dir=str(tmp_path / "r"), progress=False).run()
    last = ckpt.checkpoint_files(tmp_path / "r" / "restart")[-1]
    assert read_snapshot(str(tmp_path / "r" / "snapshot_0003.hdf5")).time == 0.3
    cont = Simulation.from_checkpoint(last, until=0.4, progress=False)
    cont.run()
    assert cont.state.t == 0.4
    assert read_snapshot(str(tmp_path / "r" / "snapshot_0004.hdf5")).time == 0.4
    assert not (tmp_path / "r" / "snapshot_0005.hdf5").exists()
