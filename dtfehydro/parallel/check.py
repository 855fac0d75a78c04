"""Check the distributed machinery against the serial code: ``mpiexec -n R python -m dtfehydro.parallel.check``.

On R ranks (R = 1 without mpiexec) it decomposes random periodic sets (3D, 2D, and a degenerate 3D
lattice), migrates them, builds the distributed tessellation, DTFE and SPH densities, an ordered sum and a
multi-file snapshot, and compares everything with the serial functions on rank 0: simplex sets and
densities must be bitwise equal, the particles and ids conserved, the cost balanced. Prints one JSON line
of measurements on rank 0 (``--out DIR`` also writes it to DIR/summary.json); a failed comparison raises
AssertionError. Bad input: a one-line message and exit code 2.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from ..estimators.dtfe import contiguous_volumes as serial_volumes
from ..estimators.dtfe import dtfe_density
from ..estimators.sph import sph_density
from ..io.snapshot import Snapshot, read_snapshot
from ..mesh.tessellation import canonical_order, delaunay
from ..periodic import wrap
from .comm import SerialComm, world
from .decomposition import imbalance
from .dtfe import contiguous_volumes, distributed_dtfe_density
from .keys import morton_keys
from .migration import distribute, rebalance
from .reductions import ordered_sum
from .snapshots import write_snapshot_files
from .sph import distributed_sph_density
from .tessellation import distributed_delaunay


def _particle_set(kind, n, dim):
    """(positions, masses, box) of a test set: "random" points or a "lattice" of about n points."""
    rng = np.random.default_rng(20030306 + dim)
    box = np.array([1.0, 1.3, 0.8][:dim])
    if kind == "lattice":
        side = max(2, round(n ** (1.0 / dim)))
        g = np.stack(np.meshgrid(*[np.arange(side)] * dim, indexing="ij"), -1).reshape(-1, dim)
        x = (g + 0.5) / side * box
    else:
        x = rng.random((n, dim)) * box
    return x, rng.uniform(0.5, 1.5, len(x)), box


def _gathered(comm, *arrays):
    """Every array's rows from all ranks on rank 0, concatenated in rank order."""
    return [comm.gather_rows(np.asarray(a)) for a in arrays]


def _first_share(x, m, comm):
    """The particles a rank starts with: a contiguous block of ids (not yet its domain)."""
    n = len(x)
    lo, hi = n * comm.rank // comm.size, n * (comm.rank + 1) // comm.size
    return {"ids": np.arange(lo, hi, dtype=np.int64), "positions": x[lo:hi].copy(), "masses": m[lo:hi].copy()}


def _check_migration(parts, dec, x, weights, box, comm):
    """Every particle once, with its own position, on the rank owning its key; returns the imbalance."""
    keys = morton_keys(parts["positions"], box)
    assert np.all(dec.owner(keys) == comm.rank), "a particle is on a rank that does not own its key"
    ids, pos = _gathered(comm, parts["ids"], parts["positions"])
    if comm.rank == 0:
        assert np.array_equal(np.sort(ids), np.arange(len(x))), "migration lost or duplicated particles"
        assert np.array_equal(pos, x[ids]), "migration changed positions"
    return imbalance(keys, weights(parts["positions"]), dec, comm)


def _check_tessellation(parts, box, dec, comm, x, m):
    """Union of the owned certified simplices = the serial set; densities and ring-2 stars bitwise."""
    t0 = time.perf_counter()
    rho, tess = distributed_dtfe_density(parts, box, dec, comm)
    elapsed = time.perf_counter() - t0
    tess2 = distributed_delaunay(parts, box, dec, comm, rings=2)
    done = tess2.complete
    simp, img = tess.global_simplices(tess.owned)
    got = _gathered(comm, simp, img, parts["ids"], rho, tess2.ids[done], contiguous_volumes(tess2)[done])
    out = {"rounds": tess.rounds, "halo_points_per_particle": tess.points / len(parts["ids"]),
           "time": elapsed}
    if comm.rank == 0:
        ser = delaunay(x, box)
        simp, img, _ = canonical_order(got[0], got[1])
        assert np.array_equal(simp, ser.simplices) and np.array_equal(img, ser.images), \
            "the union of the ranks' simplices is not the serial tessellation"
        assert np.array_equal(got[3], dtfe_density(x, m, box, tess=ser)[got[2]]), "DTFE densities differ"
        assert np.array_equal(got[5], serial_volumes(ser, x)[got[4]]), "ring-2 star volumes differ"
        out["simplices"] = len(ser.simplices)
    return out


def _check_sph(parts, box, dec, comm, x, m):
    """SPH densities and smoothing lengths bitwise the serial ones."""
    rho, h, halo = distributed_sph_density(parts, box, dec, comm)
    ids, r, hh = _gathered(comm, parts["ids"], rho, h)
    if comm.rank == 0:
        rho_s, h_s = sph_density(x, m, box)
        assert np.array_equal(hh, h_s[ids]) and np.array_equal(r, rho_s[ids]), "SPH densities differ"
    return {"sph_halo_per_particle": len(halo.held["ids"]) / len(parts["ids"])}


def _check_sum_and_snapshot(parts, box, comm, out_dir, x):
    """An ordered sum equal to the one-rank sum; a multi-file snapshot read back whole."""
    total = ordered_sum(parts["masses"] * parts["positions"][:, 0], parts["ids"], comm)
    snap = Snapshot.from_arrays(parts["positions"], parts["masses"], box=box, ids=parts["ids"].astype(np.uint64))
    first = write_snapshot_files(os.path.join(out_dir, "snapshot_0000"), snap, comm)
    ids, m = _gathered(comm, parts["ids"], parts["masses"])
    if comm.rank == 0:
        assert total == ordered_sum(m * x[ids, 0], ids, SerialComm()), "the ordered sum depends on the rank count"
        back = read_snapshot(first)
        assert np.array_equal(back.positions[np.argsort(back.ids)], x), "multi-file snapshot round trip"
    return {"snapshot": first}


def run(n, out_dir, comm):
    """All checks on this communicator; returns the measurements (rank 0) or None."""
    summary = {"ranks": comm.size}
    for kind, dim, size in (("random", 3, n), ("random", 2, n), ("lattice", 3, n // 2)):
        x, m, box = _particle_set(kind, size, dim)
        weights = lambda pos: 1.0 + pos[:, 0]  # a cost that varies across the box
        share = _first_share(x, m, comm)
        parts, dec = distribute(share, box, comm, weights=weights(share["positions"]))
        res = {"imbalance": _check_migration(parts, dec, x, weights, box, comm)}
        res.update(_check_tessellation(parts, box, dec, comm, x, m))
        if kind == "random":
            res.update(_check_sph(parts, box, dec, comm, x, m))
            moved = dict(parts, positions=wrap(parts["positions"] + 0.3 * box, box))
            moved, dec, before = rebalance(moved, box, dec, comm, weights(moved["positions"]), tolerance=0.005)
            res["imbalance_after_move"] = before
            res["imbalance_rebalanced"] = _check_migration(moved, dec, wrap(x + 0.3 * box, box), weights, box, comm)
        summary[f"{kind}_{dim}d"] = res
    summary.update(_check_sum_and_snapshot(parts, box, comm, out_dir, x))
    return summary if comm.rank == 0 else None


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m dtfehydro.parallel.check", description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=4000, help="particles of the random sets")
    p.add_argument("--out", default=".", help="directory for the snapshot files and summary.json")
    args = p.parse_args(argv)
    comm = world()
    try:
        summary = run(args.n, args.out, comm)
    except ValueError as exc:
        if comm.rank == 0:
            print(f"dtfehydro: error: {exc}", file=sys.stderr)
        return 2
    if summary is not None:
        line = json.dumps(summary)
        print(line)
        with open(os.path.join(args.out, "summary.json"), "w") as f:
            f.write(line + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
