# Crr against the tread temperature (issue #14; MODEL.md "Generalised tread rubber"): the
# generic tread compound (rrm_fast.RUBBERS["generic_tread"]: K 3e8 N m-3, nine Maxwell
# arms, WLF universal constants at T_ref = 0 degC) from -10 to 50 degC in 5 K steps, on the
# paper's seven surfaces (MPD-matched surrogates, 0.5 m long so that the car's 0.12 m
# contact has room) and the three bundled CAPTIF chipseal scans, for both readings of the
# tread kinematics and two tires, given as points: one Wehner/Schulze cone (the paper's
# machine, step 1 contact) and the passenger-car preset (0.12 m contact, 22 m/s).
# run.py reads the result; tire: is not needed, the points give every tire parameter.
output: work/temperature.nc

model: {kinematics: patch, geometry: deformed, mu_loc: 1.0e-3}

rubber: {preset: generic_tread}

tread: {groove_pitch: null, groove_width: 0.0}

profiles:
  - {surrogate: Tile, length: 0.5, dx: 5.0e-5, seed: 1}
  - {surrogate: E1, length: 0.5, dx: 5.0e-5, seed: 1}
  - {surrogate: E2, length: 0.5, dx: 5.0e-5, seed: 1}
  - {surrogate: A, length: 0.5, dx: 5.0e-5, seed: 1}
  - {surrogate: M2, length: 0.5, dx: 5.0e-5, seed: 1}
  - {surrogate: F, length: 0.5, dx: 5.0e-5, seed: 1}
  - {surrogate: M1, length: 0.5, dx: 5.0e-5, seed: 1}
  - {set: captif, files: "../../rrm_fast/data/captif/station_*.dat", dx: 5.0e-5,
     spike_alpha: 6}

sweep:
  temperature: ["-10 degC", "-5 degC", "0 degC", "5 degC", "10 degC", "15 degC", "20 degC",
                "25 degC", "30 degC", "35 degC", "40 degC", "45 degC", "50 degC"]
  kinematics: [patch, rolling]
  mu_loc: [0.0, 1.0e-3]

points:  # the tires: rrm_fast.WS_CONE and rrm_fast.CAR
  - {radius: 0.029, width: 0.060, load: 130.67, speed: 4.31, contact_length: null}
  - {radius: 0.3, width: 0.2, load: 4000.0, speed: 22.0, contact_length: 0.12}

execution: {scheduler: local, workers: 2}
