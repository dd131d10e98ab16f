# Energy audit of Eq. 4 (MODEL.md "Energy audit and error bars"): does the force-ratio Crr
# equal the dissipated energy per distance rolled (crr_dissipation), within its error bar
# crr_sem? The default grid's profiles (the seven surrogates and the three CAPTIF chipseal
# scans) under one WS cone, for every reading (kinematics x geometry), over K, C and
# mu_loc. C holds the default grid's five values plus the preset's 1e4, so the default
# grid is a subset of this one. run.py adds the direct simulate calls (flat road, the car
# preset, profile resolution and length, the calibration of crr_sem).
output: work/energy.nc

model: {kinematics: patch, geometry: deformed, mu_loc: 1.0e-3}

tire: {radius: 0.029, width: 0.060, load: 130.67, speed: 4.31, K_static: null,
       contact_length: null}

rubber: {K: 3.0e8, C: 1.0e4}

tread: {groove_pitch: null, groove_width: 0.0}

profiles:
  - {surrogate: Tile, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: E1, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: E2, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: A, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: M2, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: F, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: M1, length: 0.2, dx: 5.0e-5, seed: 1}
  - {set: captif, files: "../../rrm_fast/data/captif/station_*.dat", dx: 5.0e-5,
     spike_alpha: 6}

sweep:
  K: [1.0e8, 3.0e8, 1.0e9]
  C: [0.0, 1.0e4, 2.5e4, 5.0e4, 7.5e4, 1.0e5]
  kinematics: [patch, rolling]
  geometry: [deformed, circle]
  mu_loc: [0.0, 1.0e-3, 1.0e-2]

execution: {scheduler: local, workers: 2}
