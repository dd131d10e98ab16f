"""Texture fits say which profiles they left out and why, and never print a NaN error bar.

A sweep keeps a profile whose MPD is undefined (NaN, with the reason in texture_note),
and a cell can fail (Crr NaN): the fits of rrm_fast.analysis and the report's summary
leave such profiles out, and must say so, and a fit left with too few profiles for an
error bar (or for any fit) must say that instead of "+- nan" or dropping its line.
"""

import numpy as np
import pytest

from rrm_fast import analysis, report
from rrm_fast.errors import RRMError
from rrm_fast.sweep.store import write_netcdf
from synthetic_results import DX, MPD, PROFILES, RSK, SLOPE, layout, planted_crr

NOTE = "0 of 2 segments valid: 2 have more than 5 % spikes"
CELL = {"C": 2e4}


def result(n, undefined=(1,), K=(3e8,)):
    """A result over n planted profiles, K x C (2 values) x one mu_loc, whose MPD is
    undefined (NaN, texture_note set) for the profiles ``undefined``."""
    K, C, mu = np.array(K), np.array([1e4, 2e4]), np.array([1e-3])
    crr = planted_crr(*np.meshgrid(K, C, mu, indexing="ij"), mpd=MPD[:n], slope=SLOPE[:n])
    mpd = MPD[:n].copy()
    mpd[list(undefined)] = np.nan
    ds = layout(crr, {"K": K, "C": C, "mu_loc": mu}, PROFILES[:n],
                {"mpd": mpd, "rsk": RSK[:n], "rms_slope": SLOPE[:n]}, [np.zeros(10)] * n, DX)
    for i in undefined:
        ds["texture_note"].values[i] = NOTE
    return ds


def fit_lines(text):
    """The summary's lines from the fits on (the table above them shows NaN MPD as nan)."""
    return text.split("\nat ", 1)[1].splitlines()[1:]


def test_a_fit_names_the_profiles_it_left_out_and_why():
    ds = result(7, undefined=(1, 2))
    ds["crr"].loc[{"profile": "P4", "C": 2e4}] = np.nan
    ds["status"].loc[{"profile": "P4", "C": 2e4}] = 2
    fit = analysis.texture_regression(ds, sel={"K": 3e8, "C": 2e4, "mu_loc": 1e-3})
    assert int(fit.n) == 4
    assert list(fit.used.values) == [True, False, False, False, True, True, True]
    assert fit.left_out() == {"P2": f"mpd undefined: {NOTE}", "P3": f"mpd undefined: {NOTE}",
                              "P4": "crr is NaN (failed)"}
    assert f"left out: P2 (mpd undefined: {NOTE}); P3" in repr(fit)
    assert "P2=" not in repr(fit)  # residuals of the profiles used only
    # over the grid, the reasons are kept per cell (P4 fails at C = 2e4 only)
    grid = analysis.texture_regression(ds)
    assert grid.why.sel(profile="P4", C=1e4).item() == ""
    assert grid.why.sel(profile="P4", C=2e4).item() == "crr is NaN (failed)"
    with pytest.raises(RRMError, match="left_out is for one fit"):
        grid.left_out()


def test_a_weighted_fit_names_the_profiles_without_crr_sem():
    ds = result(5, undefined=())
    ds["crr_sem"].loc[{"profile": "P3"}] = np.nan
    fit = analysis.texture_regression(ds, sel={"K": 3e8, "C": 2e4, "mu_loc": 1e-3},
                                      weights="sem")
    assert int(fit.n) == 4 and fit.left_out() == {"P3": "no crr_sem (NaN)"}


@pytest.mark.parametrize("undefined, n, says", [
    ((1,), 2, "exact: 2 coefficients through 2 points, no R^2 or standard errors"),
    ((0, 1), 1, "no fit: 2 coefficients need at least 2 usable points"),
])
def test_a_fit_too_small_for_an_error_bar_says_so(undefined, n, says):
    fit = analysis.texture_regression(result(3, undefined),
                                      sel={"K": 3e8, "C": 2e4, "mu_loc": 1e-3})
    assert int(fit.n) == n and int(fit.dof) == n - 2
    text = repr(fit)
    assert says in text and "nan" not in text.lower(), text


def test_summary_says_what_each_fit_left_out_and_never_prints_nan(tmp_path, capsys):
    """Three profiles, one without MPD: the MPD fit is exact through two (no error bar),
    the three-measure fit cannot be made; both lines are there and say why."""
    path = write_netcdf(result(3), tmp_path / "result.nc")  # texture_note survives the file
    assert report.main(["summary", str(path), "--no-figures", "--sel", "C=2e4"]) == 0
    lines = fit_lines(capsys.readouterr().out)
    assert lines == [
        "  Crr on MPD: - (exact through its 2 usable profiles: no R^2 or error bar, they "
        "need 3)",
        f"    left out: P2 (mpd undefined: {NOTE})",
        "  weighted by 1/crr_sem^2: - (exact through its 2 usable profiles: no R^2 or "
        "error bar, they need 3)",
        "    left out: P2 (as above)",
        "  Crr on MPD + Rsk + RMS slope: - (2 usable profiles; the fit of 4 coefficients "
        "needs at least 4)",
        "    left out: P2 (as above)",
    ]


def test_summary_fits_with_enough_profiles_give_their_counts(tmp_path):
    ds = result(7, undefined=(1,), K=(3e8, 4e8))  # 4 cells: a Crr column each
    text = report.summary_table(ds, CELL, measured={"P1": 0.09, "P3": 0.1, "P5": 0.11})
    lines = fit_lines(text)
    assert lines[0].startswith("  Crr on MPD: R^2 = ") and lines[0].endswith(
        "per mm MPD (6 profiles)"), lines
    assert lines[1] == f"    left out: P2 (mpd undefined: {NOTE})"
    assert any(line.startswith("  Crr on MPD + Rsk + RMS slope: R^2 = ")
               and line.endswith("; 6 profiles)") for line in lines), lines
    assert lines[-2].startswith("  Crr against measured (profiles): R^2 = ")
    assert lines[-2].endswith("(3 profiles with a measured value)")
    assert lines[-1] == "    without a measured value: P2, P4, P6, P7"
    assert not any("nan" in line.lower() for line in lines), lines


def test_summary_of_a_result_with_a_one_value_axis(tmp_path):
    """K has one value (a dim of size 1, as `sweep: {K: [3e8]}` gives): the fits are
    made at the one cell instead of failing on a 1-element array."""
    text = report.summary_table(result(6, undefined=()), CELL)
    assert fit_lines(text)[0].startswith("  Crr on MPD: R^2 = "), text
