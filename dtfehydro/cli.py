"""The ``dtfehydro`` command line. Bad input gives a one-line message and exit code 2."""
import argparse
import json
import logging
import os
import sys
import time

from .version import __version__

log = logging.getLogger("dtfehydro")


def _cmd_run(args):
    from .config import load_config
    from .io import checkpoint as ckpt
    from .simulation.distributed import simulation_class

    Simulation = simulation_class()

    cfg = load_config(args.config, args.param)
    if args.restart:
        run_dir = args.output_dir or os.path.join("runs", cfg["MetaData"]["run_name"])
        path, problems = ckpt.latest_valid(os.path.join(run_dir, cfg["Restarts"]["subdir"]))
        for p in problems:
            print(f"dtfehydro: warning: {p}; using an earlier checkpoint", file=sys.stderr)
        sim = Simulation.from_checkpoint(path, args.param, output_dir=run_dir)
        print(f"restarting from {path} (t = {sim.state.t:.6g}, step {sim.state.step})")
    else:
        sim = Simulation(cfg, output_dir=args.output_dir)
    if args.dry_run:
        print(f"{args.config}: config and initial conditions are valid ({len(sim.state.m)} particles)")
        return 0
    return _finish(sim)


def _cmd_restart(args):
    from .io import checkpoint as ckpt
    from .simulation.distributed import simulation_class

    Simulation = simulation_class()

    try:
        sim = Simulation.from_checkpoint(args.checkpoint, args.param, until=args.until, output_dir=args.output_dir)
    except ckpt.CheckpointError as exc:
        try:
            good, _ = ckpt.latest_valid(os.path.dirname(os.path.abspath(args.checkpoint)))
        except ckpt.CheckpointError:
            raise exc from None
        raise ckpt.CheckpointError(f"{exc}; the newest valid checkpoint is {good}: dtfehydro restart {good}") from None
    print(f"restarting from {args.checkpoint} (t = {sim.state.t:.6g}, step {sim.state.step})")
    return _finish(sim)


def _finish(sim):
    from .simulation.driver import Interrupted

    try:
        sim.run()
    except Interrupted as exc:
        print(f"dtfehydro: {exc}", file=sys.stderr)
        return 128 + int(exc.signum)
    cfg = sim.cfg
    print(f"run {sim.run_name}: step {sim.state.step} at t = {sim.state.t:.6g}; outputs in {sim.dir}")
    if cfg["Analysis"]["sod_compare"] and _rank() == 0:
        from .analysis.shocktube import compare_runs

        result = compare_runs([sim.dir], out=os.path.join(sim.dir, "sod_compare.png"))
        _print_sod(result)
    return 0


def _print_sod(result):
    for r in result["runs"]:
        l1 = r["l1"]
        print(f"{r['label']}: t = {r['time']:.4g}, N = {r['n']}, L1 density {l1['density']:.5f}, velocity "
              f"{l1['velocity']:.5f}, pressure {l1['pressure']:.5f}, internal energy {l1['internal_energy']:.5f}")
    print(f"plot: {result['plot']}")


def _cmd_sod_compare(args):
    from .analysis.shocktube import compare_runs

    result = compare_runs(args.run_dirs, out=args.out, labels=args.label, bins=args.bins)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print_sod(result)
    return 0


def _cmd_compare_exact(args):
    from .analysis.exact import compare_exact, summary_lines

    result = compare_exact(args.run_dirs, out=args.out, labels=args.label)
    print(json.dumps(result, indent=2, default=float) if args.json else "\n".join(summary_lines(result)))
    return 0


def _cmd_density(args):
    from .analysis.densities import snapshot_densities
    from .io.snapshot import read_snapshot, write_snapshot

    snap = snapshot_densities(read_snapshot(args.snapshot), args.method, args.neighbours)
    out = args.output or os.path.splitext(args.snapshot)[0] + "_density.hdf5"
    write_snapshot(out, snap)
    for name, method in (("DTFEDensity", "dtfe"), ("SPHDensity", "sph")):
        if args.method in (method, "both"):
            rho = snap.extra[name]
            print(f"{name}: N = {len(rho)}, mean {rho.mean():.6g}, min {rho.min():.6g}, max {rho.max():.6g}")
    print(f"wrote {out}")
    return 0


def _cmd_compare(args):
    from .analysis.comparison import compare_snapshot

    summary = compare_snapshot(args.snapshot, args.out, axis=args.axis, position=args.position, npix=args.npix)
    print(json.dumps(summary, indent=2, default=str) if args.json else _compare_text(summary))
    return 0


def _compare_text(summary):
    """The sector table (and the errors against the truth, for synthetic snapshots) as aligned text."""
    lines = [f"{summary['snapshot']}: N = {summary['n']}, {summary['dim']}D, <rho> = {summary['mean_density']:.6g}, "
             f"SPH neighbours {summary['n_neighbours']}",
             f"{'sector':<32s} {'count':>7s} {'mass frac':>9s} {'DTFE/SPH median':>15s} {'5%':>7s} {'95%':>7s}"]
    def num(v, width):
        return f"{v:{width}.3f}" if v is not None else " " * (width - 1) + "-"

    for r in summary["sectors"]:
        lines.append(f"{r['sector']}: {r['name']:<29s} {r['count']:7d} {r['mass_fraction']:9.3f} "
                     f"{num(r['ratio_median'], 15)} {num(r['ratio_p05'], 7)} {num(r['ratio_p95'], 7)}")
    lines.append(f"particles whose DTFE and SPH densities differ by a factor >= 5: "
                 f"{summary['ratio']['factor_5_fraction']:.4f}")
    if summary.get("truth"):
        lines.append(f"{'median |log10 rho/rho_true|':<32s} {'count':>7s} {'DTFE':>7s} {'SPH':>7s}  closer")
        for group in ("by_structure", "by_sector"):
            for r in summary["truth"][group]:
                lines.append(f"{r['name']:<32s} {r['count']:7d} {num(r['median_abs_log_err_dtfe'], 7)} "
                             f"{num(r['median_abs_log_err_sph'], 7)}  {r['closer']}")
    lines.append(f"figures and tables in {summary['out_dir']}")
    return "\n".join(lines)


def _cmd_grid(args):
    from .analysis.grid_fields import grid_snapshot

    summary = grid_snapshot(args.snapshot, args.output, args.n[0] if len(args.n) == 1 else args.n, args.fields,
                            args.method, region=args.region, average=args.average, samples=args.samples,
                            seed=args.seed, scalars=args.scalar, png=args.png, slice_axis=args.slice_axis,
                            slice_index=args.slice_index)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"grid {' x '.join(map(str, summary['dims']))} over {summary['left']} - {summary['right']}, method "
          f"{summary['method']}, {'cell averages' if summary['average'] else 'cell centres'}")
    for name, st in summary["fields"].items():
        rng = "all NaN" if st["mean"] is None else f"min {st['min']:.6g}, mean {st['mean']:.6g}, max {st['max']:.6g}"
        print(f"{name:18s} {str(tuple(st['shape'])):22s} {rng}, NaN cells {st['nan cells']}")
    for path in summary["pictures"]:
        print(f"picture: {path}")
    print(f"wrote {summary['file']}")
    return 0


def _cmd_ics(args):
    from .io.snapshot import write_snapshot

    if args.kind == "synthetic":
        from .ics.synthetic import make_synthetic

        snap = make_synthetic(args.n, dim=args.dim, box=args.box, seed=args.seed)
    elif args.kind == "glass":
        from .ics.glass import make_glass

        snap, hist = make_glass(args.n, dim=args.dim, box=args.box, seed=args.seed, target_scatter=args.target,
                                max_steps=args.max_steps)
        print(f"glass: DTFE density scatter {hist[0]:.4f} -> {hist[-1]:.4f} in {len(hist) - 1} steps")
    os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
    write_snapshot(args.output, snap)
    print(f"wrote {args.output} ({len(snap)} particles, {snap.dim}D)")
    return 0


def _cooling_of(config, model_name):
    """(model, mu, X_H, label) from a run config's Cooling section, or the named model's defaults."""
    from .config import load_config
    from .cooling.factory import cooling_model
    from .cooling.rates import get_model
    from .units import MU_NEUTRAL, X_H

    if config is None:
        return get_model(model_name), MU_NEUTRAL, X_H, model_name
    c = load_config(config)["Cooling"]
    model = cooling_model(c)
    if model is None:
        raise ValueError(f"{config}: Cooling:model is 'none'")
    return model, c["mean_molecular_weight"], c["hydrogen_mass_fraction"], f"{c['model']} of {config}"


def _run_config_near(path):
    """used_parameters.yml of the run directory holding a snapshot, if there is one."""
    cand = os.path.join(os.path.dirname(os.path.abspath(path)), "used_parameters.yml")
    return cand if os.path.exists(cand) else None


def _cmd_thermo(args):
    from .analysis.equilibrium_plot import plot_equilibrium
    from .cooling.equilibrium import equilibrium_summary

    model, _, _, label = _cooling_of(args.config, args.model)
    summary = equilibrium_summary(model)
    out = args.out or f"equilibrium_{args.model}.png"
    plot_equilibrium(model, out)
    if args.json:
        print(json.dumps(summary))
        return 0
    lo, hi = summary["unstable_n_H"] or (None, None)
    print(f"model {label}: P_max/k = {summary['P_max_over_k']:.5g} K cm^-3, P_min/k = "
          f"{summary['P_min_over_k']:.5g} K cm^-3, thermally unstable for {lo:.4g} < n_H < {hi:.4g} cm^-3"
          if lo is not None else f"model {label}: no thermally unstable range")
    if summary["bistable_n_H"]:
        lo, hi = summary["bistable_n_H"]
        print(f"at fixed density: a warm and a cold stable equilibrium for {lo:.4g} < n_H < {hi:.4g} cm^-3; above "
              f"{hi:.4g} gas cools to the cold branch from any temperature (dtfehydro thermo history)")
    phases = summary["two_phase"]
    if phases and phases["warm"] and phases["cold"]:
        (nw, tw), (nc, tc) = phases["warm"], phases["cold"]
        print(f"two phases at P/k = {phases['P_over_k']:.4g} K cm^-3: warm n_H = {nw:.3g} cm^-3, T = {tw:.4g} K; "
              f"cold n_H = {nc:.3g} cm^-3, T = {tc:.3g} K")
    print(f"plot: {out}")
    return 0


def _cmd_thermo_history(args):
    from astropy import units as u

    from .config import load_config
    from .cooling.one_zone import temperature_history
    from .units import GAMMA_ATOMIC

    if min(args.n_H) <= 0 or min(args.times) < 0 or args.temperature <= 0:
        raise ValueError("--n-H and --temperature must be > 0 and --times >= 0")
    model, mu, x_h, label = _cooling_of(args.config, args.model)
    gamma = load_config(args.config)["Hydro"]["adiabatic_index"] if args.config else GAMMA_ATOMIC
    times = args.times
    T = temperature_history(args.n_H, (times * u.Myr).to_value(u.s), model, args.temperature, mu=mu, gamma=gamma,
                            X_H=x_h)
    rows = [{"n_H": float(n), "time_Myr": times, "T": [float(v) for v in row]}
            for n, row in zip(args.n_H, T)]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"model {label}: T [K] at fixed density from {args.temperature:g} K")
    print(f"{'n_H [cm^-3]':>12} " + " ".join(f"{t:>9g} Myr" for t in times))
    for n, row in zip(args.n_H, T):
        print(f"{n:>12.5g} " + " ".join(f"{v:>13.5g}" for v in row))
    return 0


def _cmd_phase(args):
    from .analysis.phase import phase_summary, plot_phase

    config = args.config or (None if args.model else _run_config_near(args.snapshots[0]))
    model, mu, x_h, label = _cooling_of(config, args.model or "dm72")
    rows = [phase_summary(p, mu, x_h) for p in args.snapshots]
    if args.out:
        plot_phase(args.snapshots, args.out, model=model, mu=mu, x_h=x_h, title=f"equilibrium curve: {label}")
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for r in rows:
            print(f"{r['file']}: t = {r['time_Myr']:.2f} Myr, mass fraction T < 300 K: {r['cold_mass_fraction']:.3f}, "
                  f"T > 5000 K: {r['warm_mass_fraction']:.3f}, density contrast {r['contrast_min']:.3g} - "
                  f"{r['contrast_max']:.3g}, T {r['T_min']:.3g} - {r['T_max']:.3g} K")
        if args.out:
            print(f"plot: {args.out}")
    return 0


def _cmd_structures(args):
    from .analysis.densities import snapshot_densities
    from .analysis.phase import phase_state
    from .analysis.structures import SHAPES, find_structures, structure_summary
    from .io.snapshot import read_snapshot

    if args.threshold <= 0 or args.min_members < 2 or not 0 < args.axis_ratio < 1:
        raise ValueError("--threshold must be > 0, --min-members >= 2 and --axis-ratio in (0, 1)")
    rows = []
    for path in args.snapshots:
        snap = read_snapshot(path)
        if args.density != "snapshot":  # the DTFE or SPH density of the same particles (docs/structures.md §1)
            snap = snapshot_densities(snap, args.density)
        elif snap.density is None:
            raise ValueError(f"{path}: the snapshot holds no densities (use --density dtfe or --density sph)")
        _, temp, _ = phase_state(snap)
        found = find_structures(snap.positions, snap.masses, snap.density, snap.box, threshold=args.threshold,
                                temperature=temp, temperature_max=args.temperature_max,
                                min_members=args.min_members, axis_ratio=args.axis_ratio)
        rows.append({"file": path, "time": float(snap.time), "density": args.density, **structure_summary(found)})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    for r in rows:
        shapes = ", ".join(f"{k} {r['shapes'][k]['count']} ({r['shapes'][k]['mass_fraction']:.3f})" for k in SHAPES)
        which = "" if args.density == "snapshot" else f" ({args.density} densities)"
        print(f"{r['file']}: {r['structures']} structures above {args.threshold:g} x mean density{which}, "
              f"particles per structure median {r['particles_median']:g} (quartiles {r['particles_quartiles'][0]:g}-"
              f"{r['particles_quartiles'][1]:g}, max {r['particles_max']}; by mass {r['particles_mass_median']}), "
              f"{r['resolved_32']} with >= 32 ({r['resolved_32_mass_fraction']:.2f} of their mass); mass "
              f"fraction {r['mass_fraction']:.3f}; isolated particles {r['isolated_particles']} "
              f"({r['isolated_mass_fraction']:.3f}); shapes (mass fraction): {shapes}")
    return 0


def _print_scaling(rows, out):
    keys = ("DTFE density", "baseline density", "qhull triangulation", "DTFE step", "SPH step")
    print(f"{'D':>2} {'N':>8} " + " ".join(f"{k + ' [us/p]':>24}" for k in keys))
    for r in rows:
        print(f"{r['dim']:>2} {r['n']:>8} " + " ".join(f"{1e6 * r[k] / r['n']:>24.2f}" for k in keys))
    if out:
        print(f"plot: {out}")


def _print_kinetic(result):
    print(f"{'step':>4} {'kinetic [s]':>11} {'rebuild [s]':>11} {'ratio':>6} {'equal':>5} {'mean/max move':>15} "
          f"{'flips':>6} {'inverted':>8} {'created':>8}")
    for i, r in enumerate(result["steps"], 1):
        print(f"{i:>4} {r['kinetic [s]']:>11.4f} {r['rebuild [s]']:>11.4f} "
              f"{r['rebuild [s]'] / r['kinetic [s]']:>6.2f} {str(r['equal']):>5} "
              f"{r['mean move [spacings]']:>7.4f}/{r['max move [spacings]']:<7.4f} {r['flips']:>6} "
              f"{r['inverted']:>8} {r['created']:>8}")
    for k, v in result["summary"].items():
        print(f"{k:40s} {v}")


def _print_threads(result):
    k = result["threads"]
    print(f"{result['n']} random periodic points in {result['dim']}D, 1 against {k} numba threads, "
          f"{result['repeat']} runs each, alternating")
    for r in result["rows"]:
        print(f"{r['stage']:38s} median {r['median, 1 thread [s]']:.3f} s / {r[f'median, {k} threads [s]']:.3f} s, "
              f"speed-up {r['speed-up']:.2f}, efficiency {r['efficiency']:.2f} "
              f"(pairs {' '.join(f'{e:.2f}' for e in r['efficiency of each pair'])})")


def _print_stages(result):
    for k, v in result["stages"].items():
        print(f"{k:40s} {v:9.3f} s")
    for k, v in result["summary"].items():
        print(f"{k:40s} {v}")


def _cmd_bench(args):
    from .bench import bench_density, bench_kinetic, bench_noise, bench_scaling, bench_step, peak_memory

    if args.what == "noise":
        result = bench_noise(args.n, args.dim, steps=args.steps, seed=args.seed)
        if args.json:
            print(json.dumps(result, indent=2))
        else:
            for r in result["rows"]:
                print(f"{r['method']:52s} {r['s/step']:8.3f} s/step  {r['relative to paper DTFE']:5.2f} x paper DTFE")
        return 0
    if args.what == "scaling":
        rows = bench_scaling(tuple(args.n), tuple(args.dim), steps=args.steps, seed=args.seed, plot=args.out)
        print(json.dumps(rows, indent=2)) if args.json else _print_scaling(rows, args.out)
        return 0
    if args.what == "threads":
        from .bench.threads import bench_threads

        result = bench_threads(args.n, args.dim, repeat=args.repeat, seed=args.seed, threads=args.threads)
        print(json.dumps(result, indent=2)) if args.json else _print_threads(result)
        return 0
    if args.what == "kinetic":
        result = bench_kinetic(args.n, steps=args.steps, seed=args.seed, flow=args.flow, dim=args.dim)
        print(json.dumps(result, indent=2)) if args.json else _print_kinetic(result)
        return 0
    if args.what == "grid":
        from .bench.grid import bench_grid

        result = bench_grid(args.n, args.ngrid, seed=args.seed, samples=args.samples)
    elif args.what == "density":
        result = bench_density(args.n, args.dim, seed=args.seed, npix=args.npix, repeat=args.repeat)
    else:
        result = bench_step(args.n, args.dim, steps=args.steps, seed=args.seed)
        if args.memory:
            result["summary"].update(peak_memory(args.n, args.dim))
    print(json.dumps(result, indent=2)) if args.json else _print_stages(result)
    return 0


def _cmd_compile(args):
    from .precompile import cache_is_current, compile_kernels

    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    if cache_is_current() and not args.force:
        print("numba kernels already compiled for these sources (--force compiles again)")
        return 0
    t0 = time.perf_counter()
    compile_kernels(args.jobs, progress=lambda name, s: print(f"{name:24s} {s:6.1f} s", flush=True))
    print(f"compiled in {time.perf_counter() - t0:.1f} s")
    return 0


def build_parser():
    """The argument parser of every command."""
    p = argparse.ArgumentParser(prog="dtfehydro", description=(
        "Particle hydrodynamics with Delaunay Tessellation Field Estimator densities "
        "(Pelupessy, Schaap & van de Weygaert 2003)."))
    p.add_argument("--version", action="version", version=f"dtfehydro {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress messages")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_run_commands(sub)
    _add_snapshot_commands(sub)
    _add_grid_command(sub)
    _add_ics_command(sub)
    _add_ism_commands(sub)
    _add_bench_commands(sub)
    cp = sub.add_parser("compile", help="compile every numba kernel now, on all cores",
                        description="Compile every numba kernel into numba's on-disk cache, several processes at "
                                    "once (about a minute on 2 cores after a fresh install); later runs then "
                                    "start without compiling.")
    cp.add_argument("--jobs", type=int, help="worker processes (default: the number of CPUs)")
    cp.add_argument("--force", action="store_true", help="compile even if the cache is current")
    cp.set_defaults(func=_cmd_compile)
    return p


def _add_overrides(parser):
    parser.add_argument("-P", "--param", action="append", default=[], metavar="Section:key:value",
                        help="override a config value (repeatable)")


def _add_run_commands(sub):
    """run, restart."""
    r = sub.add_parser("run", help="run a simulation from a YAML config",
                       description="Run a simulation from a SWIFT-like YAML config.")
    r.add_argument("config")
    r.add_argument("--output-dir", help="run directory (default runs/<run_name>)")
    _add_overrides(r)
    r.add_argument("--dry-run", action="store_true", help="validate the config and initial conditions, then stop")
    r.add_argument("--restart", action="store_true", help="continue from the latest valid checkpoint of the run")
    r.set_defaults(func=_cmd_run)

    rs = sub.add_parser("restart", help="continue a run from a checkpoint",
                        description="Continue a run from a checkpoint file; the result is bitwise identical to "
                                    "an uninterrupted run.")
    rs.add_argument("checkpoint")
    rs.add_argument("--until", help="new time_end, in code units or with units (e.g. \"60 Myr\")")
    rs.add_argument("--output-dir", help="run directory (default: the checkpoint's run directory)")
    _add_overrides(rs)
    rs.set_defaults(func=_cmd_restart)


def _add_snapshot_commands(sub):
    """sod-compare, compare-exact, density, compare."""
    s = sub.add_parser("sod-compare", help="compare shock-tube runs with the exact Riemann solution",
                       description="Plot density, velocity, pressure and internal energy of the last snapshot of "
                                   "each run against the exact solution and print the L1 errors.")
    s.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run directory or snapshot file")
    s.add_argument("--out", help="PNG path (default RUN_DIR/sod_compare.png)")
    s.add_argument("--label", action="append", help="legend label per run (repeatable)")
    s.add_argument("--bins", type=int, default=200, help="x bins for 2D/3D tubes (default 200)")
    s.add_argument("--json", action="store_true", help="print the result as JSON")
    s.set_defaults(func=_cmd_sod_compare)

    e = sub.add_parser("compare-exact", help="compare test runs with their exact or reference answers",
                       description="Errors of Sod, Gresho, Sedov, Kelvin-Helmholtz and quiet-glass runs against "
                                   "their exact answers (the problem is read from each run's used_parameters.yml); "
                                   "several runs of one problem are overlaid in one PNG.")
    e.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run directory")
    e.add_argument("--out", help="PNG path (default RUN_DIR/exact_compare.png of the first run)")
    e.add_argument("--label", action="append", help="legend label per run (repeatable)")
    e.add_argument("--json", action="store_true", help="print the errors as JSON")
    e.set_defaults(func=_cmd_compare_exact)

    d = sub.add_parser("density", help="DTFE and/or SPH densities of a snapshot",
                       description="Compute DTFE (paper Eq. 4) and/or SPH (HK89, Eq. 2) densities of a snapshot "
                                   "and write them to an HDF5 file in the same layout.")
    d.add_argument("snapshot")
    d.add_argument("--method", choices=("dtfe", "sph", "both"), default="both")
    d.add_argument("--neighbours", type=int, default=None, help="SPH neighbour number (default 40/14/5 in 3D/2D/1D)")
    d.add_argument("-o", "--output", help="output file (default SNAPSHOT_density.hdf5)")
    d.set_defaults(func=_cmd_density)

    c = sub.add_parser("compare", help="the paper's DTFE vs SPH comparison (Figs. 1-2) of a snapshot",
                       description="Write the paper's Fig. 1 (slice maps) and Fig. 2 (ratio scatter with the four "
                                   "sectors) for a snapshot, and per-sector tables (JSON, CSV).")
    c.add_argument("snapshot")
    c.add_argument("--out", required=True, help="output directory")
    c.add_argument("--axis", type=int, default=2, help="slice normal axis (3D; default 2 = z)")
    c.add_argument("--position", type=float, default=None, help="slice position along the axis (default centre)")
    c.add_argument("--npix", type=int, default=512)
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=_cmd_compare)


def _add_grid_command(sub):
    """grid."""
    g = sub.add_parser("grid", help="DTFE density, velocity and its gradients on a regular grid",
                       description="Interpolate a snapshot's density, velocity, velocity gradient, divergence, "
                                   "vorticity and shear (and scalars) to a regular grid with DTFE (Cautun & van de "
                                   "Weygaert 2011; docs/grids.md), at the cell centres or averaged over each cell, "
                                   "or with SPH/CIC/TSC/NGP for comparison; the HDF5 output opens in yt.")
    g.add_argument("snapshot")
    g.add_argument("--n", type=int, nargs="+", default=[64], help="cells per axis: one value or one per axis")
    g.add_argument("--fields", nargs="+", default=["density"], metavar="FIELD",
                   help="density velocity velocity_gradient divergence vorticity shear (default density)")
    g.add_argument("--scalar", action="append", default=[], metavar="NAME",
                   help="also grid this per-particle array (InternalEnergy or a /PartType0 dataset; repeatable)")
    g.add_argument("--method", default="dtfe", help="dtfe (default), sph, cic, tsc or ngp")
    g.add_argument("--average", action="store_true", help="average over each cell (Monte Carlo) instead of "
                                                           "the value at its centre")
    g.add_argument("--samples", type=int, default=20, help="random points per cell for --average (default 20)")
    g.add_argument("--seed", type=int, default=0, help="seed of the --average sampling (default 0)")
    g.add_argument("--region", type=float, nargs="+", metavar="X0 X1",
                   help="x0 x1 y0 y1 [z0 z1] in code lengths (default the box, or the particles' bounding box)")
    g.add_argument("-o", "--output", help="output HDF5 file (default SNAPSHOT_grid.hdf5)")
    g.add_argument("--png", action="store_true", help="slice pictures OUT_<field>.png next to the output")
    g.add_argument("--slice-axis", type=int, default=2, help="3D: normal of the pictured plane (default 2 = z)")
    g.add_argument("--slice-index", type=int, default=None, help="3D: cell index of the plane (default middle)")
    g.add_argument("--json", action="store_true", help="print the summary as JSON")
    g.set_defaults(func=_cmd_grid)


def _add_ics_command(sub):
    """ics synthetic, ics glass."""
    i = sub.add_parser("ics", help="generate initial conditions", description="Generate initial conditions.")
    isub = i.add_subparsers(dest="kind", required=True, metavar="KIND")
    for kind, text in (("synthetic", "particles sampled from a known analytic density field "
                                     "(background, filaments, sheets, clumps)"),
                       ("glass", "a DTFE glass: random points relaxed with the DTFE forces")):
        k = isub.add_parser(kind, help=text, description=text)
        k.add_argument("--n", type=int, required=True, help="number of particles")
        k.add_argument("--dim", type=int, choices=(1, 2, 3), default=3)
        k.add_argument("--box", type=float, default=1.0, help="periodic box side")
        k.add_argument("--seed", type=int, default=0)
        k.add_argument("-o", "--output", required=True)
        if kind == "glass":
            k.add_argument("--target", type=float, default=0.01, help="target std/mean of the DTFE density")
            k.add_argument("--max-steps", type=int, default=200)
        k.set_defaults(func=_cmd_ics)


def _add_ism_commands(sub):
    """thermo equilibrium, thermo history, phase."""
    t = sub.add_parser("thermo", help="interstellar cooling and heating", description="Cooling and heating curves.")
    tsub = t.add_subparsers(dest="what", required=True, metavar="WHAT")
    te = tsub.add_parser("equilibrium", help="thermal equilibrium curve T_eq(n_H), P_eq/k(n_H)",
                         description="Plot the thermal equilibrium curve (T_eq and P_eq/k against n_H, unstable "
                                     "range marked) and print P_min and P_max.")
    te.add_argument("--model", choices=("dm72", "ki02"), default="dm72",
                    help="dm72: Dalgarno & McCray with ionization balance (default); ki02: Koyama & Inutsuka 2002")
    te.add_argument("--config", help="take the model and its parameters from this run config's Cooling section")
    te.add_argument("--out", help="PNG path (default equilibrium_MODEL.png)")
    te.add_argument("--json", action="store_true", help="print n_H, T_eq, P_eq_over_k, P_min_over_k, P_max_over_k, "
                                                         "unstable_n_H as one JSON object")
    te.set_defaults(func=_cmd_thermo)
    th = tsub.add_parser("history", help="temperature of gas at fixed density against time",
                         description="One-zone cooling: the temperature of gas held at each density n_H, from "
                                     "--temperature, after each of --times (exact isochoric integration of the "
                                     "cooling and heating; docs/cooling.md §13).")
    th.add_argument("--n-H", dest="n_H", type=float, nargs="+", required=True, help="densities [cm^-3]")
    th.add_argument("--times", type=float, nargs="+", default=[5.0, 10.0, 15.0, 20.0, 30.0], help="[Myr]")
    th.add_argument("--temperature", type=float, default=1.0e4, help="initial temperature [K] (default 1e4)")
    th.add_argument("--model", choices=("dm72", "ki02"), default="dm72", help="as for thermo equilibrium")
    th.add_argument("--config", help="take the model, its parameters and the adiabatic index from this run config")
    th.add_argument("--json", action="store_true", help="print one JSON object per density")
    th.set_defaults(func=_cmd_thermo_history)

    ph = sub.add_parser("phase", help="temperature-density phase diagrams of ISM snapshots",
                        description="Mass-weighted T-n_H diagrams of snapshots (with the equilibrium curve), the "
                                    "mass fractions below 300 K and above 5000 K, and the density contrasts.")
    ph.add_argument("snapshots", nargs="+", metavar="SNAPSHOT")
    ph.add_argument("--out", help="PNG with one panel per snapshot")
    ph.add_argument("--model", choices=("dm72", "ki02"), default=None,
                    help="equilibrium curve drawn, with default parameters")
    ph.add_argument("--config", help="run config whose Cooling section gives the curve, mu and X_H (default: the "
                                     "used_parameters.yml next to the first snapshot, if any)")
    ph.add_argument("--json", action="store_true")
    ph.set_defaults(func=_cmd_phase)

    st = sub.add_parser("structures", help="dense structures of a snapshot: count, sizes, shapes, mass fractions",
                        description="Friends-of-friends on the Delaunay graph of the particles denser than "
                                    "THRESHOLD x the mean density (docs/structures.md); shapes from the inertia "
                                    "tensor (clump, filament, sheet).")
    st.add_argument("snapshots", nargs="+", metavar="SNAPSHOT")
    st.add_argument("--threshold", type=float, default=10.0, help="density threshold / mean density (default 10)")
    st.add_argument("--temperature-max", type=float, default=None, help="also require T below this [K]")
    st.add_argument("--min-members", type=int, default=2, help="smallest group that counts (default 2)")
    st.add_argument("--axis-ratio", type=float, default=0.5, help="axis ratio separating the shapes (default 0.5)")
    st.add_argument("--density", choices=("snapshot", "dtfe", "sph"), default="snapshot",
                    help="threshold the snapshot's own densities (default), or the DTFE or SPH densities of its "
                         "particles, computed here")
    st.add_argument("--json", action="store_true")
    st.set_defaults(func=_cmd_structures)


def _add_bench_commands(sub):
    """bench density, step, noise, threads, kinetic, grid, scaling."""
    b = sub.add_parser("bench", help="benchmarks", description="Benchmarks of the pipeline stages.")
    bsub = b.add_subparsers(dest="what", required=True, metavar="WHAT")
    bd = bsub.add_parser("density", help="DTFE and SPH density pipeline vs the plain-scipy baseline",
                         description="Per-stage wall times of the DTFE and SPH density pipelines, and the plain "
                                     "scipy baseline (15%% ghost copies + scipy Delaunay + np.add.at) in the same run; the "
                                     "SPH density against a scipy cKDTree k-NN query and pynbody's SPH density.")
    _bench_size(bd)
    bd.add_argument("--npix", type=int, default=256)
    bd.add_argument("--repeat", type=int, default=3,
                    help="SPH density and its anchors (cKDTree query, pynbody): best of REPEAT runs (default 3)")
    _bench_options(bd)
    bs = bsub.add_parser("step", help="seconds per hydro step of the DTFE and SPH schemes",
                         description="Wall time per kick-drift-kick step of the DTFE and SPH schemes on the same "
                                     "uniform random periodic particles (Mach ~0.1 random flow), split into "
                                     "geometry, forces, energy equation and time step (seconds per step).")
    _bench_size(bs, dims=(1, 2, 3))
    bs.add_argument("--steps", type=int, default=3, help="timed steps per scheme (default 3)")
    bs.add_argument("--memory", action="store_true",
                    help="also measure the peak memory of one DTFE step in a fresh process")
    _bench_options(bs)
    bn = bsub.add_parser("noise", help="seconds per step of every noise-control method",
                         description="Wall time per hydro step of the DTFE scheme with each noise-control method "
                                     "(docs/noise.md) alone and combined, of the VPH scheme and of the SPH scheme, on "
                                     "the random flow of bench step.")
    _bench_size(bn)
    bn.add_argument("--steps", type=int, default=2, help="timed steps per method (default 2)")
    _bench_options(bn)
    bt = bsub.add_parser("threads", help="parallel efficiency of the triangulation and the DTFE densities",
                         description="The periodic Bowyer-Watson triangulation and the whole DTFE density pipeline "
                                     "of the same random points on 1 and on several numba threads, alternating; "
                                     "medians, speed-up and parallel efficiency (speed-up / threads).")
    _bench_size(bt, n=256000)
    bt.add_argument("--repeat", type=int, default=5, help="runs on each thread count (default 5)")
    bt.add_argument("--threads", type=int, default=None, help="the thread count against 1 (default: all of numba's)")
    _bench_options(bt)
    bk = bsub.add_parser("kinetic", help="kinetic re-triangulation against rebuilding, at CFL-limited moves",
                         description="Positions from DTFE hydro steps (CFL time step) of random periodic particles "
                                     "in a smooth Mach 1 flow (or uncorrelated Mach 0.1 velocities), tessellated by "
                                     "a kinetic update of the previous step and by a rebuild; times and equality.")
    _bench_size(bk)
    bk.add_argument("--steps", type=int, default=5, help="hydro steps (default 5)")
    bk.add_argument("--flow", choices=("smooth", "random"), default="smooth")
    _bench_options(bk)
    bg = bsub.add_parser("grid", help="DTFE grid of density, velocity and gradients vs the particle densities",
                         description="Wall times of a DTFE grid of density, velocity and velocity gradient (and "
                                     "optionally cell averages) from random periodic 3D particles, against the "
                                     "particle-density pipeline (dtfe_density) in the same run.")
    bg.add_argument("--n", type=int, default=64000, help="particles (default 64000)")
    bg.add_argument("--ngrid", type=int, default=128, help="cells per axis (default 128)")
    bg.add_argument("--samples", type=int, default=0, help="also time cell averages with this many samples")
    _bench_options(bg)
    bc = bsub.add_parser("scaling", help="time per particle against N in 2D and 3D, with a plot",
                         description="Density pipeline (Bowyer-Watson and Qhull), plain-scipy baseline and one "
                                     "hydro step of each scheme at every N and D; prints microseconds per "
                                     "particle and plots them against N.")
    bc.add_argument("--n", type=int, nargs="+", default=[16000, 64000, 256000])
    bc.add_argument("--dim", type=int, nargs="+", choices=(2, 3), default=[2, 3])
    bc.add_argument("--steps", type=int, default=1, help="timed steps per scheme (default 1)")
    bc.add_argument("--out", default="runs/bench/scaling.png", help="plot path (default runs/bench/scaling.png)")
    _bench_options(bc)


def _bench_size(parser, n=64000, dims=(2, 3)):
    """--n (particles) and --dim (default 3) of a benchmark."""
    parser.add_argument("--n", type=int, default=n)
    parser.add_argument("--dim", type=int, choices=dims, default=3)


def _bench_options(parser):
    parser.add_argument("--seed", type=int, default=0, help="seed of the random particles")
    parser.add_argument("--json", action="store_true")
    parser.set_defaults(func=_cmd_bench)


def _rank():
    """This process's MPI rank (0 without an MPI launcher; mpi4py is imported only under one)."""
    from .parallel.comm import under_mpi, world

    return world().rank if under_mpi() else 0


def main(argv=None):
    args = build_parser().parse_args(argv)
    if _rank():  # under mpiexec only rank 0 prints: errors of a run are raised on every rank together
        sys.stdout = sys.stderr = open(os.devnull, "w")
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s: %(message)s"))
    handler.setLevel(logging.INFO if args.verbose else logging.WARNING)
    log.addHandler(handler)
    log.propagate = False
    try:
        return args.func(args)
    except BrokenPipeError:  # the output went to a reader that closed early (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (ValueError, OSError) as exc:
        text = str(exc).strip() or exc.__class__.__name__
        for line in text.splitlines():
            print(f"dtfehydro: error: {line}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"dtfehydro: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("dtfehydro: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
