"""``dtfehydro grid`` and ``dtfehydro bench grid``: the HDF5 grid file (units, geometry, shapes), the slice
pictures, the one-line errors with exit code 2, and yt reading the file as a uniform grid."""
import astropy.units as u
import h5py
import numpy as np
import pytest

from dtfehydro.cli import main
from dtfehydro.io.snapshot import read_snapshot, write_snapshot
from dtfehydro.units import UnitSystem

UNITS = UnitSystem(length_cm=3.0e18, mass_g=2.0e33, velocity_cm_s=1.0e5)


@pytest.fixture(scope="module")
def snapshot(tmp_path_factory):
    """800 random particles in a periodic box 1 x 1 x 0.5 with a smooth velocity field, non-default units."""
    rng = np.random.default_rng(1)
    box = np.array([1.0, 1.0, 0.5])
    x = rng.random((800, 3)) * box
    v = np.stack([np.sin(2 * np.pi * x[:, 1]), -np.sin(2 * np.pi * x[:, 0]), 0.1 * x[:, 2]], axis=1)
    path = tmp_path_factory.mktemp("grid") / "snap.hdf5"
    write_snapshot(path, positions=x, masses=np.full(800, 1.0 / 800), velocities=v, box=box, units=UNITS,
                   internal_energy=1.0 + x[:, 0])
    return path


def _run(capsys, *args):
    code = main(list(map(str, args)))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_grid_file_has_units_geometry_and_shapes(snapshot, tmp_path, capsys):
    out = tmp_path / "g.hdf5"
    code, text, _ = _run(capsys, "grid", snapshot, "--n", 8, 8, 4, "--fields", "density", "velocity", "divergence",
                         "vorticity", "shear", "velocity_gradient", "--scalar", "InternalEnergy", "-o", out, "--png")
    assert code == 0 and f"wrote {out}" in text
    with h5py.File(out, "r") as f:
        g = f["Grid"].attrs
        assert list(g["Dims"]) == [8, 8, 4] and g["Dimension"] == 3 and g["Periodic"] == 1
        assert np.allclose(g["LeftEdge"], 0) and np.allclose(g["RightEdge"], [1, 1, 0.5])
        assert np.allclose(g["CellSize"], [0.125, 0.125, 0.125]) and g["GridPoints"] == "cell centres"
        assert f["Units"].attrs["UnitLength_in_cm"] == 3.0e18
        assert u.Quantity(1.0, g["length_unit"]).to_value(u.cm) == pytest.approx(3.0e18, rel=1e-15)
        shapes = {k: f["Fields"][k].shape for k in f["Fields"]}
        assert shapes == {"density": (8, 8, 4), "velocity": (8, 8, 4, 3), "divergence": (8, 8, 4),
                          "vorticity": (8, 8, 4, 3), "shear": (8, 8, 4, 3, 3), "velocity_gradient": (8, 8, 4, 3, 3),
                          "InternalEnergy": (8, 8, 4)}
        rho = f["Fields"]["density"]
        assert rho.attrs["cgs_units"] == "g*cm**-3" and rho.attrs["to_cgs"] == pytest.approx(2.0e33 / 2.7e55)
        assert u.Unit(rho.attrs["units"]).to(u.g / u.cm**3) == pytest.approx(2.0e33 / 2.7e55, rel=1e-12)
        assert u.Unit(f["Fields"]["divergence"].attrs["units"]).to(1 / u.s) == pytest.approx(1e5 / 3e18)
        assert u.Unit(f["Fields"]["InternalEnergy"].attrs["units"]).to(u.erg / u.g) == pytest.approx(1e10)
        assert np.allclose(np.mean(rho[()]) * 0.5, 1.0, rtol=0.05)  # mass 1 in a volume 0.5
    for name in ("density", "velocity", "divergence", "vorticity", "shear", "InternalEnergy"):
        assert (tmp_path / f"g_{name}.png").stat().st_size > 1000


def test_grid_methods_and_averages(snapshot, tmp_path, capsys):
    for method in ("cic", "tsc", "ngp", "sph"):
        code, text, _ = _run(capsys, "grid", snapshot, "--n", 4, "--fields", "density", "velocity", "--method",
                             method, "-o", tmp_path / f"{method}.hdf5")
        assert code == 0, method
    with h5py.File(tmp_path / "tsc.hdf5", "r") as f:
        assert f["Grid"].attrs["Method"] == "tsc"
        assert np.sum(f["Fields"]["density"][()]) * 0.25 * 0.25 * 0.125 == pytest.approx(1.0, rel=1e-13)
    code, _, _ = _run(capsys, "grid", snapshot, "--n", 4, "--average", "--samples", 3, "--region", 0.2, 0.8, 0.1,
                      0.9, 0.1, 0.4, "-o", tmp_path / "avg.hdf5")
    with h5py.File(tmp_path / "avg.hdf5", "r") as f:
        assert code == 0 and f["Grid"].attrs["GridPoints"] == "cell averages" and f["Grid"].attrs["Samples"] == 3
        assert np.allclose(f["Grid"].attrs["LeftEdge"], [0.2, 0.1, 0.1])


def _bad_velocity_snapshot(snapshot, tmp_path):
    bad = tmp_path / "bad.hdf5"
    bad.write_bytes(snapshot.read_bytes())
    with h5py.File(bad, "r+") as f:
        del f["PartType0/Velocities"]
        f["PartType0/Velocities"] = np.zeros((800, 2))
    return bad


@pytest.mark.parametrize("args, words", [
    (("--fields", "density", "vorticty"), "unknown field"),
    (("--n", 0), "n must be"),
    (("--region", 0.5, 1.5, 0, 1, 0, 0.5), "outside the periodic box"),
    (("--method", "pcs"), "unknown method"),
    (("--method", "cic", "--fields", "shear"), "need --method dtfe"),
    (("--scalar", "Temperature"), "no per-particle scalar"),
    ("bad velocities", "velocities have 2 components"),
])
def test_bad_input_one_line_exit_2(snapshot, tmp_path, capsys, args, words):
    source = snapshot
    if args == "bad velocities":
        source, args = _bad_velocity_snapshot(snapshot, tmp_path), ("--fields", "velocity")
    code, _, err = _run(capsys, "grid", source, *args, "-o", tmp_path / "x.hdf5")
    assert code == 2 and len(err.strip().splitlines()) == 1 and words in err, err


def test_help_and_bench_grid(capsys):
    for cmd in (["grid", "--help"], ["bench", "grid", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(cmd)
        assert exc.value.code == 0 and "usage" in capsys.readouterr().out
    from dtfehydro.bench.grid import bench_grid

    result = bench_grid(2000, 8, samples=2)
    assert result["summary"]["grid equal with a given tessellation"] and result["summary"]["NaN cells"] == 0
    assert all(t > 0 for t in result["stages"].values())


def test_yt_loads_the_grid_file(snapshot, tmp_path, capsys):
    """The README's snippet: yt.load_uniform_grid on the file's fields, units and bounding box."""
    yt = pytest.importorskip("yt")
    out = tmp_path / "g.hdf5"
    assert _run(capsys, "grid", snapshot, "--n", 8, 8, 4, "--fields", "density", "velocity", "divergence", "--scalar",
                "InternalEnergy", "-o", out)[0] == 0
    with h5py.File(out, "r") as f:
        g = f["Grid"].attrs
        data = {}
        for name, ds in f["Fields"].items():
            if ds.ndim == 3:
                data[name] = (ds[()], ds.attrs["units"])
            else:  # vectors: one yt field per component
                for k in range(ds.shape[3]):
                    data[f"{name}_{'xyz'[k]}"] = (ds[..., k], ds.attrs["units"])
        bbox = np.stack([g["LeftEdge"], g["RightEdge"]], axis=1)
        ds = yt.load_uniform_grid(data, tuple(g["Dims"]), length_unit=g["length_unit"], bbox=bbox,
                                  periodicity=(bool(g["Periodic"]),) * 3)
        rho, vx = f["Fields"]["density"][()], f["Fields"]["velocity"][..., 0]
        u_max = f["Fields"]["InternalEnergy"][()].max()
        snap = read_snapshot(snapshot)
    ad = ds.all_data()
    assert ds.domain_width.to("cm").value == pytest.approx([3e18, 3e18, 1.5e18])
    mass = (ad["gas", "density"] * ad["index", "cell_volume"]).sum().to("g").value
    assert mass == pytest.approx(rho.mean() * 0.5 * snap.units.mass_g, rel=1e-10)
    assert ad["stream", "velocity_x"].to("cm/s").max().value == pytest.approx(1e5 * vx.max(), rel=1e-12)
    assert ad["stream", "divergence"].to("1/s").units == ds.quan(1.0, "1/s").units
    assert ad["stream", "InternalEnergy"].to("erg/g").max().value == pytest.approx(1e10 * u_max, rel=1e-12)
