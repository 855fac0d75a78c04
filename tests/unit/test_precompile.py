"""``dtfehydro compile``: the stamp of a complete compilation follows the sources and numba's cache directory."""
from dtfehydro import precompile
from dtfehydro.cli import main


def test_stamp_written_after_a_complete_compilation(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not precompile.cache_is_current()  # an empty cache directory
    monkeypatch.setattr(precompile, "CHAINS", ((precompile._flows,),))  # a cheap workload, same machinery
    assert set(precompile.compile_kernels(jobs=1)) == {"flows"}
    assert precompile.cache_is_current()
    assert main(["compile"]) == 0  # nothing left to do
    (tmp_path / "dtfehydro-compiled.txt").write_text("another version of the sources\n")
    assert not precompile.cache_is_current()


def test_bad_job_count_exits_2(capsys):
    assert main(["compile", "--jobs", "0"]) == 2
    assert capsys.readouterr().err.strip() == "dtfehydro: error: --jobs must be >= 1, got 0"

