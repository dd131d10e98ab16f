# Areal (3-D) RRM against the 2-D model of one measured line. run.py reads this file (not
# through rrm_fast.sweep: the areal model is not a sweep parameter yet). The WS-cone tire
# (MODEL.md "Reference values") rolls, `patch` kinematics, over seeded synthetic surfaces
# whose 16 rows are the lines under its 16 tread rows (3.75 mm apart), and over stacks of
# 16 independent 1-D surrogate lines written to a temporary folder and read back through
# rrm_fast.profiles.areal.stack_lines.
tire: {radius: 0.029, width: 0.060, load: 130.67, speed: 4.31}
rubber: {K: 3.0e+8, C: 1.0e+4}
model: {kinematics: patch, geometry: deformed, mu_loc: 1.0e-3}

rows: 16              # tread rows across the 60 mm width
length: 0.2           # m along travel
dx: 5.0e-5            # m
seeds: [1, 2, 3]      # of every synthetic surface

surfaces:
  # 2-D surrogates of the paper's surfaces (isotropic): mean row MPD = the paper's MPD
  - {kind: surrogate, name: E2}
  - {kind: surrogate, name: A}
  - {kind: surrogate, name: M1}
  - {kind: surrogate, name: F}
  # anisotropic random textures, mean row MPD 0.5 mm: ridges across / along travel
  - {kind: synthetic, name: ridges-across, mpd: 5.0e-4, skewness: 0.0, anisotropy: 4.0}
  - {kind: synthetic, name: ridges-along, mpd: 5.0e-4, skewness: 0.0, anisotropy: 0.25}
  # tined concrete (3 mm deep, 3 mm wide grooves every 19 mm +- 30 %) with a fine texture
  - {kind: tined, name: tined-longitudinal, direction: longitudinal, roughness: 1.0e-4}
  - {kind: tined, name: tined-transverse, direction: transverse, roughness: 1.0e-4}
  # chip seal: 10 mm chips, 70 % cover, scaled to 1.2 mm mean row MPD
  - {kind: chipseal, name: chip-seal, chip_size: 1.0e-2, mpd: 1.2e-3}
  # parallel laser lines: 16 independent 1-D surrogates (uncorrelated across travel)
  - {kind: lines, name: lines-E2, surrogate: E2}
  - {kind: lines, name: lines-M1, surrogate: M1}

lines_averaged: [1, 2, 4, 8, 16]   # n lines measured, 2-D Crr averaged
subsets: 400                       # random choices of n lines per surface and n
tolerance: 0.05                    # "within 5 %"
G: [0.0, 1.0e+2, 1.0e+3, 1.0e+4, 1.0e+5]   # N m-1, transverse shear stiffness
G_seed: 1                          # the coupling runs use this seed only
