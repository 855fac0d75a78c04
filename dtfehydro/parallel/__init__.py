"""Runs across ranks (MPI through mpi4py, optional: ``pip install "dtfehydro[mpi]"``; docs/parallel.md).

``comm`` (the communicator, serial fallback), ``keys`` and ``decomposition`` (Morton-key ranges cut by cost),
``migration``, ``cells`` and ``halo`` (held regions and their import), ``copies`` (halo copies refreshed from
their owners), ``noise`` (the connectivity perturbation by id), ``tessellation`` (certified distributed
Delaunay, also at moved positions), ``dtfe`` and ``sph`` (densities bitwise equal to the serial ones),
``reductions`` (rank-count independent sums, and sums with the serial bits), ``snapshots`` (one file per
rank, snapshots and checkpoints) and ``check`` (the comparison with the serial code, run under mpiexec).
The hydro step on top is :mod:`dtfehydro.distributed`.
"""
