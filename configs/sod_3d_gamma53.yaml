# SWIFT's 3D Sod tube (examples/HydroTests/SodShock_3D; docs/multid.md §6): periodic box 2 x 0.5 x 0.5,
# gamma = 5/3, left state (rho = 1, P = 1) in 0 <= x < 1, right state (0.125, 0.1) in 1 <= x < 2, so the
# interfaces are at x = 1 and x = 0 = 2; the tube 0.5 < x < 1.5 around the interface at x0 = 1 is compared.
# Equal-mass particles from 2 x 2 tiles of a 3,375-particle glass across the tube (60,750 particles).
MetaData:
  run_name: sod_3d_gamma53

TimeIntegration:
  time_begin: 0.0
  time_end: 0.2
  CFL_condition: 0.3
  dt_min: 1e-8
  dt_max: 1e-2

Hydro:
  scheme: dtfe
  adiabatic_index: 1.6666666666666667

InitialConditions:
  generator: sod_3d
  parameters:
    glass_n: 3375
    glass_seed: 0
    glass_file: runs/glasses/glass_3d_3375.hdf5
    width: 0.5
    tiles_across: 2
    x0: 1.0

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: 0.1

Analysis:
  sod_compare: true
