"""``Hydro`` config keys shared by several schemes, declared once (a scheme lists the ones it uses in its
``parameters``; the section accepts every scheme's keys whichever scheme runs)."""
from ..mesh.tessellation import BACKENDS
from ..parameters import Key, non_negative


def _fraction(v):
    return None if 0.0 <= v <= 1.0 else "must be in [0, 1]"


#: The Delaunay tessellation of the tessellation schemes (DTFE, VPH).
TESSELLATION_KEYS = {
    "tessellation": Key(str, "auto", choices=BACKENDS,
                        doc="DTFE, VPH: Delaunay backend (auto: bowyer-watson for periodic boxes, qhull for open)"),
    "retriangulation": Key(str, "kinetic", choices=("kinetic", "rebuild"),
                           doc="DTFE, VPH: update the previous step's tessellation by flips (kinetic; periodic "
                               "2D and 3D boxes, same result) or build a new one every step (rebuild)"),
}

#: The Monaghan (1992) pair viscosity (SPH pairs, VPH faces).
MONAGHAN_KEYS = {
    "viscosity_alpha": Key(float, 1.0, non_negative, doc="SPH, VPH: linear Monaghan viscosity coefficient alpha"),
    "viscosity_beta": Key(float, 2.0, non_negative, doc="SPH, VPH: quadratic Monaghan viscosity coefficient beta"),
}

#: The shock switch of the artificial viscosity (docs/noise.md §1), for every scheme.
SHOCK_SWITCH_KEYS = {
    "viscosity_switch": Key(bool, None, doc="scale the viscosity by a per-particle shock switch (Cullen & "
                                            "Dehnen 2010 form): on ahead of shocks, decaying behind them "
                                            "(default: on for VPH, off for DTFE and SPH)"),
    "viscosity_switch_min": Key(float, 0.05, _fraction, doc="floor of the shock switch (fraction of the full "
                                                            "viscosity kept everywhere)"),
    "viscosity_switch_decay": Key(float, 0.1, non_negative, doc="decay rate of the shock switch in units of "
                                                                 "c_i / l_i"),
}

#: The Balsara (1995) shear switch of the artificial viscosity (docs/noise.md §11), for DTFE and SPH.
BALSARA_KEYS = {
    "balsara_switch": Key(bool, None, doc="multiply the viscosity by the Balsara (1995) factor |div v| / (|div v| + "
                                          "|curl v| + 1e-4 c/l), which turns it off in shear flows (default: on "
                                          "for DTFE, off for SPH)"),
}

#: Noise control of the tessellation schemes (docs/noise.md §2-3).
NOISE_KEYS = {
    "conduction": Key(float, 0.5, non_negative, doc="DTFE, VPH: artificial conduction of u across the Voronoi "
                                                    "faces, maximum coefficient alpha_D (0: off)"),
    "conduction_switch": Key(bool, True, doc="DTFE, VPH: evolve alpha_D per particle from the Laplacian of u "
                                             "(else constant); always limited where the viscosity switch is on"),
    "regularisation": Key(float, 0.0, non_negative, doc="DTFE, VPH: strength kappa of the Lagrangian term that "
                                                        "steers particles to the centroids of their Voronoi cells "
                                                        "(0: off)"),
}

#: The DTFE remap of u at topology changes (docs/noise.md §4).
FLIP_REMAP_KEYS = {
    "flip_remap": Key(float, 0.0, _fraction, doc="DTFE: where a re-triangulation changes a particle's star volume, "
                                                 "keep this fraction (0..1) of its pressure instead of its u "
                                                 "(energy conserved; 0: off)"),
    "flip_relaxation": Key(float, 300.0, non_negative, doc="DTFE: absorb the jump of a particle's star volume at a "
                                                         "topology change in a volume offset that relaxes "
                                                         "over this many l_i/c_i (0: off, the jump acts at once)"),
    "flip_relaxation_target": Key(str, "voronoi", choices=("star", "voronoi"),
                                  doc="DTFE: the volume a particle's effective volume relaxes to: its share "
                                      "W_i/(D+1) of the Delaunay star (star), which jumps at flips, or its "
                                      "Voronoi cell, which does not (voronoi)"),
    "offset_force": Key(float, 1.0, _fraction,
                        doc="DTFE: let the pressure gradient act on the volume offsets of flip relaxation too "
                            "(0 to 1; 1: a particle's acceleration is that of its effective volume; 0: off)"),
    "flip_relaxation_compression": Key(float, 0.0, non_negative,
                                       doc="DTFE: relax the volume offsets also at this multiple of the particle's "
                                           "compression rate max(0, -(div v)_i), so a shock releases what its "
                                           "flips hid (0: off)"),
}
