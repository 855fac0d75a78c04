"""Multi-file snapshots (GADGET layout, one file per rank): header counts, read back whole, yt/pynbody, errors."""
import h5py
import numpy as np
import pytest

from dtfehydro.io.snapshot import SnapshotReadError, read_snapshot, snapshot_files, write_snapshot


def _write_set(tmp_path, n=300, cuts=(0, 120, 200, 300)):
    rng = np.random.default_rng(5)
    x, u = rng.random((n, 3)), rng.uniform(1.0, 2.0, n)
    stem = tmp_path / "snapdir_0003" / "snapshot_0003"
    for k in range(len(cuts) - 1):
        a, b = cuts[k], cuts[k + 1]
        write_snapshot(f"{stem}.{k}.hdf5", positions=x[a:b], masses=1.0 / n, internal_energy=u[a:b], box=1.0,
                       ids=np.arange(a, b), time=0.5, density=u[a:b], file_set=(len(cuts) - 1, n))
    return stem, x, u


def test_header_and_round_trip(tmp_path):
    stem, x, u = _write_set(tmp_path)
    with h5py.File(f"{stem}.1.hdf5") as f:
        h = f["Header"].attrs
        assert h["NumFilesPerSnapshot"] == 3 and h["NumPart_ThisFile"][0] == 80 and h["NumPart_Total"][0] == 300
    assert snapshot_files(stem) == [f"{stem}.{k}.hdf5" for k in range(3)]
    for path in (stem, f"{stem}.0.hdf5", f"{stem}.2.hdf5"):
        s = read_snapshot(path)
        assert np.array_equal(s.positions, x) and np.array_equal(s.internal_energy, u)
        assert np.array_equal(s.ids, np.arange(300)) and np.array_equal(s.density, u) and s.time == 0.5


def test_single_files_are_unchanged(tmp_path):
    path = tmp_path / "snapshot_0001.0.hdf5"  # a one-file snapshot whose name looks like a part
    write_snapshot(path, positions=np.random.default_rng(1).random((50, 3)), masses=1.0, box=1.0)
    assert snapshot_files(path) == [str(path)] and len(read_snapshot(path)) == 50


def test_incomplete_sets_fail_naming_the_file(tmp_path):
    stem, _, _ = _write_set(tmp_path)
    (tmp_path / "snapdir_0003" / "snapshot_0003.2.hdf5").unlink()
    with pytest.raises(SnapshotReadError, match=r"snapshot_0003\.2\.hdf5: cannot read snapshot: file not found"):
        read_snapshot(stem)
    stem, _, _ = _write_set(tmp_path, cuts=(0, 120, 200, 299))
    with pytest.raises(SnapshotReadError, match="NumPart_Total is 300 but the 3 files hold 299"):
        read_snapshot(stem)


def test_pynbody_reads_the_set(tmp_path):
    pynbody = pytest.importorskip("pynbody")
    stem, x, _ = _write_set(tmp_path)
    s = pynbody.load(str(stem))
    assert len(s.gas) == 300
    order = np.argsort(np.asarray(s.gas["iord"]))
    assert np.array_equal(np.asarray(s.gas["pos"])[order], x)


def test_yt_reads_the_set(tmp_path):
    yt = pytest.importorskip("yt")
    yt.set_log_level(40)
    stem, _, _ = _write_set(tmp_path)
    ds = yt.load(f"{stem}.0.hdf5")
    assert len(ds.all_data()[("gas", "particle_ones")]) == 300
