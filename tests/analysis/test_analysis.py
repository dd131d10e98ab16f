"""rrm_fast.analysis on synthetic results with known answers."""

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import rrm_fast
from rrm_fast import analysis
from rrm_fast.errors import RRMError

from synthetic_results import MPD, RSK, SLOPE, planted_crr, raises


def test_planted_linear_relation_gives_its_slope_and_r2_one(planted):
    ds = planted.copy()
    ds["crr"] = xr.DataArray(2e-3 + 80.0 * ds["mpd"]).broadcast_like(ds["crr"]).transpose(*ds["crr"].dims)
    fit = analysis.texture_regression(ds, sel={"K": 3e8, "C": 1e4, "mu_loc": 1e-3})
    assert float(fit.slope) == pytest.approx(80.0, rel=1e-10)
    assert float(fit.intercept) == pytest.approx(2e-3, rel=1e-10)
    assert float(fit.r2) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(fit.residuals.values, 0.0, atol=1e-15)
    assert "R^2 = 1.0000" in repr(fit)


def test_regression_over_the_grid_keeps_its_dims(planted):
    fit = analysis.texture_regression(planted)
    assert set(fit.r2.dims) == {"K", "C", "mu_loc"}
    assert fit.residuals.dims[-1] == "profile"
    assert "cells" in repr(fit)


def test_three_term_model_explains_a_planted_three_term_relation():
    crr = xr.DataArray(1e-3 + 50 * MPD + 0.01 * RSK + 0.1 * SLOPE, dims="profile")
    preds = {"mpd": xr.DataArray(MPD, dims="profile"), "rsk": xr.DataArray(RSK, dims="profile"),
             "rms_slope": xr.DataArray(SLOPE, dims="profile")}
    three = analysis.regress(crr, preds)
    one = analysis.regress(crr, {"mpd": preds["mpd"]})
    assert float(three.r2) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(three.coef.values, [50, 0.01, 0.1], rtol=1e-8)
    assert float(one.r2) < 0.99


def test_variance_explained_labels_models(planted):
    v = analysis.variance_explained(planted, sel={"K": 3e8, "C": 1e4, "mu_loc": 0.0})
    assert list(v["model"].values) == ["mpd", "mpd+rsk+rms_slope"]
    # planted Crr is linear in mpd and rms_slope: the three-term model is exact
    assert float(v["r2"].sel(model="mpd+rsk+rms_slope")) == pytest.approx(1.0, abs=1e-12)


def test_regression_skips_nan_profiles(planted):
    ds = planted.copy(deep=True)
    ds["crr"][0] = np.nan
    fit = analysis.texture_regression(ds, sel={"K": 3e8, "C": 1e4, "mu_loc": 0.0})
    assert int(fit.n) == 6
    assert np.isnan(fit.residuals.values[0])


def test_correlation_with_measured_values_by_profile(planted):
    cell = {"K": 3e8, "C": 1e4, "mu_loc": 1e-3}
    model = analysis.select_cell(planted, cell)["crr"]
    measured = {p: 2 * float(v) + 1e-2 for p, v in zip(model.profile.values, model.values)}
    c = analysis.correlate(planted, measured, sel=cell)
    assert c.by == "profile"
    assert float(c.r) == pytest.approx(1.0, abs=1e-12)
    assert float(c.slope) == pytest.approx(0.5, rel=1e-9)
    assert float(c.spearman) == pytest.approx(1.0)
    assert "R^2 = 1.0000" in repr(c)


def test_correlation_by_surface_uses_the_surface_mean(planted):
    cell = {"K": 3e8, "C": 1e4, "mu_loc": 1e-3}
    g = analysis.by_surface(analysis.select_cell(planted, cell))
    measured = {s: float(v) for s, v in zip(g.surface.values, g["crr_mean"].values)}
    c = analysis.correlate(planted, measured, sel=cell)
    assert c.by == "surface"
    np.testing.assert_allclose(c.model.values, c.measured.values)


def test_unknown_measured_names_are_an_error(planted):
    with raises(RRMError, "match no"):
        analysis.correlate(planted, {"P1": 1.0, "nowhere": 2.0}, by="profile")


def test_calibration_finds_the_generating_grid_cell_exactly(planted):
    K, C, mu = planted.K.values[2], planted.C.values[4], planted.mu_loc.values[1]
    measured = dict(zip(planted.profile.values, planted_crr(K, C, mu)[:, ...].ravel()))
    cal = analysis.calibrate(planted, measured, refine=None)
    assert cal.grid_best == {"K": K, "C": C, "mu_loc": mu}
    assert cal.grid_misfit == pytest.approx(0.0, abs=1e-15)
    assert cal.optimum is None


@pytest.mark.parametrize("kind", ["rmse", "log"])
def test_calibration_refines_to_off_grid_parameters(planted, kind):
    truth = {"K": 4.1e8, "C": 6.2e3, "mu_loc": 2.7e-3}
    measured = dict(zip(planted.profile.values,
                        planted_crr(truth["K"], truth["C"], truth["mu_loc"]).ravel()))
    cal = analysis.calibrate(planted, measured, kind=kind, refine="interp", maxiter=2000)
    assert cal.optimum_misfit < cal.grid_misfit
    for p, v in truth.items():
        assert cal.optimum[p] == pytest.approx(v, rel=0.03), p
    assert "refined" in repr(cal)


def test_calibration_with_a_fixed_dim_and_misfit_grid(planted):
    measured = dict(zip(planted.profile.values, planted_crr(3e8, 1e4, 1e-3).ravel()))
    cal = analysis.calibrate(planted, measured, sel={"mu_loc": 1e-3}, refine=None)
    assert set(cal.misfit.dims) == {"K", "C"}
    assert cal.fixed == {"mu_loc": 1e-3}
    m = analysis.misfit(planted, measured, kind="rel")
    assert m.dims == ("K", "C", "mu_loc")


@settings(max_examples=30, deadline=None)
@given(values=st.lists(st.floats(-0.05, 0.3), min_size=7, max_size=7),
       kind=st.sampled_from(["rmse", "rel", "log"]))
def test_calibration_misfit_is_the_misfit_function(planted, values, kind):
    measured = dict(zip(planted.profile.values, values))
    with np.errstate(all="ignore"):  # tiny or zero measured values: rel and log blow up
        expected = analysis.misfit(planted, measured, kind=kind)
        finite = expected.values[np.isfinite(expected.values)]
        assume(finite.size > 0)  # otherwise calibrate refuses: no cell to choose
        cal = analysis.calibrate(planted, measured, kind=kind, refine=None)
    xr.testing.assert_identical(cal.misfit, expected)
    assert cal.grid_misfit == finite.min()


def test_calibration_by_resimulation(simulated):
    truth = {"K": 3e8, "C": 1e4}
    measured = {}
    for p in simulated.profile.values:
        out = analysis.simulate_cell(simulated, p, {}, K=truth["K"], C=truth["C"], mu_loc=1e-3)
        measured[p] = float(out["crr"].values[0])
    cal = analysis.calibrate(simulated, measured, sel={"mu_loc": 1e-3}, refine="simulate",
                             maxiter=60)
    assert cal.optimum_misfit <= cal.grid_misfit
    assert "re-simulation" in cal.method


def test_local_sensitivity_of_a_power_law_is_its_exponents(planted):
    ds = planted.copy()
    crr = 1e-2 * (ds.K / 3e8) ** 0.4 * (ds.C / 1e4) ** -0.25 * (1 + 0 * ds.mu_loc) * (1 + 0 * ds.mpd)
    ds["crr"] = crr.transpose(*planted["crr"].dims)
    s = analysis.local_sensitivity(ds)
    np.testing.assert_allclose(s.elasticity.sel(parameter="K").values, 0.4, rtol=1e-10)
    np.testing.assert_allclose(s.elasticity.sel(parameter="C").values, -0.25, rtol=1e-10)
    # mu_loc has a zero: the slope is taken in p, 0 at p = 0, and Crr does not depend on it
    np.testing.assert_allclose(s.elasticity.sel(parameter="mu_loc").values, 0.0, atol=1e-12)
    assert "median" in repr(s)


def test_local_sensitivity_of_mu_matches_the_planted_derivative(planted):
    s = analysis.local_sensitivity(planted, parameters=["mu_loc"])
    e = s.elasticity.sel(parameter="mu_loc")
    expected = planted.mu_loc / planted.crr  # d crr / d mu = 1
    np.testing.assert_allclose(e.values, expected.transpose(*e.dims).values, rtol=1e-10)


def test_sobol_indices_of_an_additive_model():
    pytest.importorskip("SALib")
    problem = {"names": ["K", "C"], "bounds": [[1e8, 5e8], [1e3, 2e4]]}
    pts = analysis.sobol_points(problem, 256, seed=3)
    assert len(pts) == 256 * 6
    K = np.array([p["K"] for p in pts])
    C = np.array([p["C"] for p in pts])
    # y = a + b x1 + c x2 with uniform inputs: S1 = ST = share of variance b^2 var(x1)
    y = (K - 1e8) / 4e8 + 2 * (C - 1e3) / 1.9e4
    ds = xr.Dataset({"crr": (("profile", "point", "mu_loc"), y[None, :, None])},
                    coords={"profile": ["P"], "mu_loc": [0.0], "K": ("point", K),
                            "C": ("point", C)})
    si = analysis.sobol_indices(ds)
    np.testing.assert_allclose(si["S1"].sel(profile="P", mu_loc=0.0).values, [0.2, 0.8], atol=0.05)
    np.testing.assert_allclose(si["ST"].sel(profile="P", mu_loc=0.0).values, [0.2, 0.8], atol=0.05)


def test_sobol_needs_a_points_sweep(planted):
    with raises(RRMError, "points sweep"):
        analysis.sobol_indices(planted)


def test_missing_salib_is_a_clear_error(monkeypatch):
    import builtins

    real = builtins.__import__

    def fake(name, *args, **kw):
        if name.startswith("SALib"):
            raise ImportError("no SALib")
        return real(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", fake)
    with raises(analysis.MissingDependencyError, "pip install"):
        analysis.sobol_points({"names": ["K"], "bounds": [[1, 2]]}, 8)


def test_by_surface_mean_and_spread(planted):
    g = analysis.by_surface(analysis.select_cell(planted, {"K": 3e8, "C": 1e4, "mu_loc": 0.0}))
    crr = analysis.select_cell(planted, {"K": 3e8, "C": 1e4, "mu_loc": 0.0})["crr"].values
    assert list(g.surface.values) == ["S1", "S2", "S3"]
    assert list(g["count"].values) == [2, 2, 3]
    assert float(g["crr_mean"].sel(surface="S3")) == pytest.approx(crr[4:].mean())
    assert float(g["crr_std"].sel(surface="S1")) == pytest.approx(np.std(crr[:2], ddof=1))
    assert float(g["mpd_mean"].sel(surface="S2")) == pytest.approx(MPD[2:4].mean())


def test_status_counts(simulated):
    counts = analysis.status_counts(simulated)
    total = counts["ok"] + counts["wedge_locked"] + counts["failed"]
    assert (total == 2 * 2 * 2).all()


def test_cell_parameters_and_resimulation_reproduce_the_grid(simulated):
    kw = analysis.cell_parameters(simulated, {"K": 4e8, "C": 5e3})
    assert kw["K"] == 4e8 and kw["mu_loc"] == [0.0, 1e-3]
    assert "contact_length" not in kw  # NaN means "not given"
    out = analysis.simulate_cell(simulated, "rough", {"K": 4e8, "C": 5e3})
    expected = simulated["crr"].sel(profile="rough", K=4e8, C=5e3)
    np.testing.assert_array_equal(out["crr"].values, expected.values)


def test_select_cell_errors(planted):
    with raises(RRMError, "not a dimension"):
        analysis.select_cell(planted, {"speed": 3.0})
    with raises(RRMError, "not on the grid"):
        analysis.select_cell(planted, {"K": 3.3e8}, strict=True)
    with raises(RRMError, "not fully selected"):
        analysis.cell_parameters(planted, {"K": 3e8})


def test_open_result_round_trip_and_errors(result_file, tmp_path):
    ds = analysis.open_result(result_file)
    assert "crr" in ds
    with raises(RRMError, "does not exist"):
        analysis.open_result(tmp_path / "missing.nc")
    bad = tmp_path / "bad.nc"
    bad.write_text("not netcdf")
    with raises(RRMError, "cannot be read"):
        analysis.open_result(bad)


def test_sobol_indices_of_a_real_salib_points_sweep(tmp_path):
    """SALib sample -> points: of a config -> sweep -> Sobol indices, end to end."""
    pytest.importorskip("SALib")
    import rrm_fast.sweep as sweep

    problem = {"names": ["C", "K"], "bounds": [[0.0, 3e4], [1e8, 1e9]]}
    points = analysis.sobol_points(problem, 8, calc_second_order=False, log=["K"])
    config = {
        "output": str(tmp_path / "sobol.nc"),
        "tire": {"radius": 0.029, "width": 0.060, "load": 130.67, "speed": 4.31},
        "rubber": {"K": 3e8, "C": 1e4},
        "model": {"mu_loc": 1e-3},
        "profiles": [{"surrogate": "E2", "length": 0.1, "dx": 1e-4, "seed": 1}],
        "points": points,
        "execution": {"scheduler": "synchronous"},
    }
    ds = sweep.run(config)
    assert ds.sizes["point"] == 8 * 4 and (ds.status == 0).all()
    s = analysis.sobol_indices(ds, parameters=["C", "K"], calc_second_order=False)
    st = s["ST"].squeeze()
    assert set(s["parameter"].values) == {"C", "K"}
    # on this road Crr depends strongly on the damping C: it must carry a total index
    assert float(st.sel(parameter="C")) > 0.2
    assert np.all(np.isfinite(st.values))


def test_simulate_parameters_come_from_the_parameter_registry():
    registry = getattr(rrm_fast.params, "PARAMETERS", None)
    if registry is not None:
        assert analysis.SIMULATE_PARAMETERS == tuple(p for p in registry if p != "mu_loc")
    keywords = inspect.signature(rrm_fast.simulate).parameters
    assert set(analysis.SIMULATE_PARAMETERS) <= set(keywords)


def test_every_public_name_is_exported():
    for name in analysis.__all__:
        assert getattr(analysis, name) is not None, name
    for helper in ("is_numeric", "scalar", "format_value", "surface_labels",
                   "align_measured", "axis_transform"):
        assert helper in analysis.__all__


def test_no_module_outside_the_package_uses_its_private_names():
    root = Path(rrm_fast.__file__).parent
    offenders = []
    for path in root.rglob("*.py"):
        if "analysis" in path.relative_to(root).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id == "analysis" and node.attr.startswith("_")):
                offenders.append(f"{path.name}:{node.lineno} analysis.{node.attr}")
            if (isinstance(node, ast.ImportFrom) and "analysis" in (node.module or "")
                    and any(a.name.startswith("_") for a in node.names)):
                offenders.append(f"{path.name}:{node.lineno} from {node.module} import _")
    assert not offenders
