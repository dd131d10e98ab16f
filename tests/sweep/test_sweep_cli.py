"""The command line: every bad input gets one paragraph and exit 2, no traceback."""

import copy
import re

import pytest
import yaml

from rrm_fast.sweep.__main__ import build_parser, main

from conftest import REPO, run_cli


def run_main(capsys, config_or_path, write_config, *args):
    path = config_or_path if not isinstance(config_or_path, dict) else write_config(
        config_or_path)
    code = main([str(path), *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def flat(text):
    return " ".join(text.split())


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
    assert re.search(match, flat(err)), err


def test_unreadable_profile(small_config, write_config, tmp_path, capsys):
    (tmp_path / "profiles" / "garbage.csv").write_bytes(b"\x00\x01 not, a\nprofile at all\n")
    c = bad(small_config, profiles=[{"name": "g", "file": "profiles/garbage.csv"}])
    code, out, err = run_main(capsys, c, write_config)
    assert code == 2
    assert_one_paragraph(err)
    assert "garbage.csv" in err


def test_profile_too_short_for_the_tire(small_config, write_config, tmp_path, capsys):
    from conftest import write_text_profile

    write_text_profile(tmp_path / "profiles" / "short.csv", n=300)
    c = bad(small_config, profiles=[{"name": "short", "file": "profiles/short.csv"}])
    code, out, err = run_main(capsys, c, write_config)
    assert code == 2
    assert_one_paragraph(err)
    assert "profile 'short'" in err and "needs at least" in flat(err)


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
    assert "cannot be written" in flat(err) and "afile/sub/grid.nc" in flat(err)


def test_yaml_syntax_error(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("output: x.nc\nprofiles:\n  - {surrogate: E1\nsweep: {}\n")
    code = main([str(path)])
    err = capsys.readouterr().err
    assert code == 2
    assert_one_paragraph(err)
    assert "YAML syntax error at line 4" in flat(err)


def test_dry_run_computes_nothing(small_config, write_config, tmp_path, capsys):
    code, out, err = run_main(capsys, small_config, write_config, "--dry-run")
    assert code == 0
    assert "= 12 cells" in out and "tasks:" in out and "element-steps" in out
    assert "estimated run time" in out and "timed probe" in out
    assert not (tmp_path / "out" / "grid.nc").exists()
    assert not (tmp_path / "out" / "grid.nc.parts").exists()


def test_run_prints_where_and_how_to_open(small_config, write_config, tmp_path, capsys):
    code, out, err = run_main(capsys, small_config, write_config, "--csv",
                              str(tmp_path / "g.csv"), "--no-profiles")
    assert code == 0, err
    assert f"wrote {tmp_path / 'out' / 'grid.nc'}" in out
    assert "xr.open_dataset(" in out
    assert "12 cells" in flat(err) and "0 cells restored" in flat(err)  # the summary
    import xarray as xr

    ds = xr.open_dataset(tmp_path / "out" / "grid.nc")
    assert "z" not in ds and "mpd" in ds
    assert (tmp_path / "g.csv").read_text().count("\n") == 12 * 3 + 1


def test_help_documents_every_option():
    result = run_cli("--help", timeout=60)
    assert result.returncode == 0
    for action in build_parser()._actions:
        for flag in action.option_strings:
            assert flag in result.stdout, flag
    for word in ("synchronous", "tcp://HOST:PORT", "exit status", "checkpoint"):
        assert word in result.stdout


def test_version():
    import rrm_fast

    result = run_cli("--version", timeout=60)
    assert result.returncode == 0 and rrm_fast.__version__ in result.stdout


def test_bundled_default_config_dry_run():
    result = run_cli(REPO / "configs" / "grid.yaml", "--dry-run", timeout=120)
    assert result.returncode == 0, result.stderr
    assert "profile 10" in result.stdout and "captif" not in result.stderr


def test_bundled_default_config_runs_in_under_a_minute(tmp_path):
    import time

    t0 = time.time()
    result = run_cli(REPO / "configs" / "grid.yaml", "--output", tmp_path / "grid.nc",
                     "--workers", "2", timeout=300)
    assert result.returncode == 0, result.stderr
    assert time.time() - t0 < 60
    assert "open it with" in result.stdout and "300 cells" in result.stderr
