"""One measured line against the whole surface: the 2-D RRM of a line vs the areal RRM.

Roads are measured today along one line (or a few) and the 2-D model is rolled over it.
This study rolls the areal model (rrm_fast.areal, MODEL.md "Areal (3-D) model") over
seeded synthetic surfaces whose 16 rows are the lines under the 16 tread rows of the WS
cone, and over stacks of 16 independent 1-D surrogate lines read back through
rrm_fast.profiles.areal.stack_lines, and asks: how far does the 2-D Crr of one line fall
from the areal Crr of the same surface, how many lines must be averaged to be within 5 %,
and what the transverse coupling (the shear layer G) changes. Parameters: config.yaml.
Run from the repository root (about a minute; scratch files go to a temporary folder):

    python sweeps/areal/run.py
"""

import sys
import tempfile
import time
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import _study  # noqa: E402

import rrm_fast  # noqa: E402
from rrm_fast.areal import compute_areal  # noqa: E402
from rrm_fast.model import compute  # noqa: E402
from rrm_fast.profiles import surrogate  # noqa: E402
from rrm_fast.profiles.areal import (areal_texture, chip_seal_surface, stack_lines,  # noqa: E402
                                     surrogate_areal, synthetic_areal, tined_surface)


def load_config():
    cfg = yaml.safe_load((HERE / "config.yaml").read_text())

    def floats(d):  # PyYAML (YAML 1.1) may read 3.0e+8 as a string
        return {k: (float(v) if isinstance(v, (int, float, str)) and k not in ("kinematics",
                    "geometry") else v) for k, v in d.items()}

    kw = {**floats(cfg["tire"]), **floats(cfg["rubber"]), **cfg["model"]}
    kw["mu_loc"] = float(kw["mu_loc"])
    return cfg, kw


def make_surface(spec, seed, cfg, scratch):
    """The 16 rows under the tread (an ArealProfile, dy = width / rows)."""
    width, rows = float(cfg["tire"]["width"]), int(cfg["rows"])
    length, dx = float(cfg["length"]), float(cfg["dx"])
    dy = width / rows
    kind = spec["kind"]
    if kind == "surrogate":
        return surrogate_areal(spec["name"], length=length, breadth=width, dx=dx, dy=dy, seed=seed)
    if kind == "synthetic":
        return synthetic_areal(length, width, dx, dy, mpd=float(spec["mpd"]),
                               skewness=float(spec["skewness"]),
                               anisotropy=float(spec["anisotropy"]), seed=seed, name=spec["name"])
    if kind == "tined":
        return tined_surface(length, width, dx, dy, direction=spec["direction"], jitter=0.3,
                             roughness=float(spec["roughness"]), seed=seed, name=spec["name"])
    if kind == "chipseal":
        return chip_seal_surface(length, width, dx, dy, chip_size=float(spec["chip_size"]),
                                 mpd=float(spec["mpd"]), seed=seed, name=spec["name"])
    if kind == "lines":
        # 16 laser lines, written as text files (x, z in mm) and read back as a stack
        paths = []
        for r in range(rows):
            line = surrogate(spec["surrogate"], length=length, dx=dx, seed=1000 * seed + r)
            path = Path(scratch) / f"{spec['name']}_{seed}_{r:02d}.csv"
            np.savetxt(path, np.column_stack([line.x * 1e3, line.z * 1e3]), delimiter=",",
                       header="x,z", comments="", fmt="%.12g")
            paths.append(path)
        return stack_lines(paths, dy, units="mm", despike=False, name=spec["name"])
    raise ValueError(f"unknown surface kind {kind!r}")


def lines_vs_areal(surf, kw, cfg, rng):
    """Areal Crr, the 2-D Crr of every line, and the error of averaging n lines."""
    areal = compute_areal(surf.z, surf.dx, **kw)
    crr = float(areal.crr[0])
    line = np.array([float(compute(row, surf.dx, **kw).crr[0]) for row in surf.z])
    errors = {}
    for n in cfg["lines_averaged"]:
        if n >= surf.n_rows:
            picks = [np.arange(surf.n_rows)]
        else:
            picks = [rng.choice(surf.n_rows, n, replace=False) for _ in range(int(cfg["subsets"]))]
        errors[n] = np.array([abs(line[p].mean() / crr - 1.0) for p in picks])
    # an areal measurement of n lines: every (16 / n)-th row, each row 16 / n times wider
    areal_n, lines_n = {}, {}
    for n in cfg["lines_averaged"]:
        if n < surf.n_rows and surf.n_rows % n == 0:
            step = surf.n_rows // n
            areal_n[n] = float(compute_areal(surf.z[step // 2::step], surf.dx, **kw).crr[0])
            lines_n[n] = float(line[step // 2::step].mean())
    return {"crr": crr, "lines": line, "errors": errors, "areal_n": areal_n, "lines_n": lines_n,
            "load_row": areal.load_row, "crr_row": areal.crr_row[:, 0]}


def main():
    started = time.time()
    warnings.simplefilter("ignore", rrm_fast.RRMWarning)  # 0.2 m roads: no crr_sem blocks
    cfg, kw = load_config()
    seeds = [int(s) for s in cfg["seeds"]]
    G_values = [float(g) for g in cfg["G"]]
    tol = float(cfg["tolerance"])
    names = [s["name"] for s in cfg["surfaces"]]
    rng = np.random.default_rng(0)
    results = {name: [] for name in names}
    texture = {}
    coupling = {}
    with tempfile.TemporaryDirectory(prefix="rrm_areal_study_") as scratch:
        for spec in cfg["surfaces"]:
            name = spec["name"]
            for seed in seeds:
                surf = make_surface(spec, seed, cfg, scratch)
                res = lines_vs_areal(surf, kw, cfg, rng)
                results[name].append(res)
                if seed == int(cfg["G_seed"]):
                    texture[name] = areal_texture(surf, spike_alpha=None)
                    runs = [compute_areal(surf.z, surf.dx, G=G, **kw) for G in G_values]
                    coupling[name] = {
                        "crr": np.array([float(r.crr[0]) for r in runs]),
                        "load_cv": np.array([float(np.std(r.load_row) / np.mean(r.load_row))
                                             for r in runs]),
                        "contact": np.array([float(r.contact_fraction) for r in runs]),
                    }
            print(f"{name}: done ({time.time() - started:.0f} s)", flush=True)

    figs = HERE / "figures"
    figs.mkdir(exist_ok=True)
    # --- tables ---------------------------------------------------------------------
    rows_tex = []
    for name in names:
        t = texture[name]
        rows_tex.append([name, t.mpd_mean * 1e3, t.mpd_std * 1e3 if np.isfinite(t.mpd_std) else None,
                         t.sq * 1e3, t.ssk, t.sdq, t.sdr])
    rows_line, summary = [], {}
    for name in names:
        ratios = np.concatenate([r["lines"] / r["crr"] for r in results[name]])
        bias = np.array([r["lines"].mean() / r["crr"] - 1.0 for r in results[name]])
        one = np.concatenate([r["errors"][1] for r in results[name]])
        crr = np.array([r["crr"] for r in results[name]])
        summary[name] = {"ratios": ratios, "bias": bias, "one_p95": np.percentile(one, 95),
                         "one_median": np.median(one)}
        rows_line.append([name, crr.mean(), np.median(ratios), np.percentile(ratios, 5),
                          np.percentile(ratios, 95), np.median(one) * 100,
                          np.percentile(one, 95) * 100, bias.mean() * 100])
    ns = [int(n) for n in cfg["lines_averaged"]]
    rows_n, needed = [], {}
    for name in names:
        p95 = [np.percentile(np.concatenate([r["errors"][n] for r in results[name]]), 95)
               for n in ns]
        ok = [n for n, p in zip(ns, p95) if p <= tol]
        needed[name] = ok[0] if ok else None
        rows_n.append([name, *[p * 100 for p in p95],
                       str(ok[0]) if ok else f"> {ns[-1]}"])
    rows_an = []
    n_areal = [n for n in ns if n < int(cfg["rows"]) and int(cfg["rows"]) % n == 0]
    for name in names:
        errs = [np.mean([abs(r[key][n] / r["crr"] - 1.0) for r in results[name]]) * 100
                for n in n_areal for key in ("lines_n", "areal_n")]
        rows_an.append([name, *errs])
    rows_g = []
    for name in names:
        c = coupling[name]
        rows_g.append([name, *(c["crr"] / c["crr"][0]), c["load_cv"][0] * 100, c["load_cv"][-1] * 100,
                       c["contact"][0], c["contact"][-1]])

    # --- figures ----------------------------------------------------------------------
    colours = dict(zip(names, plt.cm.tab20(np.linspace(0.0, 1.0, len(names)))))
    fig, ax = plt.subplots(figsize=(7, 0.45 * len(names) + 1.2))
    for i, name in enumerate(names):
        r = summary[name]["ratios"]
        ax.plot(r, np.full(r.size, i) + np.linspace(-0.2, 0.2, r.size), ".", ms=3, alpha=0.6,
                color=colours[name])
        ax.plot([np.mean(r)], [i], "k|", ms=12)
    ax.axvline(1.0, color="k", lw=0.8)
    ax.axvspan(1 - tol, 1 + tol, color="0.85", zorder=0)
    ax.set_yticks(range(len(names)), names)
    ax.set_xscale("log")
    ax.set_xlabel("2-D Crr of one line / areal Crr of the surface")
    ax.set_title(f"every line of {len(seeds)} seeds; grey: within {tol:.0%}; |: mean")
    fig.tight_layout()
    fig.savefig(figs / "line_vs_areal.png", dpi=120)
    fig, ax = plt.subplots(figsize=(6, 4))
    for row in rows_n:
        ax.plot(ns, row[1:1 + len(ns)], "o-", label=row[0], ms=3, color=colours[row[0]])
    ax.axhline(tol * 100, color="k", lw=0.8)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("lines averaged (2-D Crr of each)")
    ax.set_ylabel("95th percentile of |error| against areal Crr [%]")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(figs / "lines_needed.png", dpi=120)
    fig, ax = plt.subplots(figsize=(6, 4))
    g_pos = [g for g in G_values if g > 0]
    for name in names:
        c = coupling[name]["crr"]
        ax.plot(g_pos, [v / c[0] for g, v in zip(G_values, c) if g > 0], "o-", label=name, ms=3,
                color=colours[name])
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("transverse shear stiffness G [N m-1]")
    ax.set_ylabel("Crr(G) / Crr(G = 0)")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(figs / "coupling.png", dpi=120)
    plt.close("all")

    # --- conclusions from the numbers ---------------------------------------------------
    W = float(kw["load"])
    iso = [n for n in ("E2", "A", "M1", "F") if n in summary]
    rnd = iso + [n for n in ("ridges-across", "ridges-along", "lines-E2", "lines-M1") if n in summary]

    def span(values, fmt="{:.0f}"):
        values = list(values)
        return f"{fmt.format(min(values))} to {fmt.format(max(values))}"

    iso_med = span(summary[n]["one_median"] * 100 for n in iso)
    iso_p95 = span(summary[n]["one_p95"] * 100 for n in iso)
    rnd_bias = span((summary[n]["bias"].mean() * 100 for n in rnd), "{:+.0f}")
    others = [n for n in names if n not in rnd and abs(summary[n]["bias"].mean()) > tol]
    other_bias = ", ".join(f"{n} {summary[n]['bias'].mean() * 100:+.0f} %" for n in others)
    idle = {n: sum(int(np.sum(r["load_row"] < 0.01 * W / len(r["load_row"])))
                   for r in results[n]) for n in names}
    idle_text = "; ".join(f"{n}: {idle[n]} of {len(seeds) * int(cfg['rows'])} rows"
                          for n in names if idle[n])
    need_text = ", ".join(f"{n} {needed[n] if needed[n] else f'> {ns[-1]}'}" for n in names)
    def column(n, key):  # the rows_an column of n lines, 2-D mean (0) or areal (1)
        return {row[0]: row[1 + 2 * n_areal.index(n) + key] for row in rows_an}

    areal8, lines8 = (column(8, 1), column(8, 0)) if 8 in n_areal else ({}, {})
    areal4, lines4 = (column(4, 1), column(4, 0)) if 4 in n_areal else ({}, {})
    better8 = sum(areal8[n] < lines8[n] for n in names) if areal8 else 0
    p95_8 = {row[0]: row[1 + ns.index(8)] for row in rows_n} if 8 in ns else {}
    g_ref = 1e4 if 1e4 in G_values else G_values[-1]
    gi = G_values.index(g_ref)
    g_changes = {n: (coupling[n]["crr"][gi] / coupling[n]["crr"][0] - 1.0) * 100 for n in names}
    falls = all(v < 0 for v in g_changes.values())
    cv0 = span(coupling[n]["load_cv"][0] * 100 for n in names)
    cv1 = span(coupling[n]["load_cv"][-1] * 100 for n in names)
    spread_grows = all(coupling[n]["load_cv"][-1] > coupling[n]["load_cv"][0] for n in names)
    answers = f"""- **One line against the surface.** On the four isotropic surrogates the 2-D Crr of one
  line is off the areal Crr of its surface by a median {iso_med} % (95th percentiles
  {iso_p95} %): a line is one sample of the texture under a 60 mm wide tread. Over the
  random textures (isotropic, anisotropic, line stacks) the mean of all 16 lines comes
  within {rnd_bias} % of the areal Crr, so there averaging lines converges, if slowly.
  Elsewhere it converges to another value: {other_bias or 'nowhere here'}. Rows that carry (almost) no
  load in the areal contact, below 1 % of W / 16: {idle_text or 'none'}; a line along a
  tining groove still gives a full 2-D Crr, but the tire does not rest on it.
- **Lines needed to be within {tol:.0%}** (95th percentile over random choices of lines,
  pooled over seeds): {need_text}. Eight lines leave a 95th percentile of
  {span(p95_8.values(), "{:.0f}") if p95_8 else "-"} %. On the same evenly spaced lines,
  the areal model with one row per line is within {span(areal8.values(), "{:.1f}") if areal8 else "-"} %
  of the 16-row result with 8 lines (the mean 2-D Crr of those lines: {span(lines8.values(), "{:.1f}") if lines8 else "-"} %;
  the areal model is closer on {better8} of {len(names)} surfaces), and within
  {span(areal4.values(), "{:.0f}") if areal4 else "-"} % with 4 (table "Few lines").
- **Transverse coupling.** At G = {g_ref:g} N m-1 (a spread length sqrt(G / K) of
  {np.sqrt(g_ref / float(kw['K'])) * 1e3:.1f} mm, MODEL.md) Crr {'falls on every surface' if falls else 'changes'}:
  {', '.join(f'{n} {g_changes[n]:+.0f} %' for n in names)}. The row loads spread
  {'more' if spread_grows else 'differently'} as G grows (coefficient of variation
  {cv0} % at G = 0, {cv1} % at G = {G_values[-1]:g}): a layer stiff against differences
  between neighbouring rows bridges the low rows and lets the high ones carry the load
  (the fraction of elements in contact falls from {span((coupling[n]["contact"][0] for n in names), "{:.2f}")}
  at G = 0 to {span((coupling[n]["contact"][-1] for n in names), "{:.2f}")} at G = {G_values[-1]:g}).
  A plausible tread G changes Crr as much as the choice of the measured line does, so
  the transverse interaction the paper names is not a detail; G of a real tread is not
  known here and would have to be measured (shear modulus times tread depth)."""

    text = f"""# One line or the whole surface: the areal RRM against the 2-D model

Generated by `sweeps/areal/run.py` from [`config.yaml`](config.yaml); every number comes
from the run described at the end. The WS-cone tire (R = 29 mm, l = 60 mm, W = 130.67 N,
V = 4.31 m/s, K = 3e8 N m-3, C = 1e4 N s m-3, mu_loc = 1e-3, `patch`, `deformed`) rolls
over 0.2 m of each surface. The areal model (MODEL.md "Areal (3-D) model") splits the
tread into {cfg['rows']} rows of 3.75 mm, each on its own line of the surface, one tire
position balancing the load over all {cfg['rows']} x 271 elements. "2-D Crr of a line"
is `rrm_fast.simulate` on that line alone with the whole tire, the way a road is
measured and modelled today. Surfaces ({len(seeds)} seeds each): the 2-D extensions of
the paper's surrogates E2, A, M1, F (isotropic; mean row MPD = the paper's), two
anisotropic random textures (0.5 mm MPD, ridges across and along travel), tined concrete
(3 mm grooves every 19 mm +- 30 % with a 0.1 mm fine texture), a chip seal (10 mm chips,
1.2 mm MPD) and two stacks of 16 independent 1-D surrogate lines (E2, M1) read back from
text files as a laser-line stack. These are synthetic surfaces, not measurements.

## Answers

{answers}

## The surfaces (seed {cfg['G_seed']})

MPD: ISO 13473-1 of every row (spike rule off: synthetic surfaces), mean and spread over
the 16 rows; Sq, Ssk, Sdq, Sdr: ISO 25178-2 on the 16 rows (rrm_fast.profiles.areal).

{_study.table(["surface", "MPD mean [mm]", "MPD sd [mm]", "Sq [mm]", "Ssk", "Sdq", "Sdr"],
              rows_tex, {1: ".3f", 2: ".3f", 3: ".3f", 4: ".2f", 5: ".3f", 6: ".4f"})}

## One line against the areal Crr

"line / areal": the 2-D Crr of each of the 16 lines over the areal Crr of its surface
(all seeds); "one-line error": |line / areal - 1|; "16-line bias": mean of the 16 lines'
Crr over the areal Crr, minus 1 (mean over seeds).

{_study.table(["surface", "areal Crr", "line / areal, median", "5 %", "95 %",
               "one-line error, median [%]", "95th pct [%]", "16-line bias [%]"], rows_line,
              {1: ".4g", 2: ".3f", 3: ".3f", 4: ".3f", 5: ".1f", 6: ".1f", 7: "+.1f"})}

![2-D Crr of every line over the areal Crr](figures/line_vs_areal.png)

## How many lines

95th percentile of |mean 2-D Crr of n lines / areal Crr - 1| [%] over {cfg['subsets']}
random choices of n lines per seed; the last column is the smallest n within {tol:.0%}.

{_study.table(["surface", *[f"n = {n}" for n in ns], "n needed"], rows_n,
              {i: ".1f" for i in range(1, len(ns) + 1)})}

![error against lines averaged](figures/lines_needed.png)

### Few lines

Every (16/n)-th line (evenly spaced), as a measurement of n lines would take them:
|estimate / areal Crr with 16 rows - 1| [%], mean over seeds, for the mean 2-D Crr of those
lines ("2-D") and for the areal model with one (16/n times wider) tread row per line
("areal").

{_study.table(["surface", *[f"n = {n}, {k}" for n in n_areal for k in ("2-D", "areal")]],
              rows_an, {i: ".1f" for i in range(1, 2 * len(n_areal) + 1)})}

## Transverse coupling

Crr(G) / Crr(G = 0) (seed {cfg['G_seed']}), the spread of the row loads (coefficient of
variation of load_row) and the fraction of rubber elements in contact, at G = 0 and at the
largest G.

{_study.table(["surface", *[f"G = {g:g}" for g in G_values], "load CV, G = 0 [%]",
               f"load CV, G = {G_values[-1]:g} [%]", "contact fraction, G = 0",
               f"contact fraction, G = {G_values[-1]:g}"], rows_g,
              {**{i: ".4f" for i in range(1, len(G_values) + 1)},
               len(G_values) + 1: ".1f", len(G_values) + 2: ".1f",
               len(G_values) + 3: ".3f", len(G_values) + 4: ".3f"})}

![Crr against G](figures/coupling.png)

{_study.provenance(HERE / "config.yaml", started)}
"""
    (HERE / "results.md").write_text(text)
    print(f"wrote {HERE / 'results.md'} in {time.time() - started:.0f} s")


if __name__ == "__main__":
    main()
