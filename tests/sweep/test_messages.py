"""The sweep's messages in the words of the interface they reach, and what --dry-run tells.

CLI messages name flags (--overwrite, --fresh), Python ones keyword arguments
(overwrite=True, fresh=True); a dry run reports an existing checkpoint or output and what
a run would do with it; the estimate says what it covers.
"""

import copy
import importlib
import threading
import time

import numpy as np
import pytest

import rrm_fast.sweep as sweep
from rrm_fast.errors import ConfigError
from rrm_fast.sweep import store
from rrm_fast.sweep.__main__ import main
from rrm_fast.sweep.execute import plan
from rrm_fast.sweep.grid import compute_cells

from helpers import assert_in, raises, squash


def two_configs(small_config, tmp_path):
    """Config A and config B (another mu_loc axis), same output."""
    a = copy.deepcopy(small_config)
    a["profiles"] = a["profiles"][:1]
    a["output"] = str(tmp_path / "out" / "grid.nc")
    b = copy.deepcopy(a)
    b["sweep"]["mu_loc"] = [0.0, 2.0e-3]
    return a, b


def stopped_run(config, tmp_path):
    """A checkpoint of ``config`` holding its first task (a run killed after one task)."""
    p = plan(sweep.load_config(config, base_dir=tmp_path), probe=False)
    ck = store.Checkpoint(p.output, p.key, p.sections)
    ck.open()
    task = p.tasks_for(np.arange(p.grid.n_cells))[0]
    prof = p.grid.profiles[task.profile].profile
    ck.save(compute_cells(prof.z, prof.dx, p.grid.cell_params(task.cells), task.cells))
    return ck


def cli(capsys, write_config, config, *args):
    code = main([str(write_config(config)), *args])
    out = capsys.readouterr()
    return code, out.out, out.err


# --- item 14: flags on the command line, keyword arguments in Python -------------------

def test_foreign_output_names_flags_on_the_cli_and_keywords_in_python(
        small_config, tmp_path, write_config, capsys):
    a, b = two_configs(small_config, tmp_path)
    sweep.run(sweep.load_config(a, base_dir=tmp_path))
    with pytest.raises(ConfigError) as info:
        sweep.run(sweep.load_config(b, base_dir=tmp_path))
    assert_in(str(info.value), "pass overwrite=True to replace it, or fresh=True, or choose "
                               "another output with output=")
    assert "--" not in str(info.value)
    code, _, err = cli(capsys, write_config, b, "--quiet")
    assert code == 2
    assert_in(err, "pass --overwrite to replace it, or --fresh, or choose another output "
                   "with --output")
    assert "=True" not in err


def test_foreign_checkpoint_names_flags_on_the_cli_and_keywords_in_python(
        small_config, tmp_path, write_config, capsys):
    a, b = two_configs(small_config, tmp_path)
    stopped_run(a, tmp_path)
    with raises(ConfigError, r"written by a different sweep \(sweep changed.*\)\. Rerun "
                             r"with fresh=True to discard it"):
        sweep.run(sweep.load_config(b, base_dir=tmp_path))
    code, _, err = cli(capsys, write_config, b, "--quiet")
    assert code == 2
    assert_in(err, "Rerun with --fresh to discard it")
    assert "fresh=True" not in err


def test_python_argument_errors_name_keywords(small_config, tmp_path):
    with raises(ConfigError, r"workers=0: give at least 1 worker"):
        plan(sweep.load_config(small_config, base_dir=tmp_path), workers=0, probe=False)
    with raises(ConfigError, r"^scheduler='nowhere': "):
        plan(sweep.load_config(small_config, base_dir=tmp_path), scheduler="nowhere",
             probe=False)


# --- item 8: a dry run reports the checkpoint and the output --------------------------

def test_dry_run_reports_a_mismatched_checkpoint(small_config, tmp_path, write_config,
                                                  capsys):
    a, b = two_configs(small_config, tmp_path)
    ck = stopped_run(a, tmp_path)
    code, out, _ = cli(capsys, write_config, b, "--dry-run")
    assert code == 0
    assert_in(out, f"the checkpoint {str(ck.dir)!r} holds 1 finished task(s) of a different "
                   "sweep (sweep changed", "a run refuses it unless --fresh")
    code, out, _ = cli(capsys, write_config, b, "--dry-run", "--fresh")
    assert_in(out, "--fresh given, a run discards it and computes every cell")
    assert "refuses" not in out
    # the same config: resumed
    code, out, _ = cli(capsys, write_config, a, "--dry-run")
    assert_in(out, "holds 1 finished task(s) of this sweep: a run resumes it, computing "
                   "only the missing cells (--fresh starts over)")
    assert ck.has_results  # a dry run changes nothing
    # and what the dry run said is what the run does
    code, _, err = cli(capsys, write_config, b, "--quiet")
    assert code == 2
    assert_in(err, "written by a different sweep")  # wrapped at 88 columns


def test_dry_run_overwrite_says_the_output_is_replaced(small_config, tmp_path,
                                                       write_config, capsys):
    a, b = two_configs(small_config, tmp_path)
    sweep.run(sweep.load_config(a, base_dir=tmp_path))
    code, out, _ = cli(capsys, write_config, b, "--dry-run")
    assert_in(out, "written by another config", "a run refuses it unless --overwrite or "
                                                 "--fresh")
    code, out, _ = cli(capsys, write_config, b, "--dry-run", "--overwrite")
    assert_in(out, "written by another config", "--overwrite given, a run replaces it")
    assert "refuses" not in out


# --- item 12: what the estimate covers; cluster start-up only for a cluster ------------

def test_dry_run_estimate_says_what_it_covers(small_config, tmp_path, write_config, capsys):
    a, _ = two_configs(small_config, tmp_path)
    code, out, _ = cli(capsys, write_config, a, "--dry-run")  # synchronous
    assert_in(out, "kernel time only", "without numba compilation",
              "the run goes in this process: no cluster to start")
    assert "cluster start-up" not in squash(out)
    local = dict(a, execution={"scheduler": "local", "in_process_seconds": 0})
    code, out, _ = cli(capsys, write_config, local, "--dry-run", "--workers", "2")
    assert_in(out, "plus a few seconds of cluster start-up")
    small = dict(a, execution={"scheduler": "local"})  # the default threshold
    code, out, _ = cli(capsys, write_config, small, "--dry-run")
    assert "cluster start-up" not in squash(out)
    assert_in(out, "no cluster to start")
    # the dashboard is the cluster's: asking for it starts one, however small the grid
    shown = dict(a, execution={"scheduler": "local", "dashboard": True})
    code, out, _ = cli(capsys, write_config, shown, "--dry-run")
    assert_in(out, "plus a few seconds of cluster start-up")


def test_summary_kernel_time_excludes_compilation(small_config, tmp_path):
    a, _ = two_configs(small_config, tmp_path)
    p = plan(sweep.load_config(a, base_dir=tmp_path))
    assert p.probe_cell is not None  # the workers warm up on the grid's own kernel
    outcome = sweep.execute(p)
    assert_in(outcome.summary(), "s of kernel time (compiled before timing)")


@pytest.mark.parametrize("slow", [True, False])
@pytest.mark.parametrize("quiet", [False, True])
def test_a_kernel_load_that_waits_on_numba_says_so(small_config, tmp_path, write_config,
                                                   capsys, monkeypatch, slow, quiet):
    # the first run after an install compiles the kernels for ~20 s under a 0 % bar
    ex = importlib.import_module("rrm_fast.sweep.execute")  # (sweep.execute: the function)
    monkeypatch.setattr(ex, "COMPILE_NOTICE_SECONDS", 0.05)
    monkeypatch.setattr(ex, "_compile_said", threading.Event())  # as in a new process
    warm = ex._warm_here
    probe = ex._probe

    def slow_warm(p):
        if slow:
            time.sleep(0.3)
        warm(p)

    def slow_probe(*args):
        if slow:
            time.sleep(0.3)
        return probe(*args)

    monkeypatch.setattr(ex, "_warm_here", slow_warm)
    monkeypatch.setattr(ex, "_probe", slow_probe)
    a, _ = two_configs(small_config, tmp_path)
    code, _, err = cli(capsys, write_config, a, *(["--quiet"] if quiet else []))
    assert code == 0
    # both waits (the probe's kernel while planning, then the batched one): one notice
    assert squash(err).count(squash(ex.COMPILE_NOTICE)) == (1 if slow and not quiet else 0)


# --- item 13: a missing qsub is reported before any progress bar -----------------------

def test_pbs_without_qsub_fails_before_the_progress_bar(small_config, tmp_path,
                                                         write_config, capsys, monkeypatch):
    pytest.importorskip("dask_jobqueue")
    a, _ = two_configs(small_config, tmp_path)
    a["execution"] = {"scheduler": "pbs", "jobqueue": {"cores": 1, "memory": "1GB"}}
    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    code, _, err = cli(capsys, write_config, a)
    assert code == 2
    assert_in(err, "qsub is not on PATH", "--scheduler local")
    assert "tasks [" not in err and "%|" not in err  # no progress bar drawn
    assert not (tmp_path / "out" / "grid.nc").exists()


# --- item 15: the CSV message, once; no free space for a missing directory -------------

def test_csv_to_a_missing_directory_is_one_clear_message(small_config, tmp_path,
                                                         write_config, capsys):
    a, _ = two_configs(small_config, tmp_path)
    target = tmp_path / "nonexist" / "dir" / "x.csv"
    code, _, err = cli(capsys, write_config, a, "--quiet", "--csv", str(target))
    assert code == 4
    assert squash(err).count("cannot write") == 1, err
    assert_in(err, f"cannot write: the CSV file {str(target)!r}: its directory "
                   f"{str(target.parent)!r} does not exist")
    assert "free on" not in squash(err)


def test_points_csv_errors_name_the_file_line(small_config, tmp_path, write_config, capsys):
    c = copy.deepcopy(small_config)
    c["sweep"] = {"mu_loc": [0.0]}
    (tmp_path / "pts.csv").write_text("K,C\n2e8,0\n3e8,banana\n")
    c["points"] = "pts.csv"
    code, _, err = cli(capsys, write_config, c, "--dry-run")
    assert code == 2
    assert_in(err, "points (pts.csv), line 3: C")
    assert "[1]" not in err
    (tmp_path / "pts.csv").write_text("K,Kk\n2e8,0\n")
    code, _, err = cli(capsys, write_config, c, "--dry-run")
    assert code == 2
    assert_in(err, "points (pts.csv), line 1 (the header)")
