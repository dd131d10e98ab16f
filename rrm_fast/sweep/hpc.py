"""Batch-system clusters for the sweep (SLURM, PBS, SGE, LSF) through dask-jobqueue.

``execution.scheduler: slurm | pbs | sge | lsf`` runs the dask scheduler in this process
and its workers as batch jobs; ``execution.jobqueue`` holds the keyword arguments of the
dask-jobqueue cluster class (``cores``, ``memory`` per job, ``processes``, ``walltime``,
``queue``, ``account``, ``job_extra_directives``, ...), checked against that class's
signature, and ``execution.workers`` is the number of dask worker processes to start
(in jobs of ``processes`` each; default one job). The run then is the ``tcp://`` one: the
tasks carry the profile heights, so the compute nodes need rrm_fast installed (the
workers run the submitting Python unless ``jobqueue.python`` says otherwise) but no
shared disk.

Every exit path closes the cluster, which cancels its jobs (:func:`close`).
"""

from __future__ import annotations

import contextlib
import inspect
import logging
import math
import re
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time

from rrm_fast.errors import ConfigError

__all__ = ["JOBQUEUE", "check_options", "close", "describe_jobs", "start"]

# scheduler word -> (dask-jobqueue cluster class, the command that lists its jobs)
JOBQUEUE = {
    "slurm": ("SLURMCluster", "squeue"),
    "pbs": ("PBSCluster", "qstat"),
    "sge": ("SGECluster", "qstat"),
    "lsf": ("LSFCluster", "bjobs"),
}
# keyword arguments of the cluster classes that rrm_fast sets itself, or that dask-jobqueue
# has renamed (it still takes them, with a FutureWarning): what to write instead
RESERVED = {
    "n_workers": "the number of worker processes is execution.workers",
    "name": "rrm_fast names the workers", "scheduler": "rrm_fast sets it",
    "job_cls": "rrm_fast sets it", "scheduler_cls": "rrm_fast sets it",
    "loop": "rrm_fast sets it", "asynchronous": "rrm_fast sets it",
    "silence_logs": "rrm_fast sets it",
    "dashboard_address": "give it as scheduler_options: {dashboard_address: ...}",
    "host": "give it as scheduler_options: {host: ...}",
    "extra": "renamed worker_extra_args", "job_extra": "renamed job_extra_directives",
    "env_extra": "renamed job_script_prologue", "header_skip": "renamed job_directives_skip",
}
# the worker processes compute with dask's threads; numba and BLAS stay single-threaded
# (the local cluster sets the same, see STYLE.md)
# batch-system words for a key, and the key they are here
SYNONYMS = {"partition": "queue", "time": "walltime", "mem": "memory",
            "cpus_per_task": "cores"}
# options that are lists of lines or arguments (a string would be split into characters)
LIST_KEYS = ("job_extra_directives", "job_script_prologue", "worker_extra_args",
             "job_directives_skip")
WORKER_ENV = "export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1"
POLL_SECONDS = 0.5
CANCEL_SECONDS = 30.0


def _dask_jobqueue():
    """Import dask_jobqueue, keeping this process's SIGINT handler.

    dask-jobqueue 0.9.0 replaces the SIGINT handler by ``sys.exit()`` when imported
    (dask/dask-jobqueue issue 696, fixed after 0.9.0): Ctrl-C would end the run with exit
    status 0, without saying what is saved. Its import also fails outside the main thread.
    """
    if "dask_jobqueue" in sys.modules:
        return sys.modules["dask_jobqueue"]
    if threading.current_thread() is not threading.main_thread():
        raise ConfigError("plan a batch-system sweep (execution.scheduler slurm, pbs, sge, "
                          "lsf, or execution.jobqueue) in the main thread: dask-jobqueue sets a "
                          "signal handler when it is imported, which only the main thread may.")
    previous = signal.getsignal(signal.SIGINT)
    try:
        import dask_jobqueue
    finally:
        restore_sigint(previous)
    return dask_jobqueue


def restore_sigint(previous) -> None:
    """Put back the SIGINT handler ``previous`` (from signal.signal or getsignal); None,
    a handler set outside Python, cannot be put back: Python's own takes its place."""
    signal.signal(signal.SIGINT, signal.default_int_handler if previous is None else previous)


@contextlib.contextmanager
def sigint_deferred():
    """Hold a Ctrl-C (SIGINT) back until the block ends, then raise KeyboardInterrupt.

    For the construction of distributed's clients and clusters: one interrupted half-way
    is an object no name holds, which a run cannot close, and whose finaliser at exit
    waits forever on an event loop that has stopped. A second Ctrl-C is not held back.
    Outside the main thread (no signal handlers there) the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []

    def hold(signum, frame):
        if caught:
            raise KeyboardInterrupt
        caught.append(signum)

    previous = signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        restore_sigint(previous)
    if caught:
        raise KeyboardInterrupt


def new_client(target, **kwargs):
    """A distributed Client of ``target`` (an address or a cluster) that Ctrl-C cannot
    leave half-built: an interrupt during its start closes it, then is raised."""
    from distributed import Client

    client = None
    try:
        with sigint_deferred():
            client = Client(target, **kwargs)
    except KeyboardInterrupt:
        if client is not None:
            client.close(timeout=10)
        raise
    return client


def cluster_class(scheduler: str):
    """The dask-jobqueue cluster class of a scheduler word (``"slurm"`` ...)."""
    return getattr(_dask_jobqueue(), JOBQUEUE[scheduler][0])


def _keys(scheduler: str) -> set:
    """Keyword arguments of the scheduler's cluster and job classes (their __init__s)."""
    cls = cluster_class(scheduler)
    keys = set()
    for owner in (*cls.__mro__, *cls.job_cls.__mro__):
        if "__init__" in vars(owner) and owner.__module__.startswith("dask_jobqueue"):
            for name, par in inspect.signature(owner.__init__).parameters.items():
                if name != "self" and par.kind in (par.POSITIONAL_OR_KEYWORD,
                                                   par.KEYWORD_ONLY):
                    keys.add(name)
    return keys


def allowed_keys(scheduler: str) -> list:
    """The ``execution.jobqueue`` keys of a scheduler (every jobqueue one if not one)."""
    words = [scheduler] if scheduler in JOBQUEUE else list(JOBQUEUE)
    keys = set().union(*(_keys(w) for w in words)) - set(RESERVED)
    if "account" in keys and len(words) == 1:
        keys.discard("project")  # SLURM, PBS: renamed account
    return sorted(keys)


def check_options(scheduler: str, options: dict, *, complete=False) -> None:
    """Check the keys of ``execution.jobqueue`` against the cluster class of ``scheduler``.

    Parameters
    ----------
    scheduler : str
        The scheduler word; for one that is not a batch system (``local``, ...) the keys
        are checked against every jobqueue class (the mapping is used with ``--scheduler``).
    options : dict
        The ``execution.jobqueue`` mapping.
    complete : bool
        Also require ``cores`` and ``memory`` (per job) unless dask's jobqueue
        configuration gives them.

    Raises
    ------
    ValueError
        A message naming the key (``execution.jobqueue.KEY: ...``) and the fix.
    """
    if not options and not (complete and scheduler in JOBQUEUE):
        return
    from .config import _unknown

    allowed = allowed_keys(scheduler)
    what = (f"dask_jobqueue.{JOBQUEUE[scheduler][0]} keyword" if scheduler in JOBQUEUE
            else "dask-jobqueue keyword")
    for key in options:
        if key in allowed:
            continue
        where = f"execution.jobqueue.{key}"
        if key in RESERVED or (key == "project" and "account" in allowed):
            hint = RESERVED.get(key, "renamed account")
            raise ValueError(f"{where}: not taken here ({hint}).")
        if SYNONYMS.get(key) in allowed:
            raise ValueError(f"{where}: unknown {what} {key!r}: that batch-system option "
                             f"is the key {SYNONYMS[key]!r} here.")
        raise ValueError(f"{where}: {_unknown(key, allowed, what)}")
    for key in ("cores", "processes"):
        value = options.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < 1):
            raise ValueError(f"execution.jobqueue.{key}: give a whole number >= 1 (per job), "
                             f"got {value!r:.60}.")
    cores, processes = options.get("cores"), options.get("processes")
    if cores is not None and processes is not None and processes > cores:
        raise ValueError(f"execution.jobqueue.processes = {processes}: at most cores = {cores} "
                         "(each dask worker process of a job has at least one core).")
    for key in LIST_KEYS:
        value = options.get(key)
        if value is not None and not (isinstance(value, list)
                                      and all(isinstance(v, str) for v in value)):
            raise ValueError(f"execution.jobqueue.{key}: give a list of strings, e.g. "
                             f"{key}: [\"--exclusive\"] (got {value!r:.60}).")
    if complete and scheduler in JOBQUEUE:
        import dask

        section = options.get("config_name") or scheduler
        missing = [k for k in ("cores", "memory") if options.get(k) is None
                   and dask.config.get(f"jobqueue.{section}.{k}", None) is None]
        if missing:
            raise ValueError(
                f"execution.jobqueue: give {' and '.join(missing)} (per job), e.g. "
                f"jobqueue: {{cores: 4, memory: 8GB, processes: 4, walltime: '01:00:00'}}.")


def processes_per_job(options: dict, scheduler: str) -> int:
    """Dask worker processes in one job (dask-jobqueue's default: about sqrt(cores))."""
    import dask

    _dask_jobqueue()  # its defaults in dask.config

    section = options.get("config_name") or scheduler
    processes = options.get("processes") or dask.config.get(
        f"jobqueue.{section}.processes", None)
    if processes:
        return max(int(processes), 1)
    from distributed.deploy.local import nprocesses_nthreads

    cores = options.get("cores") or dask.config.get(f"jobqueue.{section}.cores", None) or 1
    return max(int(nprocesses_nthreads(int(cores))[0]), 1)


def make_cluster(scheduler: str, options: dict, *, dry_run=False):
    """The dask-jobqueue cluster of ``execution.jobqueue``, with no job submitted yet.

    Its scheduler runs in this process (a random dashboard port unless
    ``scheduler_options.dashboard_address`` says otherwise).

    Raises
    ------
    rrm_fast.errors.ConfigError
        The class refuses an option (its message quoted), or the job's submit command
        is not on PATH (unless ``dry_run``).
    """
    try:
        check_options(scheduler, options, complete=True)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    cls = cluster_class(scheduler)
    if not dry_run:
        check_submit(scheduler)
    kwargs = dict(options)
    kwargs["scheduler_options"] = {"dashboard_address": ":0",
                                   **(options.get("scheduler_options") or {})}
    kwargs["job_script_prologue"] = [WORKER_ENV, *(options.get("job_script_prologue") or [])]
    cluster = None
    try:
        with sigint_deferred():  # (a cluster cut short by Ctrl-C cannot be closed)
            cluster = cls(silence_logs=logging.CRITICAL, **kwargs)
    except KeyboardInterrupt:
        if cluster is not None:
            cluster.close()
        raise
    except (TypeError, ValueError, KeyError, OSError, ArithmeticError) as exc:
        text = " ".join(str(exc).split())
        raise ConfigError(f"execution.jobqueue: dask_jobqueue.{cls.__name__} refuses the "
                          f"options: {text[:400]}") from None
    return cluster


def check_submit(scheduler: str) -> None:
    """Raise ConfigError if the batch system's submit command (qsub, sbatch, ...) is not
    on PATH: no job could be submitted."""
    submit = cluster_class(scheduler).job_cls.submit_command
    if shutil.which(shlex.split(submit)[0]) is None:
        from rrm_fast.profiles import naming

        raise ConfigError(
            f"execution.scheduler {scheduler}: {submit} is not on PATH, so no job can be "
            f"submitted: run the sweep where {scheduler} jobs are submitted (a login node), "
            "or use " + naming.choose("scheduler='local'", cli="--scheduler local") + ".")


def describe_jobs(p) -> str:
    """What ``--dry-run`` adds for a batch system: the jobs and the job script.

    The cluster's scheduler is started here (its address is in the script) and closed;
    nothing is submitted.
    """
    options = p.config.execution.jobqueue
    cluster = make_cluster(p.scheduler, options, dry_run=True)
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    per_job = processes_per_job(options, p.scheduler)
    n = p.workers or per_job
    submit = cluster_class(p.scheduler).job_cls.submit_command
    lines = [f"scheduler: {p.scheduler} (dask_jobqueue.{JOBQUEUE[p.scheduler][0]}): "
             f"{math.ceil(n / per_job)} job(s) of {per_job} dask worker process(es), "
             f"submitted with {submit}; the job script (a run gives each job its own "
             "worker name, and its scheduler its own port):"]
    lines += ["    " + line if line else "" for line in script.rstrip().splitlines()]
    if shutil.which(shlex.split(submit)[0]) is None:
        lines.append(f"note: {submit} is not on PATH here: run the sweep where "
                     f"{p.scheduler} jobs are submitted.")
    return "\n".join(lines)


def _submit_failure(exc) -> str:
    """The submit command's own words from dask-jobqueue's RuntimeError."""
    text = str(exc)
    match = re.search(r"stderr:\s*(.*)", text, re.S)
    reason = (match.group(1) if match else text).strip() or text
    return " ".join(reason.split())[:400]


def start(p, log):
    """Create the plan's jobqueue cluster, submit its jobs and wait for the first worker.

    Returns
    -------
    (cluster, client)
        The cluster (close it with :func:`close`) and a client connected to it.

    Raises
    ------
    rrm_fast.errors.ConfigError
        The options are refused, a submission fails (the command's message quoted), or no
        worker starts within ``execution.start_timeout``; the cluster is closed then.
    """
    ex = p.config.execution
    options = ex.jobqueue
    per_job = processes_per_job(options, p.scheduler)
    n = p.workers or per_job
    jobs = math.ceil(n / per_job)
    cluster = make_cluster(p.scheduler, options)
    client = None
    try:
        # the spec of `jobs` jobs, then submit them here (what scale() schedules on the
        # loop): a failing submission is raised, not logged as a never-retrieved error
        while len(cluster.worker_spec) < jobs:
            cluster.worker_spec.update(cluster.new_worker_spec())
        submit = cluster.job_cls.submit_command
        try:
            cluster.sync(cluster._correct_state)
        except RuntimeError as exc:
            raise ConfigError(f"execution.scheduler {p.scheduler}: {submit} failed: "
                              f"{_submit_failure(exc)}") from None
        ids = ", ".join(sorted((str(w.job_id) for w in cluster.workers.values()),
                               key=lambda job: (len(job), job)))
        timeout = ex.start_timeout
        log(f"submitted {jobs} {p.scheduler} job(s) ({ids}) for {jobs * per_job} dask worker "
            f"process(es); waiting up to {timeout:g} s for the first worker "
            "(execution.start_timeout)")
        client = new_client(cluster, set_as_default=False)
        if ex.dashboard:
            log(f"dashboard: {client.dashboard_link}")
        deadline = time.monotonic() + timeout
        while not client.scheduler_info(n_workers=-1).get("workers"):
            if time.monotonic() > deadline:
                status = JOBQUEUE[p.scheduler][1]
                raise ConfigError(
                    f"no worker started within {timeout:g} s (execution.start_timeout) of "
                    f"submitting {p.scheduler} job(s) {ids}; check {status} (still queued? "
                    "raise execution.start_timeout) and the job's log (jobqueue."
                    "log_directory, or the batch system's output file): a worker that "
                    f"cannot reach the scheduler at {cluster.scheduler_address}, or a "
                    "python without rrm_fast on the compute node (jobqueue.python), never "
                    "registers. The jobs are cancelled.")
            time.sleep(POLL_SECONDS)
        return cluster, client
    except BaseException:  # a refusal, the timeout, Ctrl-C: cancel what was submitted
        if client is not None:
            client.close(timeout=10)
        close(cluster)
        raise


def close(cluster) -> None:
    """Close a jobqueue cluster and cancel its jobs, also after a failed start."""
    jobs = [w.job_id for w in cluster.workers.values() if getattr(w, "job_id", None)]
    # a job whose submission failed has nothing to cancel, and distributed's close
    # refuses a worker that never started
    for name in [n for n, w in cluster.workers.items() if not getattr(w, "job_id", None)]:
        del cluster.workers[name]
    try:
        cluster.close(timeout=CANCEL_SECONDS)
    except Exception:  # cancel the jobs ourselves: none may outlive the run
        cancel = shlex.split(cluster.job_cls.cancel_command)
        for job in jobs:
            try:
                subprocess.run([*cancel, str(job)], capture_output=True,
                               timeout=CANCEL_SECONDS, check=False)
            except (OSError, subprocess.SubprocessError):
                pass
