"""Batch systems through dask-jobqueue, end to end with a stand-in SLURM.

The stand-in ``sbatch``, ``squeue`` and ``scancel`` (Python scripts put first on PATH) run
a submitted job script as a background process of this machine, so the real
dask-jobqueue code path submits, starts real dask workers, and cancels them.
"""

import copy
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

import rrm_fast.sweep as sweep
from rrm_fast.sweep.__main__ import main

from helpers import assert_in, sigint_as_from_a_terminal

STUB = '''#!{python}
"""Stand-in for {name} (tests/sweep/test_jobqueue.py): jobs run on this machine."""
import os, signal, subprocess, sys
from pathlib import Path

state = Path({state!r})
name = Path(sys.argv[0]).name
mode = (state / "mode").read_text().strip()
if name == "sbatch":
    if mode == "fail":
        sys.exit("sbatch: error: invalid partition specified: nosuch")
    script = Path(sys.argv[-1]).read_text()  # the caller deletes its file: keep a copy
    job = 100
    while True:  # the cluster submits its jobs concurrently
        try:
            fd = os.open(state / f"{{job}}.sh", os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            break
        except FileExistsError:
            job += 1
    os.write(fd, script.encode())
    os.close(fd)
    if mode == "run":
        log = open(state / f"slurm-{{job}}.out", "w")
        proc = subprocess.Popen(["bash", str(state / f"{{job}}.sh")], stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        (state / f"{{job}}.pid").write_text(str(proc.pid))
    print(f"Submitted batch job {{job}}")  # what dask-jobqueue parses
elif name == "scancel":
    for job in sys.argv[1:]:
        with open(state / "scancel.log", "a") as f:
            f.write(job + "\\n")
        (state / f"{{job}}.cancelled").touch()
        pid = state / f"{{job}}.pid"
        if pid.exists():
            try:
                os.killpg(int(pid.read_text()), signal.SIGTERM)
            except ProcessLookupError:
                pass
elif name == "squeue":
    print("JOBID PARTITION NAME ST")
    for script in sorted(state.glob("*.sh")):
        job = script.stem
        if (state / f"{{job}}.cancelled").exists():
            continue
        pid = state / f"{{job}}.pid"
        if not pid.exists():
            print(f"{{job}} batch dask-worker PD")
            continue
        try:
            os.kill(int(pid.read_text()), 0)
        except ProcessLookupError:
            continue  # ended
        print(f"{{job}} batch dask-worker R")
'''


class FakeSlurm:
    """The stand-in's state directory: the job scripts, pids and cancellations."""

    def __init__(self, root):
        self.state = root / "slurm-state"
        self.bin = root / "slurm-bin"
        self.state.mkdir()
        self.bin.mkdir()
        self.set_mode("run")
        for name in ("sbatch", "squeue", "scancel"):
            path = self.bin / name
            path.write_text(STUB.format(python=sys.executable, name=name,
                                        state=str(self.state)))
            path.chmod(0o755)

    def set_mode(self, mode):
        """run: start the job; queued: it never starts; fail: sbatch refuses it."""
        (self.state / "mode").write_text(mode)

    def jobs(self) -> list:
        return sorted(p.stem for p in self.state.glob("*.sh"))

    def scripts(self) -> list:
        return [p.read_text() for p in sorted(self.state.glob("*.sh"))]

    def cancelled(self) -> list:
        log = self.state / "scancel.log"
        return sorted(log.read_text().split()) if log.exists() else []

    def queue(self) -> list:
        out = subprocess.run([str(self.bin / "squeue")], capture_output=True, text=True,
                             check=True).stdout
        return out.splitlines()[1:]

    def pids(self) -> list:
        return [int(p.read_text()) for p in self.state.glob("*.pid")]


@pytest.fixture
def fake_slurm(tmp_path, monkeypatch):
    slurm = FakeSlurm(tmp_path)
    monkeypatch.setenv("PATH", f"{slurm.bin}{os.pathsep}{os.environ['PATH']}")
    yield slurm
    for pid in slurm.pids():  # a failed test leaves no worker behind
        try:
            os.killpg(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


JOBQUEUE = {"cores": 1, "memory": "1GB", "processes": 1, "walltime": "00:05:00",
            "queue": "short", "account": "rrm", "interface": "lo", "nanny": False,
            "job_extra_directives": ["--exclusive"]}


def slurm_config(small_config, **execution):
    c = copy.deepcopy(small_config)
    c["execution"] = {"scheduler": "slurm", "jobqueue": dict(JOBQUEUE), **execution}
    return c


def test_a_slurm_sweep_starts_workers_as_jobs_and_gives_the_local_field(
        small_config, write_config, tmp_path, fake_slurm, cli):
    path = write_config(slurm_config(small_config, workers=2), "slurm.yaml")
    r = cli(path, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    assert_in(r.stderr, "submitted 2 slurm job(s) (100, 101) for 2 dask worker process(es)")
    # two jobs, sized by execution.jobqueue, running this python's dask worker
    scripts = fake_slurm.scripts()
    assert len(scripts) == 2
    for script in scripts:
        for line in ("#SBATCH -p short", "#SBATCH -A rrm", "#SBATCH -t 00:05:00",
                     "#SBATCH --cpus-per-task=1", "#SBATCH --exclusive",
                     "export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1",
                     f"{sys.executable} -m distributed.cli.dask_worker tcp://127.0.0.1:"):
            assert line in script, (line, script)
    logs = [p.read_text() for p in fake_slurm.state.glob("slurm-*.out")]
    assert any("Registered to" in log for log in logs), logs  # real workers joined
    # the run cancelled both jobs, whose processes are gone
    assert fake_slurm.cancelled() == ["100", "101"]
    assert fake_slurm.queue() == []
    deadline = time.time() + 10
    while any(_alive(pid) for pid in fake_slurm.pids()):
        assert time.time() < deadline, "a job's process outlived the run"
        time.sleep(0.1)
    local = sweep.run(sweep.load_config(small_config, base_dir=tmp_path),
                      output=tmp_path / "synchronous.nc")
    with xr.open_dataset(tmp_path / "out" / "grid.nc") as ds:
        assert (ds.status.values < 2).all()  # (1: wedge-locked at mu_loc 5, a result)
        for var in ("crr", "crr_std", "locked_steps", "status", "delta_mean"):
            np.testing.assert_array_equal(ds[var].values, local[var].values, err_msg=var)


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_pbs_dry_run_prints_the_job_script_and_submits_nothing(
        small_config, write_config, capsys, fake_slurm):
    qsub = fake_slurm.bin / "qsub"  # a qsub that would leave a trace
    qsub.write_text(f"#!/bin/sh\ntouch {fake_slurm.state / 'qsub-called'}\n")
    qsub.chmod(0o755)
    c = copy.deepcopy(small_config)
    c["execution"] = {"scheduler": "pbs", "workers": 6, "jobqueue": {
        "cores": 4, "memory": "8GB", "processes": 2, "queue": "workq",
        "walltime": "02:00:00", "resource_spec": "select=1:ncpus=4:mem=8GB"}}
    path = write_config(c, "pbs.yaml")
    assert main([str(path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert_in(out, "scheduler: pbs (dask_jobqueue.PBSCluster): 3 job(s) of 2 dask worker "
                   "process(es), submitted with qsub", "#PBS -q workq",
              "#PBS -l select=1:ncpus=4:mem=8GB", "#PBS -l walltime=02:00:00",
              "--nworkers 2", "dry run: nothing computed.")
    assert "#PBS" in out
    # the same words for --scheduler: this config's jobs as SGE jobs
    assert main([str(path), "--dry-run", "--scheduler", "sge"]) == 0
    out = capsys.readouterr().out
    assert_in(out, "dask_jobqueue.SGECluster", "#$ -q workq", "#$ -l h_rt=02:00:00")
    assert not (fake_slurm.state / "qsub-called").exists()
    assert fake_slurm.jobs() == []


@pytest.mark.parametrize("scheduler, jobqueue, argv, words", [
    ("slurm", {"cores": 1, "memory": "1GB", "walltme": "01:00:00"}, [],
     ["execution.jobqueue.walltme", "unknown dask_jobqueue.SLURMCluster keyword",
      "did you mean 'walltime'"]),
    ("slurm", {"cores": 1, "memory": "1GB", "partition": "short"}, [],
     ["execution.jobqueue.partition", "is the key 'queue' here"]),
    ("slurm", {"cores": 1, "memory": "1GB", "n_workers": 4}, [],
     ["execution.jobqueue.n_workers", "execution.workers"]),
    ("slurm", {"cores": 1}, [], ["execution.jobqueue: give memory (per job)"]),
    ("slurm", {"cores": 2, "memory": "1GB", "processes": 4}, [],
     ["execution.jobqueue.processes = 4: at most cores = 2"]),
    ("slurm", {"cores": 1, "memory": "1GB", "job_extra_directives": "--exclusive"}, [],
     ["execution.jobqueue.job_extra_directives: give a list of strings"]),
    # a PBS key, valid in the config, not for the LSF class that --scheduler asks for
    ("pbs", {"cores": 1, "memory": "1GB", "resource_spec": "select=1"}, ["--scheduler", "lsf"],
     ["--scheduler lsf: execution.jobqueue.resource_spec",
      "unknown dask_jobqueue.LSFCluster keyword"]),
])
def test_a_bad_jobqueue_key_is_exit_2_naming_it(small_config, write_config, capsys,
                                                fake_slurm, scheduler, jobqueue, argv, words):
    c = copy.deepcopy(small_config)
    c["execution"] = {"scheduler": scheduler, "jobqueue": jobqueue}
    assert main([str(write_config(c)), "--dry-run"] + argv) == 2
    err = capsys.readouterr().err
    assert_in(err, *words)
    assert "Traceback" not in err
    assert fake_slurm.jobs() == []


def test_no_worker_within_start_timeout_is_exit_2_and_cancels_the_jobs(
        small_config, write_config, capsys, fake_slurm):
    fake_slurm.set_mode("queued")  # the jobs never leave the queue
    path = write_config(slurm_config(small_config, start_timeout=1))
    assert main([str(path)]) == 2
    err = capsys.readouterr().err
    assert_in(err, "no worker started within 1 s (execution.start_timeout) of submitting "
                   "slurm job(s) 100; check squeue", "the job's log", "The jobs are cancelled.")
    assert fake_slurm.cancelled() == ["100"]
    assert fake_slurm.queue() == []


def test_a_refused_submission_quotes_sbatch(small_config, write_config, capsys, fake_slurm):
    fake_slurm.set_mode("fail")
    assert main([str(write_config(slurm_config(small_config)))]) == 2
    err = capsys.readouterr().err
    assert_in(err, "execution.scheduler slurm: sbatch failed: sbatch: error: invalid "
                   "partition specified: nosuch")
    assert "Traceback" not in err and "never retrieved" not in err


def test_ctrl_c_while_the_jobs_queue_cancels_them(small_config, write_config, fake_slurm):
    fake_slurm.set_mode("queued")
    path = write_config(slurm_config(small_config, workers=2, start_timeout=300))
    # -X faulthandler: if the run hangs, SIGABRT below prints where (into the failure)
    proc = subprocess.Popen([sys.executable, "-X", "faulthandler", "-m", "rrm_fast.sweep",
                             str(path)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True,
                            preexec_fn=sigint_as_from_a_terminal)
    try:
        lines = []
        for line in proc.stderr:  # the sweep says when it has submitted
            lines.append(line)
            if "waiting up to 300 s for the first worker" in line:
                break
        assert fake_slurm.queue() == ["100 batch dask-worker PD", "101 batch dask-worker PD"]
        os.killpg(proc.pid, signal.SIGINT)
        try:
            err = "".join(lines) + proc.communicate(timeout=60)[1]
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGABRT)
            pytest.fail("the sweep hung after Ctrl-C:\n" + "".join(lines)
                        + proc.communicate(timeout=30)[1])
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert_in(err, "interrupted: 0 of 12 cells are saved")
    assert fake_slurm.cancelled() == ["100", "101"]
    assert fake_slurm.queue() == []


def test_the_job_runs_the_submitting_python_by_default():
    """dask-jobqueue starts the workers with sys.executable unless jobqueue.python is set."""
    from rrm_fast.sweep import hpc

    cluster = hpc.make_cluster("slurm", {"cores": 1, "memory": "1GB"}, dry_run=True)
    try:
        assert f"{sys.executable} -m distributed.cli.dask_worker" in cluster.job_script()
    finally:
        cluster.close()


def test_a_ctrl_c_while_a_client_starts_is_raised_after_it_and_closes_it(monkeypatch):
    """Cut half-way, a distributed Client is an object no name holds: at exit its finaliser
    waits forever on a stopped event loop (a sweep once hung so after Ctrl-C)."""
    import distributed

    from rrm_fast.sweep import hpc

    made = []

    class Client:  # a client whose start takes a Ctrl-C
        def __init__(self, target, **kwargs):
            os.kill(os.getpid(), signal.SIGINT)
            made.append(self)
            self.closed = False

        def close(self, timeout=None):
            self.closed = True

    monkeypatch.setattr(distributed, "Client", Client)
    with pytest.raises(KeyboardInterrupt):
        hpc.new_client("tcp://127.0.0.1:1")
    assert len(made) == 1 and made[0].closed
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_second_ctrl_c_is_not_held_back():
    from rrm_fast.sweep import hpc

    reached = []
    with pytest.raises(KeyboardInterrupt):
        with hpc.sigint_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            reached.append("after the first")
            os.kill(os.getpid(), signal.SIGINT)
            reached.append("after the second")
    assert reached == ["after the first"]
    with hpc.sigint_deferred():  # no Ctrl-C: nothing raised
        reached.append("quiet")
    assert reached[-1] == "quiet"
