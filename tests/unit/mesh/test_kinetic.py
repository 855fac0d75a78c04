"""Kinetic re-triangulation (dtfehydro.mesh.kinetic): every update must equal a fresh Delaunay tessellation."""
import numpy as np
import pytest

from dtfehydro.integrator import Integrator, State
from dtfehydro.mesh.ghosts import perturbation
from dtfehydro.mesh.kinetic import KineticMesh, _link
from dtfehydro.mesh.tessellation import delaunay
from dtfehydro.mesh.tessellator import Tessellator
from dtfehydro.schemes.dtfe import DTFEScheme


BOX = np.array([1.0, 0.8, 1.2])


def _smooth_velocity(x, rng, modes=24, kmax=4):
    """A smooth random periodic velocity field: a few Fourier modes of the box."""
    d = x.shape[1]
    k = rng.integers(-kmax, kmax + 1, size=(modes, d)) * (2 * np.pi / BOX[:d])
    amp = rng.standard_normal((modes, d)) / modes**0.5
    phase = rng.uniform(0, 2 * np.pi, modes)
    return np.cos(x @ k.T + phase) @ amp


def _assert_same(tess, ref):
    assert np.array_equal(tess.simplices, ref.simplices)
    assert np.array_equal(tess.images, ref.images)


@pytest.mark.parametrize("dim, relative", [(3, 0.0), (3, 0.03), (2, 0.0), (2, 0.1)])
def test_updates_equal_fresh_tessellations(dim, relative):
    """Smooth flow (sub-spacing moves, particles wrapping across the box) plus, in the second case of each
    dimension, uncorrelated moves of 3% (3D) or 10% (2D) of the spacing that invert simplices: every update
    equals delaunay()."""
    rng = np.random.default_rng(3)
    n = 3000
    box = BOX[:dim]
    x = rng.random((n, dim)) * box
    spacing = (np.prod(box) / n) ** (1 / dim)
    v = _smooth_velocity(x, rng)
    v *= 0.15 * spacing / np.abs(v).max()
    tessellate = Tessellator()
    tessellate(x, box)
    work = {"flips": 0, "inverted": 0, "removed": 0}
    for _ in range(6):
        x = np.mod(x + v + relative * spacing * rng.standard_normal((n, dim)), box)
        tess = tessellate(x, box)
        assert tessellate.last["method"] == "kinetic", tessellate.last
        for key in work:
            work[key] += tessellate.last[key]
        _assert_same(tess, delaunay(x, box))
    assert tessellate.counts == {"kinetic": 6, "rebuilt": 1}
    assert work["flips"] > 100
    if relative:  # the removal / re-insertion path was exercised
        assert work["inverted"] > 0 and work["removed"] > 0


def test_uniform_translation_needs_no_flips():
    """A rigid translation changes no tetrahedron, only the periodic images of those that cross the box."""
    rng = np.random.default_rng(4)
    x = rng.random((2000, 3)) * BOX
    tessellate = Tessellator()
    tessellate(x, BOX)
    for _ in range(5):
        x = np.mod(x + np.array([0.17, -0.05, 0.31]), BOX)
        tess = tessellate(x, BOX)
        assert tessellate.last["method"] == "kinetic" and tessellate.last["flips"] == 0
        _assert_same(tess, delaunay(x, BOX))


def test_large_moves_fall_back_to_a_rebuild():
    """Moves of a whole spacing in random directions cannot be certified by flips: the tessellator
    rebuilds, and the result is still the Delaunay tessellation."""
    rng = np.random.default_rng(5)
    n = 2000
    x = rng.random((n, 3)) * BOX
    spacing = (np.prod(BOX) / n) ** (1 / 3)
    noise = perturbation(n, BOX)
    mesh = KineticMesh.from_tessellation(delaunay(x, BOX), x, noise)
    x2 = np.mod(x + spacing * rng.standard_normal((n, 3)), BOX)
    assert mesh.update(x2) is None
    tessellate = Tessellator()
    tessellate(x, BOX)
    _assert_same(tessellate(x2, BOX), delaunay(x2, BOX))
    assert tessellate.last["method"] == "rebuilt" and tessellate.counts["rebuilt"] == 2


def test_only_periodic_2d_and_3d_are_tracked():
    rng = np.random.default_rng(6)
    for x, box in ((rng.random((500, 1)), np.ones(1)), (rng.random((500, 3)), None), (rng.random((500, 2)), None)):
        tessellate = Tessellator()
        tessellate(x, box)
        tessellate(x * 0.999, box)
        assert tessellate.counts == {"kinetic": 0, "rebuilt": 2}


@pytest.mark.parametrize("dim", [2, 3])
def test_kinetic_and_rebuild_runs_are_bitwise_identical(dim):
    """Hydro steps with kinetic updates give bitwise the state of steps that rebuild every time. At least 7 of
    the 8 updates are kinetic (in 2D the last step inverts a triangle whose repair is not certified, and that
    update falls back to a rebuild, as it should)."""
    rng = np.random.default_rng(7)
    n = 1500
    box = BOX[:dim]
    x0 = rng.random((n, dim)) * box
    v0 = _smooth_velocity(x0, rng)
    states = []
    for mode in ("kinetic", "rebuild"):
        scheme = DTFEScheme(5.0 / 3.0, retriangulation=mode)
        state = State(x0.copy(), v0.copy(), np.full(n, 1.0 / n), np.ones(n), np.arange(n, dtype=np.uint64), box)
        integ = Integrator(scheme, cfl=0.3)
        for _ in range(8):
            integ.step(state, integ.timestep(state))
        states.append(state)
        counts = scheme.tessellator.counts
        if mode == "kinetic":
            assert counts["kinetic"] >= 7 and counts["kinetic"] + counts["rebuilt"] == 9, counts
        else:
            assert counts == {"kinetic": 0, "rebuilt": 9}
    for field in ("x", "v", "u"):
        assert np.array_equal(getattr(states[0], field), getattr(states[1], field)), field


@pytest.mark.parametrize("dim, side, sheared", [(2, 32, False), (3, 12, False), (3, 12, True)])
def test_lattice_updates_equal_fresh_tessellations(dim, side, sheared):
    """Co-circular (2D) and co-spherical (3D) starts: a square or cubic lattice set moving in a smooth flow of
    a tenth to a third of the spacing per step. The first update repairs every degenerate cell by flips (the
    connectivity perturbation decides each split) and gives the split of a rebuild. A shear along x that
    depends on y alone keeps co-planar, co-circular rectangles: their slivers have ill-conditioned
    circumcentres, some on a box face, and each is still kept exactly once (every face has its partner)."""
    g = (np.arange(side) + 0.5) / side
    x = np.stack(np.meshgrid(*([g] * dim), indexing="ij"), -1).reshape(-1, dim)
    box = np.ones(dim)
    if sheared:
        v = np.zeros_like(x)
        v[:, 0] = 0.1 / side * np.sin(2 * np.pi * x[:, 1])
    else:
        v = (0.3 if dim == 2 else 0.1) / side * np.sin(2 * np.pi * np.roll(x, 1, axis=1) + 0.3 * np.arange(dim))
    tessellate = Tessellator()
    tessellate(x, box)
    flips = []
    for _ in range(4):
        x = np.mod(x + v, box)
        tess = tessellate(x, box)
        assert tessellate.last["method"] == "kinetic", tessellate.last
        flips.append(tessellate.last["flips"])
        ref = delaunay(x, box)
        _assert_same(tess, ref)
        offset = np.zeros((len(ref.simplices), dim + 1, 3), dtype=np.int8)
        offset[:, :, :dim] = ref.images
        assert _link(ref.simplices.astype(np.int32), offset, len(x))[1]   # every face matched once
    assert flips[0] > len(x) / 4
