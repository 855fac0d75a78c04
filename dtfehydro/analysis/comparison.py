"""The paper's Sect. 3.1 comparison of DTFE and SPH densities on any periodic snapshot: both estimates,
the sector and truth tables (:mod:`dtfehydro.analysis.sectors`), the figures
(:mod:`dtfehydro.analysis.comparison_figures`) and the files of the report."""
from __future__ import annotations

import csv
import json
import math
import os
import time
from dataclasses import dataclass

import numpy as np

from ..estimators.dtfe import dtfe_density, dtfe_slice, slice_points
from ..estimators.kernels import neighbour_number
from ..estimators.sph import sph_density, sph_field
from ..ics.synthetic import SyntheticField
from ..io.snapshot import read_snapshot
from ..mesh.tessellation import delaunay
from ..periodic import minimum_image
from ..timing import StageTimer
from ..units import KPC_CM
from .comparison_figures import FigureData, figure_density_maps, figure_sectors, figure_truth
from .sectors import sector_of, sector_table, truth_table

__all__ = ["compare_snapshot"]

_AXIS_NAMES = "xyz"
_DPI = 150


# ----------------------------------------------------------------------------------------------- output
def _clean(obj):
    """JSON-safe copy: numpy scalars/arrays to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _write_json(path, obj):
    with open(path, "w") as f:
        json.dump(_clean(obj), f, indent=2)
        f.write("\n")


def _write_csv(path, rows):
    keys = list(rows[0].keys()) if rows else []
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in keys})


def _length_unit(units):
    cm = getattr(units, "length_cm", None)
    if cm is None:
        return ""
    for name, ref in (("kpc", KPC_CM), ("pc", KPC_CM * 1e-3), ("Mpc", KPC_CM * 1e3), ("cm", 1.0),
                      ("m", 100.0), ("km", 1e5)):
        if math.isclose(cm, ref, rel_tol=1e-6):
            return name
    return f"{cm:.3g} cm"


# --------------------------------------------------------------------------------------------- pipeline
def _slab_mask(x, axis, position, width, box):
    d = minimum_image(x[:, axis] - position, box[axis])
    return np.abs(d) < 0.5 * width


@dataclass
class _Slice:
    """The slice maps of the comparison, in units of <rho>, and where they lie."""

    position: float | None    # along the slice normal (3D), None in 2D
    points: np.ndarray
    extent: tuple
    axes: tuple               # the in-plane axes
    dtfe_map: np.ndarray
    sph_map: np.ndarray
    true_map: np.ndarray | None


def _read_periodic(path, axis):
    """The snapshot, checked to be periodic and 2D or 3D (with a valid slice axis)."""
    snap = read_snapshot(path)
    if snap.box is None:
        raise ValueError(f"{os.fspath(path)}: compare_snapshot needs a periodic snapshot")
    if snap.dim not in (2, 3):
        raise ValueError(f"{os.fspath(path)}: compare_snapshot needs a 2D or 3D snapshot, got {snap.dim}D")
    if snap.dim == 3 and axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, got {axis}")
    return snap


def _densities(snap, n_neighbours, timer):
    """The tessellation, rho_DTFE, rho_SPH and the smoothing lengths."""
    x, m, box = snap.positions, snap.masses, snap.box
    tess = timer("tessellation", delaunay, x, box)
    rho_dtfe = timer("dtfe_density", dtfe_density, x, m, box, tess=tess)
    rho_sph, h = timer("sph_density", sph_density, x, m, box, n_neighbours=n_neighbours)
    return tess, rho_dtfe, rho_sph, h


def _synthetic_field(snap):
    """The synthetic field a snapshot records, or None (also for an unreadable record)."""
    if "synthetic_field" not in snap.attrs:
        return None
    try:
        return SyntheticField.from_json(snap.attrs["synthetic_field"])
    except (ValueError, KeyError, TypeError):
        return None


def _tables(snap, field, rho_dtfe, rho_sph, mean_rho):
    """Sector of every particle, the sector table, and for a known density the true densities and the truth
    table (else None, None)."""
    sectors = sector_of(rho_dtfe, rho_sph, mean_rho)
    table = sector_table(rho_dtfe, rho_sph, snap.masses, mean_rho)
    rho_true = snap.extra.get("TrueDensity")
    if rho_true is None:
        return sectors, table, None, None
    rho_true = np.asarray(rho_true, dtype=np.float64)
    structure = snap.extra.get("StructureType")
    if structure is None and field is not None:
        structure = field.structure_type(snap.positions)
    return sectors, table, rho_true, truth_table(rho_dtfe, rho_sph, rho_true, sectors, structure)


def _slice_maps(snap, axis, position, npix, tess, rho_dtfe, rho_sph, h, mean_rho, field, timer):
    """DTFE, SPH and (synthetic snapshots) true density on the slice, divided by <rho>."""
    x, m, box = snap.positions, snap.masses, snap.box
    pos_val = None
    if snap.dim == 3:
        pos_val = 0.5 * box[axis] if position is None else float(position)
    pts, extent, axes = slice_points(box, axis, pos_val, npix)
    dtfe_map, extent = timer("dtfe_slice", dtfe_slice, x, m, box, axis, pos_val, npix, tess=tess, density=rho_dtfe)
    dtfe_map = dtfe_map / mean_rho
    sph_map = timer("sph_slice", sph_field, x, m, rho_sph, h, pts, box).reshape(npix, npix) / mean_rho
    true_map = None
    if field is not None:
        true_map = timer("true_slice", field.density, pts).reshape(npix, npix) / mean_rho
    return _Slice(pos_val, pts, extent, axes, dtfe_map, sph_map, true_map)


def _slabs(snap, axis, cut, unit, slice_width, sector_slab_width):
    """The particle slabs of Figs. 1 and 2 around the slice: (widths, masks, titles, where the slice is)."""
    n, dim = len(snap), snap.dim
    if dim == 2:
        everyone = np.ones(n, dtype=bool)
        return (None, None), (everyone, everyone), (f"Particles ({n:,})", f"All particles ({n:,})"), "full plane"
    spacing = (float(np.prod(snap.box)) / n) ** (1.0 / dim)
    w1 = 2.0 * spacing if slice_width is None else float(slice_width)
    w2 = 2.0 * w1 if sector_slab_width is None else float(sector_slab_width)
    slab1 = _slab_mask(snap.positions, axis, cut.position, w1, snap.box)
    slab2 = _slab_mask(snap.positions, axis, cut.position, w2, snap.box)
    an = _AXIS_NAMES[axis]
    us = f" {unit}" if unit else ""
    titles = (f"Particles, {w1:.3g}{us} slab at {an} = {cut.position:.3g}{us}",
              f"Particles in a {w2:.3g}{us} slab ({slab2.sum():,})")
    return (w1, w2), (slab1, slab2), titles, f"slice {an} = {cut.position:.3g}{us}"


def _figure_data(path, snap, cut, slabs, n_neighbours, rho_dtfe, rho_sph, mean_rho, sectors, truth_panels):
    """The panels' content (:class:`~dtfehydro.analysis.comparison_figures.FigureData`); ``truth_panels`` are
    its fields for a known density."""
    x, n, dim = snap.positions, len(snap), snap.dim
    _, (slab1, slab2), (slab_title, thick_title), where = slabs
    unit = _length_unit(snap.units)
    ulab = f" [{unit}]" if unit else ""
    u, v = cut.axes
    name = os.path.basename(os.fspath(path))
    suptitle = (f"{name}: N = {n:,}, {dim}D periodic, {where}, "
                rf"$N_{{\rm SPH}}$ = {neighbour_number(dim, n_neighbours)}")
    return FigureData(extent=cut.extent, labels=(f"{_AXIS_NAMES[u]}{ulab}", f"{_AXIS_NAMES[v]}{ulab}"),
                      suptitle=suptitle, x_sph=rho_sph / mean_rho, ratio=rho_dtfe / rho_sph, sectors=sectors,
                      sph_map=cut.sph_map, dtfe_map=cut.dtfe_map, slab_uv=(x[slab1, u], x[slab1, v]),
                      slab_title=slab_title, thick_uv=(x[slab2, u], x[slab2, v]), thick_sectors=sectors[slab2],
                      thick_title=thick_title, **truth_panels)


def _save(fig, path):
    fig.savefig(path, dpi=_DPI)


def _write_figures(out_dir, data, cmap, timer):
    """fig1_density_maps.png, fig2_sectors.png and, when the truth is in ``data``, fig3_truth.png."""
    files = {"fig1": os.path.join(out_dir, "fig1_density_maps.png"), "fig2": os.path.join(out_dir, "fig2_sectors.png")}
    timer("fig1", lambda: _save(figure_density_maps(data, cmap=cmap), files["fig1"]))
    timer("fig2", lambda: _save(figure_sectors(data), files["fig2"]))
    if data.truth is not None and data.true_map is not None:
        files["fig3"] = os.path.join(out_dir, "fig3_truth.png")
        timer("fig3", lambda: _save(figure_truth(data, cmap=cmap), files["fig3"]))
    return files


def _write_tables(out_dir, table, truth, files):
    """sectors.json/csv and, with a known density, truth.json/csv; their paths are added to ``files``."""
    files["sectors_json"] = os.path.join(out_dir, "sectors.json")
    files["sectors_csv"] = os.path.join(out_dir, "sectors.csv")
    _write_json(files["sectors_json"], table)
    _write_csv(files["sectors_csv"], table)
    if truth is not None:
        files["truth_json"] = os.path.join(out_dir, "truth.json")
        files["truth_csv"] = os.path.join(out_dir, "truth.csv")
        _write_json(files["truth_json"], truth)
        _write_csv(files["truth_csv"], [truth["all"]] + truth["by_sector"] + truth["by_structure"])


def compare_snapshot(path, out_dir, *, axis=2, position=None, npix=512, slice_width=None, n_neighbours=None,
                     sector_slab_width=None, cmap="magma") -> dict:
    """The paper's Sect. 3.1 analysis of a periodic 2D or 3D snapshot; writes figures and tables.

    Both densities are always recomputed (whatever Density/SmoothingLength the file holds): rho_DTFE
    with :func:`dtfehydro.estimators.dtfe.dtfe_density` (one tessellation, reused for the slice map) and rho_SPH
    with :func:`dtfehydro.estimators.sph.sph_density` (``n_neighbours``, default 40 in 3D). <rho> = total mass /
    box volume.

    3D: the maps are zero-thickness slices perpendicular to ``axis`` at ``position`` (default mid-box);
    the particle panels show slabs of width ``slice_width`` (Fig. 1; default 2 mean interparticle
    spacings) and ``sector_slab_width`` (Fig. 2; default 2 x slice_width) centred on the slice.
    2D: the slice is the plane itself and the slabs hold all particles.

    Files in ``out_dir``: fig1_density_maps.png, fig2_sectors.png, sectors.json, sectors.csv,
    summary.json; with a ``TrueDensity`` array also truth.json, truth.csv and (when the snapshot
    records its synthetic field, or has TrueDensity only) fig3_truth.png.

    Parameters
    ----------
    path : str or os.PathLike
        A periodic 2D or 3D snapshot.
    out_dir : str or os.PathLike
        Directory of the figures and tables (created).
    axis, position, npix : int, float, int
        Slice normal (3D), its position and the map resolution.
    slice_width, sector_slab_width : float, optional
        Slab widths of the particle panels (3D).
    n_neighbours : int, optional
        SPH neighbour number.
    cmap : str
        Colour map of the density maps.

    Returns
    -------
    dict
        The summary: snapshot, out_dir, n, dim, box, mean_density, n_neighbours, slice (axis, position,
        npix, extent, slice_width, sector_slab_width), ratio (median, p05, p95 over all particles and the
        fraction of particles whose two estimates differ by a factor >= 5),
        sectors (the :func:`~dtfehydro.analysis.sectors.sector_table`), truth
        (:func:`~dtfehydro.analysis.sectors.truth_table` or None), files (name -> path) and timings
        (seconds per stage).
    """
    t_start = time.perf_counter()
    timer = StageTimer()
    snap = timer("read", _read_periodic, path, axis)
    os.makedirs(out_dir, exist_ok=True)
    tess, rho_dtfe, rho_sph, h = _densities(snap, n_neighbours, timer)
    mean_rho = float(snap.masses.sum() / float(np.prod(snap.box)))
    field = _synthetic_field(snap)
    sectors, table, rho_true, truth = timer("tables", _tables, snap, field, rho_dtfe, rho_sph, mean_rho)
    cut = _slice_maps(snap, axis, position, npix, tess, rho_dtfe, rho_sph, h, mean_rho, field, timer)
    slabs = _slabs(snap, axis, cut, _length_unit(snap.units), slice_width, sector_slab_width)
    truth_panels = {} if truth is None else dict(true_map=cut.true_map, rho_true=rho_true, rho_sph=rho_sph,
                                                 rho_dtfe=rho_dtfe, x_true=rho_true / mean_rho, truth=truth)
    data = _figure_data(path, snap, cut, slabs, n_neighbours, rho_dtfe, rho_sph, mean_rho, sectors, truth_panels)
    files = _write_figures(out_dir, data, cmap, timer)
    _write_tables(out_dir, table, truth, files)
    files["summary_json"] = os.path.join(out_dir, "summary.json")
    timings = {**timer.stages, "total": time.perf_counter() - t_start}
    (w1, w2), _, _, _ = slabs
    summary = _clean({
        "snapshot": os.fspath(path), "out_dir": os.fspath(out_dir), "n": len(snap), "dim": snap.dim,
        "box": snap.box.tolist(), "mean_density": mean_rho, "n_neighbours": neighbour_number(snap.dim, n_neighbours),
        "slice": {"axis": int(axis) if snap.dim == 3 else None, "position": cut.position, "npix": int(npix),
                  "extent": list(cut.extent), "slice_width": w1, "sector_slab_width": w2},
        "ratio": {"median": float(np.median(data.ratio)), "p05": float(np.percentile(data.ratio, 5)),
                  "p95": float(np.percentile(data.ratio, 95)),
                  "factor_5_fraction": float(np.mean(np.maximum(data.ratio, 1.0 / data.ratio) >= 5.0))},
        "sectors": table, "truth": truth, "files": files, "timings": timings,
    })
    _write_json(files["summary_json"], summary)
    return summary
