"""The structure finder on planted structures of known size and shape (docs/structures.md)."""
import numpy as np

from dtfehydro.analysis.structures import SHAPES, find_structures, mass_weighted_median, structure_summary


def planted(seed=3):
    """A periodic unit box: 3000 background points (density 1) and four dense structures (density 100):
    a ball of 300 points straddling the x = 0 face, a filament of 200, a sheet of 400, one lone point."""
    rng = np.random.default_rng(seed)
    background = rng.random((3000, 3))
    ball = rng.normal(0.0, 0.03, (300, 3)) + [0.0, 0.5, 0.5]
    t = np.linspace(0.1, 0.9, 200)
    filament = np.stack([np.full(200, 0.25), t, np.full(200, 0.25)], 1) + rng.normal(0, 0.003, (200, 3))
    uv = rng.random((400, 2)) * 0.3
    sheet = np.stack([0.5 + uv[:, 0], np.full(400, 0.8), 0.5 + uv[:, 1]], 1) + rng.normal(0, 0.002, (400, 3))
    lone = np.array([[0.75, 0.2, 0.8]])
    x = np.concatenate([background, ball, filament, sheet, lone]) % 1.0
    rho = np.concatenate([np.ones(3000), np.full(901, 100.0)])
    return x, rho


def test_planted_structures_are_found_with_their_shapes():
    x, rho = planted()
    n = len(x)
    m = np.full(n, 1.0 / n)
    st = find_structures(x, m, rho, np.ones(3), threshold=10.0)
    assert list(st.members) == [400, 300, 200]
    assert [SHAPES[k] for k in st.shape] == ["sheet", "clump", "filament"]
    assert st.isolated == 1
    # the ball straddles the periodic face: its centre is at x = 0 (mod 1) and its axes ~ 0.03 each
    ball = 1
    assert min(st.centre[ball, 0], 1 - st.centre[ball, 0]) < 0.01
    assert np.allclose(st.axes[ball], 0.03, rtol=0.2)
    assert st.axes[2, 0] > 0.2 and st.axes[2, 1] < 0.01          # filament: one long axis
    summary = structure_summary(st)
    assert summary["structures"] == 3 and summary["particles_median"] == 300
    assert np.isclose(summary["mass_fraction"], 900 / n)
    assert summary["shapes"]["sheet"]["count"] == 1
    assert (st.label >= 0).sum() == 900


def test_many_small_groups_move_the_median_by_number_not_by_mass():
    """Twenty planted pairs of dense points: the median by number falls to 2, while half the structure mass
    stays in structures of >= 300 particles (the median by mass) and 900 of the 940 particles are in
    structures of >= 32."""
    x, rho = planted()
    rng = np.random.default_rng(7)
    centres = np.empty((0, 3))
    while len(centres) < 20:  # apart from each other and from the planted structures (periodic distances)
        c = rng.random(3)
        d = np.concatenate([centres, x[rho > 10]]) - c
        if np.all(np.linalg.norm(d - np.round(d), axis=1) > 0.2):
            centres = np.vstack([centres, c])
    pairs = (np.repeat(centres, 2, axis=0) + rng.normal(0.0, 1e-3, (40, 3))) % 1.0
    x = np.concatenate([x, pairs])
    rho = np.concatenate([rho, np.full(40, 100.0)])
    m = np.full(len(x), 1.0 / len(x))
    summary = structure_summary(find_structures(x, m, rho, np.ones(3), threshold=10.0))
    assert summary["structures"] == 23 and summary["particles_median"] == 2
    assert summary["particles_mass_median"] == 300
    assert np.isclose(summary["resolved_32_mass_fraction"], 900 / 940)
    assert mass_weighted_median(np.array([]), np.array([])) == 0


def test_two_dimensional_filament_and_clump_and_1d_refused():
    """In 2D a strip of dense particles is a filament and a disc a clump; a 1D set is refused."""
    import pytest

    rng = np.random.default_rng(5)
    background = rng.random((2000, 2))
    disc = rng.normal(0.0, 0.02, (150, 2)) + 0.5
    strip = np.stack([np.linspace(0.1, 0.5, 150), np.full(150, 0.15)], 1) + rng.normal(0, 0.0005, (150, 2))
    x = np.concatenate([background, disc, strip]) % 1.0
    rho = np.concatenate([np.ones(2000), np.full(300, 100.0)])
    st = find_structures(x, np.full(len(x), 1.0 / len(x)), rho, np.ones(2))
    assert sorted(st.members) == [150, 150]
    assert sorted(SHAPES[k] for k in st.shape) == ["clump", "filament"]
    with pytest.raises(ValueError, match="2D or 3D"):
        find_structures(np.random.default_rng(0).random((100, 1)), 1.0, np.ones(100), np.ones(1))


def test_threshold_and_temperature_cut():
    x, rho = planted()
    m = np.full(len(x), 1.0 / len(x))
    assert len(find_structures(x, m, rho, np.ones(3), threshold=1e4).members) == 0
    T = np.where(np.arange(len(x)) < 3300, 50.0, 5000.0)   # only the ball is cold
    st = find_structures(x, m, rho, np.ones(3), threshold=10.0, temperature=T, temperature_max=300.0)
    assert list(st.members) == [300]


def test_structures_command(tmp_path, capsys):
    """`dtfehydro structures SNAPSHOT --json` on the planted set; a bad threshold is a one-line error, exit 2."""
    import json

    from dtfehydro.cli import main
    from dtfehydro.io.snapshot import Snapshot, write_snapshot

    x, rho = planted()
    n = len(x)
    snap = Snapshot(x, np.zeros_like(x), np.full(n, 1.0 / n), np.ones(n), np.arange(n), np.ones(3), density=rho)
    path = str(tmp_path / "s.hdf5")
    write_snapshot(path, snap)
    assert main(["structures", path, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["structures"] == 3 and rows[0]["particles_max"] == 400 and rows[0]["isolated_particles"] == 1
    assert rows[0]["particles_mass_median"] == 300 and rows[0]["resolved_32_mass_fraction"] == 1.0
    assert main(["structures", path, "--threshold", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--threshold" in err[0]


def test_structures_command_on_the_densities_of_the_particles(tmp_path, capsys):
    """`--density dtfe|sph` thresholds that estimator's densities of the snapshot's particles, here of a snapshot
    that stores none: the finder's result on those densities, with the planted sheet and ball among them (SPH
    also keeps the thin filament whole). Without densities and without the option: a one-line error, exit 2."""
    import json

    from dtfehydro.cli import main
    from dtfehydro.estimators.dtfe import dtfe_density
    from dtfehydro.estimators.sph import sph_density
    from dtfehydro.io.snapshot import Snapshot, write_snapshot

    x, _ = planted()
    n, box = len(x), np.ones(3)
    m = np.full(n, 1.0 / n)
    path = str(tmp_path / "s.hdf5")
    write_snapshot(path, Snapshot(x, np.zeros_like(x), m, np.ones(n), np.arange(n), box))
    assert main(["structures", path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no densities" in err[0] and "--density" in err[0]
    for method, rho in (("dtfe", dtfe_density(x, m, box)), ("sph", sph_density(x, m, box)[0])):
        assert main(["structures", path, "--density", method, "--json"]) == 0
        row = json.loads(capsys.readouterr().out)[0]
        found = find_structures(x, m, rho, box, threshold=10.0)
        assert row["density"] == method and row == {**row, **structure_summary(found)}
        assert sorted(found.members)[-2] >= 250  # the sheet (400) and the ball (300), nearly whole
    assert row["structures"] == 3 and row["particles_max"] >= 380  # SPH: sheet, ball and filament
