# Sedov-Taylor blast in 3D as SWIFT's SedovBlast_3D sets it up (docs/multid.md §3): E = 1 shared by the 15
# particles nearest to the centre of a unit periodic box of rho = 1, P = 1e-6, gamma = 5/3; 2 x 2 x 2 tiles of
# an 8,000-particle glass (64,000 particles). At t = 0.05 the exact shock radius is
# 1.15167 (E t^2 / rho)^(1/5) = 0.3474. Compare with `dtfehydro compare-exact runs/sedov_3d`.
# -P TimeIntegration:time_begin:0.012568 starts instead from the exact similarity solution at that time
# (shock radius 0.2, eight mean spacings): the blast resolved from the start (docs/multid.md §3).
MetaData:
  run_name: sedov_3d

TimeIntegration:
  time_begin: 0.0
  time_end: 0.05
  CFL_condition: 0.3
  dt_min: 1e-10
  dt_max: 1e-3

Hydro:
  scheme: dtfe
  adiabatic_index: 1.6666666666666667

InitialConditions:
  generator: sedov
  parameters:
    glass_n: 8000
    glass_seed: 0
    glass_file: runs/glasses/glass_3d_8000.hdf5
    tiles: 2
    energy: 1.0
    pressure: 1e-6
    n_inject: 15

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: 0.01
