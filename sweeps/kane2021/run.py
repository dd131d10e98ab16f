"""The paper's study: calibrate K, C, mu_loc to Kane et al.'s Crr_RRM, for both kinematics.

Runs config.yaml through rrm_fast.sweep (7 surrogate surfaces x K x C x kinematics x
mu_loc), calibrates the grid to the paper's Crr_RRM column (Table 2) for each kinematics
reading, re-runs the calibrated cells through the sweep, and writes results.md with the
table side by side with the paper's, the R^2 of Crr against MPD and against Crr_WS, and
the figures. Run from the repository root:

    python sweeps/kane2021/run.py
"""

import copy
import math
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import _study  # noqa: E402

import rrm_fast.sweep  # noqa: E402
from rrm_fast import analysis, plot  # noqa: E402
from rrm_fast.data import kane2021_table  # noqa: E402

KINEMATICS = ("patch", "rolling")
MISFITS = ("log", "rmse")
PRESET = {"K": 3.0e8, "C": 1.0e4, "mu_loc": 1.0e-3}  # the WS-cone preset, not calibrated




def run_cell(base, kinematics, cell, name):
    """One cell through the sweep (the product's path): fixed K, C, mu_loc, kinematics."""
    cfg = copy.deepcopy(base)
    cfg.pop("sweep", None)
    cfg["rubber"].update(K=float(cell["K"]), C=float(cell["C"]))
    cfg["model"].update(kinematics=kinematics, mu_loc=float(cell["mu_loc"]))
    cfg["output"] = str(HERE / "work" / f"{name}.nc")
    cfg["execution"] = {"scheduler": "synchronous"}
    return rrm_fast.sweep.run(cfg, fresh=True)


def r2_pair(ds, crr_ws):
    """R^2 of Crr against MPD and against Crr_WS at the cell ds is at."""
    return (float(analysis.texture_regression(ds).r2),
            float(analysis.correlate(ds, crr_ws).r2))


def main():
    started = time.time()
    config_path = HERE / "config.yaml"
    paper = kane2021_table()
    crr_rrm = {k: v["crr_rrm"] for k, v in paper.items()}
    crr_ws = {k: v["crr_ws"] for k, v in paper.items()}
    surf = list(paper)

    def column(c):
        return xr.DataArray([paper[k][c] for k in surf], dims="surface",
                            coords={"surface": surf})

    p_rrm, p_mpd, p_ws = column("crr_rrm"), column("mpd"), column("crr_ws")
    paper_r2_mpd = float(analysis.regress(p_rrm, {"mpd": p_mpd}, dim="surface").r2)
    paper_r2_ws = float(analysis.regress(p_rrm, {"ws": p_ws}, dim="surface").r2)
    paper_r2_ws_mpd = float(analysis.regress(p_ws, {"mpd": p_mpd}, dim="surface").r2)

    base = yaml.safe_load(config_path.read_text())
    ds = rrm_fast.sweep.run(str(config_path), fresh=True)
    n_cells = int(ds["crr"].size / ds.sizes["mu_loc"])

    figs = HERE / "figures"
    rows_r2, calibrated, cal_text = [], {}, []
    for kin in KINEMATICS:
        at_preset = analysis.select_cell(ds, {"kinematics": kin, **PRESET})
        r_mpd, r_ws = r2_pair(at_preset, crr_ws)
        rows_r2.append([kin, "WS preset (not calibrated)", f"K={PRESET['K']:.3g}, "
                        f"C={PRESET['C']:.3g}, mu={PRESET['mu_loc']:.3g}", None, r_mpd, r_ws])
        grid_r2 = analysis.texture_regression(ds, sel={"kinematics": kin}).r2
        best = grid_r2.where(grid_r2 == grid_r2.max(), drop=True)
        cell = {d: float(best[d].values[0]) for d in ("K", "C", "mu_loc")}
        one = analysis.select_cell(ds, {"kinematics": kin, **cell})
        r_mpd, r_ws = r2_pair(one, crr_ws)
        rows_r2.append([kin, "grid cell of highest R^2(MPD)",
                        f"K={cell['K']:.3g}, C={cell['C']:.3g}, mu={cell['mu_loc']:.3g}",
                        None, r_mpd, r_ws])
        for kind in MISFITS:
            cal = analysis.calibrate(ds, crr_rrm, sel={"kinematics": kin}, kind=kind,
                                     refine="interp")
            opt = cal.best
            res = run_cell(base, kin, opt, f"calibrated_{kin}_{kind}")
            calibrated[(kin, kind)] = (cal, res)
            r_mpd, r_ws = r2_pair(res, crr_ws)
            mis = float(analysis.misfit(res, crr_rrm, kind=kind).squeeze())
            rows_r2.append([kin, f"calibrated to Crr_RRM (misfit {kind})",
                            f"K={opt['K']:.3g}, C={opt['C']:.3g}, mu={opt['mu_loc']:.3g}",
                            mis, r_mpd, r_ws])
            cal_text.append(f"### {kin}, misfit `{kind}`\n\n```\n{cal!r}\n```\n"
                            f"Re-simulated at the refined optimum: misfit {mis:.4g}.\n")
            if kind == "log":
                stem = f"{kin}"
                plot.crr_mpd(res, measured=crr_ws, measured_label="Crr_WS (paper)",
                             path=figs / f"crr_mpd_{stem}")
                plot.crr_measured(res, crr_ws, measured_label="Crr_WS (paper)",
                                  path=figs / f"crr_ws_{stem}")
                plot.crr_measured(res, crr_rrm, measured_label="Crr_RRM (paper)",
                                  path=figs / f"crr_rrm_{stem}")
        plot.crr_parameters(ds, {"kinematics": kin, **PRESET}, path=figs / f"crr_params_{kin}")
    res_patch = calibrated[("patch", "log")][1]
    plot.contact(res_patch, "F", path=figs / "contact_F_patch")
    plot.crr_series(res_patch, "F", path=figs / "crr_t_F_patch")
    import matplotlib.pyplot as plt

    plt.close("all")

    # The table side by side with the paper's.
    header = ["surface", "MPD paper [mm]", "MPD surrogate [mm]", "Rsk surrogate",
              "Crr_RRM paper"] + [f"Crr {k} ({m})" for k in KINEMATICS for m in MISFITS] + [
              "Crr_WS paper"]
    rows = []
    for i, name in enumerate(str(p) for p in ds["profile"].values):
        row = [name, paper[name]["mpd"] * 1e3, float(ds["mpd"][i]) * 1e3, float(ds["rsk"][i]),
               paper[name]["crr_rrm"]]
        for k in KINEMATICS:
            for m in MISFITS:
                row.append(float(calibrated[(k, m)][1]["crr"].sel(profile=name).squeeze()))
        row.append(paper[name]["crr_ws"])
        rows.append(row)

    failed = int((ds["status"] == 2).sum())
    locked = int((ds["status"] == 1).sum())
    text = f"""# The paper's study: which reading of the RRM reproduces Kane et al. (2021)?

Generated by `sweeps/kane2021/run.py`; every number below comes from the run described
at the end. The seven surfaces are MPD-matched synthetic surrogates
(`rrm_fast.profiles.surrogate`, 0.2 m at 0.05 mm, seed 1), not the paper's scans: their
MPD matches Table 1, their skewness and spectrum are guesses from the surface
descriptions (see `rrm_fast/profiles/surrogates.py`). The paper gives neither K, C,
mu_loc nor its tire, so the WS-cone preset (MODEL.md) is used and K, C, mu_loc are
calibrated to the paper's Crr_RRM column.

Grid: {ds.sizes['profile']} surfaces x {ds.sizes['K']} K x {ds.sizes['C']} C x
{ds.sizes['kinematics']} kinematics = {n_cells} simulations, each evaluating
{ds.sizes['mu_loc']} mu_loc values; {locked} wedge-locked and {failed} failed (surface, cell,
mu_loc) entries.

Calibration: least misfit between the model's Crr and Crr_RRM over the grid, then
Nelder-Mead on a pchip interpolation of the grid (in ln K, ln C and mu_loc) inside its
bounds; the optimum is then re-run through the sweep, and those re-run values are what
the tables show. Misfit `log` is the RMS of ln(model / paper), which weighs the smooth
tile (Crr 1.3e-3) like the rough surfaces; `rmse` is the RMS difference, dominated by the
rough ones.

## R^2 of Crr against MPD and against Crr_WS

Paper (from its Table 2): R^2(Crr_RRM vs MPD) = {paper_r2_mpd:.3f}, R^2(Crr_RRM vs
Crr_WS) = {paper_r2_ws:.3f} (and R^2(Crr_WS vs MPD) = {paper_r2_ws_mpd:.3f}).

{_study.table(["kinematics", "parameters from", "K [N m-3], C [N s m-3], mu_loc",
               "misfit to Crr_RRM", "R^2 vs MPD", "R^2 vs Crr_WS"], rows_r2,
              {3: ".3g", 4: ".3f", 5: ".3f"})}

## Crr per surface, side by side with the paper

{_study.table(header, rows, {1: ".2f", 2: ".3f", 3: ".2f"})}

## Reading the result

{_reading(calibrated, paper_r2_mpd, paper_r2_ws, crr_ws)}

## Calibration details

{chr(10).join(cal_text)}
## Figures

Calibrated (`log` misfit) cells: Crr against MPD with Crr_WS against MPD (the paper's
Figures 6-7), model against Crr_WS (Figure 5) and against the paper's Crr_RRM:

![patch: Crr vs MPD](figures/crr_mpd_patch.png)
![patch: Crr vs Crr_WS](figures/crr_ws_patch.png)
![patch: Crr vs paper Crr_RRM](figures/crr_rrm_patch.png)
![rolling: Crr vs MPD](figures/crr_mpd_rolling.png)
![rolling: Crr vs Crr_WS](figures/crr_ws_rolling.png)
![rolling: Crr vs paper Crr_RRM](figures/crr_rrm_rolling.png)

Crr against each parameter around the WS preset, and the contact and Crr(t) on F
(patch, calibrated):

![patch: parameters](figures/crr_params_patch.png)
![rolling: parameters](figures/crr_params_rolling.png)
![contact on F](figures/contact_F_patch.png)
![Crr(t) on F](figures/crr_t_F_patch.png)

{_study.provenance(config_path, started)}
"""
    (HERE / "results.md").write_text(text)
    print(f"wrote {HERE / 'results.md'} in {time.time() - started:.0f} s")


def _reading(calibrated, paper_r2_mpd, paper_r2_ws, crr_ws):
    """A few sentences comparing the two readings, from the computed numbers."""
    lines = []
    for kin in KINEMATICS:
        cal, res = calibrated[(kin, "log")]
        r_mpd, r_ws = r2_pair(res, crr_ws)
        crr = res["crr"].squeeze()
        spread = float(crr.max() / crr.min()) if float(crr.min()) > 0 else float("nan")
        lines.append(
            f"- `{kin}`: calibrated (log misfit {cal.optimum_misfit:.3g}, i.e. a typical "
            f"factor {math.exp(cal.optimum_misfit):.2f} off the paper's "
            f"Crr_RRM), Crr spans a factor {spread:.3g} from the smoothest to the "
            f"roughest surface (paper: {max(v for v in _rrm().values()) / min(_rrm().values()):.3g}); "
            f"R^2 vs MPD {r_mpd:.3f} (paper {paper_r2_mpd:.3f}), vs Crr_WS {r_ws:.3f} "
            f"(paper {paper_r2_ws:.3f}).")
        worst = abs(np.log(cal.model / cal.measured)).idxmax().item()
        lines.append(f"  The surface furthest from the paper is {worst} "
                     f"(model {float(cal.model.sel(profile=worst)):.3g}, paper "
                     f"{float(cal.measured.sel(profile=worst)):.3g}).")
    mis = {kin: calibrated[(kin, "log")][0].optimum_misfit for kin in KINEMATICS}
    closer = min(mis, key=mis.get)
    lines.append(f"- The `{closer}` reading reproduces the paper's Crr_RRM more closely "
                 f"(log misfit {mis[closer]:.3g} against "
                 f"{max(mis.values()):.3g}).")
    return "\n".join(lines)


def _rrm():
    return {k: v["crr_rrm"] for k, v in kane2021_table().items()}


if __name__ == "__main__":
    main()
