"""The texture command line: python -m rrm_fast.profiles (and its alias rrm_fast.texture)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rrm_fast.texture
from helpers import assert_in
from rrm_fast.profiles import CleaningOptions, captif_paths, surrogate
from rrm_fast.profiles.__main__ import build_parser, cleaning_options, main

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = ("rrm_fast.profiles", "rrm_fast.texture")


def run_cli(*args, module="rrm_fast.profiles"):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", module, *map(str, args)],
        capture_output=True, text=True, env=env, cwd=ROOT, timeout=120,
    )


def test_both_commands_measure_a_captif_file_alike():
    station_0 = ROOT / "rrm_fast" / "data" / "captif" / "station_0.dat"
    runs = [run_cli(station_0, "--json", "--spike-alpha", "6", module=m) for m in COMMANDS]
    for res in runs:
        assert res.returncode == 0 and res.stderr == ""
    assert runs[0].stdout == runs[1].stdout
    (record,) = json.loads(runs[0].stdout)
    assert record["mpd_mm"] == pytest.approx(3.2778, rel=0.01) and record["n_segments"] == 18
    # The alias holds no logic of its own.
    assert rrm_fast.texture.main is main and rrm_fast.texture.build_parser is build_parser


def test_json_output_parses_and_failing_file_gives_error_object(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,z\n0,1\n1,oops\n")
    res = run_cli(captif_paths()["station_0"], bad, tmp_path / "missing.txt", "--json", "--spike-alpha", "6")
    assert res.returncode == 1
    assert "Traceback" not in res.stderr
    out = json.loads(res.stdout)
    assert [Path(r["file"]).name for r in out] == ["station_0.dat", "bad.csv", "missing.txt"]
    good = out[0]
    for key in ("file", "mpd_mm", "etd_mm", "rq_mm", "rsk", "rms_slope", "dx_mm", "length_mm",
                "n_segments", "valid_segments", "dropout_fraction"):
        assert key in good
    assert good["mpd_mm"] == pytest.approx(3.2778, rel=0.01)
    assert good["etd_mm"] == pytest.approx(0.2 + 0.8 * good["mpd_mm"])
    assert good["n_segments"] == 18
    assert_in(out[1]["error"], "line 3", "oops")
    assert_in(out[2]["error"], "no such file")


def test_table_output_and_error_line(tmp_path, capsys):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    sur = tmp_path / "E1.nc"
    surrogate("E1").to_netcdf(sur)
    code = main([str(sur), str(empty)])
    out, err = capsys.readouterr()
    assert code == 1
    assert_in(out, "MPD mm", "E1.nc", "0.2700")
    assert err.count("\n") == 1 and err.startswith("error:")
    assert_in(err, "empty")


def test_success_exit_zero_and_options(tmp_path, capsys):
    x = np.arange(4000) * 0.05
    z = 0.3 * np.sin(2 * np.pi * x / 10) + 0.01 * x
    p = tmp_path / "p.txt"
    p.write_text("\n".join(f"{a}\t{b}" for a, b in zip(x, z)))
    code = main([str(p), "--json", "--spacing", "1.0", "--no-detrend", "--dx", "0.1", "--x-range", "10", "190"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out[0]["dx_mm"] == pytest.approx(0.1)
    assert out[0]["n_segments"] == 1 and out[0]["mpd_mm"] == pytest.approx(0.3, rel=0.02)


def test_flags_are_the_cleaning_options_in_mm():
    parser = build_parser()
    assert cleaning_options(parser.parse_args(["f"])) == CleaningOptions()
    dests = {a.dest for a in parser._actions}
    assert set(CleaningOptions.fields()) <= dests
    args = parser.parse_args(["f", "--dx", "0.1", "--x-range", "10", "190", "--plate-threshold", "25",
                              "--no-despike", "--no-cut-plates", "--spike-alpha", "6"])
    assert cleaning_options(args) == CleaningOptions(
        dx=0.1 * 1e-3, x_range=(10 * 1e-3, 190 * 1e-3), plate_threshold=25 * 1e-3, despike=False,
        cut_plates=False, spike_alpha=6.0)


def test_bad_option_value_is_a_usage_error(capsys):
    code = main([str(captif_paths()["station_0"]), "--max-dropout", "1.5"])
    assert code == 2  # the command line is at fault, not the file
    # Written for the command line: the flag, not the Python keyword.
    assert_in(capsys.readouterr().err, "--max-dropout 1.5 must be a fraction in [0, 1]")


@pytest.mark.parametrize("module", COMMANDS)
def test_help_documents_every_option(module):
    res = run_cli("--help", module=module)
    assert res.returncode == 0
    parser = build_parser()
    for action in parser._actions:
        for opt in action.option_strings:
            assert opt in res.stdout
        assert action.help, action.dest


@pytest.mark.parametrize("module", COMMANDS)
def test_usage_error_is_one_line_no_traceback(module):
    res = run_cli("--spacing", "abc", "x.csv", module=module)
    assert res.returncode == 2 and "Traceback" not in res.stderr


def test_mpd_from_few_segments_is_a_warning_line(capsys):
    """Chipseal at the default spike threshold: station 1 keeps 3 of its 18 segments. The
    MPD is printed, and a warning line says from how many segments, why and what to do."""
    station_1 = captif_paths()["station_1"]
    assert main([str(station_1)]) == 0
    out, err = capsys.readouterr()
    assert_in(out, "3/18")
    assert err.count("\n") == 1
    assert_in(err, "warning: ", "station_1.dat: MPD from 3 of 18 segments only: 15 have more "
              "than 5 % spikes (alpha = 3)", "raise --spike-alpha (--spike-alpha 6 for "
              "chipseal)")
    assert main([str(station_1), "--spike-alpha", "6"]) == 0
    out, err = capsys.readouterr()
    assert_in(out, "16/18")
    assert err == ""
