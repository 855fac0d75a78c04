# Zero-force regression: random particles with uniform density and pressure in a periodic box.
# With the DTFE forces (paper Eq. 9) every acceleration vanishes to round-off (the paper's own claim),
# so the particles must stay at rest; statistics.txt shows the kinetic energy at round-off level.
MetaData:
  run_name: uniform_pressure_3d

TimeIntegration:
  time_begin: 0.0
  time_end: 0.05
  CFL_condition: 0.3
  dt_min: 1e-10
  dt_max: 1e-3

Hydro:
  scheme: dtfe
  adiabatic_index: 1.6666666666666667
  viscosity_C1: 0.25
  viscosity_C2: 1.0
  # the paper's scheme: conduction smooths u (so P) and the flip offsets relax to the Voronoi cells, and
  # either would move the particles of this uniform-P state on its own
  flip_relaxation: 0.0
  conduction: 0.0
  residual_viscosity: 0.0
  balsara_switch: false

InitialConditions:
  generator: uniform
  parameters:
    dim: 3
    n: 4096
    kind: random
    box: 1.0
    density: 1.0
    pressure: 1.0
    seed: 1

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: 0.05
