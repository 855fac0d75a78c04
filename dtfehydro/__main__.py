"""``python -m dtfehydro ...``: the command line, as the ``dtfehydro`` script; under MPI, ``mpiexec -n R python -m
mpi4py -m dtfehydro run CONFIG`` aborts every rank on an uncaught exception (docs/parallel.md)."""
import sys

from .cli import main

sys.exit(main())
