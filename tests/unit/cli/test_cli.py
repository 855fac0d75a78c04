"""Command line and config: every subcommand has --help, bad input exits 2 with one line per problem."""
import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from dtfehydro.cli import main
from dtfehydro.config import ConfigError, load_config
from dtfehydro.io.snapshot import read_snapshot, write_snapshot


COMMANDS = ["run", "restart", "sod-compare", "density", "compare", "ics", "ics synthetic", "ics glass", "thermo",
            "thermo equilibrium", "bench", "bench density", "bench step", "bench kinetic", "bench scaling", "phase",
            "compile"]


def _cli(*args):
    """The command in a process of its own (``python -m dtfehydro``): its real exit code and output (bad input,
    tracebacks)."""
    return subprocess.run([sys.executable, "-m", "dtfehydro", *args], capture_output=True, text=True)


@pytest.fixture
def cli(capsys):
    """cli(*args): the command through ``main`` in this process (kernels already loaded), as a CompletedProcess."""
    def run(*args):
        capsys.readouterr()  # what earlier calls printed
        code = main(list(args))
        out = capsys.readouterr()
        return subprocess.CompletedProcess(args, code, out.out, out.err)
    return run


def _write(tmp_path, cfg):
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg) if isinstance(cfg, dict) else cfg)
    return str(path)


BASE = {"MetaData": {"run_name": "t"}, "TimeIntegration": {"time_end": 0.01},
        "InitialConditions": {"generator": "sod_1d", "parameters": {"n": 50}}, "Snapshots": {"delta_time": 0.01}}


def test_help_lists_everything():
    out = _cli("--help")
    assert out.returncode == 0
    for cmd in ("run", "restart", "sod-compare", "density", "compare", "ics", "thermo", "bench"):
        assert cmd in out.stdout


@pytest.mark.parametrize("cmd", COMMANDS)
def test_subcommand_help(cmd, capsys):
    with pytest.raises(SystemExit) as exc:
        main(cmd.split() + ["--help"])
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_config_errors_reported_at_once(tmp_path):
    cfg = yaml.safe_load(yaml.safe_dump(BASE))
    cfg["TimeIntegration"].update(CFL_condtion=0.2, CFL_condition=2.0, dt_min="1e-7", time_begin=1.0)
    cfg["Hydro"] = {"scheme": "spk", "adiabatic_index": "abc"}
    cfg["Snapshot"] = {}
    with pytest.raises(ConfigError) as exc:
        load_config(_write(tmp_path, cfg))
    msg = str(exc.value).splitlines()
    text = "\n".join(msg)
    assert "unknown key 'CFL_condtion' (did you mean 'CFL_condition'?)" in text
    assert "CFL_condition: must be in (0, 1]" in text
    assert "unknown section 'Snapshot' (did you mean 'Snapshots'?)" in text
    assert "scheme: must be one of dtfe" in text
    assert "adiabatic_index: expected a number" in text
    assert "time_end must be larger than time_begin" in text
    assert "dt_min" not in text  # SWIFT-style 1e-7 (a string to PyYAML) is accepted
    assert len(msg) == 6


def test_overrides_and_defaults(tmp_path):
    cfg = load_config(_write(tmp_path, BASE), ["InitialConditions:parameters:n:64", "Hydro:viscosity_C2:2"])
    assert cfg["InitialConditions"]["parameters"]["n"] == 64
    assert cfg["Hydro"]["viscosity_C2"] == 2.0 and cfg["TimeIntegration"]["CFL_condition"] == 0.3
    with pytest.raises(ConfigError, match="unknown key 'nn'"):
        load_config(_write(tmp_path, BASE), ["InitialConditions:parameters:nn:64"])
    with pytest.raises(ConfigError, match=r"residual_viscosity: must be in \[0, 0.5\] \(the explicit friction's"):
        load_config(_write(tmp_path, BASE), ["Hydro:residual_viscosity:0.8"])


@pytest.mark.parametrize("content, needle", [
    ("MetaData: [unclosed", "malformed YAML"),
    ("- a\n- b\n", "mapping of sections"),
    (yaml.safe_dump({**BASE, "Snapshots": {}}), "missing required key 'delta_time'"),
    (yaml.safe_dump({**BASE, "InitialConditions": {"generator": "sod1d"}}), "did you mean 'sod_1d'"),
    (yaml.safe_dump({**BASE, "InitialConditions": {"file_name": "/nonexistent/ics.hdf5"}}), "cannot read snapshot"),
])
def test_bad_configs_exit_2_without_traceback(tmp_path, content, needle):
    out = _cli("run", _write(tmp_path, content), "--output-dir", str(tmp_path / "out"))
    assert out.returncode == 2, out.stderr
    assert needle in out.stderr and "Traceback" not in out.stderr


def test_bad_particle_files_exit_2(tmp_path):
    rng = np.random.default_rng(0)
    x = rng.random((50, 3))
    x[7] = x[3]
    write_snapshot(tmp_path / "dup.hdf5", positions=x, masses=1.0, box=1.0)
    out = _cli("density", str(tmp_path / "dup.hdf5"))
    assert out.returncode == 2 and "duplicate positions" in out.stderr and "Traceback" not in out.stderr
    (tmp_path / "junk.hdf5").write_bytes(b"not an hdf5 file")
    out = _cli("density", str(tmp_path / "junk.hdf5"))
    assert out.returncode == 2 and "junk.hdf5" in out.stderr and "Traceback" not in out.stderr


def test_run_density_and_sod_compare(tmp_path, cli):
    """A tiny Sod run through the CLI, its outputs, then density and sod-compare on the result."""
    cfg = _write(tmp_path, {**BASE, "TimeIntegration": {"time_end": 0.02}})
    run_dir = tmp_path / "run"
    assert main(["run", cfg, "--output-dir", str(run_dir)]) == 0
    for name in ("used_parameters.yml", "run.log", "timesteps.txt", "statistics.txt", "snapshot_0000.hdf5",
                 "snapshot_0002.hdf5"):
        assert (run_dir / name).exists(), name
    assert yaml.safe_load((run_dir / "used_parameters.yml").read_text())["Hydro"]["scheme"] == "dtfe"
    snap = read_snapshot(run_dir / "snapshot_0002.hdf5")
    assert snap.time == 0.02 and snap.smoothing_length is not None
    out = cli("sod-compare", str(run_dir), "--json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["runs"][0]["l1"]["density"] < 0.05 and (run_dir / "sod_compare.png").stat().st_size > 0
    out = cli("density", str(run_dir / "snapshot_0002.hdf5"), "--method", "both", "-o", str(tmp_path / "d.hdf5"))
    assert out.returncode == 0, out.stderr
    d = read_snapshot(tmp_path / "d.hdf5")
    assert {"DTFEDensity", "SPHDensity"} <= set(d.extra) and np.all(d.smoothing_length > 0)


def test_dry_run(tmp_path, cli):
    out = cli("run", _write(tmp_path, BASE), "--dry-run", "--output-dir", str(tmp_path / "x"))
    assert out.returncode == 0 and "valid" in out.stdout and not (tmp_path / "x").exists()


def test_thermo_equilibrium_json(tmp_path, cli):
    out = cli("thermo", "equilibrium", "--model", "ki02", "--json", "--out", str(tmp_path / "eq.png"))
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert set(res) == {"n_H", "T_eq", "P_eq_over_k", "P_min_over_k", "P_max_over_k", "unstable_n_H", "two_phase",
                        "bistable_n_H"}
    assert abs(res["P_max_over_k"] / 5007 - 1) < 5e-3 and abs(res["P_min_over_k"] / 1597 - 1) < 5e-3
    warm, cold = res["two_phase"]["warm"], res["two_phase"]["cold"]      # at P/k = sqrt(1597 x 5007) = 2828
    assert warm[0] < 0.99 < 8.68 < cold[0] and warm[1] > 5000 and cold[1] < 200
    assert res["n_H"][0] == 0.01 and abs(res["n_H"][-1] - 1e4) < 1e-6 and (tmp_path / "eq.png").exists()


def test_ics_synthetic_and_compare_text(tmp_path, cli):
    """`ics synthetic` then `compare`: readable sector and truth tables; a snapshot without truth works too."""
    snap = tmp_path / "synth.hdf5"
    out = cli("ics", "synthetic", "--n", "3000", "--dim", "3", "-o", str(snap))
    assert out.returncode == 0, out.stderr
    out = cli("compare", str(snap), "--out", str(tmp_path / "c"), "--npix", "48")
    assert out.returncode == 0, out.stderr
    assert "4: high density" in out.stdout and "filament" in out.stdout and "closer" in out.stdout
    for name in ("fig1_density_maps.png", "fig2_sectors.png", "sectors.json", "sectors.csv", "truth.csv"):
        assert (tmp_path / "c" / name).exists(), name
    plain = tmp_path / "plain.hdf5"
    write_snapshot(plain, positions=np.random.default_rng(0).random((2000, 3)), masses=1.0, box=1.0)
    out = cli("compare", str(plain), "--out", str(tmp_path / "p"), "--npix", "32")
    assert out.returncode == 0 and "1: low density" in out.stdout and "closer" not in out.stdout, out.stderr


def test_incompatible_units_exit_2():
    out = subprocess.run([sys.executable, "-m", "dtfehydro.cli", "run", "configs/ism_two_phase.yaml", "--dry-run",
                          "-P", "TimeIntegration:time_end:15 kpc"], capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr and "time_end" in out.stderr


def test_phase_and_equilibrium_use_the_run_cooling_model(tmp_path):
    """`dtfehydro phase` draws the equilibrium curve of the run's own Cooling section (found as the
    used_parameters.yml beside the snapshots), not the default parameters."""
    from dtfehydro.cli import _cooling_of, _run_config_near

    model, mu, x_h, _ = _cooling_of("configs/ism_two_phase.yaml", "dm72")
    assert model.electron_fraction == 0.1 and model.pe_efficiency == 0.05 and mu == pytest.approx(1.4 / 1.1) and x_h == pytest.approx(1 / 1.4)
    default, _, _, _ = _cooling_of(None, "dm72")
    assert default.zeta == 1.8e-17
    (tmp_path / "used_parameters.yml").write_text(open("configs/ism_two_phase.yaml").read())
    assert _run_config_near(str(tmp_path / "snapshot_0000.hdf5")) == str(tmp_path / "used_parameters.yml")
    assert _run_config_near("/nonexistent/snapshot_0000.hdf5") is None


def test_output_to_a_closed_pipe_stops_quietly(tmp_path):
    """`dtfehydro ... | head -1`: when the reader closes the pipe, the command stops with exit code 1 and
    prints nothing to stderr (no "Broken pipe" error, no traceback)."""
    proc = subprocess.Popen([sys.executable, "-m", "dtfehydro.cli", "thermo", "equilibrium", "--json",
                             "--out", str(tmp_path / "eq.png")], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # before the process has started writing
    err = proc.stderr.read().decode()
    assert proc.wait() == 1 and err == "", err
