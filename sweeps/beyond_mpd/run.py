"""Beyond MPD: how much of Crr's variance does MPD explain, and what do Rsk and slope add?

Writes synthetic profiles of equal MPD and different skewness and sharpness
(rrm_fast.profiles.synthetic_profile) to work/profiles/, runs config.yaml through
rrm_fast.sweep (with the paper's F and M1 surrogates, equal MPD 0.69 mm), and reports
R^2 of Crr on MPD alone against MPD + Rsk + RMS slope, for both kinematics. Run from the
repository root:

    python sweeps/beyond_mpd/run.py
"""

import itertools
import sys
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import _study  # noqa: E402

import rrm_fast.sweep  # noqa: E402
from rrm_fast import analysis, plot  # noqa: E402
from rrm_fast.profiles import synthetic_profile  # noqa: E402

LENGTH, DX = 0.2, 5.0e-5
MPDS = (0.35e-3, 0.7e-3)
SKEWNESS = (-1.0, -0.5, 0.5, 1.0)
SHARPNESS = {"sharp": -1.5, "rounded": -3.0}  # spectral slope of the height PSD
BAND = (2.0e-3, 2.0e-2)
SEEDS = (1, 2)
PRESET = {"K": 3.0e8, "C": 1.0e4, "mu_loc": 1.0e-3}


def write_profiles():
    out = HERE / "work" / "profiles"
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.nc"):
        old.unlink()
    for mpd, sk, (sharp, slope), seed in itertools.product(MPDS, SKEWNESS, SHARPNESS.items(),
                                                           SEEDS):
        name = f"mpd{mpd * 1e3:.2f}_{sharp}_rsk{sk:+.1f}_s{seed}"
        p = synthetic_profile(LENGTH, DX, mpd=mpd, skewness=sk, spectral_slope=slope,
                              band=BAND, seed=seed, name=name)
        p.to_netcdf(out / f"{name}.nc")


def main():
    started = time.time()
    config_path = HERE / "config.yaml"
    write_profiles()
    ds = rrm_fast.sweep.run(str(config_path), fresh=True)
    figs = HERE / "figures"
    n_cells = int(ds["crr"].size / ds.sizes["mu_loc"])

    rows_preset, rows_grid, rows_coef, rows_fm, rows_single = [], [], [], [], []
    synth = [p for p in ds["profile"].values if str(p).startswith("mpd")]
    sub = ds.sel(profile=synth)
    for kin in ("patch", "rolling"):
        for name, data in (("all profiles", ds), ("synthetic only", sub)):
            v = analysis.variance_explained(data, sel={"kinematics": kin, **PRESET})
            r1, r3 = (float(v["r2"].sel(model=m)) for m in ("mpd", "mpd+rsk+rms_slope"))
            a1, a3 = (float(v["adj_r2"].sel(model=m)) for m in ("mpd", "mpd+rsk+rms_slope"))
            rows_preset.append([kin, name, data.sizes["profile"], r1, a1, r3, a3])
        single = analysis.variance_explained(
            ds, sel={"kinematics": kin, **PRESET},
            models=(("mpd",), ("rsk",), ("rms_slope",), ("mpd", "rsk"), ("mpd", "rms_slope"),
                    analysis.MPD_RSK_SLOPE))
        rows_single.append([kin, *[float(r) for r in single["r2"].values]])
        v = analysis.variance_explained(ds, sel={"kinematics": kin})
        for m in ("mpd", "mpd+rsk+rms_slope"):
            r = v["r2"].sel(model=m)
            rows_grid.append([kin, m, float(r.min()), float(r.median()), float(r.max())])
        one = analysis.select_cell(ds, {"kinematics": kin, **PRESET})
        fit = analysis.texture_regression(one, analysis.MPD_RSK_SLOPE)
        sd_y = float(one["crr"].std())
        for term in analysis.MPD_RSK_SLOPE:
            coef = float(fit.coef.sel(term=term))
            rows_coef.append([kin, term, coef, coef * float(one[term].std()) / sd_y])
        for p in ("F", "M1"):
            rows_fm.append([kin, p, float(one["mpd"].sel(profile=p)) * 1e3,
                            float(one["rsk"].sel(profile=p)),
                            float(one["rms_slope"].sel(profile=p)),
                            float(one["crr"].sel(profile=p))])
        at07 = one["crr"].where(abs(one["mpd"] - 0.7e-3) < 0.05e-3, drop=True)
        rows_fm.append([kin, f"all {at07.sizes['profile']} profiles of MPD 0.7 mm: min..max",
                        None, None, None, f"{float(at07.min()):.3g} .. {float(at07.max()):.3g}"])

        plot.crr_mpd(ds, {"kinematics": kin, **PRESET}, path=figs / f"crr_mpd_{kin}")
        plot.crr_texture(ds, "rsk", {"kinematics": kin, **PRESET}, path=figs / f"crr_rsk_{kin}")
        plot.crr_texture(ds, "rms_slope", {"kinematics": kin, **PRESET},
                         path=figs / f"crr_slope_{kin}")
    plot.contact(ds, "F", {"kinematics": "patch", "K": PRESET["K"], "C": PRESET["C"]},
                 path=figs / "contact_F_patch")
    plot.contact(ds, "M1", {"kinematics": "patch", "K": PRESET["K"], "C": PRESET["C"]},
                 path=figs / "contact_M1_patch")
    plt.close("all")

    gen = _study.table(
        ["MPD [mm]", "Rsk target", "sharpness (PSD slope)", "band [mm]", "seeds", "length, dx"],
        [[f"{m * 1e3:g}", ", ".join(f"{s:+g}" for s in SKEWNESS),
          ", ".join(f"{k} ({v:g})" for k, v in SHARPNESS.items()),
          f"{BAND[0] * 1e3:g} .. {BAND[1] * 1e3:g}", ", ".join(map(str, SEEDS)),
          f"{LENGTH:g} m, {DX * 1e3:g} mm"] for m in MPDS])
    pr = rows_preset
    text = f"""# Beyond MPD: skewness and sharpness at equal MPD

Generated by `sweeps/beyond_mpd/run.py`; every number comes from the run described at
the end. The paper (Discussion) notes that F and M1 have the same MPD (0.69 mm) but
different texture (F: prominent, randomly placed chippings, positive texture; M1:
plateaux with voids) and asks whether "beyond the macrotexture, the positivity of the
texture should also be taken into account". Here {len(synth)} synthetic profiles of two
MPD levels, each with four skewness targets and two degrees of sharpness, plus the F and
M1 surrogates, roll under the WS cone over a {ds.sizes['K']} K x {ds.sizes['C']} C grid
for both kinematics ({n_cells} simulations, {int((ds['status'] == 1).sum())} wedge-locked
and {int((ds['status'] == 2).sum())} failed entries).

Synthetic profiles (`synthetic_profile`, measured Rsk and RMS slope are used in the fits):

{gen}

## R^2 at the WS preset (K = {PRESET['K']:.3g}, C = {PRESET['C']:.3g}, mu_loc = {PRESET['mu_loc']:g})

{_study.table(["kinematics", "profiles", "n", "R^2 MPD", "adj. R^2 MPD",
               "R^2 MPD+Rsk+slope", "adj. R^2 MPD+Rsk+slope"], pr,
              {3: ".3f", 4: ".3f", 5: ".3f", 6: ".3f"})}

With the patch reading MPD alone explains {pr[0][3]:.0%} of the variance of Crr over
all profiles; adding Rsk and RMS slope raises that to {pr[0][5]:.0%}. With the rolling
reading: {pr[2][3]:.0%} and {pr[2][5]:.0%}.

R^2 of each texture model at the preset (all profiles):

{_study.table(["kinematics", "MPD", "Rsk", "RMS slope", "MPD+Rsk", "MPD+slope",
               "MPD+Rsk+slope"], rows_single, dict.fromkeys(range(1, 7), ".3f"))}

## R^2 over the whole K x C x mu_loc grid (all profiles)

{_study.table(["kinematics", "model", "min", "median", "max"], rows_grid,
              {2: ".3f", 3: ".3f", 4: ".3f"})}

## Three-term fit at the preset: Crr = a + b MPD + c Rsk + d RMS slope

"standardised" is the coefficient times the predictor's standard deviation over Crr's:
the change of Crr, in standard deviations, per standard deviation of the measure.

{_study.table(["kinematics", "term", "coefficient", "standardised"], rows_coef,
              {2: ".4g", 3: ".3f"})}

## F against M1 (equal MPD), at the preset

{_study.table(["kinematics", "profile", "MPD [mm]", "Rsk", "RMS slope", "Crr"], rows_fm,
              {2: ".3f", 3: ".2f", 4: ".3f"})}

## Figures

![patch: Crr vs MPD](figures/crr_mpd_patch.png)
![patch: Crr vs Rsk](figures/crr_rsk_patch.png)
![patch: Crr vs RMS slope](figures/crr_slope_patch.png)
![rolling: Crr vs MPD](figures/crr_mpd_rolling.png)
![rolling: Crr vs Rsk](figures/crr_rsk_rolling.png)
![rolling: Crr vs RMS slope](figures/crr_slope_rolling.png)
![contact on F](figures/contact_F_patch.png)
![contact on M1](figures/contact_M1_patch.png)

{_study.provenance(config_path, started)}
"""
    (HERE / "results.md").write_text(text)
    print(f"wrote {HERE / 'results.md'} in {time.time() - started:.0f} s")


if __name__ == "__main__":
    main()
