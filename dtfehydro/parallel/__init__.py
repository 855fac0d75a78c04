"""Runs across ranks (MPI through mpi4py, optional: ``pip install "dtfehydro[mpi]"``; docs/parallel.md).

``comm`` (the communicator, serial fallback), ``keys`` and ``decomposition`` (Morton-key ranges cut by cost),
``migration``, ``cells`` and ``halo`` (held regions and their import), ``noise`` (the connectivity
perturbation by id), ``tessellation`` (certified distributed Delaunay), ``dtfe`` and ``sph`` (densities
bitwise equal to the serial ones), ``reductions`` (rank-count independent sums), ``snapshots`` (one file
per rank) and ``check`` (the comparison with the serial code, run under mpiexec).
"""
