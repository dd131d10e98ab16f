# Can the damping be neglected (Kane et al. 2021, Discussion)? Crr as the rubber
# viscosity C goes to 0, at fixed texture (four surrogate surfaces), for both readings of
# the tread kinematics and three stiffnesses around the WS-cone preset.
output: work/damping.nc

model: {kinematics: patch, geometry: deformed, mu_loc: 1.0e-3}

tire: {radius: 0.029, width: 0.060, load: 130.67, speed: 4.31, K_static: null,
       contact_length: null}

rubber: {K: 3.0e8, C: 1.0e4}

tread: {groove_pitch: null, groove_width: 0.0}

profiles:
  - {surrogate: E1, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: A, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: F, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: M1, length: 0.2, dx: 5.0e-5, seed: 1}

sweep:
  K: [1.0e8, 3.0e8, 1.0e9]
  C: [0.0, 10.0, 30.0, 100.0, 300.0, 1.0e3, 3.0e3, 1.0e4, 3.0e4, 1.0e5]
  kinematics: [patch, rolling]
  mu_loc: [0.0, 1.0e-3]

execution: {scheduler: local, workers: 2}
