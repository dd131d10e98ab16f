# The paper's study (Kane, Riahi, Do 2021, Tables 1-2, Figures 5-7): the seven surfaces
# (MPD-matched surrogates, rrm_fast.profiles.surrogates) under one Wehner/Schulze cone,
# over a grid of rubber stiffness K, viscosity C and local friction mu_loc, for both
# readings of the tread kinematics. run.py calibrates K, C, mu_loc to the paper's Crr_RRM.
output: work/kane2021.nc

model: {kinematics: patch, geometry: deformed, mu_loc: 1.0e-3}

tire:                      # WS cone preset (MODEL.md "Reference values")
  radius: 0.029
  width: 0.060
  load: 130.67
  speed: 4.31
  K_static: null
  contact_length: null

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

sweep:
  K: {start: 3.0e7, stop: 3.0e9, num: 11, spacing: log}
  C: {start: 1.0e2, stop: 1.0e5, num: 10, spacing: log}
  kinematics: [patch, rolling]
  mu_loc: [0.0, 5.0e-4, 1.0e-3, 2.0e-3, 4.0e-3, 8.0e-3, 1.6e-2, 3.2e-2, 6.4e-2]

execution: {scheduler: local, workers: 2}
