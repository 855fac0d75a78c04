"""Slice pictures of gridded fields (``dtfehydro grid --png``): one PNG per field with a colour bar in the
field's units; vectors are drawn as their magnitude, tensors as their norm (σ_ij σ_ij)^1/2."""
import numpy as np

from ..io.grid_file import unit_strings
from ..units import KPC_CM

__all__ = ["plot_grid_slices", "slice_of"]

_AXES = "xyz"
_LENGTHS = (("kpc", KPC_CM), ("pc", KPC_CM * 1e-3), ("Mpc", KPC_CM * 1e3), ("cm", 1.0), ("km", 1e5))


def slice_of(field, dims, axis=2, index=None):
    """(image (rows along the second in-plane axis), in-plane axes, index) of a scalar field: the plane
    ``index`` (default the middle) across ``axis`` in 3D, the field itself in 2D."""
    d = len(dims)
    if d == 2:
        return field.T, (0, 1), None
    if axis not in (0, 1, 2):
        raise ValueError(f"slice axis must be 0, 1 or 2, got {axis}")
    index = dims[axis] // 2 if index is None else int(index)
    if not 0 <= index < dims[axis]:
        raise ValueError(f"slice index {index} is outside 0..{dims[axis] - 1} along {_AXES[axis]}")
    plane = np.take(field, index, axis=axis)
    return plane.T, tuple(k for k in range(3) if k != axis), index


def _scalar_view(name, data, d):
    """(label, scalar array) of a field: magnitude of vectors, norm of tensors."""
    extra = data.ndim - d
    if extra == 0:
        return name, data
    if extra == 1:
        return f"|{name}|", np.sqrt(np.sum(data**2, axis=-1))
    return f"|{name}| (Frobenius norm)", np.sqrt(np.sum(data**2, axis=(-2, -1)))


def _length_label(units):
    for name, cm in _LENGTHS:
        if np.isclose(units.length_cm, cm, rtol=1e-6):
            return name
    return f"{units.length_cm:.4g} cm"


def _unit_label(scaling, units):
    """The code unit of a field as "<factor> <cgs unit>" in mathtext, e.g. 6.768e-22 g cm^-3."""
    import astropy.units as u

    factor, cgs, _ = unit_strings(scaling, units)
    return f"{factor:.4g}" + (f" {u.Unit(cgs).to_string('latex_inline')}" if cgs else "")


def _norm(img):
    """Log scale for positive fields spanning more than a decade, symmetric linear for signed ones."""
    from matplotlib.colors import LogNorm, Normalize

    finite = img[np.isfinite(img)]
    if finite.size == 0:
        return Normalize(0, 1), "viridis"
    lo, hi = float(finite.min()), float(finite.max())
    if lo > 0 and hi > 10 * lo:
        return LogNorm(lo, hi), "viridis"
    if lo < 0 < hi:
        top = max(-lo, hi)
        return Normalize(-top, top), "RdBu_r"
    return Normalize(lo, hi if hi > lo else lo + 1.0), "viridis"


def plot_grid_slices(fields, geom, scalings, units, base, axis=2, index=None, title=""):
    """Write ``base_<field>.png`` for every field; returns the paths."""
    from matplotlib.figure import Figure

    d = len(geom.dims)
    paths = []
    length = _length_label(units)
    for name, data in fields.items():
        label, scalar = _scalar_view(name, np.asarray(data), d)
        img, (ku, kv), idx = slice_of(scalar, geom.dims, axis, index)
        extent = (geom.left[ku], geom.right[ku], geom.left[kv], geom.right[kv])
        norm, cmap = _norm(img)
        fig = Figure(figsize=(6.0, 5.0))
        ax = fig.add_subplot()
        im = ax.imshow(np.ma.masked_invalid(img), origin="lower", extent=extent, norm=norm, cmap=cmap,
                       interpolation="nearest")
        fig.colorbar(im, ax=ax, label=f"{label} [{_unit_label(scalings.get(name, (0, 0, 0)), units)}]")
        ax.set_xlabel(f"{_AXES[ku]} [{length}]")
        ax.set_ylabel(f"{_AXES[kv]} [{length}]")
        where = "" if idx is None else (f", {_AXES[axis]} = {geom.left[axis] + (idx + 0.5) * geom.cell[axis]:.4g} "
                                        f"{length} (plane {idx})")
        ax.set_title(f"{title}{where}", fontsize=9)
        path = f"{base}_{name}.png"
        fig.savefig(path, dpi=120, bbox_inches="tight")
        paths.append(path)
    return paths
