"""Throughput of the areal (3-D) kernels: ``python -m benchmarks.areal [--write]``.

Element-steps per second (steps x rows x window slots) of the uncoupled areal kernel on
16 rows against the 1-D kernel (``rrm_fast.model.run(prepare(...))``) on one of the same
lines (target: at least 70 %), and the cost of the shear layer (G > 0) against G = 0.
Every figure is a median over repeats, compilation excluded (one warm call first); every
comparison is a ratio measured in this run. Prints the table; ``--write`` also writes
``benchmarks/areal_results.md``.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

import rrm_fast
from rrm_fast.areal import prepare_areal, run_areal
from rrm_fast.model import prepare, run
from rrm_fast.profiles import synthetic_profile

from .run import CASES, DX, machine, timed

HERE = Path(__file__).resolve().parent
ROWS = 16


def surface(length, seed=7):
    """16 road lines: the 1-D benchmark's seeded random road (0.5 mm MPD, negative skew)
    with seeds 7.. for the rows (independent lines; a correlated areal texture of 2 m
    under a car tire would cost more to make than to roll)."""
    return np.stack([synthetic_profile(length, DX, mpd=0.5e-3, skewness=-0.5, seed=seed + r).z
                     for r in range(ROWS)])


def throughput(case, length, repeats):
    """The areal kernel (G = 0) against the 1-D kernel on one of its lines."""
    kw = CASES[case]
    z = surface(length)
    line = prepare(z[0], DX, **kw)
    areal = prepare_areal(z, DX, **kw)
    n_slots, n_steps = line.window.n_slots, line.n_steps
    t_line, _ = timed(lambda: run(line), repeats)
    t_areal, _ = timed(lambda: run_areal(areal), repeats)
    eps_line = n_steps * n_slots / t_line
    eps_areal = n_steps * n_slots * ROWS / t_areal
    return {"case": case, "length_m": length, "slots": n_slots, "steps": n_steps,
            "line_s": t_line, "areal_s": t_areal, "line_eps": eps_line,
            "areal_eps": eps_areal, "ratio": eps_areal / eps_line}


def shear_cost(case, length, repeats, values=(1e3, 1e4, 1e5)):
    """The coupled kernel (one LCP per step) against G = 0 on the same surface."""
    kw = CASES[case]
    z = surface(length)
    rows = []
    for kin in ("patch", "rolling"):
        base = prepare_areal(z, DX, **dict(kw, kinematics=kin))
        t0, _ = timed(lambda: run_areal(base), repeats)
        for G in values:
            setup = prepare_areal(z, DX, G=G, **dict(kw, kinematics=kin))
            t, _ = timed(lambda: run_areal(setup), max(3, repeats // 2))
            steps = run_areal(setup, keep_steps=True).steps
            rows.append({"case": case, "kinematics": kin, "G": G, "time_s": t,
                         "over_G0": t / t0, "newton": float(steps["newton"].mean()),
                         "eps": setup.n_steps * setup.line.window.n_slots * ROWS / t})
    return rows


def reference_speedup(repeats):
    """The uncoupled kernel against the plain numpy version, on a short road."""
    kw = CASES["ws_cone"]
    setup = prepare_areal(surface(0.1), DX, **kw)
    t_k, _ = timed(lambda: run_areal(setup), repeats)
    t_n, _ = timed(lambda: run_areal(setup, engine="numpy"), 1)
    return {"kernel_s": t_k, "numpy_s": t_n, "speedup": t_n / t_k}


def markdown(res) -> str:
    m = res["machine"]
    lines = [
        f"Measured {m['date']} on {m['cpu']} ({m['cores']} cores, shared), Python {m['python']}, "
        f"numpy {m['numpy']}, numba {m['numba']}, rrm_fast {m['rrm_fast']}; medians over "
        f"{res['repeats']} repeats, compilation excluded. Written by `python -m benchmarks.areal --write`.",
        "",
        f"Uncoupled areal kernel (G = 0) on {ROWS} rows against the 1-D kernel on one of its "
        "lines (element-steps = steps x rows x window slots; target >= 70 %):",
        "",
        "| case | slots | 1-D kernel [element-steps/s] | areal kernel, 16 rows | areal / 1-D |",
        "|---|---|---|---|---|",
    ]
    for k in res["throughput"]:
        lines.append(f"| {k['case']} ({k['length_m']:g} m) | {k['slots']} | {k['line_eps']:.3g} | "
                     f"{k['areal_eps']:.3g} | {100 * k['ratio']:.0f} % |")
    lines += ["", "The shear layer (G > 0: one LCP per step) against G = 0 on the same surface, "
                  f"{res['shear'][0]['case']} preset, 0.2 m, 16 rows:", "",
              "| kinematics | G [N m-1] | time / time at G = 0 | Newton iterations per step | "
              "element-steps/s |", "|---|---|---|---|---|"]
    for s in res["shear"]:
        lines.append(f"| {s['kinematics']} | {s['G']:.0e} | {s['over_G0']:.1f}x | "
                     f"{s['newton']:.2f} | {s['eps']:.3g} |")
    r = res["reference"]
    lines += ["", f"Uncoupled kernel against the plain numpy version (0.1 m, 16 rows): "
                  f"{r['speedup']:.0f}x ({r['numpy_s']:.2f} s against {1e3 * r['kernel_s']:.1f} ms)."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m benchmarks.areal", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=9, help="timed repeats per figure (default 9)")
    p.add_argument("--length", type=float, default=2.0, help="long road [m] (default 2)")
    p.add_argument("--write", action="store_true", help="write benchmarks/areal_results.md")
    p.add_argument("--quick", action="store_true", help="short roads, few repeats (a smoke test)")
    args = p.parse_args(argv)
    warnings.simplefilter("ignore", rrm_fast.RRMWarning)  # short roads: no crr_sem
    if args.quick:
        args.repeats, args.length = 2, 0.4
    res = {"machine": machine(), "repeats": args.repeats, "throughput": []}
    for case, length in (("ws_cone", 0.2), ("ws_cone", args.length), ("car", args.length)):
        res["throughput"].append(throughput(case, length, args.repeats))
        print(res["throughput"][-1], flush=True)
    res["shear"] = shear_cost("ws_cone", 0.2, args.repeats)
    res["reference"] = reference_speedup(args.repeats)
    text = markdown(res)
    print(text)
    if args.write:
        (HERE / "areal_results.md").write_text(text)
        print(f"wrote {HERE / 'areal_results.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
