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
    (tmp_path / "dtfehydro-compiled-0.txt").write_text("another version of the sources\n")
    assert not precompile.cache_is_current()


def test_each_chain_is_recorded_on_its_own(tmp_path, monkeypatch):
    """The test workers compile a chain each (tests/conftest.py): the cache is current once every chain is, and a
    stale cache loses its kernels and every chain's record together."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(precompile, "CHAINS", ((precompile._flows,), (precompile._flows,)))
    assert [name for name, _ in precompile.compile_chain(1)] == ["flows"]
    assert precompile.chain_is_current(1) and not precompile.chain_is_current(0)
    assert not precompile.cache_is_current()
    precompile.clear_stale_kernels()  # chain 1's record goes with the kernels it described
    assert not precompile.chain_is_current(1)
    precompile.compile_chain(0)
    precompile.compile_chain(1)
    assert precompile.cache_is_current()
    precompile.clear_stale_kernels()  # a current cache is kept
    assert precompile.cache_is_current()


def test_changed_sources_clear_the_cached_kernels(tmp_path, monkeypatch):
    """A kernel's cache is checked against its own file only, so after a change anywhere in the package the
    package's cached kernels are deleted before compiling; other projects' cache files stay."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    ours, theirs = tmp_path / "mesh_0123abcd", tmp_path / "elsewhere_0123abcd"
    for folder in (ours, theirs):
        folder.mkdir()
        (folder / "kernel-12.py311.nbi").write_text("index")
        (folder / "kernel-12.py311.1.nbc").write_text("code")
    (tmp_path / "dtfehydro-compiled-0.txt").write_text("another version of the sources\n")
    monkeypatch.setattr(precompile, "CHAINS", ((precompile._flows,),))
    precompile.compile_kernels(jobs=1)
    assert not list(ours.iterdir())
    assert sorted(p.name for p in theirs.iterdir()) == ["kernel-12.py311.1.nbc", "kernel-12.py311.nbi"]
    assert precompile.cache_is_current()


def test_bad_job_count_exits_2(capsys):
    assert main(["compile", "--jobs", "0"]) == 2
    assert capsys.readouterr().err.strip() == "dtfehydro: error: --jobs must be >= 1, got 0"

