# Kelvin-Helmholtz instability in 2D as SWIFT's KelvinHelmholtz_2D sets it up (docs/multid.md §4): a strip
# 0.25 < y < 0.75 of rho = 2 moving at +0.5 in rho = 1 moving at -0.5, P = 2.5, gamma = 5/3, the mode
# k = 4 pi seeded in v_y; equal-mass particles on two hexagonal lattices (128 per row where rho = 1, 28,786
# particles). Linear theory: sigma = k dv sqrt(rho1 rho2)/(rho1 + rho2) = 5.92, tau_KH = 0.169.
# `dtfehydro compare-exact runs/kelvin_helmholtz_2d` fits the growth and draws the density maps.
MetaData:
  run_name: kelvin_helmholtz_2d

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
  generator: kelvin_helmholtz
  parameters:
    n: 128
    shear: 1.0
    amplitude: 0.1

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: 0.025
