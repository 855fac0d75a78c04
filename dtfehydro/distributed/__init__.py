"""Hydro runs across ranks (docs/parallel.md §8): every rank steps its own particles with the serial scheme and
integrator code, run on its held particles (own and halo copies) with halo copies refreshed from their
owners after every stage, so its own particles get the serial bits.

``held`` (a rank's held particles and their certified geometry per scheme), ``scheme`` (the serial scheme
with its per-particle results refreshed on the halo copies) and ``integrator`` (the KDK step of the
particles of one rank, with migration, the global time step and the serial-order sums).
"""
