"""The rrm_fast benchmark suite: ``python -m benchmarks.run`` (see the README).

Writes ``benchmarks/results.json`` (every figure, machine-readable) and
``benchmarks/results.md`` (the table the README shows); ``--quick`` writes them to a
scratch folder instead (a smoke test must not replace the measured tables). Each figure
is a median over repeats with compilation excluded; each comparison is a ratio measured
in this run on the same inputs. The kernels run on one thread: element-steps/s are per
core.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import rrm_fast
from rrm_fast.kernel import BATCH, run_kernel
from rrm_fast.model import averaging_range, batch_steps, prepare, run, run_batch

from .floor import fma_seconds, floor_fast, floor_strict

HERE = Path(__file__).resolve().parent
SCRATCH = Path(tempfile.gettempdir()) / "rrm_fast-benchmarks-quick"
DX = 5e-5
TEN_MU = list(np.linspace(0.0, 1e-2, 10))


def machine() -> dict:
    """What the figures were measured on."""
    cpu = platform.processor()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    return {
        "cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
        "numpy": np.__version__, "numba": numba.__version__, "rrm_fast": rrm_fast.__version__,
        "date": dt.date.today().isoformat(),
    }


def timed(fn, repeats):
    """Median and all wall times [s] of ``fn()`` over ``repeats`` calls (after one warm call)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def road(length, dx=DX, seed=7):
    """A seeded random macrotexture road (0.5 mm MPD, negative skew) for timing."""
    from rrm_fast.profiles import synthetic_profile

    return synthetic_profile(length, dx, mpd=0.5e-3, skewness=-0.5, seed=seed).z


CASES = {
    "ws_cone": rrm_fast.WS_CONE.kwargs(),
    "car": rrm_fast.CAR.kwargs(),
}


def kernel_case(name, length, mu, repeats, numpy_repeats):
    """Throughput of the kernel, the numpy version and the floor on one case."""
    z = road(length)
    setup = prepare(z, DX, **dict(CASES[name], mu_loc=mu))
    n_slots = setup.window.n_slots
    n_steps = setup.n_steps
    work = n_steps * n_slots
    t_kernel, _ = timed(lambda: run(setup), repeats)
    t_plain, _ = timed(lambda: run(setup, audit=False), repeats)
    out = {"case": name, "length_m": length, "n_mu": len(mu), "slots": n_slots,
           "steps": n_steps, "element_steps": work, "kernel_s": t_kernel,
           "kernel_eps": work / t_kernel, "no_audit_s": t_plain, "no_audit_eps": work / t_plain,
           "audit_cost": t_kernel / t_plain}
    if numpy_repeats:
        t_numpy, _ = timed(lambda: run(setup, engine="numpy"), numpy_repeats)
        out.update(numpy_s=t_numpy, numpy_eps=work / t_numpy, speedup=t_numpy / t_kernel)
    w = np.zeros(n_slots)
    h = setup.window.h
    for label, fn in (("floor", floor_fast), ("floor_strict", floor_strict)):
        t, _ = timed(lambda: fn(setup.z, h, w, setup.beta, n_steps), repeats)
        out[f"{label}_s"] = t
        out[f"{label}_eps"] = work / t
        out[f"over_{label}"] = t_kernel / t
    return out


# A sweep's cells of one profile and window: the case's C and speed scaled (K, load and
# the window shared), so that beta, A and n_warm differ from lane to lane.
SPREAD = [(1.0, 1.0), (0.0, 1.0), (0.3, 0.5), (2.0, 2.3), (1.0, 0.25), (0.5, 1.0),
          (0.1, 7.0), (0.8, 1.4)]


def batch_cells(name, length, mu):
    """``BATCH`` prepared cells of ``name`` on one road, differing in C and speed."""
    z = road(length)
    kw = CASES[name]
    return [prepare(z, DX, **dict(kw, mu_loc=mu, C=kw["C"] * c, speed=kw["speed"] * v))
            for c, v in (SPREAD * BATCH)[:BATCH]]


def one_cell_steps(setup):
    """The one-cell kernel alone on ``setup`` (what run() reduces: its averaging sums)."""
    w = setup.window
    start = w.delta0 if np.isfinite(w.delta0) else 0.0
    return run_kernel(setup.z, w.h, w.h_slope, setup.void, setup.mu, setup.dx, setup.rolling,
                      setup.beta, setup.area, setup.load, start, setup.n_steps,
                      averaging=averaging_range(setup.n_warm, setup.n_steps), series=False)


def batch_case(name, length, mu, repeats):
    """The batched kernel against the one-cell kernel (and the floor) on BATCH cells.

    ``batch`` and ``one_cell`` time the kernels with their drivers, forming the averaging
    sums without per-step outputs (as run() and a sweep run them); ``run_batch`` and
    ``run`` add the reduction of every cell to its Result.
    """
    setups = batch_cells(name, length, mu)
    s0 = setups[0]
    n_slots, n_steps = s0.window.n_slots, s0.n_steps
    work = len(setups) * n_steps * n_slots
    t_batch, _ = timed(lambda: batch_steps(setups, series=False), repeats)
    t_plain, _ = timed(lambda: batch_steps(setups, audit=False, series=False), repeats)
    t_one, _ = timed(lambda: [one_cell_steps(s) for s in setups], repeats)
    t_run_batch, _ = timed(lambda: run_batch(setups), repeats)
    t_run, _ = timed(lambda: [run(s) for s in setups], repeats)
    w = np.zeros(n_slots)
    t_floor, _ = timed(lambda: floor_fast(s0.z, s0.window.h, w, s0.beta, n_steps), repeats)
    return {"case": name, "length_m": length, "n_mu": len(mu), "cells": len(setups),
            "slots": n_slots, "steps": n_steps, "element_steps": work,
            "batch_s": t_batch, "batch_eps": work / t_batch,
            "no_audit_s": t_plain, "no_audit_eps": work / t_plain,
            "audit_cost": t_batch / t_plain,
            "one_cell_s": t_one, "one_cell_eps": work / t_one, "speedup": t_one / t_batch,
            "floor_eps": n_steps * n_slots / t_floor,
            "over_floor": t_batch / (len(setups) * t_floor),
            "run_batch_s": t_run_batch, "run_s": t_run, "run_speedup": t_run / t_run_batch}


def mu_cost_pairs(name, length, pairs):
    """Ten mu against one in the batch, timed in alternating pairs (one, ten, one, ...),
    and the same for the one-cell kernel on the first cell.

    The VM's speed drifts over seconds, so a ratio of two medians taken minutes apart can
    move by 0.2; each pair's ratio sees the same spell. The 8-lane FMA peak is timed
    inside every pair too, and its fastest run kept.
    """
    one, ten = batch_cells(name, length, [1e-3]), batch_cells(name, length, TEN_MU)
    batch_steps(one, series=False)
    batch_steps(ten, series=False)
    ratios, single, t_one, peak = [], [], [], float("inf")
    for _ in range(pairs):
        t1, _ = timed(lambda: batch_steps(one, series=False), 1)
        t10, _ = timed(lambda: batch_steps(ten, series=False), 1)
        c1, _ = timed(lambda: one_cell_steps(one[0]), 1)
        c10, _ = timed(lambda: one_cell_steps(ten[0]), 1)
        peak = min(peak, fma_seconds(8, n=5_000_000, repeats=2))
        ratios.append(t10 / t1)
        single.append(c10 / c1)
        t_one.append(t1)
    step = statistics.median(t_one) / one[0].n_steps
    rows = -(-one[0].window.n_slots // 8) * 8
    return {"case": name, "length_m": length, "pairs": pairs,
            "ratio": statistics.median(ratios), "ratio_min": min(ratios),
            "ratio_max": max(ratios), "one_cell_ratio": statistics.median(single),
            "one_cell_ratio_min": min(single), "one_cell_ratio_max": max(single),
            "fma_peak_s": peak, "bound": 1.0 + 9 * rows * peak / step}


def scaling(repeats):
    """Kernel time against profile length and against window size: fitted exponents."""
    kw = rrm_fast.WS_CONE.kwargs()
    lengths = [0.25, 0.5, 1.0, 2.0, 4.0]
    by_length = [prepare(road(L), DX, **kw) for L in lengths]
    t_len = [timed(lambda: run(s), repeats)[0] for s in by_length]
    z = road(2.0)
    half = [50, 100, 200, 400, 800]
    car = rrm_fast.CAR.kwargs()  # a radius that admits every window below
    setups = [prepare(z, DX, **dict(car, contact_length=2 * k * DX)) for k in half]
    t_win = [timed(lambda: run(s), repeats)[0] for s in setups]
    slots = [2 * k + 1 for k in half]
    return {
        "lengths_m": lengths, "time_vs_length_s": t_len,
        "length_exponent": float(np.polyfit(np.log(lengths), np.log(t_len), 1)[0]),
        "window_slots": slots, "time_vs_window_s": t_win,
        "window_exponent": float(np.polyfit(np.log(slots), np.log(t_win), 1)[0]),
    }


def arms_case(name, length, n_arms, repeats):
    """Element-steps/s against the number of Maxwell arms: one-cell run and run_batch.

    Arms of equal stiffness (K / n each), tau log-uniform from 1e-2 dt to 10 dt (one arm:
    tau = dt). With arms, run_batch runs the cells one by one (the batched
    loop has no arms); without, it batches ``BATCH`` cells.
    """
    z = road(length)
    kw = CASES[name]
    dt = DX / kw["speed"]
    prony = [(kw["K"] / n_arms, dt * 10.0 ** (-2.0 + 3.0 * i / (n_arms - 1) if n_arms > 1
                                              else 0.0)) for i in range(n_arms)] or None
    setups = [prepare(z, DX, **dict(kw, mu_loc=[1e-3], C=kw["C"] * c, prony=prony))
              for c in (1.0, 0.0, 0.3, 2.0, 1.0, 0.5, 0.1, 0.8)[:BATCH]]
    s0 = setups[0]
    work = s0.n_steps * s0.window.n_slots
    t_one, _ = timed(lambda: run(s0), repeats)
    t_batch, _ = timed(lambda: run_batch(setups), repeats)
    return {"case": name, "length_m": length, "arms": n_arms, "slots": s0.window.n_slots,
            "one_cell_s": t_one, "one_cell_eps": work / t_one,
            "run_batch_eps": len(setups) * work / t_batch}


def markdown(res) -> str:
    m = res["machine"]
    lines = [
        f"Measured {m['date']} on {m['cpu']} ({m['cores']} cores), Python {m['python']}, "
        f"numpy {m['numpy']}, numba {m['numba']}, rrm_fast {m['rrm_fast']}; "
        "medians over repeats, compilation excluded.",
        "",
        "| case | slots | mu values | kernel [element-steps/s] | without the energy audit | "
        "audit's cost [time] | numpy version | speed-up | floor (vectorised) | kernel / floor "
        "| kernel / strict floor |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for k in res["kernel"]:
        numpy = f"{k['numpy_eps']:.3g}" if "numpy_eps" in k else "-"
        speed = f"{k['speedup']:.0f}x" if "speedup" in k else "-"
        lines.append(
            f"| {k['case']} ({k['length_m']:g} m) | {k['slots']} | {k['n_mu']} | "
            f"{k['kernel_eps']:.3g} | {k['no_audit_eps']:.3g} | {k['audit_cost']:.2f}x | "
            f"{numpy} | {speed} | {k['floor_eps']:.3g} | "
            f"{k['over_floor']:.2f} | {k['over_floor_strict']:.2f} |")
    mu = res["mu_cost"]
    lines += ["", "Ten mu values cost " + ", ".join(
        f"{v:.2f}x one ({c})" for c, v in mu.items()) + "."]
    s = res["scaling"]
    lines += ["", f"Kernel time grows as length^{s['length_exponent']:.3f} "
                  f"(0.25-4 m, WS preset) and as window^{s['window_exponent']:.3f} "
                  "(101-1601 slots, car tire)."]
    if res.get("batch"):
        lines += ["", f"Batched kernel: {BATCH} cells of one profile and window (the case's C "
                      "and speed spread), one thread; every lane gives the one-cell kernel's "
                      "bits.", "",
                  "| case | slots | mu values | batched [element-steps/s] | without the energy "
                  "audit | one-cell kernel | batched / one-cell | floor (vectorised) | "
                  "batched / floor | run_batch / run (with the reduction) |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for k in res["batch"]:
            lines.append(
                f"| {k['case']} ({k['length_m']:g} m) | {k['slots']} | {k['n_mu']} | "
                f"{k['batch_eps']:.3g} | {k['no_audit_eps']:.3g} | {k['one_cell_eps']:.3g} | "
                f"{k['speedup']:.2f}x | "
                f"{k['floor_eps']:.3g} | {k['over_floor']:.2f} | {k['run_speedup']:.2f}x |")
        cost = res["batch_mu_cost"]
        lines += ["", "From the medians above, in the batch ten mu values cost " + ", ".join(
            f"{v:.2f}x one ({c})" for c, v in cost.items()) + "."]
        if "batch_mu_pairs" in res:
            pairs = res["batch_mu_pairs"]
            lines += ["", f"Timed in {pairs[0]['pairs']} alternating pairs (one mu, then ten, "
                          "the same cells), ten mu cost " + ", ".join(
                              f"{k['ratio']:.2f}x one ({k['case']}; pairs "
                              f"{k['ratio_min']:.2f}-{k['ratio_max']:.2f})" for k in pairs)
                      + "; in the one-cell kernel (its first cell) " + ", ".join(
                          f"{k['one_cell_ratio']:.2f}x ({k['case']}; pairs "
                          f"{k['one_cell_ratio_min']:.2f}-{k['one_cell_ratio_max']:.2f})"
                          for k in pairs)
                      + ". The machine's FMA peak (twelve independent chains, no memory; "
                      "the fastest of the runs between the pairs): " + ", ".join(
                          f"{k['fma_peak_s'] * 1e9:.3f} ns" for k in pairs)
                      + " per 8-lane FMA. At that peak nine more mu (one FMA per padded "
                      "slot and step each) on top of the one-mu step bound ten mu in the "
                      "batch to at least " + ", ".join(
                          f"{k['bound']:.2f}x one ({k['case']})" for k in pairs) + "."]
    if res.get("arms"):
        lines += ["", "Maxwell arms (MODEL.md \"Generalised tread rubber\"): element-steps/s "
                      "against the arm count, one mu, run() of one cell and run_batch() of "
                      f"{BATCH} cells (cells with arms run one by one there).", "",
                  "| case | arms | one-cell run [element-steps/s] | vs 0 arms | "
                  "run_batch [element-steps/s] |", "|---|---|---|---|---|"]
        base = {k["case"]: k["one_cell_eps"] for k in res["arms"] if k["arms"] == 0}
        for k in res["arms"]:
            lines.append(
                f"| {k['case']} ({k['length_m']:g} m) | {k['arms']} | {k['one_cell_eps']:.3g} "
                f"| {k['one_cell_eps'] / base[k['case']]:.2f} | {k['run_batch_eps']:.3g} |")
    if "sweep" in res:
        lines += ["", res["sweep"]["markdown"]]
    return "\n".join(lines) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m benchmarks.run", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=7, help="timed repeats per figure (default 7)")
    p.add_argument("--numpy-repeats", type=int, default=3,
                   help="repeats of the (slow) numpy version (default 3)")
    p.add_argument("--length", type=float, default=2.0, help="profile length [m] (default 2)")
    p.add_argument("--no-sweep", action="store_true", help="skip the end-to-end sweep figures")
    p.add_argument("--sweep-repeats", type=int, default=3,
                   help="runs of each sweep figure, median reported (default 3; about 3 min each)")
    p.add_argument("--quick", action="store_true",
                   help="short profile and few repeats: a smoke test, not a measurement "
                        f"(writes to {SCRATCH} unless --out is given)")
    p.add_argument("--out", type=Path, default=None,
                   help="folder for results.json/.md (default: benchmarks/, or the scratch "
                        "folder with --quick)")
    args = p.parse_args(argv)
    if args.quick:
        args.repeats, args.numpy_repeats, args.length = 2, 1, 0.5
    if args.out is None:
        args.out = SCRATCH if args.quick else HERE
    res = {"machine": machine(), "kernel": []}
    # the WS preset on 200 mm (the core engine's speed figure), then each case at --length
    runs = [("ws_cone", 0.2, [1e-3])] + [(c, args.length, mu) for c in CASES
                                         for mu in ([1e-3], TEN_MU)]
    for case, length, mu in runs:
        k = kernel_case(case, length, mu, args.repeats,
                        args.numpy_repeats if len(mu) == 1 else 0)
        res["kernel"].append(k)
        print(json.dumps(k), flush=True)
    long = [k for k in res["kernel"] if k["length_m"] == args.length]
    res["mu_cost"] = {
        case: next(k["kernel_s"] for k in long if k["case"] == case and k["n_mu"] == 10)
        / next(k["kernel_s"] for k in long if k["case"] == case and k["n_mu"] == 1)
        for case in CASES
    }
    res["scaling"] = scaling(max(2, args.repeats // 2))
    print(json.dumps(res["scaling"]), flush=True)
    # the batched kernel: the WS preset on 200 mm, then each case at --length
    res["batch"] = []
    for case, length, mu in [("ws_cone", 0.2, [1e-3]), ("ws_cone", 0.2, TEN_MU)] + [
            (c, args.length, mu) for c in CASES for mu in ([1e-3], TEN_MU)]:
        k = batch_case(case, length, mu, args.repeats)
        res["batch"].append(k)
        print(json.dumps(k), flush=True)
    long = [k for k in res["batch"] if k["length_m"] == args.length]
    res["batch_mu_cost"] = {
        case: next(k["batch_s"] for k in long if k["case"] == case and k["n_mu"] == 10)
        / next(k["batch_s"] for k in long if k["case"] == case and k["n_mu"] == 1)
        for case in CASES
    }
    # ten mu against one in alternating pairs, with the best ten mu can do: nine more
    # 8-lane FMAs per padded slot and step at the machine's peak, on top of the one-mu step
    res["batch_mu_pairs"] = []
    for case in CASES:
        k = mu_cost_pairs(case, args.length, max(3, args.repeats))
        res["batch_mu_pairs"].append(k)
        print(json.dumps(k), flush=True)
    res["arms"] = []
    for n_arms in (0, 1, 3, 8):
        k = arms_case("ws_cone", 0.2 if args.quick else args.length / 4, n_arms, args.repeats)
        res["arms"].append(k)
        print(json.dumps(k), flush=True)
    if not args.no_sweep:
        from .sweep_bench import sweep_figures

        res["sweep"] = sweep_figures(quick=args.quick, repeats=args.sweep_repeats)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(res, indent=2) + "\n")
    (args.out / "results.md").write_text(markdown(res))
    print(markdown(res))
    print(f"wrote {args.out / 'results.json'} and {args.out / 'results.md'}")


if __name__ == "__main__":
    main()
