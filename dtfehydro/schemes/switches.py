"""Per-particle switches of the artificial viscosity and conduction (docs/noise.md §1-2).

Both are fields of ``State.aux`` that a scheme evolves once per step (``update_auxiliary``), so snapshots and
checkpoints carry them and restarts continue them exactly.

* :class:`ShockSwitch` (the shock indicator of Cullen & Dehnen 2010, MNRAS 408, 669, in the form SWIFT's
  SPHENIX scheme uses): with the particle's velocity divergence div_i and its change since the last step,
  S_i = l_i^2 max(0, -d(div)/dt) where div_i < 0 (converging flow that converges ever faster, i.e. ahead of
  a shock), the local value f_loc = S_i / (S_i + c_i^2) in [0, 1); f_i jumps up to f_loc and otherwise decays
  towards it at the rate decay * c_i / l_i (implicitly, stable for any step), never below ``minimum``.
  The scheme multiplies its viscosity by f (per simplex or pair: the mean of the vertices' or ends' f).
* :class:`ConductionSwitch` (Price 2008, JCP 227, 10040; the alpha_D evolution of SPHENIX): alpha_D,i grows
  with the Laplacian of u, beta l_i lap(u)_i / sqrt(u_i), decays at c_i / l_i towards ``minimum``, and is
  capped by maximum (1 - f_i) so that there is no conduction where the viscosity acts (shocks). Without the
  switch alpha_D = maximum (1 - f_i) everywhere.
* :func:`balsara_factors` (Balsara 1995, JCP 121, 357): B_i = |div v|_i / (|div v|_i + |curl v|_i + 1e-4 c_i/l_i),
  1 in pure compression and 0 in pure shear; recomputed from the velocities at every force evaluation.
"""
import numpy as np

#: Snapshot names of the fields.
VISCOSITY_SWITCH = "ViscositySwitch"
DIVERGENCE_PREVIOUS = "VelocityDivergencePrevious"
CONDUCTION_SWITCH = "ConductionSwitch"
#: Floor of the Balsara denominator in units of c_i / l_i.
BALSARA_EPS = 1e-4


def balsara_factors(div, curl, c, lengths):
    """Balsara (1995) B_i = |div v|_i / (|div v|_i + |curl v|_i + 1e-4 c_i / l_i) of per-particle estimates of
    div v (N,) and |curl v| (N,), with sound speeds c and lengths l (h_i in SPH)."""
    denom = np.abs(div) + curl + BALSARA_EPS * c / lengths
    return np.divide(np.abs(div), denom, out=np.zeros_like(div), where=denom > 0.0)


class ShockSwitch:
    """The viscosity switch f_i (module docstring).

    Parameters
    ----------
    minimum : float
        Floor of f (fraction of the full viscosity kept everywhere).
    decay : float
        Decay rate of f in units of c_i / l_i.
    """

    def __init__(self, minimum=0.0, decay=0.1):
        self.minimum = float(minimum)
        self.decay = float(decay)

    def fields(self):
        """The switch starts at its floor; the divergence history at zero."""
        return {VISCOSITY_SWITCH: self.minimum, DIVERGENCE_PREVIOUS: 0.0}

    def update(self, aux, div, lengths, c, dt_previous):
        """Evolve f in ``aux`` from the divergence now (div) and at the last step's start.

        Parameters
        ----------
        aux : dict
            Holds :data:`VISCOSITY_SWITCH` and :data:`DIVERGENCE_PREVIOUS`, replaced by their new values.
        div : ndarray (N,)
            Velocity divergence of every particle now.
        lengths, c : ndarray (N,)
            Particle sizes l_i and sound speeds c_i.
        dt_previous : float
            Time since the last update (0 before the first step: no rate, no decay).
        """
        f = aux[VISCOSITY_SWITCH]
        rate = (div - aux[DIVERGENCE_PREVIOUS]) / dt_previous if dt_previous > 0.0 else np.zeros_like(div)
        source = np.where(div < 0.0, lengths**2 * np.maximum(-rate, 0.0), 0.0)
        local = source / np.maximum(source + c**2, 1e-300)
        ratio = dt_previous * self.decay * c / lengths
        decayed = (f + local * ratio) / (1.0 + ratio)
        aux[VISCOSITY_SWITCH] = np.maximum(np.where(local > f, local, decayed), self.minimum)
        aux[DIVERGENCE_PREVIOUS] = div


class ConductionSwitch:
    """The conduction coefficient alpha_D,i (module docstring).

    Parameters
    ----------
    maximum : float
        Largest alpha_D (the ``conduction`` key).
    switched : bool
        Evolve alpha_D from the Laplacian of u; else alpha_D = maximum (1 - f_i).
    beta : float
        Growth coefficient of the switch.
    minimum : float
        Floor of alpha_D.
    """

    def __init__(self, maximum, switched=True, beta=1.0, minimum=0.0):
        self.maximum = float(maximum)
        self.switched = bool(switched)
        self.beta = float(beta)
        self.minimum = float(minimum)

    def fields(self):
        """alpha_D starts at its floor (switched) or at its maximum (constant)."""
        return {CONDUCTION_SWITCH: self.minimum if self.switched else self.maximum}

    def update(self, aux, laplace_u, u, lengths, c, dt_previous):
        """Evolve alpha_D in ``aux`` over dt_previous, then cap it where the viscosity switch is on.

        Parameters
        ----------
        aux : dict
            Holds :data:`CONDUCTION_SWITCH` (and :data:`VISCOSITY_SWITCH` if the viscosity is switched).
        laplace_u : ndarray (N,)
            Laplacian of the specific internal energy at every particle.
        u, lengths, c : ndarray (N,)
            Specific internal energies, particle sizes and sound speeds.
        dt_previous : float
            Time since the last update.
        """
        alpha = aux[CONDUCTION_SWITCH]
        if self.switched:
            growth = self.beta * lengths * laplace_u / np.sqrt(np.maximum(u, 1e-300))
            alpha = alpha + dt_previous * (growth - (alpha - self.minimum) * c / lengths)
        else:
            alpha = np.full_like(u, self.maximum)
        cap = self.maximum * (1.0 - aux[VISCOSITY_SWITCH]) if VISCOSITY_SWITCH in aux else self.maximum
        aux[CONDUCTION_SWITCH] = np.clip(alpha, self.minimum, np.maximum(cap, self.minimum))
