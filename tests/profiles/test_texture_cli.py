"""The command line: python -m rrm_fast.texture."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rrm_fast.profiles import captif_paths, surrogate
from rrm_fast.texture import build_parser, main

ROOT = Path(__file__).resolve().parents[2]


def run_cli(*args):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", "rrm_fast.texture", *map(str, args)],
        capture_output=True, text=True, env=env, cwd=ROOT, timeout=120,
    )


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
    assert "line 3" in out[1]["error"] and "oops" in out[1]["error"]
    assert "no such file" in out[2]["error"]


def test_table_output_and_error_line(tmp_path, capsys):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    sur = tmp_path / "E1.nc"
    surrogate("E1").to_netcdf(sur)
    code = main([str(sur), str(empty)])
    out, err = capsys.readouterr()
    assert code == 1
    assert "MPD mm" in out and "E1.nc" in out and "0.2700" in out
    assert err.count("\n") == 1 and err.startswith("error:") and "empty" in err


def test_success_exit_zero_and_options(tmp_path, capsys):
    x = np.arange(4000) * 0.05
    z = 0.3 * np.sin(2 * np.pi * x / 10) + 0.01 * x
    p = tmp_path / "p.txt"
    p.write_text("\n".join(f"{a}\t{b}" for a, b in zip(x, z)))
    code = main([str(p), "--json", "--spacing", "1.0", "--no-detrend", "--dx", "0.1", "--x-range", "10", "190"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out[0]["dx_mm"] == pytest.approx(0.1)
    assert out[0]["n_segments"] == 1 and out[0]["mpd_mm"] == pytest.approx(0.3, rel=0.02)


def test_help_documents_every_option():
    res = run_cli("--help")
    assert res.returncode == 0
    parser = build_parser()
    for action in parser._actions:
        for opt in action.option_strings:
            assert opt in res.stdout
        assert action.help, action.dest


def test_usage_error_is_one_line_no_traceback():
    res = run_cli("--spacing", "0.7", "x.csv")
    assert res.returncode == 2 and "Traceback" not in res.stderr
