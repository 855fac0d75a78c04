# Classic Sod (1978) shock tube in 1D with the DTFE scheme: the README's first run (< 1 minute).
# The tube x in [0, 1] (interface at x = 0.5) is simulated as half of a periodic [0, 2) box mirrored
# about x = 1, i.e. with reflecting walls at x = 0 and x = 1. Ends with runs/sod_1d/sod_compare.png.
MetaData:
  run_name: sod_1d

TimeIntegration:
  time_begin: 0.0
  time_end: 0.2
  CFL_condition: 0.3
  dt_min: 1e-8
  dt_max: 1e-2

Hydro:
  scheme: dtfe
  adiabatic_index: 1.4
  viscosity_C1: 0.25     # linear (Landshoff) term
  viscosity_C2: 1.0      # quadratic (von Neumann-Richtmyer) term

InitialConditions:
  generator: sod_1d
  parameters:
    n: 800               # particles in [0, 1]; 8/9 of them on the dense side
    x0: 0.5

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: 0.1

Analysis:
  sod_compare: true
