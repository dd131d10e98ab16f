"""How does Crr move with the tread temperature? The generic compound on the paper's surfaces.

Runs config.yaml through rrm_fast.sweep (the generic tread compound, -10..50 degC, the
seven surrogate surfaces and the three CAPTIF scans, both kinematics, the WS cone and the
car tire) and writes README.md (the findings, with the config and the run's provenance),
results.csv (Crr and d ln Crr / dT for every curve) and figures/. The slope is compared
with ISO 28580's temperature correction for passenger-car tyres, a plausibility anchor
only (README.md says why it is not the same quantity). Run from the repository root:

    python sweeps/temperature/run.py
    python sweeps/temperature/run.py --quick --outdir /tmp/temperature  # a smoke run

The sweep's NetCDF goes to ``work/`` under the output folder (not tracked).
"""

import csv
import sys
import time
from pathlib import Path

import numpy as np
import yaml

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import _study  # noqa: E402

import rrm_fast  # noqa: E402
import rrm_fast.sweep  # noqa: E402
from rrm_fast import plot  # noqa: E402
from rrm_fast.rubber import GENERIC_TREAD  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402  (after rrm_fast.plot chose the backend)

ISO_KT = 0.008  # ISO 28580 temperature correction of passenger-car (C1) tyres [K-1]
T_ISO = 298.15  # the reference ambient temperature of that correction, 25 degC [K]
ZERO_C = 273.15
MU = 1.0e-3  # the paper's mu_loc
TIRES = {0.029: "WS cone", 0.3: "car"}  # the points, by radius [m]
FIGURE_NAMES = {"WS cone": "ws_cone", "car": "car"}
TABLE_T = (-10.0, 0.0, 10.0, 20.0, 25.0, 30.0, 40.0, 50.0)  # degC columns of the tables
CAPTIF = sorted((HERE.parents[1] / "rrm_fast" / "data" / "captif").glob("station_*.dat"))


def sweep_config(quick: bool, work: Path) -> Path:
    """config.yaml, or its quick subset (two surrogates, a CAPTIF piece, 5 T) in ``work``."""
    path = HERE / "config.yaml"
    if not quick:
        return path
    cfg = yaml.safe_load(path.read_text())
    cfg["profiles"] = [{"surrogate": "Tile", "length": 0.4, "dx": 5.0e-5, "seed": 1},
                       {"surrogate": "F", "length": 0.4, "dx": 5.0e-5, "seed": 1},
                       {"name": "station_10", "set": "captif", "file": str(CAPTIF[-1]),
                        "dx": 5.0e-5, "spike_alpha": 6, "x_range": [0.0, 0.5]}]
    cfg["sweep"]["temperature"] = ["0 degC", "20 degC", "25 degC", "30 degC", "50 degC"]
    cfg["output"] = str(work / "temperature.nc")
    cfg["execution"] = {"scheduler": "synchronous"}
    quick_path = work / "quick.yaml"
    quick_path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return quick_path


# ---------------------------------------------------------------- the numbers

def log_slope(values, T):
    """d ln(values) / dT [K-1] along the last axis (np.gradient), NaN where values <= 0."""
    with np.errstate(invalid="ignore", divide="ignore"):
        logs = np.where(values > 0.0, np.log(np.where(values > 0.0, values, 1.0)), np.nan)
    return np.gradient(logs, T, axis=-1)


def curves(ds):
    """Crr(T) and its log slope per (tire, kinematics, profile), at mu_loc = MU and 0.

    Returns a list of dicts with ``tire``, ``kinematics``, ``profile``, ``set``, ``mpd``
    [m], ``crr`` and ``texture`` (mu_loc = 0) over temperature, their slopes ``slope``,
    ``texture_slope`` [K-1] and ``status`` (the worst cell status along the curve).
    """
    T = ds["temperature"].values
    out = []
    for point in ds["point"].values:
        tire = TIRES.get(float(ds["radius"].sel(point=point)), f"point {point}")
        for kin in ds["kinematics"].values:
            for name in ds["profile"].values:
                cell = ds.sel(point=point, kinematics=kin, profile=name)
                crr = cell["crr"].sel(mu_loc=MU).transpose("temperature").values
                texture = cell["crr"].sel(mu_loc=0.0).transpose("temperature").values
                out.append(dict(
                    tire=tire, kinematics=str(kin), profile=str(name),
                    set=str(cell["profile_set"].values), mpd=float(cell["mpd"]),
                    crr=crr, texture=texture, slope=log_slope(crr, T),
                    texture_slope=log_slope(texture, T),
                    status=int(cell["status"].max())))
    return out


def wlf_slope(T):
    """d ln a_T / dT of the generic compound's WLF law on the grid ``T`` [K-1]."""
    return log_slope(np.array([GENERIC_TREAD.shift_factor(t) for t in T]), T)


def damping_equivalent(T, dt):
    """The dashpot the arms act as when every one is faster than a step:
    C_eff = C + sum K_i tau_i a_T [N s m-3] (MODEL.md "Generalised tread rubber"), and the
    slowest arm's tau over the step ``dt`` [s]."""
    a = np.array([GENERIC_TREAD.shift_factor(t) for t in T])
    k_tau = sum(k * t for k, t in GENERIC_TREAD.prony)
    tau_max = max(t for _, t in GENERIC_TREAD.prony)
    return GENERIC_TREAD.C + k_tau * a, tau_max * a / dt


def at(T, values, celsius):
    """``values`` at the grid temperature nearest ``celsius`` [degC] (None if off grid)."""
    i = int(np.argmin(np.abs(T - (ZERO_C + celsius))))
    return float(values[i]) if abs(T[i] - ZERO_C - celsius) < 1e-6 else None


def summary(rows, T, tire, kinematics, key="slope"):
    """(median, min, max) of the slope at 25 degC over the surfaces of one reading."""
    s = [at(T, r[key], 25.0) for r in rows if r["tire"] == tire and r["kinematics"] == kinematics]
    s = np.array([v for v in s if v is not None and np.isfinite(v)])
    if s.size == 0:
        return (np.nan, np.nan, np.nan)
    return float(np.median(s)), float(s.min()), float(s.max())


def peak_celsius(T, crr):
    """The grid temperature of the largest Crr [degC] (NaN if no cell of it ran)."""
    if not np.isfinite(crr).any():
        return np.nan
    return float(T[int(np.nanargmax(crr))] - ZERO_C)


def write_csv(rows, T, path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["tire", "kinematics", "profile", "profile_set", "mpd_mm",
                    "temperature_K", "temperature_degC", "crr", "dlncrr_dT_per_K",
                    "crr_mu0", "dlncrr_mu0_dT_per_K"])
        for r in rows:
            for i, t in enumerate(T):
                w.writerow([r["tire"], r["kinematics"], r["profile"], r["set"],
                            f"{r['mpd'] * 1e3:.4g}", f"{t:.2f}", f"{t - ZERO_C:.2f}",
                            f"{r['crr'][i]:.6g}", f"{r['slope'][i]:.5g}",
                            f"{r['texture'][i]:.6g}", f"{r['texture_slope'][i]:.5g}"])


# ---------------------------------------------------------------- figures

def figure_curves(rows, T, tire, path):
    """Crr against temperature, patch (log axis) and rolling, one line per surface."""
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.0))
    c = T - ZERO_C
    for ax, kin in zip(axes, ("patch", "rolling")):
        for r in rows:
            if r["tire"] == tire and r["kinematics"] == kin:
                style = "--" if r["set"] == "captif" else "-"
                ax.plot(c, r["crr"], style, marker="o", ms=3, lw=1.2, label=r["profile"])
        ax.axvline(T_ISO - ZERO_C, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel("tread temperature [degC]")
        ax.set_ylabel(f"Crr (mu_loc = {MU:g})")
        ax.set_title(f"{tire}, {kin}")
        if kin == "patch":
            ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle("generic tread compound (WLF, T_ref = 0 degC): Crr against temperature",
                 fontsize=10)
    fig.tight_layout()
    plot.save(fig, path)


def figure_slopes(rows, T, path):
    """d ln Crr / dT against temperature (patch), both tires, with ISO 28580 and the WLF."""
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.0), sharey=True)
    c = T - ZERO_C
    wlf = wlf_slope(T)
    for ax, tire in zip(axes, TIRES.values()):
        for r in rows:
            if r["tire"] == tire and r["kinematics"] == "patch":
                style = "--" if r["set"] == "captif" else "-"
                ax.plot(c, r["slope"], style, marker="o", ms=3, lw=1.0, label=r["profile"])
        ax.plot(c, wlf, "k:", lw=1.5, label="d ln a_T / dT (WLF)")
        ax.axhline(-ISO_KT, color="tab:red", lw=1.5, label="ISO 28580, C1 tyres (-0.008)")
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_xlabel("tread temperature [degC]")
        ax.set_title(f"{tire}, patch")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("d ln Crr / dT [1/K]")
    axes[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    plot.save(fig, path)


def figure_sensitivity(rows, T, path):
    """The slope at 25 degC per surface (patch, both tires) against ISO's."""
    names = [r["profile"] for r in rows if r["tire"] == "WS cone" and r["kinematics"] == "patch"]
    fig, ax = plt.subplots(figsize=(8.0, 3.6))
    x = np.arange(len(names))
    for k, tire in enumerate(TIRES.values()):
        s = [at(T, r["slope"], 25.0) for r in rows
             if r["tire"] == tire and r["kinematics"] == "patch"]
        ax.bar(x + (k - 0.5) * 0.38, [np.nan if v is None else v for v in s], 0.38,
               label=f"{tire}, patch")
    ax.axhline(-ISO_KT, color="tab:red", lw=1.5, label="ISO 28580, C1 tyres")
    ax.set_xticks(x, names, rotation=30, fontsize=8)
    ax.set_ylabel("d ln Crr / dT at 25 degC [1/K]")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8, ncol=3, loc="lower center", bbox_to_anchor=(0.5, 1.0))
    fig.tight_layout()
    plot.save(fig, path)


# ---------------------------------------------------------------- the report

def crr_table(rows, T, kinematics):
    cols = [c for c in TABLE_T if at(T, T, c) is not None]
    body = []
    for r in rows:
        if r["kinematics"] == kinematics:
            body.append([r["tire"], r["profile"], *[at(T, r["crr"], c) for c in cols]])
    return _study.table(["tire", "surface", *[f"{c:g} degC" for c in cols]], body)


def slope_table(rows, T):
    """Slopes at 25 degC per surface, sorted by the WS cone patch slope (steepest first)."""
    by = {(r["tire"], r["kinematics"], r["profile"]): r for r in rows}
    names = [r["profile"] for r in rows if r["tire"] == "WS cone" and r["kinematics"] == "patch"]
    def slope(key, name, which="slope"):
        value = at(T, by[key + (name,)][which], 25.0)
        return value if value is not None and np.isfinite(value) else None

    body = []
    for name in names:
        ws, car = by[("WS cone", "patch", name)], by[("car", "patch", name)]
        body.append([name, ws["mpd"] * 1e3, slope(("WS cone", "patch"), name),
                     slope(("WS cone", "patch"), name, "texture_slope"),
                     slope(("WS cone", "rolling"), name), slope(("car", "patch"), name),
                     slope(("car", "rolling"), name),
                     peak_celsius(T, ws["crr"]), peak_celsius(T, car["crr"])])
    body.sort(key=lambda row: row[2] if row[2] is not None else 0.0)
    return body, _study.table(
        ["surface", "MPD [mm]", "WS patch", "WS patch, mu_loc = 0", "WS rolling",
         "car patch", "car rolling", "WS Crr peak [degC]", "car Crr peak [degC]"], body,
        {1: ".3f", 2: ".4f", 3: ".4f", 4: ".2g", 5: ".4f", 6: ".2g", 7: ".0f", 8: ".0f"})


def _finite(values):
    return np.array([v for v in values if v is not None and np.isfinite(v)])


def render(ds, rows, T, quick, config_path, started):
    ws_p, car_p = summary(rows, T, "WS cone", "patch"), summary(rows, T, "car", "patch")
    ws_t = summary(rows, T, "WS cone", "patch", "texture_slope")
    car_t = summary(rows, T, "car", "patch", "texture_slope")
    wlf25 = at(T, wlf_slope(T), 25.0)
    a25 = GENERIC_TREAD.shift_factor(T_ISO)
    dt = {tire: float(ds["dx"].max() / ds["speed"].sel(point=i))
          for i, tire in enumerate(TIRES.values())}
    c_eff, tau_ws = damping_equivalent(np.array([T_ISO]), dt["WS cone"])
    _, tau_car = damping_equivalent(np.array([T_ISO]), dt["car"])
    body, slopes = slope_table(rows, T)
    n_surf = len(body)
    steep = [row[0] for row in body[:min(3, n_surf - 1)]]
    flat = body[-1]
    textured = _finite(row[2] for row in body[:-1])
    textured_car = _finite(row[5] for row in body[:-1])
    from scipy.stats import spearmanr

    def rho(col):
        pairs = [(row[1], row[col]) for row in body
                 if row[col] is not None and np.isfinite(row[col])]
        return float(spearmanr(*zip(*pairs))[0]) if len(pairs) > 2 else np.nan

    peaks = {tire: [peak_celsius(T, r["crr"]) for r in rows
                    if r["tire"] == tire and r["kinematics"] == "patch"]
             for tire in TIRES.values()}
    coldest = T[0] - ZERO_C
    rolling = [r for r in rows if r["kinematics"] == "rolling"]
    negative = [r for r in rolling if np.nanmin(r["crr"]) < 0.0]
    negative25 = [r for r in rolling if (at(T, r["crr"], 25.0) or 0.0) < 0.0]
    warm = T - ZERO_C >= 20.0
    # curves whose Crr stays clear of zero from 20 degC up: their slope means something
    clear = [r for r in rolling if warm.any() and np.nanmin(r["crr"][warm]) > 0.5 * MU]
    steepest = [float(np.nanmax(np.abs(r["slope"][warm]))) for r in clear]
    rolling_med = float(np.median(steepest)) if steepest else np.nan
    worst = clear[int(np.argmax(steepest))] if steepest else None
    n_cells = int(ds["crr"].size / ds.sizes["mu_loc"])
    n_bad = int((ds["status"] != 0).sum())
    quick_note = ("\n> **Quick mode** (`--quick`): a smoke test of the script on two "
                  "short surrogates, a 0.5 m piece of one CAPTIF scan and five "
                  "temperatures; the numbers are not the study's.\n" if quick else "")

    def span(values):
        lo, hi = min(values), max(values)
        return f"{lo:g} degC" if lo == hi else f"{lo:g} to {hi:g} degC"

    at_coldest = [f"{r['tire']} on {r['profile']}" for r in rows if r["kinematics"] ==
                  "patch" and peak_celsius(T, r["crr"]) == coldest]
    peak_note = (f" ({', '.join(at_coldest)}: at the coldest temperature of the grid, no "
                 "peak within it)" if at_coldest else "")
    warmer = ("\n  The car loads the tread faster (steps of {:.2g} s against {:.2g} s), so its "
              "peak sits warmer:\n  the time-temperature superposition at work.".format(
                  dt["car"], dt["WS cone"])
              if np.median(peaks["car"]) > np.median(peaks["WS cone"]) else "")
    rolling_text = (
        f"from 20 degC up, temperature {'hardly ' if rolling_med < 0.01 else ''}moves Crr: "
        f"on the {len(clear)} of {len(rolling)} curves whose Crr stays clear of zero there, "
        f"the largest |d ln Crr / dT| is a median {rolling_med:.2g} per K (at most "
        f"{max(steepest):.2g}, the {worst['tire']} on {worst['profile']})"
        if worst is not None else "no rolling curve stays clear of zero from 20 degC up")
    return f"""# Crr against the tread temperature

Generated by `sweeps/temperature/run.py`; every number comes from the run described at
the end. The paper leaves temperature out ("its rise tends to soften the rubber and thus
the rolling resistance"). Here the generic tread compound of `rrm_fast.RUBBERS`
(`generic_tread`: K = 3e8 N m-3, nine Maxwell arms of 3.3e9 N m-3 with tau_i one a decade
from 1e-12 to 1e-4 s at T_ref = 0 degC, the WLF universal constants C1 = 8.86,
C2 = 101.6 K; illustrative, not a measured compound) rolls from {T[0] - ZERO_C:g} to
{T[-1] - ZERO_C:g} degC in {len(T)} steps over {n_surf} surfaces (the paper's seven as
MPD-matched surrogates, and the CAPTIF chipseal scans), for both kinematics, under the WS
cone and the passenger-car tire (`rrm_fast.WS_CONE`, `rrm_fast.CAR`): {n_cells} cells
({n_bad} Crr values wedge-locked or failed). MODEL.md "Generalised tread rubber" has the
element and the shift (C and every tau_i times a_T, stiffnesses unshifted);
`results.csv` holds every curve and its slope d ln Crr / dT.
{quick_note}
## Answer

- **patch** (the paper's reading): warming the tread lowers Crr steeply. At 25 degC,
  d ln Crr / dT is a median {ws_p[0]:.3f} per K over the {n_surf} surfaces under the WS
  cone (range {ws_p[1]:.3f} to {ws_p[2]:.3f}) and {car_p[0]:.3f} per K under the car tire
  ({car_p[1]:.3f} to {car_p[2]:.3f}): {ws_p[0] / -ISO_KT:.0f} and
  {car_p[0] / -ISO_KT:.0f} times ISO 28580's -{ISO_KT:g} per K. The compound sets the
  slope. At 25 degC its WLF shift moves every time constant by d ln a_T / dT =
  {wlf25:.3f} per K (a_T = {a25:.3g}); its slowest arm then relaxes in
  {tau_ws[0]:.2f} of a WS-cone step (dt = {dt['WS cone']:.3g} s) and {tau_car[0]:.2f} of a
  car step ({dt['car']:.2g} s), so the arms act nearly as one dashpot
  C_eff = sum K_i tau_i a_T = {c_eff[0]:.3g} N s m-3, proportional to a_T. The patch
  reading's Crr grows about in proportion to C (sweeps/damping), so it follows a_T: the
  texture part (Crr at mu_loc = 0) has a median slope of {ws_t[0]:.3f} per K (WS cone)
  and {car_t[0]:.3f} (car), {ws_t[0] / wlf25:.2f} and {car_t[0] / wlf25:.2f} of the
  shift's; mu_loc adds a floor that does not move with temperature.
- Colder, the slow arms no longer relax within the contact and stiffen instead of
  damping: Crr is largest at {span(peaks['WS cone'])} under the WS cone and at
  {span(peaks['car'])} under the car tire{peak_note}, and falls below that.{warmer}
- **rolling**: {rolling_text}, as the damping hardly moves Crr in this reading
  (sweeps/damping): Crr stays near mu_loc. Cold, with slow arms, Crr turns negative
  on {len(negative)} of the {len(rolling)} surface x tire curves ({len(negative25)} of
  them at 25 degC already), the rolling reading's known artefact (sweeps/energy, "Why
  `rolling` goes negative"); slopes of a Crr near zero in the table below mean nothing.
- **Most temperature-sensitive surfaces** (patch, WS cone, steepest at 25 degC):
  {', '.join(steep)}; least: {flat[0]} (MPD {flat[1]:.2f} mm), whose texture part follows
  a_T as closely as the others' ({flat[3]:.3f} per K at mu_loc = 0) but is small against
  the mu_loc floor. The other {textured.size} surfaces lie close together:
  {textured.min():.3f} to {textured.max():.3f} per K under the WS cone,
  {textured_car.min():.3f} to {textured_car.max():.3f} under the car tire, a spread small
  against their distance from ISO, and texture depth barely orders them (Spearman rho
  between MPD and the slope over all {n_surf}: {rho(2):.2f} for the WS cone,
  {rho(5):.2f} for the car). With this compound the sensitivity belongs to the rubber, not
  to the road: a surface matters only through how much of its Crr is damping.
- **Against ISO 28580.** ISO 28580 brings a drum measurement at ambient temperature t to
  25 degC with the factor 1 + K_t (t - 25), K_t = {ISO_KT:g} per K for passenger-car
  (C1) tyres: a measured tyre's Crr falls by about {ISO_KT:.1%} per kelvin of ambient
  temperature. That is a plausibility anchor, not the same quantity: it is the whole
  tyre's rolling resistance on a smooth steel drum (mostly the hysteresis of carcass,
  sidewalls and tread bulk at the wheel's rotation frequency, a few to tens of Hz), against
  the *ambient* temperature of a tyre that runs warmer than the air, whereas the model's
  Crr is the texture-induced loss of the tread's surface layer at the texture's
  frequencies (V over millimetre wavelengths: kHz), against the *tread* temperature, for
  an illustrative compound. The model's slope is {ws_p[0] / -ISO_KT:.0f} times steeper: with
  this compound the texture part of Crr is far more temperature-sensitive than a whole
  tyre, and matching ISO would take a shift law about {ws_p[0] / -ISO_KT:.0f} times
  flatter at 25 degC (if Crr keeps following a_T). A measured master curve of a tread
  compound (`Rubber.from_table`, `Rubber.from_master_curve`) is what would turn the slope
  into a prediction.

## Crr against temperature: patch (mu_loc = {MU:g})

{crr_table(rows, T, "patch")}

## Crr against temperature: rolling (mu_loc = {MU:g})

{crr_table(rows, T, "rolling")}

## d ln Crr / dT at 25 degC [1/K], and where Crr peaks

Central differences over the grid (20 and 30 degC), at mu_loc = {MU:g} unless said;
sorted by the WS cone's patch slope. ISO 28580 (C1 tyres): -{ISO_KT:g}. The compound's
d ln a_T / dT at 25 degC: {wlf25:.4f}. "-": Crr <= 0 next to 25 degC.

{slopes}

## Figures

![Crr against temperature, WS cone](figures/crr_temperature_ws_cone.png)
![Crr against temperature, car tire](figures/crr_temperature_car.png)
![d ln Crr / dT against temperature, patch](figures/slope_temperature.png)
![d ln Crr / dT at 25 degC per surface](figures/sensitivity_25C.png)

{_study.provenance(config_path, started)}
"""


def main(argv=None):
    started = time.time()
    quick, out, figs, work = _study.quick_or_full(__doc__.splitlines()[0], HERE,
                                                  "README.md, results.csv", argv)
    config_path = sweep_config(quick, work)
    ds = rrm_fast.sweep.run(str(config_path), fresh=True, output=str(work / "temperature.nc"))
    T = ds["temperature"].values
    rows = curves(ds)
    write_csv(rows, T, out / "results.csv")
    for tire in TIRES.values():
        figure_curves(rows, T, tire, figs / f"crr_temperature_{FIGURE_NAMES[tire]}")
    figure_slopes(rows, T, figs / "slope_temperature")
    figure_sensitivity(rows, T, figs / "sensitivity_25C")
    plt.close("all")
    (out / "README.md").write_text(render(ds, rows, T, quick, config_path, started))
    print(f"wrote {out / 'README.md'} in {time.time() - started:.0f} s")
    return out / "README.md"


if __name__ == "__main__":
    main()
