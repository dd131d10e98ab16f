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
    m = re.search(r"(\d+) task\(s\) computed \((\d+) cells\), (\d+) cells restored",
                  rerun.stderr)
    assert m, rerun.stderr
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
    with pytest.raises(ConfigError, match=r"written by a different sweep.*--fresh"):
        sweep.run(sweep.load_config(changed, base_dir=tmp_path))
    sweep.run(sweep.load_config(changed, base_dir=tmp_path), fresh=True)
    assert not ck.dir.exists()


def test_execution_settings_do_not_change_the_key(small_config, tmp_path):
    a = sweep.plan(sweep.load_config(small_config, base_dir=tmp_path), probe=False)
    b = sweep.plan(sweep.load_config(small_config, base_dir=tmp_path), workers=7,
                   scheduler="local", output=tmp_path / "elsewhere.nc", probe=False)
    assert a.key == b.key


@pytest.mark.parametrize("scheduler", ["synchronous", "local"])
def test_ctrl_c_saves_and_says_how_to_resume(small_config, tmp_path, scheduler):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) keeps the work."""
    c = slow_config(small_config)
    c["output"] = "interrupted.nc"
    c["execution"]["scheduler"] = scheduler
    if scheduler == "local":
        c["execution"]["workers"] = 2
    path = tmp_path / "interrupted.yaml"
    path.write_text(yaml.safe_dump(c))
    parts = tmp_path / "interrupted.nc.parts"
    proc = subprocess.Popen([sys.executable, "-m", "rrm_fast.sweep", str(path), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.time() + 120
    while len(list(parts.glob("cells-*.npz"))) < 3:
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        assert time.time() < deadline
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "interrupted" in err and "rerun the same command" in err
    saved = shard_cells(parts)
    assert 0 < saved < 3 * 4 * 5 * 2
    rerun = run_cli(path)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{saved} cells restored" in rerun.stderr


def test_checkpoint_without_results_is_started_afresh(small_config, tmp_path):
    """A run that died before its first task (a dead scheduler, say) protects nothing."""
    from rrm_fast.sweep import store

    p = sweep.plan(sweep.load_config(small_config, base_dir=tmp_path))
    store.Checkpoint(p.output, "another-key").open()  # a manifest, no shards
    out = sweep.execute(p)
    assert out.restored_cells == 0 and out.computed_cells == p.grid.n_cells
