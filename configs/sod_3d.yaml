# 3D Sod shock tube with the DTFE scheme: the tube [0, 1] x [0, 0.1]^2 (interface at x = 0.5) inside a
# periodic [0, 2) x [0, 0.1)^2 box whose second interface (x = 1.5) stays out of [0, 1] until t ~ 0.3.
# Both states are tiled from one DTFE glass; equal-mass particles (the right-state tiles are stretched by 2). ~50k particles.
MetaData:
  run_name: sod_3d

TimeIntegration:
  time_begin: 0.0
  time_end: 0.2
  CFL_condition: 0.3
  dt_min: 1e-8
  dt_max: 1e-2

Hydro:
  scheme: dtfe
  adiabatic_index: 1.4
  viscosity_C1: 0.25
  viscosity_C2: 1.0

InitialConditions:
  generator: sod_3d
  parameters:
    glass_n: 556          # glass tile; the left state has 2 x 2 tiles across the tube
    glass_seed: 0
    width: 0.1
    tiles_across: 2
    x0: 0.5

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: 0.1

Analysis:
  sod_compare: true
