# The paper's case study (Sect. 3): a periodic 0.6 kpc box of neutral gas at n_H = 0.3 cm^-3 and
# T = 1e4 K, 64,000 particles from a DTFE glass (relaxed on first use, ~2 min, kept in runs/glass/; a
# tiled glass such as glass_n: 8000 with glass_tiles: 2 evolves identically in every tile), and the
# cooling and heating of the first author's code Fi with its legacy switches (docs/cooling.md §7):
# Dalgarno & McCray-type cooling at a fixed electron fraction 0.1, photoelectric heating by a 1.7 G0 FUV
# field with the constant efficiency 0.05, no cosmic rays. Nothing is tuned: n_H = 0.3 is thermally
# unstable in this model (dtfehydro thermo equilibrium --config configs/ism_two_phase.yaml) and the box
# is two-phase at 15 Myr (README). Thermal conduction resolves the Field length
# (-P Conduction:model:none to switch it off).
# Run in the SPH mode as the paper did; -P Hydro:scheme:dtfe for the DTFE mode. Then, e.g.:
#   dtfehydro phase runs/ism_two_phase/snapshot_00{00,02,04,06,08}.hdf5 --out runs/ism_two_phase/phase.png
#   dtfehydro structures runs/ism_two_phase/snapshot_0006.hdf5
#   dtfehydro compare runs/ism_two_phase/snapshot_0006.hdf5 --out runs/ism_two_phase/compare
MetaData:
  run_name: ism_two_phase

InternalUnitSystem:            # kpc, 1e10 Msun, km/s: what yt assumes for GADGET files
  UnitLength_in_cgs: 3.0856775814913673e21
  UnitMass_in_cgs: 1.988409870698051e43
  UnitVelocity_in_cgs: 1e5

TimeIntegration:
  time_begin: 0.0
  time_end: "20 Myr"
  CFL_condition: 0.3
  dt_min: "1e-7 Myr"
  dt_max: "0.25 Myr"

Hydro:
  scheme: sph
  adiabatic_index: 1.6666666666666667
  viscosity_alpha: 1.0         # SPH (Monaghan 1992)
  viscosity_beta: 2.0
  viscosity_C1: 0.25           # DTFE
  viscosity_C2: 1.0

Cooling:
  model: dm72
  G0: 1.7
  electron_fraction: 0.1
  photoelectric_efficiency: constant
  photoelectric_epsilon: 0.05
  cosmic_ray_ionization_rate: 0.0
  minimal_temperature: "10 K"
  mean_molecular_weight: 1.2727272727272727   # neutral gas, He/H = 0.1
  hydrogen_mass_fraction: 0.7142857142857143  # 1.4 m_H per H nucleus

Conduction:                    # resolves the Field length (docs/cooling.md §12); model: none to switch off
  model: neutral
  kappa_0: 2.5e3               # erg s^-1 cm^-1 K^-3/2, neutral gas (Parker 1953)
  kappa_floor: 2.5e9           # erg s^-1 cm^-1 K^-1: lambda_F = 7.4 pc at n_H = 0.3, 5000 K; 2 pi lambda_F = 3 spacings

InitialConditions:
  generator: ism_box
  parameters:
    glass_n: 64000
    glass_tiles: 1
    glass_seed: 0
    glass_file: runs/glass/glass_3d_64000_seed0.hdf5
    box: "0.6 kpc"
    n_H: "0.3 cm^-3"
    temperature: "1e4 K"

Snapshots:
  basename: snapshot
  subdir: .
  time_first: 0.0
  delta_time: "2.5 Myr"

Statistics:
  delta_time: "0.1 Myr"

Restarts:
  delta_time: "1 Myr"
