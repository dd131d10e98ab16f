"""Finished work is never lost: kill -9 a sweep, rerun it, get the uninterrupted values."""

import copy
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
import yaml

import rrm_fast.sweep as sweep
from rrm_fast.errors import ConfigError

from conftest import run_cli
from helpers import assert_in, assert_search, raises, sigint_as_from_a_terminal

VALUES = ("crr", "crr_std", "locked_steps", "status", "crr_moment", "contact_fraction",
          "delta_mean", "half_slots", "n_avg", "error", "z")


def slow_config(config):
    """Many small tasks, long enough that a kill lands in the middle of the sweep."""
    c = copy.deepcopy(config)
    c["profiles"] = [{"set": "captif", "files": str(
        __import__("rrm_fast.profiles", fromlist=["x"]).captif_paths()["station_0"].parent
        / "station_*.dat"), "dx": 5.0e-5}]
    c["sweep"] = {"K": [1e8, 2e8, 3e8, 5e8], "C": {"start": 0, "stop": 4e4, "num": 5},
                  "kinematics": ["patch", "rolling"], "mu_loc": [0.0, 1e-3]}
    c["execution"] = {"scheduler": "synchronous", "task_seconds": 0.02}
    return c


def shard_cells(parts):
    n = 0
    for f in parts.glob("cells-*.npz"):
        with np.load(f) as d:
            n += d["cells"].size
    return n


# The script of a sweep that kills itself (SIGKILL, what kill -9 sends) right after its
# AFTER-th shard is saved, leaving the temporary file of a shard it was writing: a kill -9
# at a known point, so the test needs no polling and no long sweep.
KILLED_AFTER = """
import os, signal, sys

import rrm_fast.sweep as sweep
from rrm_fast.sweep import store

config, after = sys.argv[1], int(sys.argv[2])
save = store.Checkpoint.save


def save_then_die(self, result):
    path = save(self, result)
    if len(list(self.dir.glob("cells-*.npz"))) == after:
        (self.dir / ".tmp-killed-while-writing.npz").write_bytes(b"PK\\x03\\x04 half a shard")
        os.kill(os.getpid(), signal.SIGKILL)
    return path


store.Checkpoint.save = save_then_die
sweep.run(config, quiet=True)
raise SystemExit("the sweep was not killed")
"""


def test_killed_sweep_resumes_to_the_uninterrupted_values(small_config, tmp_path, capsys):
    """The fast kill -9 test: SIGKILL after 3 of 12 one-cell tasks, resume, compare."""
    from rrm_fast.sweep.__main__ import main

    c = copy.deepcopy(small_config)
    c["output"] = "killed.nc"
    c["execution"]["task_seconds"] = 1e-6  # one cell per task
    killed = tmp_path / "killed.yaml"
    killed.write_text(yaml.safe_dump(c, sort_keys=False))
    parts = tmp_path / "killed.nc.parts"
    proc = subprocess.run([sys.executable, "-c", KILLED_AFTER, str(killed), "3"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert not (tmp_path / "killed.nc").exists()
    assert len(list(parts.glob("cells-*.npz"))) == 3 and list(parts.glob(".tmp-*"))
    saved = shard_cells(parts)
    n_cells = 3 * 2 * 2
    assert 0 < saved < n_cells

    assert main([str(killed)]) == 0
    err = capsys.readouterr().err
    m = assert_search(r"(\d+) task\(s\) computed \((\d+) cells\), (\d+) cells restored", err)
    assert int(m.group(3)) == saved
    assert int(m.group(2)) == n_cells - saved
    assert not parts.exists()

    whole = sweep.run(killed, output=tmp_path / "whole.nc")
    a = xr.open_dataset(tmp_path / "killed.nc")
    for var in VALUES:
        np.testing.assert_array_equal(a[var].values, whole[var].values, err_msg=var)
    assert a.attrs["config_hash"] == whole.attrs["config_hash"]


@pytest.mark.slow  # fast: test_killed_sweep_resumes_to_the_uninterrupted_values
def test_kill_9_then_resume_equals_uninterrupted(small_config, tmp_path):
    c = slow_config(small_config)
    killed = tmp_path / "killed.yaml"
    c["output"] = "killed.nc"
    killed.write_text(yaml.safe_dump(c))
    parts = tmp_path / "killed.nc.parts"
    proc = subprocess.Popen([sys.executable, "-m", "rrm_fast.sweep", str(killed), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while len(list(parts.glob("cells-*.npz"))) < 3:
        assert proc.poll() is None, "the sweep ended before it could be killed"
        assert time.time() < deadline
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "killed.nc").exists()
    saved = shard_cells(parts)
    n_cells = 3 * 4 * 5 * 2
    assert 0 < saved < n_cells

    rerun = run_cli(killed)
    assert rerun.returncode == 0, rerun.stderr
    m = assert_search(r"(\d+) task\(s\) computed \((\d+) cells\), (\d+) cells restored",
                      rerun.stderr)
    assert int(m.group(3)) == saved
    assert int(m.group(2)) == n_cells - saved
    assert not parts.exists()

    c["output"] = "whole.nc"
    whole = tmp_path / "whole.yaml"
    whole.write_text(yaml.safe_dump(c))
    assert run_cli(whole, "--quiet").returncode == 0
    a, b = xr.open_dataset(tmp_path / "killed.nc"), xr.open_dataset(tmp_path / "whole.nc")
    for var in VALUES:
        np.testing.assert_array_equal(a[var].values, b[var].values, err_msg=var)
    assert a.attrs["config_hash"] == b.attrs["config_hash"]


def test_resume_in_process_and_mismatch_refused(small_config, tmp_path):
    cfg = sweep.load_config(small_config, base_dir=tmp_path)
    p = sweep.plan(cfg)
    # a partial checkpoint: the first task only
    from rrm_fast.sweep import store
    from rrm_fast.sweep.grid import compute_cells

    ck = store.Checkpoint(p.output, p.key)
    ck.open()
    task = p.tasks_for(np.arange(p.grid.n_cells))[0]
    prof = p.grid.profiles[task.profile].profile
    ck.save(compute_cells(prof.z, prof.dx, [p.grid.cell(int(i))[1] for i in task.cells],
                          task.cells))
    out = sweep.execute(p)
    assert out.restored_cells == task.cells.size
    assert out.computed_cells == p.grid.n_cells - task.cells.size
    fresh = sweep.run(cfg, fresh=True, output=tmp_path / "fresh.nc")
    for var in VALUES:
        np.testing.assert_array_equal(out.dataset[var].values, fresh[var].values)

    # a checkpoint (with finished work) of another config is refused, then discarded
    # with fresh=True
    ck.open()
    ck.save(compute_cells(prof.z, prof.dx, [p.grid.cell(int(i))[1] for i in task.cells],
                          task.cells))
    changed = copy.deepcopy(small_config)
    changed["rubber"]["C"] = 2e4
    changed["sweep"].pop("C")
    with raises(ConfigError, r"written by a different sweep.*fresh=True"):
        sweep.run(sweep.load_config(changed, base_dir=tmp_path))
    sweep.run(sweep.load_config(changed, base_dir=tmp_path), fresh=True)
    assert not ck.dir.exists()


def test_execution_settings_do_not_change_the_key(small_config, tmp_path):
    a = sweep.plan(sweep.load_config(small_config, base_dir=tmp_path), probe=False)
    b = sweep.plan(sweep.load_config(small_config, base_dir=tmp_path), workers=7,
                   scheduler="local", output=tmp_path / "elsewhere.nc", probe=False)
    assert a.key == b.key


@pytest.mark.parametrize("scheduler", ["synchronous", "local"])
def test_ctrl_c_saves_and_says_how_to_resume(small_config, tmp_path, capsys, scheduler):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) keeps the work."""
    from rrm_fast.sweep.__main__ import main

    c = slow_config(small_config)
    if scheduler == "synchronous":
        c["sweep"]["kinematics"] = ["patch"]  # 60 cells: plenty to interrupt, a short rerun
    n_cells = 3 * 4 * 5 * len(c["sweep"]["kinematics"])
    c["output"] = "interrupted.nc"
    c["execution"]["scheduler"] = scheduler
    if scheduler == "local":  # worker processes, not the in-process threads of small grids
        c["execution"].update(workers=2, in_process_seconds=0)
    path = tmp_path / "interrupted.yaml"
    path.write_text(yaml.safe_dump(c))
    parts = tmp_path / "interrupted.nc.parts"
    proc = subprocess.Popen([sys.executable, "-m", "rrm_fast.sweep", str(path), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=sigint_as_from_a_terminal)
    deadline = time.time() + 120
    while len(list(parts.glob("cells-*.npz"))) < 3:
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        assert time.time() < deadline
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    saved = shard_cells(parts)
    assert 0 < saved < n_cells
    assert_in(err, f"interrupted: {saved} of {n_cells} cells are saved in {parts}",
              "rerun the same command")
    # the rerun, in this process; the local one on the synchronous scheduler, which
    # computes the same cells (the checkpoint's key ignores where they run) without a
    # second cluster start-up
    rerun = [str(path)] + (["--scheduler", "synchronous"] if scheduler == "local" else [])
    assert main(rerun) == 0
    assert_in(capsys.readouterr().err, f"({n_cells - saved} cells), {saved} cells restored")
    assert not parts.exists()


def test_a_shard_in_place_counts_as_saved_when_ctrl_c_cuts_its_save_short(tmp_path,
                                                                           monkeypatch):
    """The resume message counts what is on disk: a Ctrl-C right after a shard's rename,
    before save() returns, once made it say 2 cells where 3 were saved."""
    import contextlib

    from rrm_fast.sweep import store

    checkpoint = store.Checkpoint(tmp_path / "out.nc", "k" * 64)
    checkpoint.open(n_cells=10, n_mu=1)
    result = {"cells": np.arange(3), "crr": np.zeros((3, 1))}
    checkpoint.save(result)
    renamed = store.replacing

    @contextlib.contextmanager
    def interrupted_after_the_rename(path, tmp):
        with renamed(path, tmp) as t:
            yield t
        raise KeyboardInterrupt

    monkeypatch.setattr(store, "replacing", interrupted_after_the_rename)
    with pytest.raises(KeyboardInterrupt):
        checkpoint.save({"cells": np.arange(3, 5), "crr": np.zeros((2, 1))})
    assert checkpoint.saved_cells == 5
    checkpoint.shard_path(np.arange(3)).unlink()
    assert checkpoint.saved_cells == 2


def test_checkpoint_without_results_is_started_afresh(small_config, tmp_path):
    """A run that died before its first task (a dead scheduler, say) protects nothing."""
    from rrm_fast.sweep import store

    p = sweep.plan(sweep.load_config(small_config, base_dir=tmp_path))
    store.Checkpoint(p.output, "another-key").open()  # a manifest, no shards
    out = sweep.execute(p)
    assert out.restored_cells == 0 and out.computed_cells == p.grid.n_cells
