"""Faults of the dask cluster: a worker killed mid-run loses no cell, a lost scheduler is
one paragraph and exit 3.

Workers are killed with SIGKILL from inside (a worker plugin that kills its own process
when a task starts there, the moment the kill does most harm: the worker holds a profile's
heights and is computing), so the tests need no polling; the slow ones also kill a worker
of the sweep's own LocalCluster from outside, and the processes of a real ``dask
scheduler`` / ``dask worker`` cluster (with and without its nanny) on 127.0.0.1.
"""

import copy
import importlib
import logging
import os
import signal
import subprocess
import sys
import time

import cloudpickle
import numpy as np
import pytest
import xarray as xr
import yaml
from distributed.diagnostics.plugin import WorkerPlugin

import rrm_fast.sweep as sweep
from rrm_fast.sweep import store
from rrm_fast.sweep.__main__ import main

from helpers import assert_in, assert_search, squash, start_dask_cluster, stop_processes as stop

sweep_execute = importlib.import_module("rrm_fast.sweep.execute")  # (sweep.execute: the function)
VALUES = ("crr", "crr_std", "locked_steps", "status", "crr_moment", "contact_fraction",
          "delta_mean", "half_slots", "n_avg", "error", "z")

# the plugins below travel to the workers by value (the workers cannot import this module)
cloudpickle.register_pickle_by_value(sys.modules[__name__])


class KillOnTask(WorkerPlugin):
    """SIGKILL this worker when a task of the sweep starts executing here.

    ``when`` is "heights": the first compute task on a worker that holds a profile's
    heights (once per marker file: the kill happens once in the cluster); or a cell
    number: every task whose first cell it is (each send dies: the bounded retries).
    """

    def __init__(self, marker, when="heights"):
        self.marker, self.when = str(marker), when

    def setup(self, worker):
        self.worker = worker

    def transition(self, key, start, finish, **kwargs):
        key = str(key)
        if finish != "executing" or not key.startswith("rrm-") or key.startswith("rrm-z-"):
            return
        if self.when == "heights":
            holds = any(str(k).startswith("rrm-z-") for k in self.worker.data)
            if not holds or os.path.exists(self.marker):
                return
        elif key.split("-")[3] != str(self.when):
            return
        with open(self.marker, "a") as f:
            f.write(f"{os.getpid()} {key}\n")
        os.kill(os.getpid(), signal.SIGKILL)


def many_tasks(config, output="grid.nc"):
    c = copy.deepcopy(config)
    c["output"] = output
    c["sweep"]["kinematics"] = ["patch", "rolling"]  # 24 cells
    c["execution"]["task_seconds"] = 1e-6  # one cell per task
    return c


def write(tmp_path, config, name):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def reference(config, tmp_path):
    return sweep.run(sweep.load_config(config, base_dir=tmp_path), scheduler="synchronous",
                     output=tmp_path / "synchronous.nc", fresh=True)


def same_values(a, b):
    for var in VALUES:
        np.testing.assert_array_equal(a[var].values, b[var].values, err_msg=var)


@pytest.fixture
def local_cluster():
    """A LocalCluster of 2 worker processes (with nannies) owned by the test."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL,
                      env={"NUMBA_NUM_THREADS": "1"}) as cluster:
        yield cluster


def register(address, plugin):
    from distributed import Client

    with Client(address, timeout=30, set_as_default=False) as client:
        client.register_plugin(plugin)


def test_killing_the_worker_that_holds_the_heights_loses_nothing(
        small_config, tmp_path, capsys, local_cluster):
    """Exit 0 and the field of an uninterrupted run (before: 'lost dependencies')."""
    c = many_tasks(small_config)
    marker = tmp_path / "killed"
    register(local_cluster.scheduler_address, KillOnTask(marker))
    code = main([str(write(tmp_path, c, "c.yaml")), "--scheduler",
                 local_cluster.scheduler_address])
    err = capsys.readouterr().err
    assert code == 0, err
    assert marker.exists(), "no worker was killed"
    assert_in(err, "(24 cells), 0 cells restored")
    same_values(xr.open_dataset(tmp_path / "grid.nc"), reference(c, tmp_path))


def test_a_worker_that_died_is_reported(small_config, tmp_path, capsys, local_cluster):
    # dask computes a dead worker's tasks again without telling the client: the sweep
    # says that it happened, and no more (the cells are all there)
    c = many_tasks(small_config)
    register(local_cluster.scheduler_address, KillOnTask(tmp_path / "killed"))
    code = main([str(write(tmp_path, c, "c.yaml")), "--scheduler",
                 local_cluster.scheduler_address])
    err = squash(capsys.readouterr().err)
    assert code == 0, err
    assert_in(err, "1 worker(s) left the cluster during the run (died or were stopped); "
                   "dask computed their unfinished tasks again")
    assert "failed" not in err


def test_no_worker_left_no_report(small_config, tmp_path, capsys, local_cluster):
    c = many_tasks(small_config)
    code = main([str(write(tmp_path, c, "c.yaml")), "--scheduler",
                 local_cluster.scheduler_address])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "left the cluster" not in err


@pytest.mark.slow  # fast: test_killing_the_worker_that_holds_the_heights_loses_nothing
def test_a_task_that_always_kills_its_worker_fails_after_bounded_sends(
        small_config, tmp_path, capsys):
    """Each send of the task of cell 5 kills its worker: 3 sends, then its cell fails."""
    import dask
    from distributed import LocalCluster

    c = many_tasks(small_config)
    marker = tmp_path / "killed"
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          host="127.0.0.1", dashboard_address="127.0.0.1:0",
                          silence_logs=logging.CRITICAL) as cluster:
            register(cluster.scheduler_address, KillOnTask(marker, when=5))
            code = main([str(write(tmp_path, c, "c.yaml")), "--scheduler",
                         cluster.scheduler_address])
    err = capsys.readouterr().err
    assert code == 1, err
    assert len(marker.read_text().splitlines()) == sweep_execute.MAX_SENDS
    assert_in(err, "cell(s) FAILED", "task failed on the cluster 3 times", "KilledWorker")
    ds = xr.open_dataset(tmp_path / "grid.nc")
    ref = reference(c, tmp_path)
    failed = ds.error.values != ""
    assert failed.ravel()[5]
    # a task queued on the same worker can die with it on each of the three sends (a
    # known limit, NOTES.md): any other failed cell must be such a KilledWorker
    others = np.delete(ds.error.values.ravel(), 5)
    assert all("KilledWorker" in e for e in others if e), others
    for var in ("crr", "crr_std", "status"):
        a, b = ds[var].values, ref[var].values
        keep = ~failed.reshape(failed.shape + (1,) * (a.ndim - failed.ndim))
        keep = np.broadcast_to(keep, a.shape)
        np.testing.assert_array_equal(a[keep], b[keep], err_msg=var)


def test_a_lost_scheduler_is_one_paragraph_and_exit_3(small_config, tmp_path, capsys,
                                                      monkeypatch):
    """The scheduler goes away after two tasks: exit 3, shards kept, the rerun resumes."""
    from distributed import LocalCluster

    c = many_tasks(small_config)
    path = write(tmp_path, c, "c.yaml")
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                           protocol="tcp", host="127.0.0.1", dashboard_address="127.0.0.1:0",
                           silence_logs=logging.CRITICAL)
    save = store.Checkpoint.save

    def save_then_lose_the_scheduler(self, result):
        out = save(self, result)
        if len(list(self.dir.glob("cells-*.npz"))) == 2:
            cluster.close()
        return out

    monkeypatch.setattr(store.Checkpoint, "save", save_then_lose_the_scheduler)
    t0 = time.time()
    code = main([str(path), "--scheduler", cluster.scheduler_address, "--quiet"])
    err = capsys.readouterr().err
    assert code == 3, err
    assert time.time() - t0 < 60
    assert "Traceback" not in err and "\n\n" not in err.strip()
    assert err.startswith("rrm_fast.sweep: cluster lost: lost the dask scheduler at tcp://")
    assert squash(err).count("lost the dask scheduler") == 1
    saved = int(assert_search(r"(\d+) of 24 cells are saved in", err).group(1))
    assert saved >= 2 and len(list((tmp_path / "grid.nc.parts").glob("cells-*.npz"))) == saved
    monkeypatch.setattr(store.Checkpoint, "save", save)
    assert main([str(path), "--scheduler", "synchronous"]) == 0
    assert_in(capsys.readouterr().err, f"{saved} cells restored")
    same_values(xr.open_dataset(tmp_path / "grid.nc"), reference(c, tmp_path))


def test_a_cluster_without_workers_is_lost(small_config, tmp_path, capsys, monkeypatch):
    """Every worker gone (no nanny to restart them): exit 3 after NO_WORKERS_SECONDS."""
    from distributed import LocalCluster

    monkeypatch.setattr(sweep_execute, "NO_WORKERS_SECONDS", 1.0)
    monkeypatch.setattr(sweep_execute, "HEALTH_SECONDS", 0.2)
    c = many_tasks(small_config)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                      host="127.0.0.1", dashboard_address="127.0.0.1:0",
                      silence_logs=logging.CRITICAL) as cluster:
        save = store.Checkpoint.save

        def save_then_stop_the_workers(self, result):
            out = save(self, result)
            if len(list(self.dir.glob("cells-*.npz"))) == 2:
                cluster.scale(0)
            return out

        monkeypatch.setattr(store.Checkpoint, "save", save_then_stop_the_workers)
        code = main([str(write(tmp_path, c, "c.yaml")), "--scheduler",
                     cluster.scheduler_address, "--quiet"])
    err = capsys.readouterr().err
    assert code == 3, err
    assert_in(err, "has had no worker for 1 s", "cells are saved in", "rerun the same command")


def test_a_script_without_the_main_guard_gets_one_hint(tmp_path):
    """A script that runs a sweep on a local cluster without ``if __name__ == "__main__":``.

    Its worker processes import it again and re-run the sweep, which finds the output
    locked by the script's own run: they exit quietly (no traceback per worker), and the
    script's ``sweep.run`` raises the one ConfigError that names the guard.
    """
    config = {
        "output": str(tmp_path / "grid.nc"),
        "model": {"mu_loc": 1.0e-3},
        "tire": {"radius": 0.029, "width": 0.060, "load": 130.67, "speed": 4.31},
        "rubber": {"K": 3.0e8, "C": 1.0e4},
        "profiles": [{"surrogate": "E1", "length": 0.1, "dx": 1.0e-4, "seed": 1}],
        "sweep": {"C": [0.0, 1.0e4]},
        "execution": {"scheduler": "local", "workers": 2, "in_process_seconds": 0},
    }
    script = tmp_path / "unguarded.py"
    script.write_text(f"import rrm_fast.sweep as sweep\n\nsweep.run({config!r})\n"
                      "print('the sweep ran')\n")
    run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 1 and "the sweep ran" not in run.stdout, run.stderr[-3000:]
    # one traceback, the script's own, ending in the hint
    assert run.stderr.count("Traceback") == 1 and lines[0].startswith("Traceback"), run.stderr
    assert lines[-1].startswith("rrm_fast.errors.ConfigError: the local dask cluster's worker "
                                "processes failed to start"), run.stderr
    assert_in(lines[-1], str(script), 'put the sweep under  if __name__ == "__main__":')
    assert "OutputBusyError" not in run.stderr and "spawn" not in run.stderr, run.stderr
    assert len(lines) <= 20, run.stderr
    assert not (tmp_path / "grid.nc").exists()


# --- the slow ones: the sweep's own local cluster, a real dask scheduler + workers -----------

def captif(config, output):
    from rrm_fast.profiles import captif_paths

    c = copy.deepcopy(config)
    c["output"] = output
    c["profiles"] = [{"set": "captif", "files": str(
        captif_paths()["station_0"].parent / "station_*.dat"), "dx": 5.0e-5}]
    c["sweep"] = {"K": [1e8, 2e8, 3e8, 5e8], "C": {"start": 0, "stop": 4e4, "num": 5},
                  "kinematics": ["patch", "rolling"], "mu_loc": [0.0, 1e-3]}
    # in_process_seconds 0: worker processes even for this small grid (they are killed)
    c["execution"] = {"scheduler": "local", "workers": 2, "task_seconds": 1e-6,
                      "in_process_seconds": 0}
    return c


def shard_worker_pid(parts, exclude=()):
    """The pid of a worker that computed a saved shard (each shard names its worker)."""
    for path in sorted(parts.glob("cells-*.npz"), key=os.path.getmtime, reverse=True):
        try:
            with np.load(path) as d:
                pid = int(str(d["worker"]).rsplit(":", 1)[1])
        except Exception:  # being replaced
            continue
        if pid not in exclude:
            return pid
    return None


@pytest.mark.slow  # fast: test_killing_the_worker_that_holds_the_heights_loses_nothing
def test_kill_9_a_worker_of_the_sweeps_local_cluster(small_config, tmp_path):
    """The command line's own LocalCluster: SIGKILL one of its worker processes twice."""
    c = captif(small_config, "local.nc")
    path = write(tmp_path, c, "local.yaml")
    parts = tmp_path / "local.nc.parts"
    proc = subprocess.Popen([sys.executable, "-m", "rrm_fast.sweep", str(path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = []
    deadline = time.time() + 180
    for after in (3, 30):
        while len(list(parts.glob("cells-*.npz"))) < after or shard_worker_pid(
                parts, killed) is None:
            assert proc.poll() is None, "the sweep ended before a worker was killed"
            assert time.time() < deadline
            time.sleep(0.02)
        pid = shard_worker_pid(parts, killed)
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert_in(err, "(120 cells), 0 cells restored")
    c["execution"]["scheduler"] = "synchronous"
    same_values(xr.open_dataset(tmp_path / "local.nc"), reference(c, tmp_path))


@pytest.mark.slow  # fast: test_killing_the_worker_that_holds_the_heights_loses_nothing
@pytest.mark.parametrize("nanny", [True, False], ids=["nanny", "no-nanny"])
def test_kill_a_worker_of_an_external_dask_cluster(small_config, tmp_path, capsys, nanny):
    c = many_tasks(small_config)
    address, procs = start_dask_cluster(tmp_path, nanny)
    try:
        marker = tmp_path / "killed"
        register(address, KillOnTask(marker))
        code = main([str(write(tmp_path, c, "c.yaml")), "--scheduler", address])
        err = capsys.readouterr().err
        assert code == 0, err
        assert marker.exists()
    finally:
        stop(procs)
    same_values(xr.open_dataset(tmp_path / "grid.nc"), reference(c, tmp_path))


@pytest.mark.slow  # fast: test_a_lost_scheduler_is_one_paragraph_and_exit_3
def test_kill_9_the_scheduler_of_an_external_cluster(small_config, tmp_path):
    """The command line in a subprocess: one paragraph on stderr, exit 3, no traceback."""
    c = captif(small_config, "lost.nc")
    path = write(tmp_path, c, "lost.yaml")
    parts = tmp_path / "lost.nc.parts"
    address, procs = start_dask_cluster(tmp_path, nanny=True)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "rrm_fast.sweep", str(path),
                                 "--scheduler", address, "--quiet"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 120
        while len(list(parts.glob("cells-*.npz"))) < 3:
            assert proc.poll() is None and time.time() < deadline
            time.sleep(0.02)
        os.killpg(procs[0].pid, signal.SIGKILL)  # the scheduler
        out, err = proc.communicate(timeout=120)
    finally:
        stop(procs)
    assert proc.returncode == 3, err
    assert "Traceback" not in err and "\n\n" not in err.strip()
    assert err.startswith("rrm_fast.sweep: cluster lost:")
    assert squash(err).count("lost the dask scheduler") == 1
    saved = int(assert_search(r"(\d+) of 120 cells are saved in", err).group(1))
    assert saved >= 3
    rerun = subprocess.run([sys.executable, "-m", "rrm_fast.sweep", str(path), "--scheduler",
                            "synchronous"], capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert_in(rerun.stderr, f"{saved} cells restored")
    c["execution"]["scheduler"] = "synchronous"
    same_values(xr.open_dataset(tmp_path / "lost.nc"), reference(c, tmp_path))
