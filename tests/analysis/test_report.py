"""The report CLI on a small result file made in the test."""

import subprocess
import sys

import pytest

from rrm_fast import report
from synthetic_results import flat


@pytest.fixture
def measured_csv(tmp_path):
    path = tmp_path / "measured.csv"
    path.write_text("surface,crr_ws\nA,0.088\nB,0.095\n")
    return path


def test_summary_prints_the_table_and_writes_figures(result_file, measured_csv, capsys):
    rc = report.main([str(result_file), "--measured", str(measured_csv), "--column", "crr_ws",
                      "--sel", "K=2e8"])
    out = capsys.readouterr().out
    assert rc == 0
    for word in ("smooth", "medium", "rough", "MPD[mm]", "Rsk", "ok", "locked", "R^2"):
        assert word in out
    pngs = sorted(p.name for p in result_file.parent.glob("*.png"))
    assert pngs == ["result_contact.png", "result_crr_measured.png", "result_crr_mpd.png",
                    "result_crr_params.png", "result_crr_t.png"]
    assert all(p.stat().st_size > 1000 for p in result_file.parent.glob("*.svg"))


def test_summary_without_figures_shows_every_cell_column(result_file, capsys):
    rc = report.main(["summary", str(result_file), "--no-figures", "--sel", "mu_loc=0"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "Crr at the cell" in out  # 8 cells > 6 columns: cell + min/median/max
    assert not list(result_file.parent.glob("*.png"))


def test_plot_subcommand_writes_one_figure(result_file, tmp_path, capsys):
    out = tmp_path / "figs" / "contact"
    rc = report.main(["plot", "contact", str(result_file), "--profile", "medium",
                      "--step", "300", "-o", str(out)])
    assert rc == 0
    assert (tmp_path / "figs" / "contact.png").stat().st_size > 1000
    assert (tmp_path / "figs" / "contact.svg").is_file()


@pytest.mark.parametrize("args, message", [
    (["missing.nc"], "does not exist"),
    (["plot", "crr-measured", "{result}"], "needs measured values"),
    (["{result}", "--sel", "Q=1"], "--sel Q is not a swept parameter"),
    (["{result}", "--sel", "K"], "NAME=VALUE"),
    (["plot", "crr-t", "{result}", "--profile", "nope"], "not in the result"),
    (["{result}", "--measured", "{result}.csv", "--column", "x"], "does not exist"),
])
def test_user_errors_print_a_message_and_exit_nonzero(result_file, args, message, capsys):
    args = [a.format(result=result_file) for a in args]
    rc = report.main(args)
    err = capsys.readouterr().err
    assert rc == 2
    assert message in flat(err) and "Traceback" not in err


def test_module_runs_as_a_script_with_help():
    done = subprocess.run([sys.executable, "-m", "rrm_fast.report", "--help"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0
    assert "crr-mpd" in done.stdout
    bad = subprocess.run([sys.executable, "-m", "rrm_fast.report", "nowhere.nc"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_plot_crr_texture_subcommand(result_file, capsys):
    rc = report.main(["plot", "crr-texture", str(result_file), "--measure", "rms_slope"])
    assert rc == 0
    assert (result_file.parent / "result_crr_texture.png").stat().st_size > 1000


def test_sel_off_the_grid_says_which_value_it_used(result_file, capsys):
    import xarray as xr

    ks = xr.open_dataset(result_file)["K"].values
    off = 0.9 * ks[0] + 0.1 * ks[1]  # nearest is the first K
    rc = report.main(["summary", str(result_file), "--no-figures", "--sel", f"K={off:g}"])
    err = flat(capsys.readouterr().err)
    assert rc == 0
    assert f"K = {off:g} is not on the grid; using the nearest, K = {ks[0]:g}" in err
    rc = report.main(["summary", str(result_file), "--no-figures", "--sel", f"K={ks[1]:g}"])
    assert rc == 0 and "not on the grid" not in capsys.readouterr().err
