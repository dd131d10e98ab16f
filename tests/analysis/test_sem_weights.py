"""crr_sem in the analysis: standard errors of the fits, weighting by 1/crr_sem^2.

The planted results carry crr_sem (5 % of |Crr| unless a test plants another); weighting
must move a fit towards the profiles with small error bars, and leave every unweighted
number as it was.
"""

import numpy as np
import pytest
import xarray as xr

from rrm_fast import analysis
from rrm_fast.errors import RRMError

from synthetic_results import MPD, PROFILES, planted_crr, raises

CELL = {"K": 3e8, "C": 1e4, "mu_loc": 1e-3}


def profile_array(values):
    return xr.DataArray(np.asarray(values, dtype=float), dims="profile",
                        coords={"profile": PROFILES})


def with_sem(ds, sem_per_profile):
    """``ds`` with crr_sem replaced by one value per profile, over the whole grid."""
    out = ds.copy()
    out["crr_sem"] = profile_array(sem_per_profile).broadcast_like(ds["crr"]).transpose(
        *ds["crr"].dims)
    return out


def test_ordinary_fit_reports_textbook_standard_errors():
    rng = np.random.default_rng(4)
    y = profile_array(1e-3 + 40.0 * MPD + 1e-3 * rng.standard_normal(MPD.size))
    fit = analysis.regress(y, {"mpd": profile_array(MPD)})
    A = np.column_stack([np.ones(MPD.size), MPD])
    coef, res, *_ = np.linalg.lstsq(A, y.values, rcond=None)
    s2 = res[0] / (MPD.size - 2)
    se = np.sqrt(np.diag(np.linalg.inv(A.T @ A)) * s2)
    assert float(fit.slope) == pytest.approx(coef[1], rel=1e-12)
    assert float(fit.intercept_se) == pytest.approx(se[0], rel=1e-9)
    assert float(fit.slope_se) == pytest.approx(se[1], rel=1e-9)
    assert not fit.weighted and np.isnan(float(fit.chi2_red))
    assert "standard errors" in repr(fit)


def test_weighted_fit_is_weighted_least_squares():
    rng = np.random.default_rng(5)
    sigma = np.array([1, 2, 1, 4, 1, 8, 2]) * 1e-3
    y = 1e-3 + 40.0 * MPD + sigma * rng.standard_normal(MPD.size)
    fit = analysis.regress(profile_array(y), {"mpd": profile_array(MPD)},
                           sigma=profile_array(sigma))
    w = 1.0 / sigma ** 2
    A = np.column_stack([np.ones(MPD.size), MPD])
    normal = A.T @ (A * w[:, None])
    coef = np.linalg.solve(normal, A.T @ (w * y))
    chi2 = float(np.sum(w * (y - A @ coef) ** 2)) / (MPD.size - 2)
    np.testing.assert_allclose([float(fit.intercept), float(fit.slope)], coef, rtol=1e-10)
    assert float(fit.chi2_red) == pytest.approx(chi2, rel=1e-10)
    assert float(fit.slope_se) == pytest.approx(np.sqrt(np.linalg.inv(normal)[1, 1] * chi2),
                                                rel=1e-9)
    assert fit.weighted and "weighted by 1/sem^2" in repr(fit)


def test_weighting_follows_the_precise_profiles(planted):
    """Two profiles far off the line but with large error bars: weights ignore them."""
    truth = 2e-3 + 80.0 * MPD
    off = np.zeros(MPD.size)
    off[[2, 5]] = [0.03, -0.02]  # the noisy ones
    ds = planted.copy()
    ds["crr"] = profile_array(truth + off).broadcast_like(ds["crr"]).transpose(
        *ds["crr"].dims)
    ds = with_sem(ds, np.where(off != 0, 0.03, 1e-5))
    plain = analysis.texture_regression(ds, sel=CELL)
    weighted = analysis.texture_regression(ds, sel=CELL, weights="sem")
    assert abs(float(weighted.slope) - 80.0) < 1e-2 * abs(float(plain.slope) - 80.0)
    assert float(weighted.slope) == pytest.approx(80.0, rel=1e-3)
    # the weighted residuals of the precise profiles are tiny, the noisy ones carry the rest
    assert np.abs(weighted.residuals.values[off == 0]).max() < 1e-5
    assert float(weighted.slope_se) < float(plain.slope_se)


def test_unweighted_fits_ignore_crr_sem(planted):
    bare = planted.drop_vars("crr_sem")
    for measures in (analysis.MPD_ONLY, analysis.MPD_RSK_SLOPE):
        a = analysis.texture_regression(planted, measures).to_dataset()
        b = analysis.texture_regression(bare, measures).to_dataset()
        xr.testing.assert_identical(a, b)
    xr.testing.assert_identical(analysis.variance_explained(planted),
                                analysis.variance_explained(bare))


def test_weights_need_a_standard_error(planted):
    with raises(RRMError, "needs the standard error crr_sem"):
        analysis.texture_regression(planted.drop_vars("crr_sem"), weights="sem")
    nan = planted.copy()
    nan["crr_sem"] = nan["crr_sem"] * np.nan
    with raises(RRMError, "NaN everywhere"):
        analysis.texture_regression(nan, weights="sem")
    with raises(RRMError, "use None or 'sem'"):
        analysis.texture_regression(planted, weights="inverse")


def test_weighted_fit_leaves_out_profiles_without_an_error_bar(planted):
    ds = with_sem(planted, [1e-3, np.nan, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3])
    fit = analysis.texture_regression(ds, sel=CELL, weights="sem")
    assert int(fit.n) == 6


def test_weighted_r2_over_the_grid(planted):
    v = analysis.variance_explained(planted, weights="sem")
    assert set(v["r2"].dims) == {"model", "K", "C", "mu_loc"}
    assert np.isfinite(v["r2"].values).all()


def corrupted_measurements(planted):
    """Crr of one grid cell, with P6 measured 50 % high, and the cell's coordinates."""
    K, C, mu = planted.K.values[2], planted.C.values[4], planted.mu_loc.values[1]
    values = planted_crr(K, C, mu).ravel().copy()
    values[5] *= 1.5
    return dict(zip(PROFILES, values)), {"K": K, "C": C, "mu_loc": mu}


def test_calibration_weighted_by_sem_discounts_a_noisy_profile(planted):
    measured, truth = corrupted_measurements(planted)
    ds = with_sem(planted, [1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1.0, 1e-5])
    plain = analysis.calibrate(ds, measured, refine=None)
    weighted = analysis.calibrate(ds, measured, refine=None, weights="sem")
    assert plain.grid_best != truth
    assert weighted.grid_best == truth
    assert weighted.weights == "sem" and "weighted by 1/sem^2" in repr(weighted)
    np.testing.assert_allclose(weighted.model_sem.values, [1e-5] * 5 + [1.0, 1e-5])
    assert "sem (grid)" in repr(plain)  # errors are reported whether or not they weigh


@pytest.mark.parametrize("kind", ["rmse", "rel", "log"])
def test_weighted_misfit_by_hand(planted, kind):
    measured, truth = corrupted_measurements(planted)
    sem = np.array([1, 2, 3, 1, 2, 3, 1]) * 1e-3
    ds = with_sem(planted, sem)
    got = float(analysis.misfit(ds, measured, kind=kind, weights="sem").sel(truth))
    model = analysis.select_cell(ds, truth)["crr"].values
    meas = np.array(list(measured.values()))
    err = {"rmse": model - meas, "rel": (model - meas) / meas,
           "log": np.log(model / meas)}[kind]
    sigma = {"rmse": sem, "rel": sem / meas, "log": sem / model}[kind]
    w = 1.0 / sigma ** 2
    assert got == pytest.approx(np.sqrt(np.sum(w * err ** 2) / np.sum(w)), rel=1e-12)


def test_unweighted_misfit_and_calibration_ignore_crr_sem(planted):
    measured, _ = corrupted_measurements(planted)
    bare = planted.drop_vars("crr_sem")
    for kind in ("rmse", "rel", "log"):
        xr.testing.assert_identical(analysis.misfit(planted, measured, kind=kind),
                                    analysis.misfit(bare, measured, kind=kind))
    a = analysis.calibrate(planted, measured, refine="interp", maxiter=200)
    b = analysis.calibrate(bare, measured, refine="interp", maxiter=200)
    assert a.optimum == b.optimum and a.optimum_misfit == b.optimum_misfit
    assert b.model_sem is None and a.model_sem is not None


def test_weighted_refinement_keeps_the_grid_cell_errors(planted):
    measured, _ = corrupted_measurements(planted)
    ds = with_sem(planted, [1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1.0, 1e-5])
    cal = analysis.calibrate(ds, measured, refine="interp", weights="sem", maxiter=200)
    assert cal.optimum_misfit <= cal.grid_misfit


def test_surface_error_is_the_error_of_the_mean(planted):
    ds = with_sem(planted, [1, 2, 3, 4, 5, 6, 7])
    g = analysis.by_surface(analysis.select_cell(ds, CELL))
    assert float(g["crr_mean_sem"].sel(surface="S1")) == pytest.approx(np.sqrt(1 + 4) / 2)
    assert float(g["crr_mean_sem"].sel(surface="S3")) == pytest.approx(
        np.sqrt(25 + 36 + 49) / 3)
    assert "crr_mean_sem" not in analysis.by_surface(planted.drop_vars("crr_sem"))


def test_correlation_carries_the_model_errors(planted):
    cell = analysis.select_cell(planted, CELL)
    by_profile = analysis.correlate(planted, dict(zip(PROFILES, cell["crr"].values)),
                                    sel=CELL)
    np.testing.assert_allclose(by_profile.model_sem.values, cell["crr_sem"].values)
    by_set = analysis.correlate(planted, {"S1": 0.1, "S2": 0.2, "S3": 0.3}, sel=CELL)
    s1 = cell["crr_sem"].values[:2]
    assert float(by_set.model_sem.sel(surface="S1")) == pytest.approx(
        np.sqrt(np.sum(s1 ** 2)) / 2)
    assert "model sem" in repr(by_set)
