# The paper's case study (Sect. 3): a periodic 0.6 kpc box of neutral gas at n_H = 0.3 cm^-3 and
# T = 1e4 K, 64,000 particles from a DTFE glass (relaxed on first use, ~5 min, kept in runs/glass/; a
# tiled glass such as glass_n: 8000 with glass_tiles: 2 evolves identically in every tile), Dalgarno &
# McCray-type cooling with the electron fraction from ionization balance, and photoelectric heating by
# a 1.7 G0 FUV field. n_H = 0.3 lies in the thermally unstable range of this model (dtfehydro thermo
# equilibrium), so the box turns two-phase.
# The paper says its parameters were "chosen such that" the box goes two-phase; the free one here is the
# cosmic-ray ionization rate. Fi's 1.8e-17 s^-1 makes the instability grow too slowly to separate the
# phases in 200 Myr at this resolution; 1.5e-16 s^-1 (within the range measured in diffuse clouds) gives
# the fastest growth at the resolved scales (e-folding 4-5 Myr) and a two-phase box after 40-50 Myr,
# not the paper's ~15 Myr: cooling from 1e4 K to equilibrium alone takes ~15 Myr (README).
# Run in the SPH mode as the paper did; -P Hydro:scheme:dtfe for the DTFE mode. Then, e.g.:
#   dtfehydro phase runs/ism_two_phase/snapshot_00{00,01,02,03}.hdf5 --out runs/ism_two_phase/phase.png
#   dtfehydro compare runs/ism_two_phase/snapshot_0010.hdf5 --out runs/ism_two_phase/compare
MetaData:
  run_name: ism_two_phase

InternalUnitSystem:            # kpc, 1e10 Msun, km/s: what yt assumes for GADGET files
  UnitLength_in_cgs: 3.0856775814913673e21
  UnitMass_in_cgs: 1.988409870698051e43
  UnitVelocity_in_cgs: 1e5

TimeIntegration:
  time_begin: 0.0
  time_end: "50 Myr"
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
  cosmic_ray_ionization_rate: 1.5e-16   # s^-1 per H atom
  minimal_temperature: "10 K"
  mean_molecular_weight: 1.2727272727272727   # neutral gas, He/H = 0.1
  hydrogen_mass_fraction: 0.7142857142857143  # 1.4 m_H per H nucleus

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
  delta_time: "5 Myr"

Statistics:
  delta_time: "0.1 Myr"

Restarts:
  delta_time: "1 Myr"
