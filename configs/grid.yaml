# The default sweep of rrm_fast: the paper's seven surfaces (synthetic surrogates with the
# measured MPD, see rrm_fast.profiles.surrogates) and the three bundled CAPTIF chipseal
# profiles (real laser scans), rolled under one Wehner/Schulze rubber cone (MODEL.md
# "Reference values") over a grid of rubber stiffness K, viscosity C and local friction
# mu_loc. Run it with:   python -m rrm_fast.sweep configs/grid.yaml
# Paths are relative to this file. Values are SI, or strings with units ("15.5 km/h").
output: ../out/grid.nc

model:
  kinematics: patch        # patch | rolling (MODEL.md "Step 2")
  geometry: deformed       # deformed | circle
  mu_loc: 1.0e-3           # [1], overridden by the sweep axis below

tire:                      # one WS cone: mean radius 29 mm, 392 N / 3, 500 rpm at 82.25 mm
  radius: 0.029            # [m]
  width: 0.060             # [m]
  load: 130.67             # [N]
  speed: 4.31              # [m s-1]
  K_static: null           # [N m-3]; null: use K
  contact_length: null     # [m]; null: from step 1

rubber:
  K: 3.0e8                 # [N m-3], overridden by the sweep axis below
  C: 1.0e4                 # [N s m-3]

tread: {groove_pitch: null, groove_width: 0.0}

profiles:
  - {surrogate: Tile, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: E1, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: E2, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: A, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: M2, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: F, length: 0.2, dx: 5.0e-5, seed: 1}
  - {surrogate: M1, length: 0.2, dx: 5.0e-5, seed: 1}
  # chipseal: spike threshold alpha = 6, the instrument makers' setting for this texture
  - {set: captif, files: "../rrm_fast/data/captif/station_*.dat", dx: 5.0e-5, spike_alpha: 6}

sweep:                     # dims: profile, K, C, kinematics, then mu_loc (always last)
  K: [1.0e8, 3.0e8, 1.0e9]
  C: {start: 0.0, stop: 1.0e5, num: 5}
  kinematics: [patch, rolling]
  mu_loc: [0.0, 1.0e-3, 1.0e-2]

execution:
  scheduler: local         # local | synchronous | tcp://HOST:PORT
  workers: null            # null: one worker process per core
  dashboard: false         # true: print the dask dashboard link (127.0.0.1 only)
