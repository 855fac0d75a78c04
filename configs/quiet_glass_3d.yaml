# Quiet start (docs/multid.md §5): a relaxed 32,768-particle DTFE glass at uniform specific energy in the unit
# periodic box (rho = 1, c = 1), run for two sound-crossing times. Nothing should happen: the density scatter
# and the rms Mach number must not grow. `dtfehydro compare-exact runs/quiet_glass_3d` prints both.
MetaData:
  run_name: quiet_glass_3d

TimeIntegration:
  time_begin: 0.0
  time_end: 2.0
  CFL_condition: 0.3
  dt_min: 1e-8
  dt_max: 1e-2

Hydro:
  scheme: dtfe
  adiabatic_index: 1.6666666666666667

InitialConditions:
  generator: uniform
  parameters:
    dim: 3
    n: 32768
    kind: glass
    box: 1.0
    density: 1.0
    pressure: 0.6
    thermal: specific_energy
    seed: 1
    glass_file: runs/glasses/glass_3d_32768.hdf5

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: 0.1
