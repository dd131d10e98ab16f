"""This tree against a previous release, end to end, in one run (``python -m benchmarks.release``).

Absolute times on a shared VM drift from run to run, so each figure is measured for both
trees in the same run, alternating, and reported as medians with their ratio. The
previous release is checked out into a temporary folder (``git worktree`` of a commit,
default the first release, 8cf0aa0) and run from there with ``PYTHONPATH``; both trees use
the same installed dependencies.

Figures: the default config (``configs/grid.yaml``) end to end on its default local
scheduler; the 24,000-value grid of the throughput issue (4 surrogate profiles of 1 m at
0.05 mm, 10 K x 60 C x 10 mu_loc) on 1 and 2 workers (each tree's default: the previous
release starts a local dask cluster, the current one runs the grid in threads), and on
2 workers in the current tree with ``model.audit: false`` (the outputs the previous release
computes: no energy audit) and on a local dask cluster (``in_process_seconds: 0``),
against the previous release's 2-worker run; and kernel element-steps
per second with one and with ten mu_loc on the WS preset (0.2 m), the variants timed in
turns within each tree's process (ten/one: the median of the rounds' ratios). Results go to
``benchmarks/release.md`` with ``--write``, else they are printed only.
``--two-workers PAIRS`` measures this tree alone: what a second worker gives the large grid
and what a second core gives the batched kernel on its own.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIRST_RELEASE = "8cf0aa0"

LARGE_GRID = """
output: large.nc
model: {kinematics: patch, geometry: deformed}
tire: {radius: 0.029, width: 0.060, load: 130.67, speed: 4.31}
rubber: {K: 3.0e8, C: 1.0e4}
profiles:
  - {surrogate: E1, length: 1.0, dx: 5.0e-5, seed: 1}
  - {surrogate: E2, length: 1.0, dx: 5.0e-5, seed: 1}
  - {surrogate: A, length: 1.0, dx: 5.0e-5, seed: 1}
  - {surrogate: F, length: 1.0, dx: 5.0e-5, seed: 1}
sweep:
  K: {start: 1.0e8, stop: 1.0e9, num: 10, spacing: log}
  C: {start: 0.0, stop: 6.0e4, num: 60}
  mu_loc: {start: 0.0, stop: 1.0e-2, num: 10}
execution: {scheduler: local, workers: WORKERS}
"""

KERNEL = textwrap.dedent("""
    import json, statistics, sys, time
    import numpy as np
    import rrm_fast
    try:
        from rrm_fast.model import prepare, run
    except ImportError:
        from rrm_fast.simulate import prepare, run
    rng = np.random.default_rng(0)
    z = np.cumsum(rng.normal(size=4000)); z -= np.convolve(z, np.ones(101) / 101, "same")
    z *= 1e-4 / z.std()
    runs = {}  # name: (setup, run()'s keywords)
    for label, mu in (("one_mu", [1e-3]), ("ten_mu", list(np.linspace(0, 1e-2, 10)))):
        s = prepare(z, 5e-5, **dict(rrm_fast.WS_CONE.kwargs(), mu_loc=mu))
        runs[label] = (s, {})
        try:
            run(s, audit=False)
            runs[label + "_no_audit"] = (s, {"audit": False})
        except TypeError:  # a release before the energy audit's switch
            pass
    for s, kw in runs.values():
        run(s, **kw)
    # the variants in turns, round by round: a slow spell of the VM then slows them alike
    times = {name: [] for name in runs}
    ratios = []
    for _ in range(21):
        for name, (s, kw) in runs.items():
            t0 = time.perf_counter(); run(s, **kw); times[name].append(time.perf_counter() - t0)
        ratios.append(times["ten_mu"][-1] / times["one_mu"][-1])
    out = {}
    for name, (s, kw) in runs.items():
        work = (z.size - 2 * s.window.half_slots - 2) * s.window.n_slots
        out[name] = work / statistics.median(times[name])
    out["ten_over_one"] = statistics.median(ratios)
    print(json.dumps(out))
""")


def checkout(commit: str, where: Path) -> Path:
    """``commit`` checked out at ``where`` (a detached git worktree; see :func:`remove`)."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(where), commit],
                   check=True, capture_output=True)
    return where


def remove(tree: Path) -> None:
    """Undo :func:`checkout`."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                   capture_output=True)


def sweep_seconds(tree: Path, config: Path, workers: int | None = None) -> float:
    """Wall time of ``python -m rrm_fast.sweep CONFIG --fresh --quiet`` run from ``tree``."""
    args = [sys.executable, "-m", "rrm_fast.sweep", str(config), "--fresh", "--quiet"]
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    run = subprocess.run(args, cwd=tree, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if run.returncode != 0:
        raise RuntimeError(f"{tree}: sweep failed: {run.stderr[-2000:]}")
    return seconds


def kernel_rates(tree: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    run = subprocess.run([sys.executable, "-c", KERNEL], cwd=tree, env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(run.stdout.strip().splitlines()[-1])


def two_workers(n_pairs: int, rounds: int = 6) -> str:
    """This tree alone: what a second worker gives the sweep, and what a second core gives
    the kernel. ``n_pairs`` alternating runs of the 24,000-value grid on 1 and 2 workers,
    then ``rounds`` of the batched kernel (eight WS cells, 1 m, ten mu, four batches) in one
    thread against two threads with twice the work, in this process."""
    import threading

    from benchmarks.run import TEN_MU, batch_cells
    from rrm_fast.model import batch_steps

    scratch = Path(tempfile.mkdtemp(prefix="rrm_release_"))
    configs = {}
    for w in (1, 2):
        configs[w] = scratch / f"large_{w}.yaml"
        configs[w].write_text(LARGE_GRID.replace("WORKERS", str(w)))
    sweep_seconds(ROOT, configs[2])  # compiles (or loads) the kernels, untimed
    pairs = []
    for i in range(n_pairs):
        t = {w: sweep_seconds(ROOT, configs[w]) for w in ((1, 2) if i % 2 == 0 else (2, 1))}
        pairs.append(t[1] / t[2])
        print(f"pair {i + 1}: 1 worker {t[1]:.1f} s, 2 workers {t[2]:.1f} s", flush=True)
    cells = [batch_cells("ws_cone", 1.0, TEN_MU) for _ in range(2)]
    batch_steps(cells[0], series=False)

    def work(c):
        for _ in range(4):
            batch_steps(c, series=False)

    threads = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        work(cells[0])
        one = time.perf_counter() - t0
        both = [threading.Thread(target=work, args=(c,)) for c in cells]
        t0 = time.perf_counter()
        for t in both:
            t.start()
        for t in both:
            t.join()
        threads.append(2 * one / (time.perf_counter() - t0))

    def spread(x):
        return f"median {statistics.median(x):.2f}x, {min(x):.2f}-{max(x):.2f}x"

    return (f"Two workers against one on the 24,000-value grid, {n_pairs} alternating pairs: "
            f"{spread(pairs)}. The batched kernel on two threads against one (twice the "
            f"work), {rounds} rounds: {spread(threads)}. This tree, {time.strftime('%Y-%m-%d')}.")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.release", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--commit", default=FIRST_RELEASE, help="the release to compare with")
    parser.add_argument("--repeats", type=int, default=3, help="runs per figure and tree")
    parser.add_argument("--current", metavar="REV", default=None,
                        help="measure this commit as the current tree (checked out like the "
                             "previous one; default: the working tree as it is)")
    parser.add_argument("--write", action="store_true", help="write benchmarks/release.md")
    parser.add_argument("--two-workers", type=int, metavar="PAIRS", default=0,
                        help="instead: this tree alone, PAIRS alternating 1/2-worker runs of "
                             "the large grid and the kernel's two-thread scaling")
    args = parser.parse_args(argv)
    if args.two_workers:
        print(two_workers(args.two_workers))
        return 0
    scratch = Path(tempfile.mkdtemp(prefix="rrm_release_"))
    old = checkout(args.commit, scratch / "old")
    new = checkout(args.current, scratch / "new") if args.current else ROOT
    trees = {"previous": old, "current": new}
    configs = {}
    for tree_name, tree in trees.items():
        for workers in (1, 2):
            path = scratch / f"large_{tree_name}_{workers}.yaml"
            path.write_text(LARGE_GRID.replace("WORKERS", str(workers))
                            .replace("large.nc", str(scratch / f"large_{tree_name}.nc")))
            configs[tree_name, workers] = path
        default = scratch / f"default_{tree_name}.yaml"
        default.write_text((tree / "configs" / "grid.yaml").read_text()
                           .replace("../out/grid.nc", str(scratch / f"grid_{tree_name}.nc"))
                           .replace("../rrm_fast/data", str(tree / "rrm_fast" / "data")))
        configs[tree_name, "default"] = default
        if tree_name == "current":  # the previous release has no model.audit key
            path = scratch / "large_current_2_no_audit.yaml"
            path.write_text(configs[tree_name, 2].read_text().replace(
                "geometry: deformed}", "geometry: deformed, audit: false}"))
            configs[tree_name, "no_audit"] = path
            # the current tree runs this grid in threads (in_process_seconds 60): the
            # same grid on a local dask cluster, as the previous release ran it
            path = scratch / "large_current_2_cluster.yaml"
            path.write_text(configs[tree_name, 2].read_text().replace(
                "workers: 2}", "workers: 2, in_process_seconds: 0}"))
            configs[tree_name, "cluster"] = path
    results = {name: {"default": [], "large_1": [], "large_2": []} for name in trees}
    results["current"]["large_2_no_audit"] = []
    results["current"]["large_2_cluster"] = []
    rates = {name: [] for name in trees}
    try:
        for name, tree in trees.items():  # compile and cache each tree's kernels, untimed
            sweep_seconds(tree, configs[name, "default"])
        for _ in range(args.repeats):  # alternate the trees so drift hits both alike
            for name, tree in trees.items():
                results[name]["default"].append(sweep_seconds(tree, configs[name, "default"]))
                for w in (1, 2):
                    results[name][f"large_{w}"].append(
                        sweep_seconds(tree, configs[name, w]))
                if (name, "no_audit") in configs:
                    results[name]["large_2_no_audit"].append(
                        sweep_seconds(tree, configs[name, "no_audit"]))
                    results[name]["large_2_cluster"].append(
                        sweep_seconds(tree, configs[name, "cluster"]))
                rates[name].append(kernel_rates(tree))
                print(name, {k: round(v[-1], 2) for k, v in results[name].items()},
                      flush=True)
    finally:
        for tree in {old, new} - {ROOT}:
            remove(tree)
    med = {n: {k: statistics.median(v) for k, v in r.items()} for n, r in results.items()}
    eps = {n: {k: statistics.median(r[k] for r in rs) for k in rs[0]}
           for n, rs in rates.items()}
    p, c = med["previous"], med["current"]
    lines = [
        f"Measured by `python -m benchmarks.release` against {args.commit}"
        + (f" (current: {args.current})" if args.current else "")
        + f", medians of {args.repeats} alternating runs after one untimed run of each "
        f"tree (compilation), on {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}.",
        "",
        "| figure | previous | current | current / previous |",
        "|---|---|---|---|",
        f"| default config end to end [s] | {p['default']:.2f} | {c['default']:.2f} | "
        f"{c['default'] / p['default']:.2f} |",
        f"| 24,000-value grid, 1 worker [s] | {p['large_1']:.1f} | {c['large_1']:.1f} | "
        f"{c['large_1'] / p['large_1']:.2f} |",
        f"| 24,000-value grid, 2 workers [s] | {p['large_2']:.1f} | {c['large_2']:.1f} | "
        f"{c['large_2'] / p['large_2']:.2f} |",
        f"| 24,000-value grid, 2 workers, current with model.audit: false [s] | "
        f"{p['large_2']:.1f} | {c['large_2_no_audit']:.1f} | "
        f"{c['large_2_no_audit'] / p['large_2']:.2f} |",
        f"| 24,000-value grid, 2 workers, current on a local dask cluster "
        f"(in_process_seconds: 0) [s] | {p['large_2']:.1f} | {c['large_2_cluster']:.1f} | "
        f"{c['large_2_cluster'] / p['large_2']:.2f} |",
        f"| 2 workers / 1 worker speed-up | {p['large_1'] / p['large_2']:.2f} | "
        f"{c['large_1'] / c['large_2']:.2f} | |",
        f"| one-cell kernel, one mu [element-steps/s] | {eps['previous']['one_mu']:.3g} | "
        f"{eps['current']['one_mu']:.3g} | {eps['current']['one_mu'] / eps['previous']['one_mu']:.2f} |",
        f"| one-cell kernel, one mu, energy audit off [element-steps/s] | "
        f"{eps['previous']['one_mu']:.3g} | {eps['current']['one_mu_no_audit']:.3g} | "
        f"{eps['current']['one_mu_no_audit'] / eps['previous']['one_mu']:.2f} |",
        f"| one-cell kernel, ten mu / one mu [time] | "
        f"{eps['previous']['ten_over_one']:.2f} | {eps['current']['ten_over_one']:.2f} | |",
    ]
    text = "\n".join(lines)
    print(text)
    if args.write:
        (ROOT / "benchmarks" / "release.md").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
