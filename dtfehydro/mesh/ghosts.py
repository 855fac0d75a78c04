"""Periodic ghost images and the connectivity perturbation of degenerate point sets (docs/tessellation.md).

A periodic box is tessellated as the particles plus their images within a ghost margin of the box
faces. Co-spherical sets (lattices) are tessellated on positions displaced by a deterministic
perturbation of :data:`PERTURBATION` mean spacings, the same for every image of a particle.
"""
import numpy as np

from ..morton import morton_order

#: Size of the connectivity perturbation in mean interparticle spacings.
PERTURBATION = 1e-8
_SEED = 20030306  # fixed: the connectivity perturbation is part of the algorithm, not of the data


def ghost_images(x, box, margin):
    """The particles x (N, D) and their periodic images within ``margin`` (D,) of the box faces.

    Returns
    -------
    points : ndarray (P, D)
        The particles first, then the images (one axis after the other, so corners are included).
    original : ndarray (P,)
        The particle each point is an image of.
    images : ndarray (P, D) int8
        The image shift of each point in box units.
    """
    n, d = x.shape
    pts, orig, img = x, np.arange(n), np.zeros((n, d), dtype=np.int8)
    for k in range(d):
        lo = pts[:, k] < margin[k]
        hi = pts[:, k] >= box[k] - margin[k]
        shift = np.zeros(d)
        shift[k] = box[k]
        add_i = np.zeros(d, dtype=np.int8)
        add_i[k] = 1
        pts = np.concatenate([pts, pts[lo] + shift, pts[hi] - shift])
        orig = np.concatenate([orig, orig[lo], orig[hi]])
        img = np.concatenate([img, img[lo] + add_i, img[hi] - add_i])
    return pts, orig, img


def ghost_points(x, box, margin, noise=None):
    """:func:`ghost_images` in Morton order, with the connectivity coordinates: (points, particle of each,
    image shifts, points + the particle's perturbation). ``noise`` defaults to :func:`perturbation`."""
    pts, orig, img = ghost_images(x, box, margin)
    order = morton_order(pts)
    pts, orig, img = pts[order], orig[order], img[order]
    if noise is None:
        noise = perturbation(len(x), box)
    return pts, orig, img, pts + noise[orig]


def perturbation_stream():
    """The generator whose uniform(-1, 1) draws, D per particle in particle order, make the perturbation."""
    return np.random.default_rng(_SEED)


def perturbation_at_spacing(n, d, spacing):
    """Deterministic displacements (n, D), uniform in +-PERTURBATION * spacing per component."""
    return perturbation_stream().uniform(-1.0, 1.0, size=(n, d)) * (PERTURBATION * spacing)


def perturbation(n, box):
    """The displacements (n, D) of the connectivity coordinates of n particles in a periodic box: the
    tessellation is that of positions + perturbation(n, box)."""
    d = len(box)
    return perturbation_at_spacing(n, d, (float(np.prod(box)) / n) ** (1.0 / d))
