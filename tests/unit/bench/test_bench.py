"""The benchmarks (dtfehydro.bench)."""
from dtfehydro.bench import bench_step


BASELINE_KEY = "baseline (15% ghosts + scipy Delaunay + np.add.at)"


def test_bench_step_reports_both_schemes():
    result = bench_step(400, 2, steps=1)
    for name in ("DTFE", "SPH"):
        assert result["summary"][f"{name} [s/step]"] > 0
        assert {f"{name} {s}" for s in ("geometry", "forces", "energy equation", "time step")} <= set(result["stages"])


def test_bench_scaling_and_memory(tmp_path):
    """The scaling benchmark times every stage of both schemes at each N (backends checked identical),
    draws its plot, and the memory probe reports per-particle numbers."""
    from dtfehydro.bench import bench_density, bench_scaling, peak_memory

    rows = bench_scaling((800, 1600), (2,), steps=1, plot=str(tmp_path / "scaling.png"))
    assert [r["n"] for r in rows] == [800, 1600] and (tmp_path / "scaling.png").stat().st_size > 0
    stages = rows[0]["stages"]
    for name in ("triangulation, bowyer-watson", "triangulation, qhull backend", "DTFE forces", "SPH forces",
                 "thermal update (dm72, 0.1 Myr)", "snapshot write (HDF5)", BASELINE_KEY):
        assert stages[name] > 0, name
    assert bench_density(1000, 3)["summary"]["backends identical"]
    mem = peak_memory(2000, 3)
    assert mem.get("peak above the empty process [bytes/particle]", 1) > 0


def test_bench_kinetic_compares_with_rebuilds():
    from dtfehydro.bench import bench_kinetic

    result = bench_kinetic(3000, steps=2)
    summary = result["summary"]
    assert summary["all equal to the rebuild"] and summary["kinetic updates / steps"] == "2/2"
    assert all(r["flips"] > 0 and 0 < r["mean move [spacings]"] < 0.2 for r in result["steps"])


def test_bench_threads_alternates_thread_counts_and_restores_the_count():
    """Both stages are timed on 1 and 2 threads, each repeat, with the efficiency = speed-up / 2 of the medians;
    the process's thread count is what it was; fewer than 2 threads is a clear error."""
    import numba
    import pytest

    from dtfehydro.bench.threads import bench_threads

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread on this machine")
    before = numba.get_num_threads()
    result = bench_threads(3000, 2, repeat=2, threads=2)
    assert numba.get_num_threads() == before
    assert [r["stage"] for r in result["rows"]] == ["triangulation, bowyer-watson", "DTFE density pipeline, dtfe_density"]
    for r in result["rows"]:
        assert len(r["1 thread [s]"]) == len(r["2 threads [s]"]) == len(r["efficiency of each pair"]) == 2
        assert r["efficiency"] == pytest.approx(0.5 * r["median, 1 thread [s]"] / r["median, 2 threads [s]"], abs=1e-3)
    with pytest.raises(ValueError, match="NUMBA_NUM_THREADS"):
        bench_threads(3000, 2, threads=1)
