"""Running a sweep: plan the tasks, execute them on a dask scheduler, store the results.

:func:`plan` validates everything and batches the cells into tasks (what ``--dry-run``
prints); :func:`execute` runs a plan's missing tasks and writes the file. Schedulers:

- ``synchronous``: every task in this process, in order (debugging, tests);
- ``local`` (default): an embedded ``distributed.LocalCluster`` sized to the machine,
  worker processes with one thread each, ``NUMBA_NUM_THREADS=1``, bound to 127.0.0.1;
  its dashboard listens on a random 127.0.0.1 port (distributed cannot switch it off)
  and its link is printed when ``execution.dashboard`` is true;
- ``tcp://HOST:PORT``: an existing dask cluster (its workers need rrm_fast installed; the
  tasks carry the profile heights, so no shared disk is needed).

The client is the only writer: it checkpoints each task's results as they arrive and
writes the final NetCDF file.
"""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rrm_fast.errors import ConfigError, RRMError

from . import store
from .config import load_config
from .grid import (THROUGHPUT, build_grid, compute_cells, estimate_costs, make_tasks,
                   profile_length_check, resolve_profiles, warm_up)

__all__ = ["Outcome", "Plan", "execute", "plan", "run_sweep"]

MIN_TASK_SECONDS = 0.2  # below this, scheduling costs stop being small
TASKS_PER_WORKER = 8
PROBE_COST = 1e7  # about 10 ms: per-call overheads (~0.3 ms) stay small, the probe short


@dataclass
class Plan:
    """A validated sweep, ready to run: grid, costs, checkpoint and the missing tasks."""

    config: object
    output: Path
    grid: object
    costs: np.ndarray
    invalid: dict
    key: str
    scheduler: str
    workers: int | None
    store_profiles: bool
    target: float = 0.0
    throughput: float = THROUGHPUT
    probed: bool = False

    @property
    def n_workers_estimate(self) -> int:
        if self.scheduler == "synchronous":
            return 1
        return self.workers or os.cpu_count() or 1

    def tasks_for(self, cells) -> list:
        """Batch ``cells`` into tasks of about the plan's target cost."""
        return make_tasks(self.grid, cells, self.costs, self.target)

    def describe(self) -> str:
        """What ``--dry-run`` prints: grid size, tasks, element-steps, estimated time."""
        g = self.grid
        tasks = self.tasks_for(np.arange(g.n_cells))
        total = float(self.costs.sum())
        w = self.n_workers_estimate
        how = ("measured by a timed probe of one cell here" if self.probed
               else "a fixed figure: no cell could be timed")
        sizes = " x ".join(f"{d} {n}" for d, n in zip(g.dims, g.shape))
        mu = f" x mu_loc {g.n_mu} (in each kernel call)" if g.mu is not None else ""
        lines = [
            f"grid: {sizes}{mu} = {g.n_cells} cells ({g.n_cells * g.n_mu} Crr values)",
            f"profiles: {', '.join(sp.profile.name for sp in g.profiles)}",
            f"tasks: {len(tasks)} (about {self.target / self.throughput:.2g} s of compute each)",
            f"work: {total:.3g} element-steps (time steps x window slots, from prepare())",
            f"estimated run time: {total / self.throughput / w:.3g} s of compute on {w} "
            f"worker(s) at {self.throughput:.3g} element-steps/s per worker ({how}), plus "
            "a few seconds of cluster start-up",
            f"output: {self.output}",
        ]
        if self.invalid:
            lines.append(f"cells that will fail (rejected by prepare): {len(self.invalid)}; "
                         f"first: {next(iter(self.invalid.values()))}")
        return "\n".join(lines)


@dataclass
class Outcome:
    """What a run did: the Dataset, where it is, and the counts of the summary."""

    dataset: object
    path: Path
    n_cells: int
    n_tasks: int
    restored_cells: int
    computed_tasks: int
    computed_cells: int
    failed: Counter = field(default_factory=Counter)
    warnings: Counter = field(default_factory=Counter)
    wall_seconds: float = 0.0
    compute_seconds: float = 0.0
    busy_fraction: float = float("nan")
    workers: int = 1
    gap_seconds: float = 0.0

    @property
    def scheduling_share(self) -> float:
        """Idle gaps between a worker's tasks / kernel time [1]."""
        return self.gap_seconds / self.compute_seconds if self.compute_seconds else 0.0

    @property
    def n_failed(self) -> int:
        return sum(self.failed.values())

    def summary(self) -> str:
        """A few lines for stderr: counts, time, overhead, failures grouped by message."""
        lines = [
            f"rrm_fast.sweep: {self.n_cells} cells in {self.n_tasks} task(s): "
            f"{self.computed_tasks} task(s) computed ({self.computed_cells} cells), "
            f"{self.restored_cells} cells restored from the checkpoint; "
            f"{self.wall_seconds:.1f} s wall, {self.compute_seconds:.1f} s of kernel time"
            + (f" on {self.workers} worker(s); scheduling gaps between tasks "
               f"{100 * self.scheduling_share:.1f} % of the kernel time, workers busy "
               f"{100 * self.busy_fraction:.1f} % of the compute phase (the rest: first-task "
               "latency and the tail)" if math.isfinite(self.busy_fraction) else "") + "."
        ]
        if self.failed:
            lines.append(f"{self.n_failed} cell(s) FAILED (status = 2, message in the "
                         "variable 'error'):")
            for msg, n in self.failed.most_common(5):
                lines.append(f"  {n} x {msg}")
            if len(self.failed) > 5:
                lines.append(f"  ... and {len(self.failed) - 5} other message(s)")
        ds = self.dataset
        if ds is not None and "texture_note" in ds:
            for name, note in zip(ds.profile.values, ds.texture_note.values):
                if note:
                    lines.append(f"profile {name}: {note}")
        if self.warnings:
            msg, n = self.warnings.most_common(1)[0]
            lines.append(f"{sum(self.warnings.values())} cell(s) warned, e.g. {n} x {msg}")
        return "\n".join(lines)


def plan(config, *, scheduler=None, workers=None, output=None, store_profiles=None,
         probe=True) -> Plan:
    """Validate a config, load its profiles and build the grid and its costs.

    Parameters
    ----------
    config : str, os.PathLike, dict or SweepConfig
    scheduler : str, optional
        Overrides ``execution.scheduler``.
    workers : int, optional
        Overrides ``execution.workers``.
    output : str or os.PathLike, optional
        Overrides ``output`` (relative to the current directory).
    store_profiles : bool, optional
        Overrides ``store_profiles``.
    probe : bool
        Time one cell here to size the tasks and estimate the run time (about 0.3 s
        with the numba cache warm); False uses the fixed :data:`THROUGHPUT`.

    Returns
    -------
    Plan

    Raises
    ------
    rrm_fast.errors.RRMError
        Any invalid input, before anything is computed.
    """
    cfg = load_config(config)
    if scheduler is not None:
        from .config import Execution

        try:
            Execution(scheduler=scheduler)
        except Exception as exc:
            raise ConfigError(f"--scheduler: {exc.errors()[0]['msg'][len('Value error, '):]}"
                              ) from None
        cfg.execution.scheduler = scheduler
    if workers is not None:
        if int(workers) < 1:
            raise ConfigError(f"workers = {workers!r}: give at least 1 worker.")
        cfg.execution.workers = int(workers)
    if store_profiles is not None:
        cfg.store_profiles = bool(store_profiles)
    out = Path(output).resolve() if output is not None else cfg.output_path
    cfg.output = str(out)
    store.check_writable(out)
    profiles = resolve_profiles(cfg)
    grid = build_grid(cfg, profiles)
    costs, invalid = estimate_costs(grid)
    profile_length_check(grid, invalid)
    key = store.sweep_key(cfg.resolved(), profiles)
    p = Plan(cfg, out, grid, costs, invalid, key, cfg.execution.scheduler,
             cfg.execution.workers, cfg.store_profiles)
    if probe:
        p.throughput, p.probed = _probe(grid, costs, invalid)
    total = float(costs.sum())
    per_task = total / (TASKS_PER_WORKER * p.n_workers_estimate)
    p.target = min(max(per_task, MIN_TASK_SECONDS * p.throughput),
                   cfg.execution.task_seconds * p.throughput)
    return p


def _probe(grid, costs, invalid):
    """Element-steps per second of this machine, timing one cell.

    The cell is the largest one under PROBE_COST element-steps (about 10 ms), so that
    per-call overheads do not dominate and the probe stays short.
    """
    valid = np.flatnonzero(costs > 0)
    if valid.size == 0:
        return THROUGHPUT, False
    small = valid[costs[valid] <= PROBE_COST]
    cell = int(small[np.argmax(costs[small])] if small.size else valid[np.argmin(costs[valid])])
    from rrm_fast.model import prepare, run

    warm_up()
    p, params = grid.cell(cell)
    prof = grid.profiles[p].profile
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            setup = prepare(prof.z, prof.dx, checked=True, **params)
    except RRMError:
        return THROUGHPUT, False
    seconds = math.inf
    for _ in range(3):  # best of three: a busy machine should not shrink the tasks
        t0 = time.perf_counter()
        run(setup)
        seconds = min(seconds, time.perf_counter() - t0)
    if seconds <= 0:
        return THROUGHPUT, False
    return costs[cell] / seconds, True


def _progress(total, quiet, restored):
    if quiet or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="task", file=sys.stderr, dynamic_ncols=True,
                desc="sweep" + (f" ({restored} cells restored)" if restored else ""),
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} tasks "
                           "[{elapsed}<{remaining}{postfix}]")


def _local_cluster(workers):
    import logging
    import signal
    import threading

    from distributed import LocalCluster

    # Worker processes inherit an ignored SIGINT (Python keeps SIG_IGN at start-up), so a
    # Ctrl-C reaches only the client, which saves what is done and shuts them down;
    # otherwise every worker prints its own KeyboardInterrupt traceback.
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
            # distributed still serves the HTTP routes with dashboard_address=None (dask/
            # distributed issues 7207, 8136), on port 8787 and clashing with any other
            # cluster; a random loopback port is the way to keep it out of the way.
            dashboard_address="127.0.0.1:0",
            env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
            # only critical worker logs: a Ctrl-C or the end of a run can catch a worker
            # mid-transfer, and its CommClosedError traceback is noise; a task that fails
            # reaches the client through its future and is reported there
            silence_logs=logging.CRITICAL,
        )
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


def _connect(address, timeout):
    from distributed import Client

    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(
            f"no dask scheduler answers at {address} (waited {timeout:g} s: "
            f"{type(exc).__name__}). Start one (dask scheduler; dask worker {address}), "
            "fix --scheduler / execution.scheduler, or use --scheduler local."
        ) from None


def _run_tasks(p: Plan, tasks, on_result, on_task_error, progress, log):
    """Execute ``tasks`` on the plan's scheduler, calling ``on_result`` per finished task.

    Returns the number of workers used and the wall time of the compute phase [s].
    """
    g = p.grid
    params = {t.task_id: [g.cell(int(c))[1] for c in t.cells] for t in tasks}
    if p.scheduler == "synchronous":
        warm_up()
        t0 = time.perf_counter()
        for t in tasks:
            prof = g.profiles[t.profile].profile
            on_result(compute_cells(prof.z, prof.dx, params[t.task_id], t.cells))
            if progress is not None:
                progress.update(1)
        return 1, time.perf_counter() - t0

    from distributed import as_completed

    cluster = None
    if p.scheduler == "local":
        n = min(p.workers or os.cpu_count() or 1, max(len(tasks), 1))
        log(f"starting a local dask cluster: {n} worker process(es), 1 thread each")
        cluster = _local_cluster(n)
        from distributed import Client

        client = Client(cluster)
        if p.config.execution.dashboard:
            log(f"dashboard: {client.dashboard_link}")
    else:
        client = _connect(p.scheduler, p.config.execution.connect_timeout)
    futures = []
    try:
        n_workers = len(client.scheduler_info().get("workers", {})) or 1
        if p.scheduler != "local":
            log(f"connected to {p.scheduler}: {n_workers} worker(s)")
        client.run(warm_up)  # compile before the clock starts: the phase times scheduling
        used = sorted({t.profile for t in tasks})
        heights = {i: client.scatter(g.profiles[i].profile.z, broadcast=False) for i in used}
        t0 = time.perf_counter()
        by_key = {}
        # largest first (dask runs earlier submissions first): the tail stays short
        for t in sorted(tasks, key=lambda t: -t.cost):
            prof = g.profiles[t.profile].profile
            fut = client.submit(compute_cells, heights[t.profile], prof.dx, params[t.task_id],
                                t.cells, key=f"rrm-{p.key[:8]}-{int(t.cells[0])}", pure=False,
                                retries=1)
            by_key[fut.key] = t
            futures.append(fut)
        for fut in as_completed(futures):
            t = by_key[fut.key]
            try:
                result = fut.result()
            except Exception as exc:  # the task itself died (worker lost, ...)
                on_task_error(t, f"task failed on the cluster: {type(exc).__name__}: {exc}")
            else:
                on_result(result)
            fut.release()
            if progress is not None:
                progress.update(1)
        return n_workers, time.perf_counter() - t0
    finally:
        for fut in futures:
            fut.cancel()
        client.close()
        if cluster is not None:
            cluster.close()


def execute(p: Plan, *, fresh=False, quiet=True, log=None) -> Outcome:
    """Run the missing cells of a plan, checkpointing as results arrive; write the file.

    Parameters
    ----------
    p : Plan
    fresh : bool
        Discard an existing checkpoint instead of resuming it.
    quiet : bool
        No progress bar.
    log : callable, optional
        Receives one-line progress messages (default: print to stderr unless quiet).

    Returns
    -------
    Outcome
    """
    if log is None:
        def log(msg):
            if not quiet:
                print(msg, file=sys.stderr, flush=True)
    wall0 = time.perf_counter()
    g = p.grid
    checkpoint = store.Checkpoint(p.output, p.key)
    shards = checkpoint.open(fresh=fresh)
    results = store.CellResults(g.n_cells, g.n_mu)
    for shard in shards:
        results.fill(shard)
    restored = int(results.done.sum())
    todo = np.flatnonzero(~results.done)
    tasks = p.tasks_for(todo)
    n_all_tasks = len(p.tasks_for(np.arange(g.n_cells)))
    if restored:
        log(f"resuming from {checkpoint.dir}: {restored} of {g.n_cells} cells restored, "
            f"{len(todo)} to compute in {len(tasks)} task(s)")
    compute_seconds = [0.0]
    computed_cells = [0]
    spans = []

    def on_result(result):
        spans.append((str(result["worker"]), float(result["started"]),
                      float(result["finished"])))
        checkpoint.save(result)
        results.fill(result)
        compute_seconds[0] += float(result["seconds"])
        computed_cells[0] += len(result["cells"])
        if progress is not None:
            progress.set_postfix_str(
                f"{computed_cells[0] / max(time.perf_counter() - wall0, 1e-9):.1f} cells/s",
                refresh=False)

    def on_task_error(task, message):
        results.fail(task.cells, message)

    if tasks and p.scheduler.startswith("tcp://"):
        # a dead address is reported before a progress bar is drawn
        _connect(p.scheduler, p.config.execution.connect_timeout).close()
    progress = _progress(len(tasks), quiet, restored)
    try:
        n_workers, phase = (_run_tasks(p, tasks, on_result, on_task_error, progress, log)
                            if tasks else (1, 0.0))
    except KeyboardInterrupt:
        if progress is not None:
            progress.close()
        saved = int(results.done.sum())
        raise KeyboardInterruptWithState(
            f"interrupted: {saved} of {g.n_cells} cells are saved in {checkpoint.dir}; "
            "rerun the same command to compute only the rest.") from None
    finally:
        if progress is not None:
            progress.close()
    ds = store.build_dataset(g, results, resolved=p.config.resolved(), key=p.key,
                             source=p.config.source, store_profiles=p.store_profiles)
    store.write_netcdf(ds, p.output)
    if results.done.all():
        checkpoint.remove()
    failed = Counter(str(e) for e in results.error if e)
    warned = Counter(str(w) for w in results.warning if w)
    busy = (compute_seconds[0] / (phase * n_workers)) if phase > 0 else float("nan")
    return Outcome(ds, p.output, g.n_cells, n_all_tasks, restored, len(tasks),
                   computed_cells[0], failed, warned, time.perf_counter() - wall0,
                   compute_seconds[0], busy, n_workers, _gaps(spans))


def _gaps(spans) -> float:
    """Idle time between consecutive tasks of the same worker [s]: the scheduling cost.

    (The wait for a worker's first task and the idle tail after its last one are
    start-up and load balance, reported by ``busy_fraction`` instead.)
    """
    total = 0.0
    by_worker = {}
    for worker, start, end in spans:
        by_worker.setdefault(worker, []).append((start, end))
    for runs in by_worker.values():
        runs.sort()
        total += sum(max(0.0, b[0] - a[1]) for a, b in zip(runs, runs[1:]))
    return total


class KeyboardInterruptWithState(KeyboardInterrupt):
    """Ctrl-C during a sweep; the message says what is saved and how to resume."""


def run_sweep(config, *, fresh=False, scheduler=None, workers=None, quiet=True,
              output=None):
    """Run a sweep and return its Dataset (the notebook entry point).

    Parameters
    ----------
    config : str, os.PathLike, dict or SweepConfig
        A YAML file, a mapping with the same content, or a loaded config.
    fresh : bool
        Discard an existing checkpoint instead of resuming it.
    scheduler : str, optional
        ``"local"``, ``"synchronous"`` or ``"tcp://HOST:PORT"``; default from the config.
    workers : int, optional
        Worker processes of the local cluster; default: one per core.
    quiet : bool
        No progress bar and no messages.
    output : str or os.PathLike, optional
        The NetCDF file to write; default from the config.

    Returns
    -------
    xarray.Dataset
        The Crr field, as written to the output file.
    """
    p = plan(config, scheduler=scheduler, workers=workers, output=output)
    outcome = execute(p, fresh=fresh, quiet=quiet)
    if not quiet:
        print(outcome.summary(), file=sys.stderr)
    return outcome.dataset
