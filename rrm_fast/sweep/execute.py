"""Running a sweep: plan the tasks, execute them on a dask scheduler, store the results.

:func:`plan` validates everything and batches the cells into tasks (what ``--dry-run``
prints); :func:`execute` runs a plan's missing tasks and writes the file. Schedulers:

- ``synchronous``: every task in this process, in order (debugging, tests);
- ``local`` (default): an embedded ``distributed.LocalCluster`` sized to the machine,
  worker processes with one thread each, ``NUMBA_NUM_THREADS=1``, bound to 127.0.0.1;
  its dashboard listens on a random 127.0.0.1 port (distributed cannot switch it off)
  and its link is printed when ``execution.dashboard`` is true;
- ``tcp://HOST:PORT``: an existing dask cluster (its workers need rrm_fast installed; the
  tasks carry the profile heights, so no shared disk is needed);
- ``slurm``, ``pbs``, ``sge``, ``lsf``: a dask-jobqueue cluster whose workers are batch
  jobs (:mod:`.hpc`), then run as ``tcp://``.

The client is the only writer: it checkpoints each task's results as they arrive and
writes the final NetCDF file, holding the output's lock (:class:`store.OutputLock`) from
before the checkpoint is opened until the file is written.

Faults. A profile's heights are a task of their own (sent once, by value), not scattered
data, so when the worker holding them dies dask recomputes them like any lost result; a
task whose worker died is sent again, at most :data:`MAX_SENDS` times (the scheduler
itself retries it ``distributed.scheduler.allowed-failures`` times per send), and only then
are its cells failed. At most :data:`IN_FLIGHT_PER_WORKER` tasks per worker are on the
cluster at a time, so a huge grid never floods the scheduler. Losing the scheduler, or
every worker for :data:`NO_WORKERS_SECONDS`, ends the run with :class:`ClusterLostError`
(the command line exits 3); finished tasks are in the checkpoint.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
import threading
import time
import uuid
import warnings
from collections import Counter, deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rrm_fast.errors import ConfigError, RRMError
from rrm_fast.profiles import naming

from . import hpc, store
from .config import load_config
from .grid import (THROUGHPUT, build_grid, compute_cells, estimate_costs, make_tasks,
                   profile_length_check, resolve_profiles, warm_up)

__all__ = ["ClusterLostError", "Outcome", "Plan", "execute", "plan", "run_sweep"]

MIN_TASK_SECONDS = 0.2  # below this, scheduling costs stop being small
TASKS_PER_WORKER = 8
PROBE_COST = 1e7  # about 10 ms: per-call overheads (~0.3 ms) stay small, the probe short
CELL_OVERHEAD_SECONDS = 2e-4  # a cell's time outside the kernel (prepare, results) [s]
COMPILE_NOTICE_SECONDS = 3.0  # a kernel load this long is numba compiling: say so
COMPILE_NOTICE = ("compiling the kernels with numba (once after an install or an update, "
                  "then cached): up to about half a minute")
MAX_SENDS = 3  # sends of a task whose worker died before its cells are failed
IN_FLIGHT_PER_WORKER = 4  # tasks on the cluster per worker (at least MIN_IN_FLIGHT)
MIN_IN_FLIGHT = 32
NO_WORKERS_SECONDS = 60.0  # a cluster without any worker this long is lost
HEALTH_SECONDS = 5.0  # how often the number of workers is checked [s]
LARGE_RUN_SECONDS = 600.0  # a run estimated longer than this is announced
DONE = ("finished", "error", "cancelled")  # states of a future that result() answers


class ClusterLostError(RRMError):
    """The dask scheduler, or every worker, was lost during a run (exit status 3)."""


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
    sections: dict = field(default_factory=dict)  # store.section_hashes
    reported_workers: int | None = None  # what a tcp:// scheduler said (use_scheduler_workers)
    probe_cell: int | None = None  # the cell the probe timed (it warms up the workers)

    @property
    def n_workers_estimate(self) -> int:
        if self.scheduler == "synchronous":
            return 1
        if self.reported_workers is not None and self.scheduler.startswith("tcp://"):
            return max(self.reported_workers, 1)
        if self.scheduler in hpc.JOBQUEUE and not self.workers:  # one job
            return hpc.processes_per_job(self.config.execution.jobqueue, self.scheduler)
        return self.workers or os.cpu_count() or 1

    def size_tasks(self) -> None:
        """Set the target cost of a task: 1/8 of a worker's share of the grid, within
        MIN_TASK_SECONDS and ``execution.task_seconds``."""
        per_task = float(self.costs.sum()) / (TASKS_PER_WORKER * self.n_workers_estimate)
        self.target = min(max(per_task, MIN_TASK_SECONDS * self.throughput),
                          self.config.execution.task_seconds * self.throughput)

    def use_scheduler_workers(self, n: int) -> None:
        """Estimate for the ``n`` workers a tcp:// scheduler reports (at least one)."""
        self.reported_workers = int(n)
        self.size_tasks()

    def tasks_for(self, cells) -> list:
        """Batch ``cells`` into tasks of about the plan's target cost."""
        return make_tasks(self.grid, cells, self.costs, self.target,
                          CELL_OVERHEAD_SECONDS * self.throughput)

    def runs_in_process(self, tasks) -> bool:
        """Whether ``tasks`` run in this process (no cluster is started for them).

        ``synchronous`` always; ``local`` when their estimated compute on the threads
        it would use is below ``execution.in_process_seconds`` and no dashboard is asked
        for (it is the cluster's).
        """
        if self.scheduler == "synchronous":
            return True
        return (self.scheduler == "local" and not self.config.execution.dashboard
                and self.in_process_estimate(tasks) < self.config.execution.in_process_seconds)

    def in_process_estimate(self, tasks) -> float:
        """Compute time of ``tasks`` on the threads a local run would use [s]."""
        return sum(t.cost for t in tasks) / self.throughput / self._local_threads(tasks)

    def _local_threads(self, tasks) -> int:
        return min(self.workers or os.cpu_count() or 1, max(len(tasks), 1))

    def estimated_seconds(self, cells=None) -> float:
        """Compute time of ``cells`` (default all) on the plan's workers [s]."""
        costs = self.costs if cells is None else self.costs[cells]
        total = float(costs.sum()) / self.throughput + CELL_OVERHEAD_SECONDS * costs.size
        return total / self.n_workers_estimate

    def describe(self, fresh=False, overwrite=False) -> str:
        """What ``--dry-run`` prints: grid size, tasks, element-steps, estimated time,
        and what a run (with ``fresh`` / ``overwrite``) would do with an existing
        checkpoint or output."""
        g = self.grid
        tasks = self.tasks_for(np.arange(g.n_cells))
        total = float(self.costs.sum())
        w = self.n_workers_estimate
        src = ""
        if self.reported_workers is not None and self.scheduler.startswith("tcp://"):
            src = (" (as the scheduler reports)" if self.reported_workers >= 1 else
                   " (the scheduler reports none yet)")
        how = ("measured by a timed probe of one cell here" if self.probed
               else "a fixed figure: no cell could be timed")
        if self.runs_in_process(tasks):
            start = "; the run goes in this process: no cluster to start"
        elif self.scheduler == "local":
            start = "; plus a few seconds of cluster start-up"
        elif self.scheduler in hpc.JOBQUEUE:
            start = "; plus the jobs' wait in the batch queue and their start-up"
        else:  # a running tcp:// cluster
            start = ""
        sizes = " x ".join(f"{d} {n}" for d, n in zip(g.dims, g.shape))
        mu = f" x mu_loc {g.n_mu} (in each kernel call)" if g.mu is not None else ""
        lines = [
            f"grid: {sizes}{mu} = {g.n_cells} cells ({g.n_cells * g.n_mu} Crr values)",
            f"profiles: {', '.join(sp.profile.name for sp in g.profiles)}",
            f"tasks: {len(tasks)} (about {self.target / self.throughput:.2g} s of compute each)",
            f"work: {total:.3g} element-steps (time steps x window slots"
            + (" x tread rows" if g.n_rows else "")
            + (f" x {g.runs_per_cell:g} simulations per cell for the self-heating balance, "
               "an estimate" if g.self_heating is not None else "") + ", from prepare())",
            f"estimated run time: {self.estimated_seconds():.3g} s of compute on {w} "
            f"worker(s){src} at {self.throughput:.3g} element-steps/s per worker ({how}); "
            "kernel time only, scaled from that one cell (cells of other sizes, kinematics "
            "or rubber can run slower), without numba compilation (tens of seconds on a "
            f"cold cache) and without writing the file{start}",
            f"output: {self.output}",
        ]
        if self.invalid:
            lines.append(f"cells that will fail (rejected by prepare): {len(self.invalid)}; "
                         f"first: {self.invalid.first()}")
        lines += self._existing_notes(fresh, overwrite)
        seconds = self.estimated_seconds()
        if seconds > LARGE_RUN_SECONDS:
            lines.append(f"note: a long run (about {_duration(seconds)} of compute); the "
                         "checkpoint keeps finished tasks, so it can be stopped and resumed")
        return "\n".join(lines)

    def _existing_notes(self, fresh, overwrite) -> list:
        """What a run would do with an existing checkpoint and output (as execute does)."""
        notes = []
        ck = store.Checkpoint(self.output, self.key, self.sections).inspect()
        if ck is not None:
            state, text = ck
            if fresh:
                notes.append(f"note: {text}: {_flag('fresh')} given, a run discards it and "
                             "computes every cell")
            elif state == "ours":
                notes.append(f"note: {text}: a run resumes it, computing only the missing "
                             f"cells ({_flag('fresh')} starts over)")
            else:
                notes.append(f"note: {text}: a run refuses it unless {_flag('fresh')}")
                return notes  # the run stops there: the output does not matter
        foreign = store.foreign_output(self.output, self.key, self.sections)
        if foreign:
            if fresh or overwrite:
                given = _flag("fresh" if fresh else "overwrite")
                notes.append(f"note: {foreign}: {given} given, a run replaces it")
            elif ck is not None:  # this sweep's checkpoint: resumed, then written there
                notes.append(f"note: {foreign}: a run resuming this sweep's checkpoint "
                             "replaces it")
            else:
                notes.append(f"note: {foreign}: a run refuses it unless "
                             f"{_flag('overwrite')} or {_flag('fresh')}")
        return notes


def _flag(option: str) -> str:
    """A switch of :func:`execute` as the interface names it: ``--fresh`` / ``fresh=True``."""
    return naming.choose(f"{option}=True", cli=f"--{option}")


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
    checkpoint_problems: list = field(default_factory=list)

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
            " (compiled before timing)"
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
         probe=True, max_cells=None, log=None) -> Plan:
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
    max_cells : int, optional
        Overrides ``execution.max_cells``, the largest grid accepted (``--max-cells``).
    log : callable, optional
        Gets one line if the probe waits on numba compiling the kernels (the first run
        after an install); None: silent.

    Returns
    -------
    Plan

    Raises
    ------
    rrm_fast.errors.RRMError
        Any invalid input, before anything is computed.
    """
    with naming.interface("config"):  # a config's messages name its YAML keys
        cfg = load_config(config, max_cells=max_cells)
    if scheduler is not None:
        from .config import Execution

        try:
            Execution(scheduler=scheduler)
        except Exception as exc:
            flag = naming.choose(f"scheduler={scheduler!r}", cli="--scheduler")
            raise ConfigError(f"{flag}: {exc.errors()[0]['msg'][len('Value error, '):]}"
                              ) from None
        cfg.execution.scheduler = scheduler
    try:  # the jobqueue keys of the scheduler that runs (cores and memory given)
        hpc.check_options(cfg.execution.scheduler, cfg.execution.jobqueue, complete=True)
    except ValueError as exc:
        flag = naming.choose(f"scheduler={scheduler!r}", cli=f"--scheduler {scheduler}")
        raise ConfigError(str(exc) if scheduler is None else f"{flag}: {exc}") from None
    if workers is not None:
        from .config import MAX_WORKERS

        named = naming.choose(f"workers={workers!r}", cli=f"--workers {workers}")
        if int(workers) < 1:
            raise ConfigError(f"{named}: give at least 1 worker.")
        if int(workers) > MAX_WORKERS:
            raise ConfigError(f"{named}: at most {MAX_WORKERS} worker processes.")
        cfg.execution.workers = int(workers)
    if store_profiles is not None:
        cfg.store_profiles = bool(store_profiles)
    raw = str(output) if output is not None else cfg.output
    if raw.endswith(("/", os.sep)) or (os.altsep and raw.endswith(os.altsep)):
        raise ConfigError(f"output {raw!r} ends with a separator, so it names a directory: "
                          f"give a file name such as {raw.rstrip('/' + os.sep) + '/grid.nc'!r}.")
    out = Path(output).resolve() if output is not None else cfg.output_path
    cfg.output = str(out)
    store.check_writable(out)
    with naming.interface("config"):  # a profile entry's options are YAML keys
        profiles = resolve_profiles(cfg)
    try:
        cfg.check_size(len(profiles))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    grid = build_grid(cfg, profiles)
    costs, invalid = estimate_costs(grid)
    profile_length_check(grid, invalid)
    key = store.sweep_key(cfg.resolved(), profiles)
    p = Plan(cfg, out, grid, costs, invalid, key, cfg.execution.scheduler,
             cfg.execution.workers, cfg.store_profiles,
             sections=store.section_hashes(cfg.resolved(), profiles))
    if probe:
        with _compile_notice(log):
            p.throughput, p.probed, p.probe_cell = _probe(grid, costs, invalid)
    p.size_tasks()
    return p


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 172800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


_compile_said = threading.Event()  # the notice is given once per process


def _say_compiling(log):
    if not _compile_said.is_set():
        _compile_said.set()
        log(COMPILE_NOTICE)


@contextlib.contextmanager
def _compile_notice(log):
    """Say what a silent wait is if what runs inside takes over COMPILE_NOTICE_SECONDS:
    the first load of the compiled kernels after an install compiles them (about 6 s for
    the one-cell kernel, 16 s for the batched one on this project's 2-core VM). Once per
    process: the notice's "up to about half a minute" is for both."""
    if log is None:
        yield
        return
    timer = threading.Timer(COMPILE_NOTICE_SECONDS, _say_compiling, args=(log,))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def _probe(grid, costs, invalid):
    """Element-steps per second of this machine, timing one cell.

    The cell is the largest one under PROBE_COST element-steps (about 10 ms), so that
    per-call overheads do not dominate and the probe stays short. It times one
    simulation (a self-heating cell counts ``grid.runs_per_cell`` of them).
    """
    if not (costs > 0).any():
        return THROUGHPUT, False, None
    small = np.where(costs <= PROBE_COST, costs, 0.0)  # (one temporary the size of costs)
    cell = int(np.argmax(small))
    if small[cell] <= 0.0:  # no valid cell is small: the cheapest one
        del small
        cell = int(np.argmin(np.where(costs > 0, costs, np.inf)))
    from .grid import prepare_cell, run_cell

    p, params = grid.cell(cell)
    prof = grid.profiles[p].profile
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            setup = prepare_cell(prof.z, prof.dx, params)
            # untimed: loads (or compiles) the kernel this cell runs, and no other (the
            # batched one is loaded where cells compute: a cluster run's client needs
            # none, and loading one costs about 0.2 s)
            run_cell(setup)
    except RRMError:
        return THROUGHPUT, False, None
    seconds = math.inf
    for _ in range(3):  # best of three: a busy machine should not shrink the tasks
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run_cell(setup)
        seconds = min(seconds, time.perf_counter() - t0)
    if seconds <= 0:
        return THROUGHPUT, False, cell
    return costs[cell] / grid.runs_per_cell / seconds, True, cell


def _warm_cell(z, dx, params):
    """Compile (or load) the kernels one cell of this grid uses, in this process.

    :func:`warm_up` compiles the Kelvin-Voigt line kernels only; an areal strip or Prony
    arms use others, whose compilation would otherwise count as the first task's kernel
    time.
    """
    from .grid import prepare_cell, run_cell

    warm_up(z)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            run_cell(prepare_cell(z, dx, params))
        except RRMError:  # the probe cell failed: the first task compiles instead
            pass


def _warm_args(p: Plan):
    """(z, dx, params) of the plan's probe cell, or None without one."""
    if p.probe_cell is None:
        return None
    i, params = p.grid.cell(p.probe_cell)
    prof = p.grid.profiles[i].profile
    return prof.z, prof.dx, params


def _warm_here(p: Plan) -> None:
    args = _warm_args(p)
    warm_up() if args is None else _warm_cell(*args)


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
            hpc.restore_sigint(previous)


def _connect(address, timeout):
    try:
        return hpc.new_client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(
            f"no dask scheduler answers at {address} (waited {timeout:g} s: "
            f"{type(exc).__name__}). Start one (dask scheduler; dask worker {address}), "
            + naming.choose("fix scheduler= / execution.scheduler, or use scheduler='local'.",
                            cli="fix --scheduler / execution.scheduler, or use --scheduler "
                                "local.")
        ) from None


def _heights(z):
    """The task that holds a profile's heights on the cluster (sent once, by value)."""
    return z


@contextlib.contextmanager
def _quiet_distributed():
    """Silence distributed's (and tornado's) loggers in this process during a run.

    A lost scheduler or worker makes them log a traceback per reconnection attempt; the
    run reports the fault itself, once.
    """
    names = ["distributed", "tornado"] + [n for n in logging.root.manager.loggerDict
                                          if n.startswith(("distributed.", "tornado."))]
    saved = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for n, level in saved.items():
            logging.getLogger(n).setLevel(level)


def _connection_lost(client, exc=None) -> bool:
    """Whether the client has lost its scheduler (not just one task or worker)."""
    if client.status not in ("running", "newly-created"):
        return True
    return exc is not None and "scheduler-connection-lost" in str(exc)


def _workers(client) -> set:
    """The addresses of the cluster's workers now (a restarted worker has a new one)."""
    return set(client.scheduler_info(n_workers=-1).get("workers", {}))


def _run_threads(p: Plan, tasks, n, estimate, on_result, on_task_error, progress, log):
    """A small local sweep in ``n`` threads of this process: no cluster to start.

    The kernels release the GIL, so the threads compute in parallel; results are taken
    (and checkpointed) here in the calling thread, as they finish.
    """
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

    g = p.grid
    log(f"running in this process: {n} thread(s) (estimated compute {estimate:.2g} s, "
        "below execution.in_process_seconds)")
    with _compile_notice(log):  # compile before the clock starts
        _warm_here(p)
    t0 = time.perf_counter()
    pool = ThreadPoolExecutor(n, thread_name_prefix="rrm-sweep")
    try:
        pending = {}
        for t in sorted(tasks, key=lambda t: -t.cost):
            prof = g.profiles[t.profile].profile
            pending[pool.submit(compute_cells, prof.z, prof.dx, g.cell_params(t.cells),
                                t.cells, g.self_heating, g.audit)] = t
        while pending:
            done, _ = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for fut in done:
                t = pending.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:  # compute_cells records cell errors itself
                    on_task_error(t, f"task failed: {type(exc).__name__}: {exc}")
                else:
                    on_result(result)
                if progress is not None:
                    progress.update(1)
    finally:  # on Ctrl-C: drop what has not started, let the running tasks end
        pool.shutdown(wait=True, cancel_futures=True)
    return n, time.perf_counter() - t0


def _run_tasks(p: Plan, tasks, on_result, on_task_error, progress, log, closing=None):
    """Execute ``tasks`` on the plan's scheduler, calling ``on_result`` per finished task.

    Returns the number of workers used and the wall time of the compute phase [s]. After
    a run that completed, a cluster is shut down in a thread appended to ``closing`` (the
    caller joins it) when that is a list; otherwise, and after any error, here.

    Raises
    ------
    ClusterLostError
        The scheduler was lost, or the cluster had no worker for NO_WORKERS_SECONDS.
    """
    g = p.grid
    if p.scheduler == "local" and p.runs_in_process(tasks):
        return _run_threads(p, tasks, p._local_threads(tasks), p.in_process_estimate(tasks),
                            on_result, on_task_error, progress, log)
    if p.scheduler == "synchronous":
        with _compile_notice(log):
            _warm_here(p)
        t0 = time.perf_counter()
        for t in tasks:
            prof = g.profiles[t.profile].profile
            on_result(compute_cells(prof.z, prof.dx, g.cell_params(t.cells), t.cells,
                                    g.self_heating, g.audit))
            if progress is not None:
                progress.update(1)
        return 1, time.perf_counter() - t0

    from distributed import wait

    cluster = None
    with _quiet_distributed():
        if p.scheduler == "local":
            n = min(p.workers or os.cpu_count() or 1, max(len(tasks), 1))
            log(f"starting a local dask cluster: {n} worker process(es), 1 thread each")
            try:
                cluster = _local_cluster(n)
            except RuntimeError as exc:
                if "failed to start" not in str(exc):
                    raise
                import __main__

                # the workers import the main module; a script without the guard runs its
                # sweep again in each of them, and they die
                raise ConfigError(
                    "the local dask cluster's worker processes failed to start. If this sweep "
                    f"runs from a script ({getattr(__main__, '__file__', 'the main module')}), "
                    "put the sweep under  if __name__ == \"__main__\":  (worker processes "
                    "import the script again); or run it with execution.scheduler: "
                    "synchronous."
                ) from None
            client = hpc.new_client(cluster, set_as_default=False)
            if p.config.execution.dashboard:
                log(f"dashboard: {client.dashboard_link}")
        elif p.scheduler in hpc.JOBQUEUE:  # submits the jobs, waits for a first worker
            cluster, client = hpc.start(p, log)
        else:
            client = _connect(p.scheduler, p.config.execution.connect_timeout)
        pending = {}  # future -> task
        completed = False
        try:
            _start_writer_imports()  # the cluster is up: while its workers compute
            with client.as_current():
                known = _workers(client)  # workers seen at the last check
                left = set()  # and those that have left since the run began
                n_workers = len(known) or 1
                if "://" in p.scheduler:
                    log(f"connected to {p.scheduler}: {n_workers} worker(s)")
                try:  # compile before the clock starts: the phase times scheduling
                    args = _warm_args(p)
                    client.run(warm_up) if args is None else client.run(_warm_cell, *args)
                except Exception:  # a worker lost meanwhile compiles on its first task
                    if _connection_lost(client):
                        raise
                run = uuid.uuid4().hex[:8]  # keys of this run: no clash with another client
                heights = {}
                sends = Counter()
                lost = Counter()

                def send(t):
                    h = heights.get(t.profile)
                    if h is None or h.status in ("error", "cancelled"):
                        # new key: the heights of a failed send are gone for good
                        h = heights[t.profile] = client.submit(
                            _heights, g.profiles[t.profile].profile.z, pure=False,
                            key=f"rrm-z-{run}-{t.profile}-{sends[('z', t.profile)]}")
                        sends[("z", t.profile)] += 1
                    sends[t.task_id] += 1
                    fut = client.submit(
                        compute_cells, h, g.profiles[t.profile].profile.dx,
                        g.cell_params(t.cells), t.cells, g.self_heating, g.audit, pure=False,
                        key=f"rrm-{p.key[:8]}-{run}-{int(t.cells[0])}-{sends[t.task_id]}")
                    pending[fut] = t

                # largest first (dask runs earlier submissions first): the tail stays short
                queue = deque(sorted(tasks, key=lambda t: -t.cost))
                in_flight = max(MIN_IN_FLIGHT, IN_FLIGHT_PER_WORKER * n_workers)
                no_workers_since, checked = None, time.monotonic()
                t0 = time.perf_counter()
                while queue or pending:
                    while queue and len(pending) < in_flight:
                        send(queue.popleft())
                    try:
                        wait(list(pending), timeout=min(2.0, HEALTH_SECONDS),
                             return_when="FIRST_COMPLETED")
                    except TimeoutError:
                        pass
                    except Exception as exc:  # cancelled futures are handled one by one
                        if _connection_lost(client, exc):
                            raise ClusterLostError(_lost_message(p)) from None
                    if _connection_lost(client):
                        raise ClusterLostError(_lost_message(p))
                    # ("lost": in memory on a worker that died; dask computes it again)
                    for fut in [f for f in pending if f.status in DONE]:
                        t = pending[fut]
                        try:
                            result = fut.result(timeout=HEALTH_SECONDS)
                        except TimeoutError:  # lost meanwhile: it stays pending
                            continue
                        except Exception as exc:  # the task died with its worker, ...
                            del pending[fut]
                            if _connection_lost(client, exc):
                                raise ClusterLostError(_lost_message(p)) from None
                            reason = f"{type(exc).__name__}: {store.os_reason(exc)}"
                            lost[reason] += 1
                            fut.release()
                            if sends[t.task_id] < MAX_SENDS:
                                queue.appendleft(t)  # again, before the rest
                                continue
                            on_task_error(t, f"task failed on the cluster {MAX_SENDS} times "
                                             f"(its worker died or it was lost): {reason}")
                        else:
                            del pending[fut]
                            on_result(result)
                            fut.release()
                        if progress is not None:
                            progress.update(1)
                    now = time.monotonic()
                    if pending and now - checked > HEALTH_SECONDS:  # no workers left?
                        checked = now
                        current = _workers(client)
                        left |= known - current
                        known, alive = current, len(current)
                        if alive:  # workers that join later (batch jobs) get tasks too
                            no_workers_since = None
                            n_workers = max(n_workers, alive)
                            in_flight = max(in_flight, IN_FLIGHT_PER_WORKER * alive)
                        elif no_workers_since is None:
                            no_workers_since = now
                        elif now - no_workers_since > NO_WORKERS_SECONDS:
                            raise ClusterLostError(
                                f"the dask cluster at {p.scheduler} has had no worker for "
                                f"{NO_WORKERS_SECONDS:.0f} s (its workers died or were "
                                "stopped" + (", or their jobs reached their walltime"
                                             if p.scheduler in hpc.JOBQUEUE else "") + ")")
                left |= known - _workers(client)
                if left:  # dask computed their unfinished tasks again, unasked
                    log(f"{len(left)} worker(s) left the cluster during the run (died or were "
                        "stopped); dask computed their unfinished tasks again")
                if lost:
                    log(f"{sum(lost.values())} task send(s) failed on the cluster (e.g. "
                        f"{lost.most_common(1)[0][0][:120]}); each task is sent up to "
                        f"{MAX_SENDS} times")
                completed = True
                return n_workers, time.perf_counter() - t0
        finally:
            if not _connection_lost(client):
                for fut in pending:
                    fut.cancel()

            def shut_down():
                try:
                    client.close(timeout=10)
                except Exception:  # a lost scheduler: nothing to close cleanly
                    pass
                if cluster is not None:  # a jobqueue cluster cancels its jobs
                    hpc.close(cluster) if p.scheduler in hpc.JOBQUEUE else cluster.close()

            if completed and closing is not None:
                closing.append(threading.Thread(target=shut_down, name="rrm-close"))
                closing[-1].start()
            else:
                shut_down()


def _lost_message(p: Plan) -> str:
    where = (f"at {p.scheduler}" if "://" in p.scheduler
             else f"of the {p.scheduler} dask cluster (in this process)")
    return f"lost the dask scheduler {where} during the run"


def execute(p: Plan, *, fresh=False, overwrite=False, quiet=True, log=None) -> Outcome:
    """Run the missing cells of a plan, checkpointing as results arrive; write the file.

    Parameters
    ----------
    p : Plan
    fresh : bool
        Discard an existing checkpoint instead of resuming it (and replace the output).
    overwrite : bool
        Replace an existing output written by another config (without it, such an output
        is refused: ConfigError). The same config's own output is always replaced.
    quiet : bool
        No progress bar.
    log : callable, optional
        Receives one-line progress messages (default: print to stderr unless quiet).

    Returns
    -------
    Outcome

    Raises
    ------
    rrm_fast.errors.ConfigError
        The output exists and was written by another config (without ``overwrite`` or
        ``fresh``), or the checkpoint by another sweep (without ``fresh``).
    store.OutputBusyError
        Another live run holds the output. (In a worker process that imports a script
        without its main guard, where the script's own run holds it: SystemExit(1), so
        that only the script's run reports, once.)
    store.StorageError
        A shard or the file cannot be written (the shards saved before are kept).
    ClusterLostError
        The dask scheduler, or every worker, was lost (the shards saved are kept).
    KeyboardInterruptWithState
        Ctrl-C (the shards saved are kept).
    """
    if log is None:
        def log(msg):
            if not quiet:
                from tqdm import tqdm

                # above a progress bar, if one is drawn, not inside its line
                tqdm.write(msg, file=sys.stderr)
    lock = store.OutputLock(p.output)
    try:
        lock.acquire()
    except store.OutputBusyError:
        if _main_reimported():
            # A worker of the local cluster that this sweep is starting, importing the
            # script without its main guard: the run would end here with a traceback in
            # every worker. Exit quietly instead; the sweep's own process then reports the
            # workers' failure to start in one message that names the guard.
            raise SystemExit(1) from None
        raise
    try:
        return _execute_locked(p, fresh, quiet, log, overwrite)
    finally:
        lock.release()


def _main_reimported() -> bool:
    """Whether this call comes from the top level of the main script that a spawned child
    process (a local cluster's worker, say) runs again while it starts: multiprocessing
    runs it as ``__mp_main__``, before the child knows its parent. Such a script has no
    ``if __name__ == "__main__":`` guard around its sweep."""
    frame = sys._getframe(1)
    while frame is not None:
        if (frame.f_code.co_name == "<module>"
                and frame.f_globals.get("__name__") == "__mp_main__"):
            return True
        frame = frame.f_back
    return False


def _import_writer():
    """Import what writing the result needs (about a second): xarray, netCDF4, and
    dask.array, which xarray imports when it builds a Dataset, to recognise chunked
    arrays (0.2 s of the default config's 0.33 s build_dataset), and distributed, which
    dask imports when xarray's to_netcdf asks for the active scheduler (0.27 s)."""
    import netCDF4  # noqa: F401
    import xarray  # noqa: F401

    try:
        import dask.array  # noqa: F401
        import distributed  # noqa: F401
    except ImportError:  # (xarray and dask then skip them too)
        pass


_WRITER_IMPORTS = threading.Lock()
_writer_imports = []


def _start_writer_imports():
    """Import the writer's modules in a thread, once per process, while cells compute
    (the kernels release the GIL). Not during a cluster's start: the client's own
    imports and the start-up would wait for the GIL it holds."""
    with _WRITER_IMPORTS:
        if not _writer_imports:
            thread = threading.Thread(target=_import_writer, name="rrm-import", daemon=True)
            thread.start()
            _writer_imports.append(thread)


def _execute_locked(p: Plan, fresh, quiet, log, overwrite=False) -> Outcome:
    wall0 = time.perf_counter()
    g = p.grid
    for path in store.remove_stale_temporaries(p.output):
        log(f"removed {path.name}, left by a run killed while writing {p.output.name}")
    checkpoint = store.Checkpoint(p.output, p.key, p.sections)
    if not (fresh or overwrite or checkpoint.has_results):  # (a checkpoint checks its key)
        store.check_output(p.output, p.key, p.sections)
    shards = checkpoint.open(fresh=fresh, n_cells=g.n_cells, n_mu=g.n_mu)
    results = store.CellResults(g.n_cells, g.n_mu, g.n_rows,
                                heating=g.self_heating is not None)
    for shard in shards:
        results.fill(shard)
    problems = list(checkpoint.problems)
    for problem in problems:
        log(f"checkpoint: {problem}")
    restored = int(results.done.sum())
    todo = np.flatnonzero(~results.done)
    tasks = p.tasks_for(todo)
    n_all_tasks = len(p.tasks_for(np.arange(g.n_cells)))
    if restored:
        log(f"resuming from {checkpoint.dir}: {restored} of {g.n_cells} cells restored, "
            f"{len(todo)} to compute in {len(tasks)} task(s)")
    if tasks and p.estimated_seconds(todo) > LARGE_RUN_SECONDS:
        log(f"a long run: {len(todo)} cells in {len(tasks)} task(s), about "
            f"{_duration(p.estimated_seconds(todo))} of compute on {p.n_workers_estimate} "
            "worker(s) (estimate); Ctrl-C keeps the finished tasks, rerun to resume")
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

    def saved():  # what is on disk, even if a Ctrl-C came between a save and its fill
        return f"{checkpoint.saved_cells} of {g.n_cells} cells are saved in {checkpoint.dir}"

    if tasks and p.scheduler.startswith("tcp://"):
        # a dead address is reported before a progress bar is drawn
        _connect(p.scheduler, p.config.execution.connect_timeout).close()
    if tasks and p.scheduler in hpc.JOBQUEUE:  # so is a missing qsub / sbatch
        hpc.check_submit(p.scheduler)
    progress = _progress(len(tasks), quiet, restored)
    if not tasks or p.runs_in_process(tasks):
        _start_writer_imports()
    closing = []  # the cluster's shutdown, in a thread while the file is written
    try:
        n_workers, phase = (_run_tasks(p, tasks, on_result, on_task_error, progress, log,
                                       closing) if tasks else (1, 0.0))
    except KeyboardInterrupt:
        if progress is not None:
            progress.close()
        raise KeyboardInterruptWithState(
            f"interrupted: {saved()}; rerun the same command to compute only the rest."
        ) from None
    except store.StorageError as exc:
        raise store.StorageError(
            f"{exc} {saved()}: free some space (or make the directory writable again) and "
            "rerun the same command to compute only the rest.") from None
    except ClusterLostError as exc:
        raise ClusterLostError(
            f"{exc}. {saved()}: restart the cluster (or use --scheduler local) and rerun "
            "the same command to compute only the rest.") from None
    finally:
        if progress is not None:
            progress.close()
    try:
        ds = store.build_dataset(g, results, sections=p.sections,
                                 resolved=p.config.resolved(), key=p.key,
                                 source=p.config.source, store_profiles=p.store_profiles)
        store.write_netcdf(ds, p.output)
    except store.StorageError as exc:
        raise store.StorageError(
            f"{exc} Every finished cell is kept in {checkpoint.dir}: free some space (or "
            "make the directory writable again) and rerun the same command to write the "
            "file without computing again.") from None
    finally:
        for thread in closing:
            thread.join()
    if results.done.all():
        checkpoint.remove()
    failed = Counter(str(e) for e in results.error if e)
    warned = Counter(str(w) for w in results.warning if w)
    busy = (compute_seconds[0] / (phase * n_workers)) if phase > 0 else float("nan")
    return Outcome(ds, p.output, g.n_cells, n_all_tasks, restored, len(tasks),
                   computed_cells[0], failed, warned, time.perf_counter() - wall0,
                   compute_seconds[0], busy, n_workers, _gaps(spans), problems)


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
              output=None, overwrite=False):
    """Run a sweep and return its Dataset (the notebook entry point).

    Parameters
    ----------
    config : str, os.PathLike, dict or SweepConfig
        A YAML file, a mapping with the same content, or a loaded config.
    fresh : bool
        Discard an existing checkpoint instead of resuming it.
    scheduler : str, optional
        ``"local"``, ``"synchronous"``, ``"tcp://HOST:PORT"`` or a batch system
        (``"slurm"``, ``"pbs"``, ``"sge"``, ``"lsf"``); default from the config.
    workers : int, optional
        Worker processes of the local cluster (default: one per core), or of a batch
        system's jobs (default: one job).
    quiet : bool
        No progress bar and no messages.
    output : str or os.PathLike, optional
        The NetCDF file to write; default from the config.
    overwrite : bool
        Replace an existing output written by another config (refused otherwise, unless
        ``fresh``); the same config's own output is always replaced.

    Returns
    -------
    xarray.Dataset
        The Crr field, as written to the output file.
    """
    p = plan(config, scheduler=scheduler, workers=workers, output=output)
    outcome = execute(p, fresh=fresh, overwrite=overwrite, quiet=quiet)
    if not quiet:
        print(outcome.summary(), file=sys.stderr)
    return outcome.dataset
