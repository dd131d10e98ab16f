"""The report on an areal result, the default cell (patch) and far-off --sel values.

The areal result is a real synchronous sweep of a 4-row, 0.1 m surrogate strip over
kinematics x G (4 areal cells, a few seconds)."""

import numpy as np
import pytest
import xarray as xr

import rrm_fast.sweep as sweep
from rrm_fast import plot, report
from synthetic_results import flat


@pytest.fixture(scope="module")
def areal_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("areal")
    strip = {"kind": "surrogate", "name": "M1", "length": 0.1, "breadth": 0.06,
             "dx": 1.0e-4, "dy": 0.015, "seed": 1}
    sweep.run({"output": str(d / "s4.nc"), "preset": "ws_cone",
               "profiles": [{"name": "M1", "generate": strip, "rows": 4}],
               "sweep": {"kinematics": ["rolling", "patch"], "G": [0.0, 1.0e3]},
               "execution": {"scheduler": "synchronous"}})
    return d / "s4.nc"


def test_areal_result_reports_with_a_note_for_the_contact_figure(areal_file, capsys):
    rc = report.main([str(areal_file), "--outdir", str(areal_file.parent / "figs")])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "Traceback" not in captured.err
    assert "contact figure skipped: profile M1 is an areal strip of 4 rows" in flat(
        captured.err)
    pngs = sorted(p.name for p in (areal_file.parent / "figs").glob("*.png"))
    assert pngs == ["s4_crr_mpd.png", "s4_crr_params.png", "s4_crr_t.png"]
    # the unset kinematics axis lists rolling first and still defaults to patch
    assert "kinematics = patch (the model's default of rolling, patch)" in flat(captured.err)


def test_areal_crr_t_draws_the_strip_and_contact_is_refused(areal_file, capsys):
    assert report.main(["plot", "crr-t", str(areal_file), "--sel", "G=1e3"]) == 0
    assert (areal_file.parent / "s4_crr_t.png").stat().st_size > 1000
    rc = report.main(["plot", "contact", str(areal_file)])
    err = flat(capsys.readouterr().err)
    assert rc == 2 and "Traceback" not in err
    assert "areal strip of 4 rows" in err and "--profile" in err


def grid(labels, name="kinematics"):
    crr = xr.DataArray(np.zeros((2, 3, len(labels), 2)),
                       dims=("profile", "K", name, "mu_loc"),
                       coords={"profile": ["a", "b"], "K": [1e8, 3e8, 1e9],
                               name: labels, "mu_loc": [0.0, 1e-3]})
    return xr.Dataset({"crr": crr})


@pytest.mark.parametrize("order", [["patch", "rolling"], ["rolling", "patch"]])
def test_default_cell_is_patch_and_says_so(order):
    ds = grid(order)
    assert plot.default_cell(ds) == {"K": 3e8, "kinematics": "patch", "mu_loc": 1e-3}
    notes = plot.cell_defaults(ds, {"K": 1e9})
    assert notes == [f"kinematics = patch (the model's default of {', '.join(order)})",
                     "mu_loc = 0.001 (the value nearest 1e-3)"]


def test_default_of_an_axis_without_the_model_default_is_its_first_value():
    cell = plot.default_cell(grid(["smooth", "grooved"], "tread"), {"K": 1e8})
    assert cell["tread"] == "smooth"


@pytest.mark.parametrize("sel, message", [
    ("K=3e7", "K=3e+07 is outside the axis range; K takes 2e+08, 4e+08"),
    ("K=5e8", "K=5e+08 is outside the axis range"),
    ("C=1e4", "C=10000 is 50% off the nearest grid value 5000; C takes 5000, 20000"),
    ("Kk=1", "Kk is not a swept parameter of the result (did you mean K?); choose from "
             "K, C, mu_loc"),
])
def test_far_off_sel_is_an_error_listing_the_axis(result_file, sel, message, capsys):
    rc = report.main(["summary", str(result_file), "--no-figures", "--sel", sel])
    err = flat(capsys.readouterr().err)
    assert rc == 2 and "Traceback" not in err
    assert f"--sel {message}" in err


def test_near_sel_snaps_with_a_note(result_file, capsys):
    rc = report.main(["summary", str(result_file), "--no-figures", "--sel", "K=2.1e8"])
    err = flat(capsys.readouterr().err)
    assert rc == 0
    assert "K = 2.1e+08 is not on the grid; using the nearest, K = 2e+08" in err
    assert "not set by --sel, using C = 20000 (the middle of the axis)" in err


def test_unknown_measure_suggests_and_lists(result_file, capsys):
    rc = report.main(["plot", "crr-texture", str(result_file), "--measure", "rmsslope"])
    err = flat(capsys.readouterr().err)
    assert rc == 2
    assert "'rmsslope' is not in the result (did you mean rms_slope?)" in err
    assert "mpd" in err and "rsk" in err


def test_plot_labels_use_units_and_name_the_rubber(simulated):
    assert plot._label("G") == "G [N m$^{-1}$]"
    assert plot._value("temperature", 293.15) == "T = 293 K"
    ds = simulated.assign_attrs(rubber="generic_tread")
    assert plot._title_of(ds, {"K": 2e8}).startswith("rubber generic_tread")
