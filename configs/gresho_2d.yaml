# Gresho-Chan vortex in 2D: a stationary exact solution (docs/multid.md §2). Hexagonal lattice of n = N_1D
# particles per row in the unit periodic square, rho = 1, gamma = 5/3. Compare with
# `dtfehydro compare-exact runs/gresho_2d` (L1 of v_phi, AREPO's measure). Add a bulk flow with
# -P InitialConditions:parameters:bulk_velocity:3 (Galilean invariance: the error must not change).
MetaData:
  run_name: gresho_2d

TimeIntegration:
  time_begin: 0.0
  time_end: 1.0
  CFL_condition: 0.3
  dt_min: 1e-8
  dt_max: 1e-2

Hydro:
  scheme: dtfe
  adiabatic_index: 1.6666666666666667

InitialConditions:
  generator: gresho
  parameters:
    dim: 2
    n: 64
    bulk_velocity: 0.0

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: 0.25

Restarts:
  delta_hours: 1.0
