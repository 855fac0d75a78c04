"""Figures of ``compare-exact`` (:mod:`dtfehydro.analysis.exact`): runs overlaid on the exact answer."""
import numpy as np

from ..estimators.dtfe import dtfe_field

_DPI = 150
_MAX_POINTS = 20000  # particles drawn per run in scatter panels


def _figure(nrows, ncols, size):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    return fig, np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False))


def _subsample(n, seed=0):
    if n <= _MAX_POINTS:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, _MAX_POINTS, replace=False))


def _radial_panel(ax, results, key, exact_label, ylabel):
    """Particles (faint), the binned mean (line) of each run and the exact profile (black: the exact function
    where the result holds its ``exact_curve``, else its bin means)."""
    for i, r in enumerate(results):
        rr, val = r["scatter"]
        s = _subsample(len(rr), i)
        ax.plot(rr[s], val[s], ".", ms=1.0, alpha=0.25, color=f"C{i}")
        ax.plot(r["profile"]["r"], r["profile"][key], "-", lw=1.5, color=f"C{i}", label=r["label"])
    prof = results[0]["profile"]
    r_exact, exact = prof.get("exact_curve", (prof["r"], prof["exact"]))  # the function itself where it is known
    ax.plot(r_exact, exact, "-", color="k", lw=1.2, label=exact_label)
    ax.set_xlabel("r")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)


def plot_gresho(results, path):
    """v_phi against r about the vortex centre."""
    fig, axes = _figure(1, 1, (7.0, 5.0))
    ax = axes[0, 0]
    _radial_panel(ax, results, "vphi", "exact", r"$v_\phi$")
    ax.set_title(f"Gresho-Chan vortex, t = {results[0]['time']:.3g}: "
                 + ", ".join(f"{r['label']} L1 = {r['l1_vphi']:.4f}" for r in results), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)


def plot_sedov(results, path):
    """Density against r with the similarity solution, shock radii marked."""
    fig, axes = _figure(1, 1, (7.0, 5.0))
    ax = axes[0, 0]
    _radial_panel(ax, results, "density", "Sedov-Taylor", r"$\rho$")
    ax.axvline(results[0]["shock_radius_exact"], color="k", ls=":", lw=0.8)
    for i, r in enumerate(results):
        ax.axvline(r["shock_radius"], color=f"C{i}", ls="--", lw=0.8)
    ax.set_title(f"Sedov blast, t = {results[0]['time']:.3g}: "
                 + ", ".join(f"{r['label']} R {100 * r['shock_radius_error']:+.1f} %" for r in results), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)


def _density_map(snap, npix=256):
    """The DTFE interpolation of the snapshot's own densities on a grid of the 2D box (paper Eq. 5)."""
    g = (np.arange(npix) + 0.5) / npix
    xx, yy = np.meshgrid(g * snap.box[0], g * snap.box[1])
    pts = np.stack([xx.ravel(), yy.ravel()], axis=1)
    return dtfe_field(snap.positions, snap.masses, pts, snap.box, density=snap.density).reshape(npix, npix)


def plot_kelvin_helmholtz(results, path, map_times=(1.0, 2.0, 4.0, 6.0)):
    """Mode amplitude against time with linear theory, and density maps at multiples of tau_KH per run."""
    fig, axes = _figure(1 + len(results), len(map_times), (3.2 * len(map_times), 3.0 * (1 + len(results))))
    top = axes[0, 0]
    for i, r in enumerate(results):
        top.semilogy(np.asarray(r["times"]) / r["tau_kh"], r["amplitude"], "-o", ms=2, color=f"C{i}", label=r["label"])
    r0 = results[0]
    t = np.asarray(r0["times"])
    t0 = r0["growth_window"][0] if np.isfinite(r0["growth_window"][0]) else t[0]
    a0 = np.interp(t0, t, r0["amplitude"])
    top.semilogy(t / r0["tau_kh"], a0 * np.exp(r0["linear_rate"] * (t - t0)), "k--", lw=1, label="linear theory")
    top.set_ylim(min(min(r["amplitude"]) for r in results) / 2, 1.0)
    top.set_xlabel(r"$t / \tau_{KH}$")
    top.set_ylabel("mode amplitude")
    top.legend(fontsize=7)
    for ax in axes[0, 1:]:
        ax.axis("off")
    for i, r in enumerate(results):
        snaps = r["snapshots"]
        for j, k in enumerate(map_times):
            ax = axes[1 + i, j]
            snap = min(snaps, key=lambda s: abs(s.time - k * r["tau_kh"]))
            ax.imshow(_density_map(snap), origin="lower", extent=(0, 1, 0, 1), cmap="viridis", vmin=0.8, vmax=2.2)
            ax.set_title(f"{r['label']}, t = {snap.time / r['tau_kh']:.2f} " + r"$\tau_{KH}$", fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)


def plot_quiet(results, path):
    """Density scatter and rms Mach number against time."""
    fig, axes = _figure(1, 2, (10.0, 4.0))
    for i, r in enumerate(results):
        axes[0, 0].plot(r["times"], r["density_scatter"], "-", color=f"C{i}", label=r["label"])
        axes[0, 1].plot(r["times"], r["rms_mach"], "-", color=f"C{i}", label=r["label"])
    axes[0, 0].set_ylabel("density scatter std/mean")
    axes[0, 1].set_ylabel("rms Mach number")
    for ax in axes[0]:
        ax.set_xlabel("t")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
