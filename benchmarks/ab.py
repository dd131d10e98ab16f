"""This tree's kernels against another commit's, in one process (``python -m benchmarks.ab``).

On this project's VM the machine's speed drifts by up to 3x over minutes (the FMA loop
of ``benchmarks.floor`` at 0.36-1.2 ns), so two runs minutes apart, or two processes one
after the other, cannot show a change of a few percent. Here the other commit's package
is imported beside this one, under another name (its ``rrm_fast`` copied to a temporary
folder as ``rrm_ab``, its imports of ``rrm_fast`` rewritten), and the two are timed in
alternation, round after round, on the same cells: each figure is the median over the
rounds of a ratio formed within one round.

Per case (1 m road, ``benchmarks.run.CASES``): the batched kernel on eight cells and the
one-cell kernel on the first of them, each with one mu and with ten
(``benchmarks.run.TEN_MU``); for each tree the ten/one ratio (also of its fastest runs:
a slow spell only ever slows a run down), and the ratio of the two trees' times. It also
checks that the trees give the same averaging sums, bit for bit.
"""

from __future__ import annotations

import argparse
import importlib
import re
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
NAME = "rrm_ab"  # the other commit's package, as imported here


def import_commit(commit: str, where: Path):
    """The package of ``commit`` as module ``rrm_ab`` (its files under ``where``)."""
    from benchmarks.release import checkout, remove

    tree = checkout(commit, where / "tree")
    try:
        package = where / "lib" / NAME
        shutil.copytree(tree / "rrm_fast", package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    finally:
        remove(tree)
    imports = re.compile(r"^(\s*)(from|import) rrm_fast\b", re.MULTILINE)
    for path in package.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        path.write_text(imports.sub(rf"\1\2 {NAME}", text), encoding="utf-8")
    sys.path.insert(0, str(where / "lib"))
    try:
        model = importlib.import_module(f"{NAME}.model")
    except ImportError:
        model = None
    if not hasattr(model, "batch_steps"):
        raise SystemExit(f"benchmarks.ab: {commit} has no batched kernel (model.batch_steps):"
                         " compare with benchmarks.release instead.")
    return model


def _one_cell(model, setup):
    """What run() reduces for one cell: the one-cell kernel's averaging sums."""
    from rrm_fast.model import averaging_range

    w = setup.window
    start = w.delta0 if np.isfinite(w.delta0) else 0.0
    return model.run_kernel(setup.z, w.h, w.h_slope, setup.void, setup.mu, setup.dx,
                            setup.rolling, setup.beta, setup.area, setup.load, start,
                            setup.n_steps, averaging=averaging_range(setup.n_warm,
                                                                     setup.n_steps),
                            series=False)["averages"]


def _batch(model, setups):
    return [out["averages"] for out in model.batch_steps(setups, series=False)]


def compare(case: str, other, rounds: int, length: float = 1.0) -> dict:
    """One case: per tree and kernel, the one-mu and ten-mu times and ratios."""
    import rrm_fast.model as this
    from benchmarks.run import TEN_MU, batch_cells

    trees = {"this": this, "other": other}
    cells = {}
    for n_mu, mu in ((1, [1e-3]), (10, TEN_MU)):
        ours = batch_cells(case, length, mu)
        cells["this", n_mu] = ours
        cells["other", n_mu] = [other.prepare(s.z, s.dx, **dict(s.params, mu_loc=list(s.mu)))
                                for s in ours]
    runs = {"batch": _batch, "one_cell": lambda m, c: _one_cell(m, c[0])}
    same = True
    for kernel, fn in runs.items():  # compiles (or loads) every kernel before timing
        for n_mu in (1, 10):
            a, b = (fn(trees[t], cells[t, n_mu]) for t in trees)
            same &= all(np.array_equal(x, y, equal_nan=True)
                        for x, y in zip(np.atleast_2d(a), np.atleast_2d(b)))
    times = {(k, t, n): [] for k in runs for t in trees for n in (1, 10)}
    for i in range(rounds):
        for kernel, fn in runs.items():
            for t in (("this", "other") if i % 2 == 0 else ("other", "this")):  # either first
                for n_mu in (1, 10):
                    t0 = time.perf_counter()
                    fn(trees[t], cells[t, n_mu])
                    times[kernel, t, n_mu].append(time.perf_counter() - t0)
    out = {"case": case, "rounds": rounds, "same_bits": bool(same)}
    for kernel in runs:
        for t in trees:
            one, ten = times[kernel, t, 1], times[kernel, t, 10]
            out[f"{kernel}_{t}_one_ms"] = 1e3 * statistics.median(one)
            out[f"{kernel}_{t}_ten_ms"] = 1e3 * statistics.median(ten)
            out[f"{kernel}_{t}_ten_over_one"] = statistics.median(
                [b / a for a, b in zip(one, ten)])
            # the fastest runs: a slow spell only ever slows a run down
            out[f"{kernel}_{t}_fastest_ten_over_one"] = min(ten) / min(one)
        for n_mu, label in ((1, "one"), (10, "ten")):
            mine, theirs = times[kernel, "this", n_mu], times[kernel, "other", n_mu]
            out[f"{kernel}_this_over_other_{label}"] = statistics.median(
                [a / b for a, b in zip(mine, theirs)])
    return out


def markdown(commit: str, results: list[dict]) -> str:
    lines = [f"This tree against {commit}, alternating in one process, 1 m roads (medians "
             "over the rounds of ratios formed within a round):", "",
             "| case | kernel | one mu [ms] this / other | ten mu [ms] this / other | "
             "ten/one this | ten/one other | fastest runs' ten/one this / other | "
             "time this/other, one mu | ten mu | same bits |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        for k in ("batch", "one_cell"):
            lines.append(
                f"| {r['case']} | {k.replace('_', '-')} | {r[f'{k}_this_one_ms']:.1f} / "
                f"{r[f'{k}_other_one_ms']:.1f} | {r[f'{k}_this_ten_ms']:.1f} / "
                f"{r[f'{k}_other_ten_ms']:.1f} | {r[f'{k}_this_ten_over_one']:.3f} | "
                f"{r[f'{k}_other_ten_over_one']:.3f} | "
                f"{r[f'{k}_this_fastest_ten_over_one']:.3f} / "
                f"{r[f'{k}_other_fastest_ten_over_one']:.3f} | {r[f'{k}_this_over_other_one']:.3f} | "
                f"{r[f'{k}_this_over_other_ten']:.3f} | {'yes' if r['same_bits'] else 'no'} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.ab", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("commit", help="the commit to compare with (any git revision)")
    p.add_argument("--cases", nargs="+", default=["ws_cone", "car"],
                   help="benchmarks.run cases (default: ws_cone car)")
    p.add_argument("--rounds", type=int, default=15,
                   help="alternating rounds per case (default 15; the car's take ~4 s each)")
    p.add_argument("--write", action="store_true",
                   help="also write the table to benchmarks/ab.md")
    args = p.parse_args(argv)
    from benchmarks.floor import fma_seconds

    with tempfile.TemporaryDirectory(prefix="rrm_ab_") as where:
        other = import_commit(args.commit, Path(where))
        peak = [fma_seconds(8, n=5_000_000, repeats=2)]
        results = []
        for case in args.cases:
            results.append(compare(case, other, args.rounds))
            peak.append(fma_seconds(8, n=5_000_000, repeats=2))
    from benchmarks.run import machine

    text = (markdown(args.commit, results) + "\n\nFMA loop (benchmarks.floor, 8 lanes) "
            "before and after each case: " + ", ".join(f"{1e9 * t:.2f}" for t in peak)
            + " ns per FMA (0.36-0.40 on a quiet VM). Machine: " + str(machine()) + "\n")
    print(text)
    if args.write:
        (ROOT / "benchmarks" / "ab.md").write_text(
            f"Made by `python -m benchmarks.ab {args.commit} --rounds {args.rounds} --write`."
            "\n\n" + text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
