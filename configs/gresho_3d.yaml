# Gresho-Chan vortex in a thin 3D slab (docs/multid.md §2): the unit square times 1/8, filled with 8 x 8 x 1
# tiles of a 512-particle DTFE glass (N_1D = 64, 32,768 particles); the vortex is a column along z.
MetaData:
  run_name: gresho_3d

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
    dim: 3
    tiles: 8
    glass_n: 512
    glass_seed: 0
    glass_file: runs/glasses/glass_3d_512.hdf5
    bulk_velocity: 0.0

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: 0.25
