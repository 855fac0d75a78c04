"""One tessellation per time step: kinetic updates of the previous one where possible, else a rebuild."""
import numpy as np

from .ghosts import perturbation
from .kinetic import KineticMesh
from .tessellation import Tessellation, check_backend, delaunay


class Tessellator:
    """Tessellations of the successive positions of one particle set, one per time step.

    With ``kinetic=True`` a periodic 2D or 3D tessellation is updated from the previous one
    (:class:`~dtfehydro.mesh.kinetic.KineticMesh`: flips and local re-insertion, certified Delaunay) and rebuilt
    with :func:`delaunay` only when that fails or nothing can be tracked (open sets, D = 1, the first
    step). Rebuilds start from the ghost margin the previous step needed. Either way the result is the
    tessellation ``delaunay(x, box)`` gives, in the same canonical order. ``counts`` tallies kinetic
    updates and rebuilds; ``last`` describes the last step.

    Parameters
    ----------
    backend : str
        Triangulation backend of the rebuilds (:data:`~dtfehydro.mesh.tessellation.BACKENDS`).
    kinetic : bool
        Update the previous tessellation where possible (paper Sect. 5; docs/tessellation.md §3).
    """

    def __init__(self, backend="auto", kinetic=True):
        check_backend(backend)
        self.backend = backend
        self.kinetic = bool(kinetic)
        self._mesh = None
        self._noise = None
        self._margin_spacings = None  # ghost margin the last tessellation needed, in mean spacings
        self.counts = {"kinetic": 0, "rebuilt": 0}
        self.last = {}

    def __call__(self, x, box, noise=None):
        """The Delaunay tessellation of positions x (N, D) in ``box`` (None: open set); ``noise`` (N, D) the
        connectivity perturbation of a periodic set (default :func:`~dtfehydro.mesh.ghosts.perturbation`), the
        same at every call."""
        n, d = x.shape
        spacing = None if box is None else (float(np.prod(box)) / n) ** (1.0 / d)
        if self._mesh is not None and self._mesh.n == n:
            out = self._mesh.update(x)
            self.last = {"method": "kinetic", **self._mesh.stats}
            if out is not None:
                simp, images, rmax = out
                self.counts["kinetic"] += 1
                self._margin_spacings = 1.15 * rmax / spacing
                return Tessellation(d, n, box, simp, images, x, min(1.15 * rmax, float(np.min(box))), rmax)
            self.last = {"method": "rebuilt", "failed kinetic": self.last}
        else:
            self.last = {"method": "rebuilt"}
        guess = None if self._margin_spacings is None else self._margin_spacings * spacing
        if box is not None:
            self._noise = perturbation(n, box) if noise is None else noise
        tess = delaunay(x, box, check=False, margin=guess, backend=self.backend, noise=self._noise)
        self.counts["rebuilt"] += 1
        self._mesh = None
        if self.kinetic and box is not None and d > 1:
            self._mesh = KineticMesh.from_tessellation(tess, x, self._noise)
        if box is not None:  # next rebuild's first guess: 15% above what this one needed
            self._margin_spacings = 1.15 * tess.margin_needed / spacing
        return tess
