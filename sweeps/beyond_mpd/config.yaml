# Beyond MPD: surfaces of equal MPD with different skewness and sharpness (the paper's F
# against M1). run.py first writes the synthetic profiles of work/profiles/ (see its
# PROFILES table: MPD 0.35 and 0.7 mm, Rsk -1 .. +1, spectral slope -1.5 "sharp" or -3
# "rounded", two seeds), then runs this config. Sets are named after MPD and sharpness.
output: work/beyond_mpd.nc

model: {kinematics: patch, geometry: deformed, mu_loc: 1.0e-3}

tire: {radius: 0.029, width: 0.060, load: 130.67, speed: 4.31, K_static: null,
       contact_length: null}

rubber: {K: 3.0e8, C: 1.0e4}

tread: {groove_pitch: null, groove_width: 0.0}

profiles:
  - {set: "0.35mm-sharp", files: "work/profiles/mpd0.35_sharp_*.nc", dx: 5.0e-5}
  - {set: "0.35mm-rounded", files: "work/profiles/mpd0.35_rounded_*.nc", dx: 5.0e-5}
  - {set: "0.7mm-sharp", files: "work/profiles/mpd0.70_sharp_*.nc", dx: 5.0e-5}
  - {set: "0.7mm-rounded", files: "work/profiles/mpd0.70_rounded_*.nc", dx: 5.0e-5}
  - {surrogate: F, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: M1, length: 0.2, dx: 5.0e-5, seed: 1}

sweep:
  K: [1.0e8, 3.0e8, 1.0e9]
  C: [3.0e3, 1.0e4, 3.0e4]
  kinematics: [patch, rolling]
  mu_loc: [0.0, 1.0e-3]

execution: {scheduler: local, workers: 2}
