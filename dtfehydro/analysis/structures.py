"""Dense structures of a snapshot: friends-of-friends on the Delaunay graph and their shapes (docs/structures.md).

Particles denser than ``threshold`` x the mean density (and, optionally, colder than ``temperature_max``)
are linked when a Delaunay edge joins them, so a structure is a connected component of the Delaunay graph
restricted to the dense particles: no linking length is needed, the tessellation supplies the natural
neighbours at every density. Groups of at least ``min_members`` particles are structures; denser particles
without a dense neighbour are reported apart as isolated.

Shapes come from the mass-weighted second-moment tensor of each structure about its centre of mass
(periodic positions by the minimum image about one member, exact for structures smaller than half the
box), with eigenvalues l1 >= l2 >= l3 and axes
a : b : c = sqrt(l1) : sqrt(l2) : sqrt(l3):

* filament   b/a < ``axis_ratio`` (one long axis);
* sheet      b/a >= ``axis_ratio`` and c/b < ``axis_ratio`` (two long axes, one short);
* clump      otherwise (all axes comparable);
* unresolved fewer than ``SHAPE_MIN`` members, too few for a shape.
"""
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..mesh.tessellation import delaunay
from ..mesh.voronoi import EDGES

__all__ = ["SHAPES", "SHAPE_MIN", "Structures", "find_structures", "mass_weighted_median", "structure_summary"]

SHAPES = ("clump", "filament", "sheet", "unresolved")
#: Fewest members whose inertia tensor is given a shape.
SHAPE_MIN = 8


@dataclass(frozen=True)
class Structures:
    """The structures of one snapshot, per structure (sorted by decreasing particle number)."""

    members: np.ndarray     # particles per structure (S,)
    mass: np.ndarray        # mass per structure (S,)
    centre: np.ndarray      # centre of mass (S, D)
    axes: np.ndarray        # a >= b >= c (S, D)
    shape: np.ndarray       # index into SHAPES (S,)
    label: np.ndarray       # structure of each particle, -1 if none (N,)
    isolated: int           # dense particles without a dense Delaunay neighbour
    isolated_mass: float
    total_mass: float


def _shapes(x, m, group, n_groups, box, axis_ratio):
    """Centres, axes (a >= b >= c) and shape indices of the groups (label ``group`` per particle, all >= 0).

    Positions are taken relative to each group's first particle by the minimum image, which is exact for
    groups smaller than half the box.
    """
    d = x.shape[1]
    first = np.full(n_groups, len(group))
    np.minimum.at(first, group, np.arange(len(group)))
    r = x - x[first][group]
    if box is not None:
        r -= box * np.round(r / box)
    mass = np.bincount(group, weights=m, minlength=n_groups)
    c = np.stack([np.bincount(group, weights=m * r[:, k], minlength=n_groups) for k in range(d)], 1) / mass[:, None]
    r -= c[group]
    tensor = np.empty((n_groups, d, d))
    for a in range(d):
        for b in range(d):
            tensor[:, a, b] = np.bincount(group, weights=m * r[:, a] * r[:, b], minlength=n_groups) / mass
    axes = np.sqrt(np.clip(np.linalg.eigvalsh(tensor)[:, ::-1], 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        q, s = axes[:, 1] / axes[:, 0], axes[:, -1] / axes[:, 1]
    shape = np.where(q < axis_ratio, SHAPES.index("filament"),
                     np.where(s < axis_ratio, SHAPES.index("sheet"), SHAPES.index("clump")))
    shape[np.bincount(group, minlength=n_groups) < SHAPE_MIN] = SHAPES.index("unresolved")
    centre = c + x[first]
    return (centre % box if box is not None else centre), axes, shape


def find_structures(positions, masses, density, box=None, *, threshold=10.0, temperature=None,
                    temperature_max=None, min_members=2, axis_ratio=0.5):
    """Friends-of-friends on the Delaunay graph above a density threshold (module docstring).

    Parameters
    ----------
    positions : ndarray (N, D)
        D = 2 or 3 (in 2D there are no sheets).
    masses, density : ndarray (N,)
    box : ndarray (D,) or None
        Periodic box sides; None for an open set.
    threshold : float
        Density threshold in units of the mean density (total mass / box volume; for an open set the mean
        of ``density``).
    temperature, temperature_max : ndarray (N,), float, optional
        Also require T < temperature_max.
    min_members : int
        Smallest group counted as a structure.
    axis_ratio : float
        Axis ratio separating the shapes.

    Returns
    -------
    Structures
    """
    x = np.asarray(positions, dtype=np.float64)
    n, d = x.shape
    if d not in (2, 3):
        raise ValueError(f"structures need a 2D or 3D particle set, got {d}D")
    m = np.broadcast_to(np.asarray(masses, dtype=np.float64), (n,))
    rho = np.asarray(density, dtype=np.float64)
    boxv = None if box is None else np.broadcast_to(np.asarray(box, dtype=np.float64), (d,))
    mean = m.sum() / np.prod(boxv) if boxv is not None else float(np.mean(rho))
    dense = rho > threshold * mean
    if temperature_max is not None:
        dense &= np.asarray(temperature) < temperature_max
    tess = delaunay(x, boxv)
    edges = tess.simplices[:, EDGES[d][:, :2]].reshape(-1, 2)
    edges = edges[dense[edges[:, 0]] & dense[edges[:, 1]]]
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    _, comp = connected_components(graph, directed=False)
    comp = np.where(dense, comp, -1)
    ids, counts = np.unique(comp[dense], return_counts=True)
    big = counts >= max(min_members, 2)
    order = np.argsort(-counts[big], kind="stable")
    rank = np.full(ids.max() + 1 if len(ids) else 1, -1, dtype=np.int64)
    rank[ids[big][order]] = np.arange(big.sum())
    label = np.where(dense, rank[np.maximum(comp, 0)], -1)
    isolated = dense & np.isin(comp, ids[counts == 1])
    sel = label >= 0
    n_groups = int(big.sum())
    centre, axes, shape = _shapes(x[sel], m[sel], label[sel], n_groups, boxv, axis_ratio)
    return Structures(np.bincount(label[sel], minlength=n_groups),
                      np.bincount(label[sel], weights=m[sel], minlength=n_groups),
                      centre, axes, shape, label, int(isolated.sum()), float(m[isolated].sum()), float(m.sum()))


def mass_weighted_median(members, mass):
    """Particles of the structure that holds the median unit of structure mass: half the mass in structures
    lies in structures with at least this many particles (0 without structures)."""
    if not len(members):
        return 0
    order = np.argsort(members, kind="stable")
    cumulative = np.cumsum(mass[order])
    return int(members[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])


def structure_summary(st: Structures) -> dict:
    """JSON-ready numbers: count, particles per structure (by number and by mass), shapes and mass fractions."""
    n = st.members
    in_structures = st.mass.sum()
    out = {
        "structures": int(len(n)),
        "particles_median": float(np.median(n)) if len(n) else 0.0,
        "particles_mean": float(np.mean(n)) if len(n) else 0.0,
        "particles_max": int(n.max()) if len(n) else 0,
        "particles_quartiles": [float(v) for v in np.percentile(n, [25, 75])] if len(n) else [0.0, 0.0],
        "resolved_32": int(np.sum(n >= 32)),
        "particles_mass_median": mass_weighted_median(n, st.mass),
        "resolved_32_mass_fraction": float(st.mass[n >= 32].sum() / in_structures) if len(n) else 0.0,
        "mass_fraction": float(in_structures / st.total_mass),
        "isolated_particles": int(st.isolated),
        "isolated_mass_fraction": st.isolated_mass / st.total_mass,
        "shapes": {},
    }
    for k, name in enumerate(SHAPES):
        sel = st.shape == k
        out["shapes"][name] = {"count": int(sel.sum()), "mass_fraction": float(st.mass[sel].sum() / st.total_mass),
                               "particles_median": float(np.median(n[sel])) if sel.any() else 0.0}
    return out
