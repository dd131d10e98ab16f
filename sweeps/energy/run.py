"""Is Eq. 4 energy-consistent? Eq. 4's Crr against the dissipated energy, with error bars.

MODEL.md "Energy audit and error bars" gives every simulation two resistances: Eq. 4's
force ratio ``crr`` and the energy the tread dissipates per distance rolled,
``crr_dissipation``, with ``crr_sem``, the standard error of the mean Crr. This study
runs config.yaml through rrm_fast.sweep (the default grid's profiles x K x C x both
kinematics x both geometries x mu_loc under the WS cone) and adds direct
rrm_fast.simulate calls for what a grid cannot show: a flat road, the car preset, the
profile resolution dx, the profile length, the window's edge and the calibration of
crr_sem on independent random roads. It writes results.md and figures/ next to itself.
Run from the repository root:

    python sweeps/energy/run.py                              # the study (about 1 min)
    python sweeps/energy/run.py --quick --outdir /tmp/energy  # a smoke run, elsewhere

Scratch output (the sweep's NetCDF) goes to ``work/`` under the output folder, which git
ignores.
"""

import math
import sys
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import yaml
from scipy import stats
from scipy.ndimage import gaussian_filter1d

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import _study  # noqa: E402

import rrm_fast  # noqa: E402
import rrm_fast.sweep  # noqa: E402
from rrm_fast import analysis, plot  # noqa: E402
from rrm_fast.profiles import load_profile, surrogate, synthetic_profile  # noqa: E402

READINGS = (("patch", "deformed"), ("patch", "circle"), ("rolling", "deformed"),
            ("rolling", "circle"))
PRESET = {"K": 3.0e8, "C": 1.0e4, "mu_loc": 1.0e-3}  # the WS cone's rubber
DEFAULT_C = (0.0, 2.5e4, 5.0e4, 7.5e4, 1.0e5)  # the C axis of configs/grid.yaml
SURROGATES = ("Tile", "E1", "E2", "A", "M2", "F", "M1")
CAPTIF = sorted((_study.REPO / "rrm_fast" / "data" / "captif").glob("station_*.dat"))
DX = 5.0e-5
WS = rrm_fast.WS_CONE.kwargs()
CAR = rrm_fast.CAR.kwargs()
TOLERANCE = 0.05  # the relative tolerance of "energy-consistent", besides 2 crr_sem

# How much each part computes. "quick" is a smoke test of the script (tests/), not a study.
SIZES = {
    "full": dict(flat=(8000, 20000), car_length=1.0, car_profiles=SURROGATES,
                 car_C=(1.0e3, 1.0e4), segment=0.3, bias_C=(0.0, 2.5e4, 5.0e4, 1.0e5),
                 roads=20, road_length=1.0, lengths=(0.25, 0.5, 1.0, 2.0),
                 prefixes=(0.3, 0.6, 1.2, 1.8), windows=(None, 0.02, 0.03, 0.04, 0.05),
                 fine_dx=6.25e-6, decimate=(32, 16, 8, 4, 2, 1), resolution_C=(2.5e3, 1.0e4),
                 rough_dx=(2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5),
                 captif_dx=(2e-4, 1e-4, 5e-5, 4e-5), sem_lengths=(0.4, 1.0, 2.0, 4.0), sets=3),
    "quick": dict(flat=(4000, 8000), car_length=0.5, car_profiles=("F",), car_C=(1.0e4,),
                  segment=0.3, bias_C=(0.0, 1.0e5), roads=4, road_length=0.3,
                  lengths=(0.3,), prefixes=(0.3,), windows=(None, 0.03), fine_dx=2.5e-5,
                  decimate=(4, 1), resolution_C=(1.0e4,), rough_dx=(1e-4, 5e-5),
                  captif_dx=(1e-4,), sem_lengths=(0.4,), sets=1),
}


# ---------------------------------------------------------------- small helpers

def roll(z, dx, base, **changes):
    """rrm_fast.simulate with ``base`` (a preset's keyword arguments) and ``changes``."""
    return rrm_fast.simulate(z, dx, **{**base, **changes})


def first(ds, name):
    """The first mu_loc value of a per-mu output, or a scalar output, as a float."""
    return float(np.atleast_1d(ds[name].values)[0])


def gaussian_road(rng, n, dx, rms, corr):
    """A stationary Gaussian road: white noise through a Gaussian filter [m].

    Its autocorrelation has the shape of ``tests/test_energy.py``'s ``smooth_road``
    (kernel exp(-x^2 / (2 (corr/2)^2))). The heights are scaled by the filter's exact
    gain, not renormalised per profile: every road is an independent draw of one
    process, which the calibration of crr_sem needs (surrogates renormalise, so their
    spread would be too small).
    """
    sigma = corr / (2.0 * dx)  # [samples]
    pad = int(4 * sigma) + 1
    impulse = np.zeros(2 * pad + 1)
    impulse[pad] = 1.0
    gain = math.sqrt(float(np.sum(gaussian_filter1d(impulse, sigma) ** 2)))
    white = rng.standard_normal(n + 2 * pad)
    return gaussian_filter1d(white, sigma)[pad:-pad] * (rms / gain)


def boundary_term(ds, load, dx):
    """What the finite averaging span adds to Eq. 4 over the dissipation [1].

    Over the averaging steps the road's work equals the dissipation plus the change of
    the stored elastic energy minus the load's work on the tire's heave; the last two
    telescope to (E_end - E_start - W (delta_end - delta_start)) / (n_avg W dx), which
    vanishes as 1/length but is not zero on a finite profile. Needs the time series.
    """
    n0 = int(ds.attrs["n_warm"])
    e = ds["energy_t"].values
    d = ds["delta_t"].values
    return ((e[-1] - e[n0 - 1]) - load * (d[-1] - d[n0 - 1])) / (
        int(ds.attrs["n_avg"]) * load * dx)


def mean_se(values):
    """Mean and standard error of the mean of independent values."""
    v = np.asarray(values, dtype=float)
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(v.size))


def pm(mean, se, fmt=".2e"):
    """``mean +- se`` as text."""
    return f"{mean:{fmt}} ± {se:.1e}"


def rms(values):
    return float(np.sqrt(np.mean(np.square(values))))


def captif_profiles(dx=DX):
    return {p.stem: load_profile(p, spike_alpha=6, dx=dx) for p in CAPTIF}


# ---------------------------------------------------------------- (a) the grid

def preset_cell(ds, kin, geo, profile=None, **sel):
    cell = {"kinematics": kin, "geometry": geo, **PRESET, **sel}
    out = analysis.select_cell(ds, cell)
    return out.sel(profile=profile) if profile is not None else out


def grid_audit(ds):
    """Per profile, at the preset: crr / crr_dissipation and the gap in crr_sem."""
    rows = []
    for p in ds["profile"].values:
        row = [str(p)]
        for kin, geo in READINGS:
            c = preset_cell(ds, kin, geo, p)
            crr, diss, sem = (float(c[v]) for v in ("crr", "crr_dissipation", "crr_sem"))
            row += [crr / diss, (crr - diss) / sem]
        c = preset_cell(ds, "rolling", "circle", p)
        row.append((float(c["crr"]) + float(c["crr_moment"])) / float(c["crr_dissipation"]))
        rows.append(row)
    return rows


def grid_summary(ds):
    """Per reading and profile family, over every cell with C > 0."""
    sets = np.array(analysis.surface_labels(ds))
    rows = []
    for kin, geo in READINGS:
        for family, mask in (("surrogates", sets != "captif"), ("chipseal", sets == "captif")):
            if not mask.any():
                continue
            c = ds.isel(profile=np.flatnonzero(mask)).sel(kinematics=kin, geometry=geo)
            c = c.sel(C=c["C"].values[c["C"].values > 0])
            crr, diss, sem = (c[v].values.ravel() for v in ("crr", "crr_dissipation",
                                                            "crr_sem"))
            moment = c["crr_moment"].broadcast_like(c["crr"]).transpose(
                *c["crr"].dims).values.ravel()
            gap = crr - diss
            ratio = crr / diss
            total = (crr + moment) / diss
            rows.append([f"{kin} + {geo}", family, crr.size, float(np.median(ratio)),
                         f"{np.quantile(ratio, 0.05):.3g} .. {np.quantile(ratio, 0.95):.3g}",
                         float(np.mean(np.abs(gap) <= 2 * sem)),
                         float(np.mean(np.abs(gap) <= TOLERANCE * np.abs(diss))),
                         float(np.median(total)) if geo == "circle" else None])
    return rows


def flat_audit(size):
    """The four readings on a flat road, WS cone and car."""
    rows = []
    for name, base, n in (("WS cone", WS, size["flat"][0]), ("car", CAR, size["flat"][1])):
        for kin, geo in READINGS:
            r = roll(np.zeros(n), DX, base, mu_loc=PRESET["mu_loc"], kinematics=kin,
                     geometry=geo)
            crr, diss, mom = first(r, "crr"), first(r, "crr_dissipation"), first(r, "crr_moment")
            rows.append([name, f"{kin} + {geo}", crr, mom, diss, (crr + mom) / diss])
    return rows


def car_audit(size):
    """The car preset on the surrogates (longer) and the chipseal scans."""
    profiles = {n: surrogate(n, length=size["car_length"], dx=DX, seed=1)
                for n in size["car_profiles"]}
    profiles.update(captif_profiles())
    rows, ratios = [], {}
    for name, prof in profiles.items():
        family = "chipseal" if name.startswith("station") else "surrogates"
        for C in size["car_C"]:
            row = [name, f"{C:g}"]
            for kin, geo in READINGS:
                r = roll(prof.z, prof.dx, CAR, C=C, mu_loc=0.0, kinematics=kin, geometry=geo)
                crr, diss, sem = (first(r, v) for v in ("crr", "crr_dissipation", "crr_sem"))
                total = crr + first(r, "crr_moment") if kin == "rolling" and geo == "circle" \
                    else crr
                row.append(f"{total / diss:.3f} ({(total - diss) / sem:+.1f})")
                ratios.setdefault((f"{kin} + {geo}", family, C), []).append(total / diss)
            rows.append(row)
    medians = {k: float(np.median(v)) for k, v in ratios.items()}
    return rows, medians


# ---------------------------------------------------------------- (b) rolling below zero

def default_C(ds):
    """The default grid's C values that the sweep holds (all of them but in --quick)."""
    return [C for C in DEFAULT_C if C in ds["C"].values]


def default_grid_negatives(ds):
    """Rolling + deformed on the default grid's cells: how many below zero, by C."""
    sub = ds.sel(kinematics="rolling", geometry="deformed", C=default_C(ds))
    crr, mu = sub["crr"], sub["mu_loc"]
    n_neg, n_all = int((crr < 0).sum()), int(crr.size)
    excess = crr - mu
    paired = (crr - crr.sel(C=0.0)).mean(("K", "mu_loc"))  # per profile: K, mu alike
    rows = []
    for C in default_C(ds):
        e = excess.sel(C=C)
        neg = int((crr.sel(C=C) < 0).sum())
        within = float((np.abs(e) <= 2 * sub["crr_sem"].sel(C=C)).mean())
        m, se = mean_se(paired.sel(C=C).values) if C > 0 else (0.0, 0.0)
        rows.append([f"{C:g}", f"{neg} / {e.size}", float(e.median()),
                     float(sub["crr_sem"].sel(C=C).median()), within, pm(m, se)])
    return n_neg, n_all, rows


def station_against_C(ds, station="station_10"):
    c = ds.sel(profile=station, kinematics="rolling", geometry="deformed", K=PRESET["K"],
               mu_loc=PRESET["mu_loc"], C=default_C(ds))
    crr0 = float(c["crr"].sel(C=0.0))
    return [[f"{C:g}", float(c["crr"].sel(C=C)), float(c["crr"].sel(C=C)) - PRESET["mu_loc"],
             float(c["crr_sem"].sel(C=C)), float(c["crr"].sel(C=C)) - crr0,
             float(c["crr_dissipation"].sel(C=C))] for C in default_C(ds)]


def bias_table(profiles, size, base=WS):
    """Mean of crr - mu (noise + bias) and of crr(C) - crr(0) (the bias) over profiles."""
    mu = PRESET["mu_loc"]
    crr, sems = {}, {}
    for C in size["bias_C"]:
        runs = [roll(z, DX, base, C=C, mu_loc=mu, kinematics="rolling") for z in profiles]
        crr[C] = np.array([first(r, "crr") for r in runs])
        sems[C] = [first(r, "crr_sem") for r in runs]
    rows, data = [], {}
    for C, v in crr.items():
        m, se = mean_se(v - mu)
        d = v - crr[0.0]
        dm, dse = mean_se(d) if C > 0 else (0.0, 0.0)
        rows.append([f"{C:g}", pm(m, se), float(np.std(v, ddof=1)), rms(sems[C]),
                     pm(dm, dse), f"{int((d < 0).sum())} / {d.size}" if C > 0 else "-"])
        data[C] = (m, se, dm, dse)
    return rows, data


def chipseal_segments(size):
    """The three CAPTIF scans cut into independent pieces of ``segment`` metres."""
    n = int(round(size["segment"] / DX))
    return [p.z[i * n:(i + 1) * n] for p in captif_profiles().values()
            for i in range(p.z.size // n)]


def rough_roads(size, length=None, seed=11):
    rng = np.random.default_rng(seed)
    n = int(round((length or size["road_length"]) / DX))
    return [gaussian_road(rng, n, DX, 1.0e-3, 3.0e-3) for _ in range(size["roads"])]


def length_table(size):
    """Rolling crr - mu against profile length: Gaussian roads and station_10 prefixes."""
    mu = PRESET["mu_loc"]
    roads = rough_roads(size, max(size["lengths"]), seed=12)
    rows = []
    for L in size["lengths"]:
        n = int(round(L / DX))
        out = [L]
        for C in (0.0, 1.0e5):
            v = np.array([first(roll(z[:n], DX, WS, C=C, mu_loc=mu, kinematics="rolling"),
                                "crr") for z in roads]) - mu
            out += [pm(*mean_se(v)), float(np.std(v, ddof=1))]
        rows.append(out)
    st = captif_profiles()["station_10"]
    prefix_rows = []
    for L in size["prefixes"]:
        n = min(int(round(L / DX)), st.z.size)
        v = [first(roll(st.z[:n], DX, WS, C=C, mu_loc=mu, kinematics="rolling"), "crr") - mu
             for C in (0.0, 1.0e5)]
        prefix_rows.append([n * DX, v[0], v[1], v[1] - v[0]])
    return rows, prefix_rows


def window_table(size):
    """rolling + circle with windows wider than the static contact: entry at the edge.

    On the Gaussian roads also at a high C, with the shift crr(C) - crr(0) of each road
    (mean +- se): whether the negative bias of part (b) survives without entry shocks.
    """
    rng = np.random.default_rng(13)
    n = int(round(size["road_length"] / DX))
    roads = {"Gaussian roads (mean)": [gaussian_road(rng, n, DX, 3.0e-4, 3.0e-3)
                                       for _ in range(size["roads"])],
             "station_10": [captif_profiles()["station_10"].z]}
    rows = []
    for name, zs in roads.items():
        for Lc in size["windows"]:
            def runs(C):
                return [roll(z, DX, WS, C=C, mu_loc=0.0, kinematics="rolling",
                             geometry="circle", contact_length=Lc) for z in zs]
            base = np.array([first(r, "crr") for r in runs(0.0)]) if len(zs) > 1 else None
            for C in (PRESET["C"], 1.0e5) if len(zs) > 1 else (PRESET["C"],):
                rs = runs(C)
                crr, mom, diss, sem, contact = (np.mean([first(r, v) for r in rs]) for v in (
                    "crr", "crr_moment", "crr_dissipation", "crr_sem", "contact_fraction"))
                shift = (pm(*mean_se([first(r, "crr") for r in rs] - base))
                         if base is not None else "-")
                width = 2 * int(rs[0].attrs["half_slots"]) * DX
                rows.append([name, f"{width * 1e3:.1f}" + (" (static)" if Lc is None else ""),
                             f"{C:g}", contact, crr, mom, diss, (crr + mom) / diss, sem, shift])
    return rows


# ---------------------------------------------------------------- (c) resolution

def resolution_tables(size):
    """Patch Eq. 4 against the dissipation as dx shrinks, on smooth and rough profiles."""
    fine = surrogate("E2", length=0.4, dx=size["fine_dx"], seed=1)
    smooth = []
    for C in size["resolution_C"]:
        for m in size["decimate"]:
            # one band-limited surface (shortest wavelength 1 mm) sampled more coarsely
            z, dx = fine.z[::m], fine.dx * m
            r = roll(z, dx, WS, C=C, mu_loc=0.0, timeseries=True)
            crr, diss, sem = (first(r, v) for v in ("crr", "crr_dissipation", "crr_sem"))
            b = boundary_term(r, WS["load"], dx)
            smooth.append([f"{C:g}", dx * 1e6, C * WS["speed"] / (PRESET["K"] * dx), crr,
                           diss, crr / diss - 1, (crr - b) / diss - 1, sem / diss])
    rough = []
    for dx in size["rough_dx"]:
        # white at the sample scale: the texture reaches down to two samples at every dx
        p = synthetic_profile(0.4, dx, mpd=0.53e-3, band=(2 * dx, 30e-3), seed=1)
        r = roll(p.z, dx, WS, mu_loc=0.0, timeseries=True)
        b = boundary_term(r, WS["load"], dx)
        rough.append(["synthetic, band 2 dx .. 30 mm", dx * 1e6,
                      first(r, "crr") / first(r, "crr_dissipation"),
                      (first(r, "crr") - b) / first(r, "crr_dissipation")])
    for dx in size["captif_dx"]:
        p = load_profile(CAPTIF[-1], spike_alpha=6, dx=dx)
        r = roll(p.z, dx, WS, mu_loc=0.0, timeseries=True)
        b = boundary_term(r, WS["load"], dx)
        rough.append([f"CAPTIF {CAPTIF[-1].stem}", dx * 1e6,
                      first(r, "crr") / first(r, "crr_dissipation"),
                      (first(r, "crr") - b) / first(r, "crr_dissipation")])
    return smooth, rough


# ---------------------------------------------------------------- (e) crr_sem

def sem_calibration(size):
    """Spread of mean Crr over independent roads of one spectrum against crr_sem.

    ``sets`` sets of ``roads`` roads each (independent seeds): the ratio of one set of
    20 scatters by about +-25 %, so each set is shown and all of them pooled.
    """
    rows = []
    for L in size["sem_lengths"]:
        n = int(round(L / DX))
        sets = [[gaussian_road(rng, n, DX, 2.0e-4, 1.0e-3) for _ in range(size["roads"])]
                for rng in (np.random.default_rng(2026 + i) for i in range(size["sets"]))]
        for kin in ("patch", "rolling"):
            means, sems, rho = [], [], []
            for roads in sets:
                runs = [roll(z, DX, WS, mu_loc=PRESET["mu_loc"], kinematics=kin,
                             timeseries=True) for z in roads]
                means.append([first(r, "crr") for r in runs])
                sems.append([first(r, "crr_sem") for r in runs])
                rho += [lag1_block_correlation(r) for r in runs]
            per_set = [float(np.std(m, ddof=1)) / rms(e) for m, e in zip(means, sems)]
            means, sems = np.ravel(means), np.ravel(sems)
            k = means.size - 1
            ratio = float(np.std(means, ddof=1)) / rms(sems)
            # 95 % interval of a standard deviation from k + 1 normal draws
            lo, hi = (ratio * math.sqrt(stats.chi2.ppf(q, k) / k) for q in (0.025, 0.975))
            r1 = float(np.mean(rho))
            rows.append([L, kin, ", ".join(f"{v:.2f}" for v in per_set), means.size,
                         float(np.mean(means)), float(np.std(means, ddof=1)), rms(sems),
                         ratio, f"{lo:.2f} .. {hi:.2f}", r1, math.sqrt(max(1 + 2 * r1, 0.0))])
    return rows


def lag1_block_correlation(r, dx=DX):
    """Lag-1 correlation of the block means behind crr_sem (blocks of sem_block steps of
    X_n = Crr_n + (delta_n - delta_(n-1)) / dx, MODEL.md)."""
    b, n0 = int(r.attrs["sem_block"]), int(r.attrs["n_warm"])
    x = r["crr_t"].values[n0:, 0] + np.diff(r["delta_t"].values[n0 - 1:]) / dx
    blocks = x[: x.size // b * b].reshape(-1, b).mean(axis=1)
    dev = blocks - blocks.mean()
    return float(np.sum(dev[1:] * dev[:-1]) / np.sum(dev * dev))


# ---------------------------------------------------------------- (d) parameters

def parameter_table():
    """Relaxation length C V / K against the contact length, and the C that tan(delta)
    of a tread compound implies at macrotexture wavelengths (assumptions stated).

    Returns the table's rows and, per preset, the relaxation lengths of that C range [m].
    """
    rows, relax_range = [], {}
    for name, base in (("WS cone", WS), ("car", CAR)):
        r = roll(np.zeros(8000 if name == "WS cone" else 20000), DX, base, mu_loc=0.0)
        contact = 2 * int(r.attrs["half_slots"]) * DX
        relax = base["C"] * base["speed"] / base["K"]
        # Kelvin-Voigt: tan(delta) = omega C / K at omega = 2 pi V / wavelength
        c_lo = 0.1 * base["K"] * 2e-3 / (2 * math.pi * base["speed"])
        c_hi = 0.3 * base["K"] * 20e-3 / (2 * math.pi * base["speed"])
        relax_range[name] = [c * base["speed"] / base["K"] for c in (c_lo, c_hi)]
        rows.append([name, base["K"], base["C"], base["speed"], contact * 1e3, relax * 1e3,
                     relax / contact, f"{c_lo:.2g} .. {c_hi:.2g}",
                     " .. ".join(f"{v * 1e3:.2g}" for v in relax_range[name])])
    return rows, relax_range


def weighted_fit_check(ds):
    """The Crr-on-MPD fit at the preset, unweighted and weighted by 1/crr_sem^2."""
    rows = []
    for kin in ("patch", "rolling"):
        one = preset_cell(ds, kin, "deformed")
        plain = analysis.texture_regression(one)
        weighted = analysis.texture_regression(one, weights="sem")
        rows.append([kin, pm(float(plain.slope) * 1e-3, float(plain.slope_se) * 1e-3, ".3g"),
                     float(plain.r2),
                     pm(float(weighted.slope) * 1e-3, float(weighted.slope_se) * 1e-3, ".3g"),
                     float(weighted.r2), float(weighted.chi2_red)])
    return rows


# ---------------------------------------------------------------- figures

def figure_ratio(ds, path):
    """crr / crr_dissipation against crr_dissipation for every cell with C > 0."""
    sets = np.array(analysis.surface_labels(ds))
    fig, axes = plt.subplots(2, 2, figsize=(9.5, 7.0), sharex=True)
    for ax, (kin, geo) in zip(axes.ravel(), READINGS):
        for family, mask, color in (("surrogates", sets != "captif", "C0"),
                                    ("chipseal", sets == "captif", "C3")):
            c = ds.isel(profile=np.flatnonzero(mask)).sel(kinematics=kin, geometry=geo)
            c = c.sel(C=c["C"].values[c["C"].values > 0])
            diss = c["crr_dissipation"].values.ravel()
            ax.errorbar(diss, c["crr"].values.ravel() / diss,
                        yerr=c["crr_sem"].values.ravel() / diss, fmt="o", ms=3, lw=0.6,
                        capsize=1.5, color=color, alpha=0.6, label=family)
        ax.axhline(1.0, color="0.3", lw=1, ls="--")
        ax.set_xscale("log")
        ax.set_title(f"{kin} + {geo}", fontsize=10)
        ax.set_ylabel("crr / crr_dissipation")
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("crr_dissipation")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Eq. 4 against the dissipated energy (error bars: crr_sem), C > 0",
                 fontsize=10)
    fig.tight_layout()
    plot.save(fig, path)


def figure_bias(data, sem_of_one, path):
    """Rolling: crr(C) - crr(0) over independent profiles, against the error bar."""
    fig, ax = plt.subplots(figsize=(6.2, 4.2))
    lowest = 0.0
    for (label, d), color in zip(data.items(), ("C3", "C0")):
        Cs = sorted(d)
        low = [d[C][2] - 2 * d[C][3] for C in Cs]
        lowest = min(lowest, *low)
        ax.errorbar(Cs, [d[C][2] for C in Cs], yerr=[2 * d[C][3] for C in Cs], fmt="o-",
                    color=color, capsize=3,
                    label=f"{label}: mean ± 2 se (crr_sem of one: {sem_of_one[label]:.2g})")
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.set_ylim(1.3 * lowest, -0.3 * lowest)  # the error bar of one profile is off scale
    ax.set_xlabel("C [N s m$^{-3}$]")
    ax.set_ylabel("crr(C) - crr(C = 0), rolling + deformed")
    ax.set_title("Rolling below zero: a bias growing with C (WS cone, K = 3e8)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    plot.save(fig, path)


def figure_resolution(smooth, rough, path):
    fig, ax = plt.subplots(figsize=(6.2, 4.4))
    preset = [r for r in smooth if float(r[0]) == PRESET["C"]] or smooth
    dx = np.array([r[1] for r in preset])
    ax.loglog(dx, [abs(r[5]) for r in preset], "o--", color="C0",
              label="E2 surrogate (smooth): |crr / diss - 1|")
    ax.loglog(dx, [abs(r[6]) for r in preset], "o-", color="C0",
              label="E2, finite-span term removed")
    for name in dict.fromkeys(r[0] for r in rough):
        rr = [r for r in rough if r[0] == name]
        ax.loglog([r[1] for r in rr], [abs(r[3] - 1) for r in rr], "s-",
                  label=f"{name}, finite-span term removed")
    ax.set_xlabel("dx [µm]")
    ax.set_ylabel("relative gap of Eq. 4 to the dissipation (patch)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    plot.save(fig, path)


# ---------------------------------------------------------------- the study

def sweep_config(quick, work):
    """The sweep's config file: config.yaml, or its quick subset written to ``work``."""
    config_path = HERE / "config.yaml"
    if not quick:
        return config_path
    cfg = yaml.safe_load(config_path.read_text())
    cfg["profiles"] = [{"surrogate": "E1", "length": 0.2, "dx": DX, "seed": 1},
                       {"surrogate": "F", "length": 0.2, "dx": DX, "seed": 1},
                       {"name": "station_10", "set": "captif", "file": str(CAPTIF[-1]),
                        "dx": DX, "spike_alpha": 6}]
    cfg["sweep"].update(K=[PRESET["K"]], C=[0.0, 1.0e4, 1.0e5])
    cfg["output"] = str(work / "energy.nc")
    cfg["execution"] = {"scheduler": "synchronous"}
    path = work / "quick.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def main(argv=None):
    started = time.time()
    quick, out, figs, work = _study.quick_or_full(__doc__.splitlines()[0], HERE,
                                                  "results.md", argv)
    size = SIZES["quick" if quick else "full"]
    config_path = sweep_config(quick, work)
    ds = rrm_fast.sweep.run(str(config_path), fresh=True,
                            output=None if quick else str(work / "energy.nc"))

    # (a) which readings are energy-consistent
    flat = flat_audit(size)
    audit = grid_audit(ds)
    summary = grid_summary(ds)
    car, car_medians = car_audit(size)
    # (b) rolling below zero
    n_neg, n_all, neg_rows = default_grid_negatives(ds)
    st10 = station_against_C(ds)
    segments = chipseal_segments(size)
    seg_rows, seg_data = bias_table(segments, size)
    roads = rough_roads(size)
    road_rows, road_data = bias_table(roads, size)
    len_rows, prefix_rows = length_table(size)
    win_rows = window_table(size)
    # (c) resolution
    smooth, rough = resolution_tables(size)
    # (e) crr_sem
    cal_rows = sem_calibration(size)
    # (d) parameters
    par_rows, relax_range = parameter_table()
    fit_rows = weighted_fit_check(ds)

    figure_ratio(ds, figs / "crr_vs_dissipation")
    figure_bias({"chipseal segments": seg_data, "Gaussian roads": road_data},
                {"chipseal segments": seg_rows[-1][3], "Gaussian roads": road_rows[-1][3]},
                figs / "rolling_bias")
    figure_resolution(smooth, rough, figs / "resolution")
    plot.crr_parameters(ds, {"kinematics": "rolling", "geometry": "deformed",
                             "K": PRESET["K"], "mu_loc": PRESET["mu_loc"]},
                        parameters=["C"], path=figs / "rolling_crr_C")
    plot.crr_mpd(ds, {"kinematics": "patch", "geometry": "deformed", **PRESET},
                 path=figs / "crr_mpd_patch")
    plt.close("all")

    text = render(ds, size, quick, dict(
        flat=flat, audit=audit, summary=summary, car=car, car_medians=car_medians,
        n_neg=n_neg, n_all=n_all,
        neg=neg_rows, st10=st10, seg=seg_rows, seg_data=seg_data, n_seg=len(segments),
        road=road_rows, road_data=road_data, length=len_rows, prefix=prefix_rows,
        window=win_rows, smooth=smooth, rough=rough, cal=cal_rows, par=par_rows,
        relax_range=relax_range, fit=fit_rows), config_path, started)
    (out / "results.md").write_text(text)
    print(f"wrote {out / 'results.md'} in {time.time() - started:.0f} s")
    return out / "results.md"


def render(ds, size, quick, r, config_path, started):
    """results.md: the tables, and conclusions whose numbers come from ``r``."""
    T = _study.table
    mu = PRESET["mu_loc"]
    readings = [f"{k} + {g}" for k, g in READINGS]
    audit_header = ["profile"] + [f"{x} {y}" for x in readings for y in ("crr/diss",
                                                                         "gap/sem")]
    audit_header.append("rolling + circle (crr+moment)/diss")
    fmt_audit = {i: ".3f" if i % 2 else "+.2f" for i in range(1, 9)}
    fmt_audit[9] = ".3f"
    summ = {(row[0], row[1]): row for row in r["summary"]}

    def share(reading, family, col):
        row = summ.get((reading, family))
        return f"{row[col]:.0%}" if row else "-"

    def median(reading, family, col=3):
        row = summ.get((reading, family))
        return f"{row[col]:.3f}" if row and row[col] is not None else "-"

    st_last = r["st10"][-1]
    flat_rd = next(row[4] for row in r["flat"] if row[0] == "WS cone"
                   and row[1] == "rolling + deformed")
    seg0 = r["seg_data"][0.0]
    seg_last, road_last = r["seg_data"][max(r["seg_data"])], r["road_data"][max(r["road_data"])]
    preset_smooth = [row for row in r["smooth"] if float(row[0]) == PRESET["C"]]
    at50 = [row for row in preset_smooth if abs(row[1] - 50.0) < 1e-6]
    finest = preset_smooth[-1]
    patch_cal = [row for row in r["cal"] if row[1] == "patch"]
    rolling_cal = [row for row in r["cal"] if row[1] == "rolling"]
    wide = [row for row in r["window"] if row[0].startswith("Gaussian")
            and float(row[2]) == PRESET["C"]]
    wide_high = [row for row in r["window"] if row[0].startswith("Gaussian")
                 and float(row[2]) != PRESET["C"]]
    st_windows = [row for row in r["window"] if row[0] == "station_10"]
    car = r["car_medians"]
    car_C = max(C for _, _, C in car)

    def car_median(reading, family):
        return f"{car.get((reading, family, car_C), float('nan')):.3f}"

    seg_C = sorted(C for C in r["seg_data"] if C > 0)
    # how fast the bias grows: the local exponent between the two largest C
    growth = {name: (math.log(d[seg_C[-1]][2] / d[seg_C[-2]][2])
                     / math.log(seg_C[-1] / seg_C[-2]) if len(seg_C) > 1 else float("nan"))
              for name, d in (("chipseal", r["seg_data"]), ("Gaussian", r["road_data"]))}
    quick_note = ("\n> **Quick mode** (`--quick`): a smoke test of the script on small "
                  "profiles and grids; the numbers below are not the study's.\n"
                  if quick else "")
    return f"""# Is Eq. 4 energy-consistent? Crr against the dissipated energy

Generated by `sweeps/energy/run.py`; every number comes from the run described at the
end. MODEL.md "Energy audit and error bars" gives each simulation two resistances: Eq. 4's
force ratio `crr` and the energy the tread's dampers dissipate per distance rolled over W,
`crr_dissipation` (both include the friction work of mu_loc), with `crr_sem`, the
batch-means standard error of the mean Crr. A reading is called **energy-consistent**
here when the two agree within 2 crr_sem *and* within {TOLERANCE:.0%} relative. The sweep:
{ds.sizes['profile']} profiles (the default grid's: seven surrogates, 0.2 m, and three
CAPTIF chipseal scans, 1.8 m, all at dx = {DX * 1e3:g} mm) x {ds.sizes['K']} K x
{ds.sizes['C']} C x 2 kinematics x 2 geometries x {ds.sizes['mu_loc']} mu_loc under the
WS cone ({int(ds['crr'].size)} values, {int((ds['status'] == 1).sum())} wedge-locked,
{int((ds['status'] == 2).sum())} failed).
{quick_note}
## Answer

- **(a) Energy-consistent: `patch` on profiles that are smooth at the sample scale.** On a
  flat road every reading but `rolling` gives crr_dissipation = mu_loc; `rolling + circle`
  is consistent there only when the body's moment is added (crr + crr_moment =
  crr_dissipation). On the surrogates, `patch` agrees within 2 crr_sem in
  {share('patch + deformed', 'surrogates', 5)} (deformed) and
  {share('patch + circle', 'surrogates', 5)} (circle) of the cells with C > 0, median
  crr/diss {median('patch + deformed', 'surrogates')} and
  {median('patch + circle', 'surrogates')}. On the chipseal it under-reads the
  dissipation: median crr/diss {median('patch + deformed', 'chipseal')}, within
  {TOLERANCE:.0%} in {share('patch + deformed', 'chipseal', 6)} of the cells: the scans are
  rough at the sample scale (part c). `rolling` is consistent nowhere on rough roads:
  median crr/diss {median('rolling + deformed', 'surrogates')} (surrogates) and
  {median('rolling + deformed', 'chipseal')} (chipseal) with the deformed tire, whose
  elements enter the window uncompressed and are compressed within one step
  (crr_dissipation {flat_rd:.3f} on a flat road at mu_loc {mu:g}, {r['st10'][1][5]:.2f} on
  station_10 at C = {r['st10'][1][0]}, where crr is {r['st10'][1][1]:.4f}); with the
  circle the same happens wherever an asperity rises above the tire's edge, unless the
  window is widened (below). The car preset (C = {car_C:g}) agrees: `patch` median
  crr/diss {car_median('patch + deformed', 'surrogates')} on the surrogates and
  {car_median('patch + deformed', 'chipseal')} on the chipseal; `rolling + deformed`
  {car_median('rolling + deformed', 'surrogates')}; `rolling + circle`, whose 0.12 m
  window holds the car's footprint, gives crr + crr_moment =
  {car_median('rolling + circle', 'surrogates')} of the dissipation on the surrogates but
  {car_median('rolling + circle', 'chipseal')} on the chipseal.
- **(b) The negative `rolling` values are a bias of Eq. 2 under that reading, growing with
  C, on top of noise.** Of the default grid's {r['n_all']} rolling values {r['n_neg']} are
  below zero. At C = 0 (no memory) the mean of crr - mu over the independent chipseal
  pieces is {pm(seg0[0], seg0[1])}, noise about zero; as C rises Crr falls on (nearly)
  every piece together: over
  {r['n_seg']} independent 0.3 m chipseal pieces crr(1e5) - crr(0) =
  {pm(seg_last[2], seg_last[3])}, on {size['roads']} independent Gaussian roads
  (time-reversible, so not a feature of chipseal's shape) {pm(road_last[2], road_last[3])},
  growing about as C^{growth['chipseal']:.1f} (chipseal) and C^{growth['Gaussian']:.1f}
  (Gaussian) between the two largest C. It is not the entry at the window's edge: with a
  window wide enough that no element enters compressed, the shift at C = 1e5 is still
  {wide_high[-1][9] if wide_high else '-'} on the Gaussian roads of the window table
  (smaller roads, smaller shift). It comes from the slope term of Eq. 2 under this
  reading (mu only adds mu): with damper memory an element's load over its passage
  correlates with the slope of its own road sample, which it cannot at C = 0.
  On station_10 (K 3e8, mu 1e-3) crr goes from {r['st10'][0][1]:.4f} to {st_last[1]:.4f}
  as C rises to 1e5: the first value is noise, the fall of {st_last[4]:.4f} matches the
  pieces' systematic shift and is {abs(st_last[4]) / st_last[3]:.1f} times its crr_sem
  ({st_last[3]:.4f}): not noise.
  Longer profiles shrink the spread, not the bias (length table).
- **(c) Resolution.** On the smooth E2 surrogate (texture down to 1 mm) `patch`'s Eq. 4
  converges to the dissipation as dx -> 0, at second order: with the finite-span term
  (stored energy and tire heave between the first and last averaged step, O(1/length))
  removed, the gap is {at50[0][6] if at50 else float('nan'):+.2%} at 50 µm and
  {finest[6]:+.2%} at {finest[1]:g} µm, whatever C. Where the texture reaches the sample
  scale the central slope of Eq. 2 sees only part of the work and the gap does not close:
  crr/diss ~ {np.mean([row[3] for row in r['rough'] if row[0].startswith('synthetic')]):.2f}
  for a texture white down to 2 dx at every dx, {r['rough'][-1][3]:.2f} for the chipseal at
  {r['rough'][-1][1]:g} µm.
- **(d) What to use.** `patch` (the default) with either geometry, and dx fine enough that
  the texture is smooth over a few samples (check: crr within 2 crr_sem of
  crr_dissipation; a gap beyond that says dx is too coarse for the texture); on chipseal
  at 0.05 mm read crr_dissipation as the resistance's upper end. Do not use `rolling` for
  texture effects; if you need it, use `circle` with a window wider than the footprint
  (`contact_length` 1.5-3x the static one on roads of 0.3 mm rms) and read
  crr + crr_moment, which then equals crr_dissipation
  ({', '.join(f'{row[7]:.3f}' for row in wide[1:])} of it on the Gaussian roads; on the
  chipseal even a {st_windows[-1][1]} mm window leaves {st_windows[-1][7]:.2f}). Realistic
  parameters are tabled in part (d).
- **(e) crr_sem** is calibrated in both kinematics on independent roads of one spectrum:
  the spread of the means is {min(row[7] for row in r['cal']):.2f} to
  {max(row[7] for row in r['cal']):.2f} of the rms crr_sem (pooled over
  {patch_cal[0][3]} roads per length, 0.4 to 4 m; `patch`
  {', '.join(f'{row[7]:.2f}' for row in patch_cal)}, `rolling`
  {', '.join(f'{row[7]:.2f}' for row in rolling_cal)}, no trend with length; one set of
  {size['roads']} scatters: {'; '.join(row[2] for row in r['cal'])}). It is the batch
  means of Crr_n + (delta_n - delta_(n-1)) / dx plus the tire's heave between the first
  and last averaged step in quadrature (MODEL.md): plain batch means of Crr_n gave
  `rolling` 4x its error, because the load's work on the heave telescopes. What is left
  is anti-correlated in `rolling` (lag-1 {np.mean([row[9] for row in rolling_cal]):+.2f}
  against {np.mean([row[9] for row in patch_cal]):+.2f} in `patch`), where the heave term
  dominates the error.

## (a) Energy consistency

### Flat road (mu_loc = {mu:g})

{T(["preset", "reading", "crr", "crr_moment", "crr_dissipation", "(crr + crr_moment)/diss"],
   r['flat'], {2: ".5f", 3: ".5f", 4: ".5f", 5: ".4f"})}

### Every profile at the preset (K {PRESET['K']:.3g}, C {PRESET['C']:.3g}, mu_loc {mu:g})

crr/diss is crr / crr_dissipation; gap/sem is (crr - crr_dissipation) / crr_sem.

{T(audit_header, r['audit'], fmt_audit)}

### The whole grid, cells with C > 0

{T(["reading", "profiles", "cells", "median crr/diss", "5 %..95 %", "within 2 crr_sem",
    f"within {TOLERANCE:.0%}", "median (crr+moment)/diss"], r['summary'],
   {3: ".3f", 5: ".0%", 6: ".0%", 7: ".3f"})}

### Car preset (R 0.3 m, 4 kN, 22 m/s, contact length 0.12 m), mu_loc = 0

Each cell: crr/diss (gap in crr_sem); for rolling + circle crr + crr_moment is used.
Surrogates {size['car_length']:g} m long.

{T(["profile", "C", *readings], r['car'])}

## (b) Why `rolling` goes below zero

### The default grid (rolling + deformed, every K and mu_loc)

"paired" is crr(C) - crr(C = 0) averaged over K and mu_loc per profile, then mean ± se
over the {ds.sizes['profile']} profiles; "within 2 sem" counts |crr - mu| <= 2 crr_sem.

{T(["C", "below zero", "median crr - mu", "median crr_sem", "within 2 sem", "paired"],
   r['neg'], {2: ".2e", 3: ".2e", 4: ".0%"})}

### station_10, K {PRESET['K']:.3g}, mu_loc {mu:g}

{T(["C", "crr", "crr - mu", "crr_sem", "crr - crr(C=0)", "crr_dissipation"], r['st10'],
   {1: ".5f", 2: ".5f", 3: ".5f", 4: ".5f", 5: ".3f"})}

### Independent profiles: noise against bias (K {PRESET['K']:.3g}, mu_loc {mu:g})

{r['n_seg']} chipseal pieces of {size['segment']:g} m (the three scans cut up):

{T(["C", "mean crr - mu ± se", "spread of crr", "rms crr_sem", "mean crr(C) - crr(0) ± se",
    "pieces below crr(0)"], r['seg'], {2: ".2e", 3: ".2e"})}

{size['roads']} Gaussian roads of {size['road_length']:g} m (rms 1 mm, correlation 3 mm):

{T(["C", "mean crr - mu ± se", "spread of crr", "rms crr_sem", "mean crr(C) - crr(0) ± se",
    "roads below crr(0)"], r['road'], {2: ".2e", 3: ".2e"})}

### Against profile length

The same Gaussian process, {size['roads']} roads cut to each length:

{T(["length [m]", "C=0: mean crr - mu ± se", "C=0: spread", "C=1e5: mean crr - mu ± se",
    "C=1e5: spread"], r['length'], {2: ".2e", 4: ".2e"})}

station_10 cut to its first L metres:

{T(["L [m]", "crr - mu, C=0", "crr - mu, C=1e5", "difference"], r['prefix'],
   {0: ".2f", 1: ".5f", 2: ".5f", 3: ".5f"})}

### The window's edge: rolling + circle with wider windows (mu_loc 0)

{size['roads']} Gaussian roads of {size['road_length']:g} m (rms 0.3 mm, correlation 3 mm;
means over the roads, and the mean ± se of each road's crr(C) - crr(0)) and station_10:

{T(["profile", "window [mm]", "C", "contact fraction", "crr", "crr_moment",
    "crr_dissipation", "(crr+moment)/diss", "crr_sem", "crr(C) - crr(0)"], r['window'],
   {3: ".2f", 4: ".2e", 5: ".5f", 6: ".5f", 7: ".3f", 8: ".2e"})}

With the static window the tire's edge meets asperities: elements enter compressed at
once and their damper work is in no term of Eq. 2. A window that holds the whole
footprint removes that: (crr + crr_moment)/diss = {wide[-1][7]:.3f} on the Gaussian roads
at the widest window, against {wide[0][7]:.3f} with the static one. On the chipseal
(Rq ~ 2.5 mm) the asperities reach the cone's edge even in a
{st_windows[-1][1]} mm window (the cone is 58 mm across), and crr_sem there
({st_windows[-1][8]:.1e}) exceeds the resistance itself.

## (c) Profile resolution (patch + deformed, mu_loc = 0)

One E2 surrogate (texture 1-30 mm) generated at {size['fine_dx'] * 1e6:g} µm and sampled
more coarsely. "corrected" removes the finite-span term (stored energy and tire heave
between the first and the last averaged step, from `energy_t` and `delta_t`), which
vanishes only as the profile gets longer; relax/dx is C V / (K dx).

{T(["C", "dx [µm]", "relax/dx", "crr", "crr_dissipation", "crr/diss - 1", "corrected",
    "crr_sem/diss"], r['smooth'],
   {1: ".4g", 2: ".3g", 3: ".5f", 4: ".5f", 5: "+.4f", 6: "+.4f", 7: ".3f"})}

Rough at the sample scale:

{T(["profile", "dx [µm]", "crr/diss", "corrected"], r['rough'], {1: ".4g", 2: ".3f", 3: ".3f"})}

## (d) What to choose, and realistic parameters

Relaxation length C V / K against the contact length of each preset, and the range of C a
Kelvin-Voigt tread gives for a loss factor tan(delta) = 2 pi V C / (K lambda) of 0.1-0.3
over macrotexture wavelengths lambda = 2-20 mm (assumed values, typical of tread
compounds; K as in the preset):

{T(["preset", "K [N m-3]", "C [N s m-3]", "V [m/s]", "contact [mm]", "C V / K [mm]",
    "C V / K / contact", "C for tan(delta) 0.1-0.3 [N s m-3]", "its C V / K [mm]"],
   r['par'], {1: ".3g", 2: ".3g", 3: ".3g", 4: ".1f", 5: ".3f", 6: ".4f"})}

- The relaxation length is a small fraction of the contact length for both presets: the
  tread forgets within a fraction of a millimetre, so what it dissipates is set by the
  texture's slopes at the scale C V / K, and the profile must resolve that scale:
  dx <= C V / K and a few samples per shortest texture wavelength. At the WS preset
  C V / K = {r['par'][0][5]:.3f} mm, about {r['par'][0][5] / (DX * 1e3):.1f} dx at 0.05 mm;
  for the car with C = 1e4 it is {r['par'][1][5]:.2f} mm, and the low end of the
  tan(delta) range brings it down to {r['relax_range']['car'][0] * 1e3:.2g} mm, about
  {r['relax_range']['car'][0] / DX:.1f} dx at 0.05 mm.
- The WS cone's K = 3e8 N m-3 is E / h for E ~ 3 MPa over h ~ 10 mm; 1e8-1e9 (the grid)
  spans E 3-10 MPa over 10-30 mm. V = 4.31 m/s is the machine's 500 rpm at 82.25 mm
  (MODEL.md); a car rolls at 14-33 m/s (50-120 km/h), which scales the C of a given
  tan(delta) down by V.
- Choose `patch`; check crr against crr_dissipation with crr_sem; use profiles long
  enough for crr_sem to be small against the differences you study (crr_sem/crr is
  {at50[0][7] if at50 else float('nan'):.0%} on one 0.4 m E2 profile at the preset and
  0.05 mm).

Error bars in the analysis: the Crr-on-MPD fit at the preset, unweighted and weighted by
1/crr_sem^2 (`texture_regression(..., weights="sem")`):

{T(["kinematics", "slope per mm MPD (plain)", "R^2", "slope (weighted)", "R^2 (weighted)",
    "chi^2/dof"], r['fit'], {2: ".3f", 4: ".3f", 5: ".3g"})}

chi^2/dof far above 1 (patch: {r['fit'][0][5]:.3g}) says the scatter about the line is
texture, not the finite length of the profiles, so the weighted fit (which follows the
profiles with the smallest error bars) is not the better one here; for rolling
chi^2/dof = {r['fit'][1][5]:.2g}: there the profiles' scatter is their finite length. The
analysis therefore keeps weighting off by default and draws crr_sem as error bars.

## (e) Calibration of crr_sem

{size['sets']} independent sets of {size['roads']} Gaussian roads per length (rms 0.2 mm,
correlation 1 mm, one spectrum, not renormalised), mu_loc {mu:g}, WS preset. "ratio" is
the spread of the means (standard deviation) over the rms crr_sem, per set and pooled,
with the pooled value's 95 % interval; "lag-1" is the mean correlation of consecutive
block means, and sqrt(1 + 2 lag-1) the ratio that correlation alone predicts.

{T(["length [m]", "kinematics", f"ratio per set of {size['roads']}", "roads", "mean crr",
    "spread", "rms crr_sem", "ratio, pooled", "95 % interval", "lag-1",
    "sqrt(1 + 2 lag-1)"], r['cal'],
   {4: ".5f", 5: ".2e", 6: ".2e", 7: ".2f", 9: "+.2f", 10: ".2f"})}

## Figures

![crr / crr_dissipation over the grid](figures/crr_vs_dissipation.png)
![rolling: crr(C) - crr(0) over independent profiles](figures/rolling_bias.png)
![rolling + deformed: Crr against C with crr_sem error bars](figures/rolling_crr_C.png)
![patch: the gap against dx](figures/resolution.png)
![patch: Crr against MPD with crr_sem error bars](figures/crr_mpd_patch.png)

{_study.provenance(config_path, started)}
"""


if __name__ == "__main__":
    main()
