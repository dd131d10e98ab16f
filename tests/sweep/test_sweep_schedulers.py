"""The same sweep on every scheduler gives identical values.

synchronous, an embedded LocalCluster with 2 worker processes, and a tcp:// scheduler on
127.0.0.1 (random free port): in the default run a dask cluster in this process (its two
worker threads take tasks over tcp like any remote worker), in the slow run also a real
``dask scheduler`` + ``dask worker`` started as separate processes.
"""

import multiprocessing
import time

import numpy as np
import pytest
import xarray as xr

import rrm_fast.sweep as sweep

from helpers import assert_in, free_port, start_dask_cluster, stop_processes

VALUES = ("crr", "crr_std", "locked_steps", "status", "crr_moment", "contact_fraction",
          "delta_mean", "half_slots", "n_avg", "error", "z", "mpd")


@pytest.fixture(scope="module", params=[
    "in-process", pytest.param("dask-cli", marks=pytest.mark.slow)])
def dask_cluster(request, tmp_path_factory):
    """The address of a tcp:// dask cluster with 2 workers, stopped afterwards.

    in-process: a LocalCluster of this process (0.5 s to start); dask-cli (slow): a
    ``dask scheduler`` and one ``dask worker`` with 2 processes, as a user starts them.
    """
    if request.param == "in-process":
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                          host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:
            yield cluster.scheduler_address
        return
    yield from dask_cli_cluster(tmp_path_factory.mktemp("dask"))


def dask_cli_cluster(tmp_path):
    """A dask scheduler and one `dask worker` with 2 processes, killed afterwards."""
    address, procs = start_dask_cluster(tmp_path, nanny=True)
    try:
        yield address
    finally:  # each process leads its own group: stop it and the worker processes it spawned
        stop_processes(procs)


def run_on(config, tmp_path, scheduler, workers=None):
    out = tmp_path / f"{scheduler.split(':')[0]}.nc"
    sweep.run(sweep.load_config(config, base_dir=tmp_path), scheduler=scheduler,
              workers=workers, output=out)
    return xr.open_dataset(out)


def assert_same_values(a, b):
    for var in VALUES:
        np.testing.assert_array_equal(a[var].values, b[var].values, err_msg=var)
    for c in a.coords:
        np.testing.assert_array_equal(a[c].values, b[c].values, err_msg=c)


def many_tasks(config):
    config["sweep"]["kinematics"] = ["patch", "rolling"]
    config["execution"]["task_seconds"] = 0.001  # many tasks: exercise batching
    return config


def test_tcp_scheduler_gives_identical_values(small_config, tmp_path, dask_cluster):
    config = many_tasks(small_config)
    ref = run_on(config, tmp_path, "synchronous")
    remote = run_on(config, tmp_path, dask_cluster)
    assert_same_values(ref, remote)
    assert (ref.status == 0).sum() > 0


@pytest.mark.slow  # fast: test_tcp_scheduler_gives_identical_values[in-process]
def test_local_cluster_gives_identical_values(small_config, tmp_path):
    """The embedded LocalCluster: 2 worker processes (a few seconds to start)."""
    config = many_tasks(small_config)
    ref = run_on(config, tmp_path, "synchronous")
    config.setdefault("execution", {})["in_process_seconds"] = 0  # the processes, always
    local = run_on(config, tmp_path, "local", workers=2).load()
    assert_same_values(ref, local)
    # the cluster shuts down while the file is written, and is gone when the run returns
    assert multiprocessing.active_children() == []
    threads = run_on(dict(config, execution=dict(config["execution"], in_process_seconds=60)),
                     tmp_path, "local", workers=2)  # a small grid: threads of this process
    assert_same_values(ref, threads)


def test_unreachable_scheduler_is_named(small_config, tmp_path, capsys):
    import yaml

    from rrm_fast.sweep.__main__ import main

    port = free_port()
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(small_config))
    t0 = time.time()
    code = main([str(path), "--scheduler", f"tcp://127.0.0.1:{port}",
                 "--connect-timeout", "1", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert_in(err, f"tcp://127.0.0.1:{port}", "no dask scheduler answers")
    assert "Traceback" not in err
    assert time.time() - t0 < 30


def test_dry_run_checks_a_tcp_scheduler(small_config, tmp_path, capsys, dask_cluster):
    import yaml

    from rrm_fast.sweep.__main__ import main

    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(small_config))
    assert main([str(path), "--scheduler", dask_cluster, "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert_in(out, f"scheduler: {dask_cluster} answers with 2 worker(s)")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
    dead = f"tcp://127.0.0.1:{free_port()}"
    assert main([str(path), "--scheduler", dead, "--dry-run", "--connect-timeout", "1"]) == 2
    assert_in(capsys.readouterr().err, "no dask scheduler answers")
