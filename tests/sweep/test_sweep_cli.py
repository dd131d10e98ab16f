"""The command line: every bad input gets one paragraph and exit 2, no traceback."""

import copy
import time

import numpy as np
import pytest
import xarray as xr
import yaml

import rrm_fast
from rrm_fast.sweep.__main__ import build_parser, main

from conftest import REPO, run_cli
from helpers import assert_in, assert_search, free_port, squash


def run_main(capsys, config_or_path, write_config, *args):
    path = config_or_path if not isinstance(config_or_path, dict) else write_config(
        config_or_path)
    code = main([str(path), *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_one_paragraph(err):
    assert "Traceback" not in err
    assert err.startswith("rrm_fast.sweep: error:")
    assert "\n\n" not in err.strip()


def bad(config, **changes):
    c = copy.deepcopy(config)
    for key, value in changes.items():
        section, _, name = key.partition("__")
        if name:
            c.setdefault(section, {})[name] = value
        else:
            c[section] = value
    return c


@pytest.mark.parametrize("changes, match", [
    ({"rubbr": {"K": 1}}, "did you mean 'rubber'"),
    ({"tire__radius": "big"}, "tire.radius = 'big' cannot be read as a number"),
    ({"execution": {"workers": [2]}}, "execution.workers: Input should be a valid integer"),
    ({"rubber__K": -1.0}, "rubber.K = -1.0 is not allowed: K must be > 0"),
    ({"rubber__K": 0}, "K must be > 0"),
    ({"sweep": {"K": [0.0, 3e8]}}, r"sweep.K\[0\] = 0.0 is not allowed"),
    ({"sweep": {"C": []}}, "sweep.C is an empty axis"),
    ({"profiles": [{"name": "x", "file": "profiles/nope.csv"}]},
     "the profile file .*nope.csv' does not exist"),
    ({"profiles": [{"set": "s", "files": "nothing/*.dat"}]}, "matches no file"),
    ({"profiles": [{"surrogate": "E9"}]}, "no surrogate 'E9'"),
    ({"tire__load": "130 m"}, "tire.load = '130 m' has the dimension"),
])
def test_bad_config(small_config, write_config, capsys, changes, match):
    code, out, err = run_main(capsys, bad(small_config, **changes), write_config)
    assert code == 2
    assert_one_paragraph(err)
    assert_search(match, err)


def test_unreadable_profile(small_config, write_config, tmp_path, capsys):
    (tmp_path / "profiles" / "garbage.csv").write_bytes(b"\x00\x01 not, a\nprofile at all\n")
    c = bad(small_config, profiles=[{"name": "g", "file": "profiles/garbage.csv"}])
    code, out, err = run_main(capsys, c, write_config)
    assert code == 2
    assert_one_paragraph(err)
    assert_in(err, "garbage.csv")


def test_profile_too_short_for_the_tire(small_config, write_config, tmp_path, capsys):
    from conftest import write_text_profile

    write_text_profile(tmp_path / "profiles" / "short.csv", n=300)
    c = bad(small_config, profiles=[{"name": "short", "file": "profiles/short.csv"}])
    code, out, err = run_main(capsys, c, write_config)
    assert code == 2
    assert_one_paragraph(err)
    assert_in(err, "profile 'short'", "needs at least")


def test_output_not_writable_found_before_computing(small_config, write_config, tmp_path,
                                                    capsys, monkeypatch):
    (tmp_path / "afile").write_text("x")
    c = bad(small_config, output="afile/sub/grid.nc")
    called = []
    import rrm_fast.sweep.grid as grid

    monkeypatch.setattr(grid, "resolve_profiles", lambda *a: called.append(1))
    code, out, err = run_main(capsys, c, write_config)
    assert code == 2 and not called
    assert_one_paragraph(err)
    assert_in(err, "cannot be written", "afile/sub/grid.nc")


def test_yaml_syntax_error(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("output: x.nc\nprofiles:\n  - {surrogate: E1\nsweep: {}\n")
    code = main([str(path)])
    err = capsys.readouterr().err
    assert code == 2
    assert_one_paragraph(err)
    assert_in(err, "YAML syntax error at line 4")


def test_dry_run_computes_nothing(small_config, write_config, tmp_path, capsys):
    code, out, err = run_main(capsys, small_config, write_config, "--dry-run")
    assert code == 0
    assert_in(out, "= 12 cells", "tasks:", "element-steps", "estimated run time", "timed probe")
    assert not (tmp_path / "out" / "grid.nc").exists()
    assert not (tmp_path / "out" / "grid.nc.parts").exists()


def test_run_prints_where_and_how_to_open(small_config, write_config, tmp_path, capsys):
    code, out, err = run_main(capsys, small_config, write_config, "--csv",
                              str(tmp_path / "g.csv"), "--no-profiles")
    assert code == 0, err
    assert_in(out, f"wrote {tmp_path / 'out' / 'grid.nc'}", "xr.open_dataset(")
    assert_in(err, "12 cells", "0 cells restored")  # the summary
    ds = xr.open_dataset(tmp_path / "out" / "grid.nc")
    assert "z" not in ds and "mpd" in ds
    assert (tmp_path / "g.csv").read_text().count("\n") == 12 * 3 + 1


# --- every option of the parser, each checked by what it does ---------------------------

OPTIONS = {flag: action.dest for action in build_parser()._actions
           for flag in action.option_strings}


class Cli:
    """``main([CONFIG, *args])`` in this process on ``small_config`` (12 cells, synchronous)."""

    def __init__(self, config, tmp_path, capsys, monkeypatch):
        self.tmp, self.capsys, self.monkeypatch = tmp_path, capsys, monkeypatch
        self.output = tmp_path / "out" / "grid.nc"
        self.config = tmp_path / "sweep.yaml"
        self.config.write_text(yaml.safe_dump(copy.deepcopy(config), sort_keys=False))

    def run(self, *args):
        """(exit status, stdout, stderr); SystemExit (--help, --version) gives its code."""
        try:
            code = main([str(self.config), *map(str, args)])
        except SystemExit as exc:
            code = exc.code
        captured = self.capsys.readouterr()
        return code, captured.out, captured.err

    def ok(self, *args):
        code, out, err = self.run(*args)
        assert code == 0, err
        return out, err

    def refused(self, *args):
        code, out, err = self.run(*args)
        assert code == 2, (code, out, err)
        assert_one_paragraph(err)
        return err


def check_help(flag, cli):
    out, err = cli.ok(flag)
    assert_in(out, "usage: python -m rrm_fast.sweep", "config")
    for other in OPTIONS:
        assert other in out, other
    # the epilog is written by hand: schedulers, checkpoints, exit codes, how to open
    assert_in(out, "synchronous", "tcp://HOST:PORT", "rerunning the same command",
              "exit status: 0 all cells ran; 1 written, some cells failed; 2 bad input; "
              "130 interrupted", "xr.open_dataset")
    assert not cli.output.exists()


def check_version(flag, cli):
    out, err = cli.ok(flag)
    assert squash(out) == f"rrm_fast {rrm_fast.__version__} (python -m rrm_fast.sweep)"
    assert not cli.output.exists()


def check_output(flag, cli):
    """--output overrides the config's output, relative to the current directory."""
    here = cli.tmp / "cwd"
    here.mkdir()
    cli.monkeypatch.chdir(here)
    out, err = cli.ok(flag, "sub/elsewhere.nc")
    assert (here / "sub" / "elsewhere.nc").exists()
    assert not cli.output.exists() and not (cli.tmp / "sub").exists()
    assert_in(out, f"wrote {here / 'sub' / 'elsewhere.nc'}")


def estimated_workers(out):
    return int(assert_search(r"estimated run time: .* on (\d+) worker\(s\)", out).group(1))


def check_scheduler(flag, cli):
    """--scheduler overrides execution.scheduler (synchronous in the config)."""
    assert estimated_workers(cli.ok("--dry-run")[0]) == 1  # synchronous: one worker
    assert estimated_workers(cli.ok(flag, "local", "--workers", 3, "--dry-run")[0]) == 3
    address = f"tcp://127.0.0.1:{free_port()}"
    assert_in(cli.refused(flag, address, "--connect-timeout", 0.2),
              f"no dask scheduler answers at {address}")
    assert_in(cli.refused(flag, "cluster"), "--scheduler:", "'cluster'")
    assert not cli.output.exists()


def check_workers(flag, cli):
    """--workers sets the local cluster's size (the dry run's estimate is per worker)."""
    assert estimated_workers(cli.ok("--scheduler", "local", "--dry-run")[0]) >= 1
    for n in (1, 5):
        out, _ = cli.ok("--scheduler", "local", flag, n, "--dry-run")
        assert estimated_workers(out) == n
    assert_in(cli.refused("--scheduler", "local", flag, 0), "give at least 1 worker")


def check_connect_timeout(flag, cli):
    """--connect-timeout bounds the wait for a tcp:// scheduler (default 10 s)."""
    address = f"tcp://127.0.0.1:{free_port()}"
    t0 = time.monotonic()
    err = cli.refused("--scheduler", address, flag, 0.3, "--dry-run")
    assert time.monotonic() - t0 < 5
    assert_in(err, f"no dask scheduler answers at {address}", "waited 0.3 s")
    assert_in(cli.refused(flag, 0), "--connect-timeout 0.0", "positive number of seconds")


def check_fresh(flag, cli):
    """A checkpoint of another sweep is refused, and discarded with --fresh."""
    import rrm_fast.sweep as sweep
    from rrm_fast.sweep import store
    from rrm_fast.sweep.grid import compute_cells

    p = sweep.plan(cli.config, probe=False)
    task = p.tasks_for(np.arange(p.grid.n_cells))[0]
    prof = p.grid.profiles[task.profile].profile
    other = store.Checkpoint(p.output, "the key of another sweep")
    other.open()
    other.save(compute_cells(prof.z, prof.dx, [p.grid.cell(int(i))[1] for i in task.cells],
                             task.cells))
    assert_in(cli.refused(), "was written by a different sweep", "--fresh")
    assert not cli.output.exists() and other.dir.exists()
    out, err = cli.ok(flag)
    assert_in(err, "(12 cells), 0 cells restored")
    assert cli.output.exists() and not other.dir.exists()


def check_dry_run(flag, cli):
    out, err = cli.ok(flag)
    assert_in(out, "= 12 cells", "dry run: nothing computed.")
    assert not cli.output.exists()
    assert not cli.output.with_name("grid.nc.parts").exists()


def check_csv(flag, cli):
    out, err = cli.ok(flag, cli.tmp / "g.csv")
    assert_in(out, f"wrote {cli.tmp / 'g.csv'}")
    lines = (cli.tmp / "g.csv").read_text().splitlines()
    assert len(lines) == 12 * 3 + 1 and "crr" in lines[0].split(",")


def check_no_profiles(flag, cli):
    cli.ok("--quiet", "--output", cli.tmp / "with.nc")
    cli.ok(flag, "--quiet")
    assert "z" in xr.open_dataset(cli.tmp / "with.nc")
    ds = xr.open_dataset(cli.output)
    assert "z" not in ds and "mpd" in ds and ds.crr.size == 12 * 3


def check_quiet(flag, cli):
    _, loud = cli.ok("--output", cli.tmp / "loud.nc")
    assert_in(loud, "12 cells in")  # without it: the summary on stderr
    out, err = cli.ok(flag)
    assert err == "" and out == ""  # nothing on success: the exit code says it
    assert cli.output.is_file()


def check_max_cells(flag, cli):
    """--max-cells raises or lowers the grid-size limit (execution.max_cells)."""
    out, _ = cli.ok(flag, 12, "--dry-run")
    assert_in(out, "= 12 cells")
    assert_in(cli.refused(flag, 11, "--dry-run"), "the grid has 12 cells",
              "more than the limit of 11", "--max-cells")
    assert not cli.output.exists()


def check_overwrite(flag, cli):
    """An output written by another config is refused, and replaced with --overwrite."""
    cli.ok("--quiet")
    changed = yaml.safe_load(cli.config.read_text())
    changed["rubber"]["C"] = 2e4
    changed["sweep"].pop("C")
    cli.config.write_text(yaml.safe_dump(changed, sort_keys=False))
    assert_in(cli.refused(), str(cli.output), "written by another config",
              "rubber, sweep changed", "--overwrite")
    cli.ok(flag, "--quiet")
    assert xr.open_dataset(cli.output).crr.size == 6 * 3


CHECKS = {"help": check_help, "version": check_version, "output": check_output,
          "scheduler": check_scheduler, "workers": check_workers,
          "connect_timeout": check_connect_timeout, "fresh": check_fresh,
          "overwrite": check_overwrite,
          "dry_run": check_dry_run, "csv": check_csv, "no_profiles": check_no_profiles,
          "quiet": check_quiet, "max_cells": check_max_cells}


@pytest.mark.parametrize("flag", sorted(OPTIONS))
def test_every_flag_does_what_it_says(flag, small_config, tmp_path, capsys, monkeypatch):
    """Each option string of the parser (aliases too) changes what the command does."""
    check = CHECKS.get(OPTIONS[flag])
    assert check is not None, f"{flag}: no check of what it does; add one to CHECKS"
    check(flag, Cli(small_config, tmp_path, capsys, monkeypatch))


def test_version():
    result = run_cli("--version", timeout=60)
    assert result.returncode == 0 and rrm_fast.__version__ in squash(result.stdout)


def test_bundled_default_config_dry_run():
    """The fast check of the bundled config: valid, 300 cells, well under a minute of work."""
    result = run_cli(REPO / "configs" / "grid.yaml", "--dry-run", "--workers", "2",
                     timeout=120)
    assert result.returncode == 0, result.stderr
    assert "captif" not in result.stderr
    assert_in(result.stdout, "profile 10", "= 300 cells", "dry run: nothing computed.")
    seconds = float(assert_search(r"estimated run time: (\S+) s of compute on 2 worker",
                                  result.stdout).group(1))
    assert seconds < 30  # the other half of the minute: cluster start-up and writing


@pytest.mark.slow  # fast: test_bundled_default_config_dry_run (size and estimated time)
def test_bundled_default_config_runs_in_under_a_minute(tmp_path):
    t0 = time.time()
    result = run_cli(REPO / "configs" / "grid.yaml", "--output", tmp_path / "grid.nc",
                     "--workers", "2", timeout=300)
    assert result.returncode == 0, result.stderr
    assert time.time() - t0 < 60
    assert_in(result.stdout, "open it with")
    assert_in(result.stderr, "300 cells")
    # the README's account of the one warning line this run prints
    assert_in(result.stderr, "8 cell(s) warned")
    ds = xr.open_dataset(tmp_path / "grid.nc")
    warned = (abs(ds.crr) > 1).any("mu_loc")
    assert int(warned.sum()) == 8 and 1.0 < float(abs(ds.crr).max()) < 1.6
    where = ds.crr.isel(mu_loc=0).where(warned)
    assert set(where.dropna("profile", how="all").profile.values) <= {
        "station_0", "station_1", "station_10"}
    assert not warned.sel(K=[3e8, 1e9]).any() and not warned.sel(kinematics="rolling").any()
    assert (ds.status.where(warned) == 0).sum() == 8 * ds.sizes["mu_loc"]
