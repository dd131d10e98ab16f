"""End-to-end sweep figures for the benchmark suite.

Cells per second for the bundled default config and for a larger grid (>= 10,000 cells,
about a minute on one worker) with 1 and 2 local workers; start-up (cluster, imports,
loading the compiled kernel) is the wall time of a one-cell sweep on the same scheduler,
reported apart and subtracted (the best of two, after one run that pays this process's
imports). Each sweep figure is the run of median wall time among three. Peak memory is the largest sum of the resident set sizes of
this process and all its children (the dask workers), sampled every 0.2 s.
"""

from __future__ import annotations

import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PAGE = os.sysconf("SC_PAGE_SIZE")


def _children(pid):
    """All descendants of ``pid`` (Linux /proc)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                parents[int(entry)] = int(fields[1])
            except (OSError, IndexError, ValueError):
                pass
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _rss(pid):
    try:
        with open(f"/proc/{pid}/statm") as f:
            return int(f.read().split()[1]) * PAGE
    except (OSError, IndexError, ValueError):
        return 0


class PeakMemory:
    """Samples the summed RSS of this process tree in a thread while in the block."""

    def __init__(self, every=0.2):
        self.every, self.peak, self._stop = every, 0, threading.Event()

    def _run(self):
        me = os.getpid()
        while not self._stop.is_set():
            total = _rss(me) + sum(_rss(p) for p in _children(me))
            self.peak = max(self.peak, total)
            self._stop.wait(self.every)

    def __enter__(self):
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def large_config(output, length=1.2, quick=False):
    """A grid of 7 surrogate surfaces x 10 K x 12 C x 12 V = 10,080 cells (3 mu each)."""
    surfaces = ["Tile", "E1", "E2", "A", "M2", "F", "M1"]
    n = (3, 3, 3) if quick else (10, 12, 12)
    return {
        "output": str(output),
        "model": {"kinematics": "patch", "geometry": "deformed", "mu_loc": 1e-3},
        "tire": {"radius": 0.029, "width": 0.060, "load": 130.67, "speed": 4.31},
        "rubber": {"K": 3e8, "C": 1e4},
        "profiles": [{"surrogate": s, "length": 0.2 if quick else length, "dx": 5e-5,
                      "seed": 1} for s in surfaces],
        "sweep": {
            "K": {"start": 1e8, "stop": 1e9, "num": n[0], "spacing": "log"},
            "C": {"start": 1e3, "stop": 3e4, "num": n[1], "spacing": "log"},
            "speed": {"start": 1.0, "stop": 20.0, "num": n[2]},
            "mu_loc": [0.0, 1e-3, 1e-2],
        },
    }


def one_cell_config(output):
    return {
        "output": str(output),
        "tire": {"radius": 0.029, "width": 0.060, "load": 130.67, "speed": 4.31},
        "rubber": {"K": 3e8, "C": 1e4},
        "model": {"mu_loc": 1e-3},
        "profiles": [{"surrogate": "E1", "length": 0.2, "dx": 5e-5, "seed": 1}],
    }


def _run(config, workers, tmp):
    from rrm_fast.sweep.execute import execute, plan

    with PeakMemory() as mem:
        t0 = time.perf_counter()
        p = plan(config, scheduler="local", workers=workers, output=tmp / "out.nc")
        outcome = execute(p, fresh=True, quiet=True)
        wall = time.perf_counter() - t0
    return {"cells": outcome.n_cells, "tasks": outcome.n_tasks, "wall_s": wall,
            "task_compute_s": outcome.compute_seconds, "peak_rss_bytes": mem.peak,
            "failed": outcome.n_failed}


def _median_run(config, workers, tmp, repeats):
    """The run of median wall time among ``repeats`` (all walls kept)."""
    runs = sorted((_run(config, workers, tmp) for _ in range(repeats)),
                  key=lambda r: r["wall_s"])
    r = dict(runs[len(runs) // 2])
    r["walls_s"] = [x["wall_s"] for x in runs]
    r["peak_rss_bytes"] = max(x["peak_rss_bytes"] for x in runs)
    return r


def sweep_figures(quick=False, repeats=3) -> dict:
    """Run the end-to-end figures; returns a dict with a ``markdown`` paragraph."""
    res = {}
    repeats = 1 if quick else repeats
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _run(one_cell_config(tmp / "one.nc"), 1, tmp)  # imports, numba cache: not start-up
        startup = {w: min(_run(one_cell_config(tmp / "one.nc"), w, tmp)["wall_s"]
                          for _ in range(2)) for w in (1, 2)}
        res["startup_s"] = startup
        default = _median_run(ROOT / "configs" / "grid.yaml", 2, tmp, repeats)
        default["cells_per_s"] = default["cells"] / (default["wall_s"] - startup[2])
        res["default"] = default
        large = {}
        for w in (1, 2):
            r = _median_run(large_config(tmp / "large.nc", quick=quick), w, tmp, repeats)
            r["compute_wall_s"] = r["wall_s"] - startup[w]
            r["cells_per_s"] = r["cells"] / r["compute_wall_s"]
            # share of the workers' time (after start-up) not spent computing cells
            r["outside_compute"] = 1.0 - r["task_compute_s"] / (w * r["compute_wall_s"])
            large[w] = r
            print({"workers": w, **r}, flush=True)
        res["large"] = large
        speedup = large[2]["cells_per_s"] / large[1]["cells_per_s"]
        res["speedup_2_workers"] = speedup
    d, l1, l2 = res["default"], large[1], large[2]
    res["markdown"] = "\n".join([
        "| sweep | cells | workers | wall [s] | start-up [s] | cells/s | time outside "
        "the cell computations | peak memory, all processes |",
        "|---|---|---|---|---|---|---|---|",
        f"| default (`configs/grid.yaml`) | {d['cells']} | 2 | {d['wall_s']:.1f} | "
        f"{startup[2]:.1f} | {d['cells_per_s']:.0f} | - | {d['peak_rss_bytes'] / 2**20:.0f} MiB |",
    ] + [
        f"| large grid | {r['cells']} | {w} | {r['wall_s']:.1f} | {startup[w]:.1f} | "
        f"{r['cells_per_s']:.0f} | {100 * r['outside_compute']:.1f} % | "
        f"{r['peak_rss_bytes'] / 2**20:.0f} MiB |" for w, r in ((1, l1), (2, l2))
    ] + ["", f"Two workers turn {speedup:.2f}x the cells per second of one on the large grid "
             "(start-up excluded; it is the wall time of a one-cell sweep). Sweep rows are "
             f"the median of {repeats} runs; their wall times: default "
             + ", ".join(f"{x:.1f}" for x in d["walls_s"]) + " s; large grid, 1 worker "
             + ", ".join(f"{x:.1f}" for x in l1["walls_s"]) + " s; 2 workers "
             + ", ".join(f"{x:.1f}" for x in l2["walls_s"]) + " s."])
    return res
