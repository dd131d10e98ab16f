"""Least-squares regression of Crr on texture measures (the paper's Figures 6-7).

:func:`regress` fits any response on any predictors along a sample dim, one fit per
cell of the other dims; :func:`texture_regression` is that fit of Crr on MPD (or on MPD,
Rsk and RMS slope, the paper's "beyond the macrotexture") across the profiles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..errors import RRMError
from .results import format_value, select_cell, sem_variable

__all__ = ["MPD_ONLY", "MPD_RSK_SLOPE", "Regression", "regress", "texture_regression",
           "variance_explained"]

MPD_ONLY = ("mpd",)
MPD_RSK_SLOPE = ("mpd", "rsk", "rms_slope")


def _ols(y, X, sigma=None):
    """Least squares of y (n,) on [1, X] (n, p), skipping non-finite rows.

    With ``sigma`` (n,), the standard errors of y, weighted least squares with weights
    1 / sigma^2; rows whose sigma is not finite and > 0 are skipped too.

    Returns coef (p + 1,) with the intercept first, r2, adj_r2, fitted (n,), residuals
    (n,), n_used, coef_se (p + 1,), chi2_red and used (n,), the rows the fit used. Too
    few finite rows (fewer than p + 1) give NaN and use none.
    R^2 is the weighted one, 1 - sum w r^2 / sum w (y - mean_w y)^2, with weights (and
    the plain one without). The standard errors are the usual scaled ones,
    sqrt(diag((A^T W A)^-1) s^2), s^2 = sum w r^2 / (n - p - 1): they hold whether or
    not sigma accounts for all the scatter. chi2_red is that s^2 with weights, the sum of
    squared residuals in units of sigma per degree of freedom (~1 when sigma explains
    the scatter); NaN without weights.
    """
    y = np.asarray(y, dtype=np.float64)
    X = np.asarray(X, dtype=np.float64).reshape(y.shape[0], -1)
    p = X.shape[1]
    ok = np.isfinite(y) & np.isfinite(X).all(axis=1)
    if sigma is not None:
        sigma = np.broadcast_to(np.asarray(sigma, dtype=np.float64), y.shape)
        with np.errstate(invalid="ignore"):
            ok &= np.isfinite(sigma) & (sigma > 0)
    n = int(ok.sum())
    coef = np.full(p + 1, np.nan)
    fitted = np.full(y.shape, np.nan)
    if n < p + 1:
        return (coef, np.nan, np.nan, fitted, fitted.copy(), float(n), coef.copy(),
                np.nan, np.zeros(y.shape, dtype=bool))
    A = np.column_stack([np.ones(n), X[ok]])
    if sigma is None:
        w = np.ones(n)
        coef, *_ = np.linalg.lstsq(A, y[ok], rcond=None)
    else:
        w = 1.0 / sigma[ok] ** 2
        root = np.sqrt(w)
        coef, *_ = np.linalg.lstsq(A * root[:, None], y[ok] * root, rcond=None)
    fitted[ok] = A @ coef
    residuals = y - fitted
    if sigma is None:  # the unweighted sums exactly as before weights existed
        ss_res = float(np.sum(residuals[ok] ** 2))
        ss_tot = float(np.sum((y[ok] - y[ok].mean()) ** 2))
    else:
        ss_res = float(np.sum(w * residuals[ok] ** 2))
        y_mean = float(np.sum(w * y[ok]) / np.sum(w))
        ss_tot = float(np.sum(w * (y[ok] - y_mean) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0.0 else np.nan
    dof = n - p - 1
    adj = 1.0 - (1.0 - r2) * (n - 1) / dof if dof > 0 else np.nan
    coef_se = np.full(p + 1, np.nan)
    chi2_red = np.nan
    if dof > 0:
        s2 = ss_res / dof
        cov = np.linalg.pinv(A.T @ (A * w[:, None])) * s2
        coef_se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        if sigma is not None:
            chi2_red = s2
    return coef, r2, adj, fitted, residuals, float(n), coef_se, chi2_red, ok


@dataclass(frozen=True, repr=False)
class Regression:
    """A least-squares fit ``y = intercept + sum_i coef_i x_i`` over profiles (or surfaces).

    Every field is an xarray object; over a grid of cells they keep the grid's dims.

    Attributes
    ----------
    response : str
        Name of y (e.g. ``"crr"``).
    terms : tuple of str
        Names of the predictors (e.g. ``("mpd",)``).
    intercept : xarray.DataArray
        [units of y].
    coef : xarray.DataArray
        Slopes over dim ``term`` [units of y per unit of x].
    r2, adj_r2 : xarray.DataArray
        Coefficient of determination and its adjusted value [1].
    n : xarray.DataArray
        Number of points used (non-finite ones are skipped) [1].
    fitted, residuals : xarray.DataArray
        Over the sample dim (``profile`` or ``surface``).
    dim : str
        The sample dim.
    intercept_se, coef_se : xarray.DataArray
        Standard errors of the intercept and of the slopes (over ``term``), from the
        scatter of the residuals [units of ``intercept``, ``coef``].
    weighted : bool
        Whether the fit is weighted by 1 / sigma^2 (``weights="sem"``).
    chi2_red : xarray.DataArray
        Weighted fits: sum of (residual / sigma)^2 per degree of freedom [1]; about 1
        when the standard errors of y explain the scatter, much more when the scatter
        is systematic (texture a measure does not capture). NaN for unweighted fits.
    used : xarray.DataArray
        Over the sample dim (and the grid's): whether the fit used the sample (none
        when fewer than ``len(terms) + 1`` samples are usable).
    why : xarray.DataArray
        Like ``used`` (of str objects): why a sample was left out (its first input that
        is not finite: a term such as ``"mpd undefined: <the profile's texture_note>"``,
        then the response, then its standard error), ``""`` where it is usable.
    """

    response: str
    terms: tuple
    intercept: xr.DataArray
    coef: xr.DataArray
    r2: xr.DataArray
    adj_r2: xr.DataArray
    n: xr.DataArray
    fitted: xr.DataArray
    residuals: xr.DataArray
    dim: str = "profile"
    intercept_se: xr.DataArray | None = None
    coef_se: xr.DataArray | None = None
    weighted: bool = False
    chi2_red: xr.DataArray | None = None
    used: xr.DataArray | None = None
    why: xr.DataArray | None = None

    @property
    def slope(self) -> xr.DataArray:
        """Coefficient of the first term (the slope of a one-term fit)."""
        return self.coef.sel(term=self.terms[0], drop=True)

    @property
    def slope_se(self) -> xr.DataArray:
        """Standard error of :attr:`slope`."""
        return self.coef_se.sel(term=self.terms[0], drop=True)

    @property
    def dof(self) -> xr.DataArray:
        """Degrees of freedom of the fit, n - len(terms) - 1 [1]: at 0 the fit passes
        through every point (R^2 = 1 means nothing, no standard errors); below, no fit."""
        return self.n - len(self.terms) - 1

    def left_out(self) -> dict:
        """The samples this fit left out, and why: ``{label: reason}`` (one fit only).

        These are the samples with an input that is not finite (:attr:`why`); when too
        few samples remain for a fit (``n < len(terms) + 1``), the usable ones are not
        used either (:attr:`used`) but are not listed here.
        """
        if self.r2.ndim:
            raise RRMError(f"left_out is for one fit; this one has {self.r2.size} cells "
                           f"({', '.join(self.r2.dims)}): select one first.")
        labels = [str(v) for v in self.why[self.dim].values]
        return {label: str(why) for label, why in zip(labels, self.why.values) if str(why)}

    def to_dataset(self) -> xr.Dataset:
        """All fields as one Dataset."""
        return xr.Dataset({"intercept": self.intercept, "coef": self.coef, "r2": self.r2,
                           "adj_r2": self.adj_r2, "n": self.n, "fitted": self.fitted,
                           "residuals": self.residuals, "intercept_se": self.intercept_se,
                           "coef_se": self.coef_se, "chi2_red": self.chi2_red})

    def __repr__(self):
        head = (f"Regression of {self.response} on {' + '.join(self.terms)} "
                f"over {self.dim}" + (", weighted by 1/sem^2" if self.weighted else ""))
        if self.r2.ndim == 0:
            n, k = int(self.n), len(self.terms) + 1
            left = self.left_out() if self.used is not None else {}
            out = ("\n  left out: " + "; ".join(f"{name} ({why})" for name, why in
                                              left.items()) if left else "")
            if n < k:
                return (f"{head} (n = {n})\n  no fit: {k} coefficients need at least {k} "
                        f"usable points" + out)
            eq = f"{self.response} = {float(self.intercept):.4g}" + "".join(
                f" {'+' if float(c) >= 0 else '-'} {abs(float(c)):.4g} {t}"
                for t, c in zip(self.terms, self.coef.values))
            if n == k:
                return (f"{head} (n = {n})\n  {eq}\n  exact: {k} coefficients through {n} "
                        f"points, no R^2 or standard errors (they need {k + 1})" + out)
            se = "standard errors: intercept {:.2g}".format(float(self.intercept_se)) + \
                "".join(f", {t} {float(e):.2g}" for t, e in zip(self.terms,
                                                               self.coef_se.values))
            chi2 = (f", chi^2/dof = {float(self.chi2_red):.3g}" if self.weighted else "")
            used = self.residuals.where(self.used, drop=True) if self.used is not None \
                else self.residuals
            return (f"{head} (n = {n})\n  {eq}\n  {se}\n"
                    f"  R^2 = {float(self.r2):.4f}, adjusted R^2 = {float(self.adj_r2):.4f}"
                    f"{chi2}\n  residuals: " + ", ".join(
                        f"{k}={v:+.3g}" for k, v in zip(
                            used[self.dim].values, used.values)) + out)
        r2 = self.r2.values
        lines = [f"{head}, {r2.size} cells ({', '.join(self.r2.dims)})",
                 f"  R^2: min {np.nanmin(r2):.4f}, median {np.nanmedian(r2):.4f}, "
                 f"max {np.nanmax(r2):.4f}"]
        if np.isfinite(r2).any():
            best = self.r2.where(self.r2 == np.nanmax(r2), drop=True)
            cell = {d: best[d].values[0] for d in best.dims}
            lines.append("  best at " + ", ".join(f"{k}={format_value(v)}"
                                                  for k, v in cell.items()))
        return "\n".join(lines)


def _why(y, X, names, sigma, response, explain):
    """Why each sample is left out of a fit: the first of its inputs that is not finite
    (the predictors in order, the response, sigma), ``""`` where none; ``explain`` maps
    an input's name to the text (a str, or per sample a DataArray of str)."""
    checks = [(X.sel(term=t, drop=True), t, f"{t} is NaN") for t in names]
    checks.append((y, response, f"{response} is NaN"))
    if sigma is not None:
        checks.append((sigma, "sigma", "no standard error (NaN or <= 0)"))
    # str objects: a fixed-width str array as wide as the longest texture_note would
    # take gigabytes over a large grid
    why = xr.full_like(y, "", dtype=object)
    for value, name, default in reversed(checks):  # the first check writes last
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(value) | ((value <= 0) if name == "sigma" else False)
        why = xr.where(bad, explain.get(name, default), why)
    return why.transpose(*y.dims)


def regress(y, predictors, *, dim="profile", response=None, sigma=None,
            explain=None) -> Regression:
    """Least squares of ``y`` on several predictors along ``dim``, optionally weighted.

    Parameters
    ----------
    y : xarray.DataArray
        Response over ``dim`` and any other dims (one fit per cell of the others).
    predictors : dict of str -> xarray.DataArray
        Each over ``dim`` only (or broadcastable to ``y``).
    dim : str
        The sample dimension.
    response : str, optional
        Name of y in the repr; default ``y.name``.
    sigma : xarray.DataArray, optional
        Standard errors of y (broadcastable to it) [units of y]: weighted least squares
        with weights 1 / sigma^2. Points whose sigma is NaN or <= 0 are left out, as
        non-finite y are (``n`` counts the points used). None (default): ordinary least
        squares, with the same numbers as before the option existed.
    explain : dict, optional
        Why a sample is left out when one of the inputs is not finite: the name of a
        predictor, of the response or ``"sigma"`` -> a text (or a DataArray of texts over
        ``dim``); the default says ``"<name> is NaN"`` (see ``Regression.why``).

    Returns
    -------
    Regression
        With the standard errors of the coefficients; weighted fits also carry
        ``chi2_red``.
    """
    if dim not in y.dims:
        raise RRMError(f"y has no dimension {dim!r} (dims: {', '.join(y.dims)}).")
    if not predictors:
        raise RRMError("regress needs at least one predictor.")
    names = tuple(predictors)
    X = xr.concat([xr.DataArray(predictors[k]).astype(float) for k in names],
                  dim=xr.DataArray(list(names), dims="term", name="term"))
    X = X.transpose(..., dim, "term")
    for d in X.dims:
        if d not in (dim, "term") and d not in y.dims:
            raise RRMError(f"predictor dimension {d!r} is not in y.")
    y = y.astype(float)
    response = response or (y.name or "y")
    weighted = sigma is not None
    if weighted:
        sigma = xr.DataArray(sigma).astype(float).broadcast_like(y)
        if dim not in sigma.dims:
            raise RRMError(f"sigma has no dimension {dim!r} (dims: {', '.join(sigma.dims)}).")
    else:
        sigma = xr.full_like(y, np.nan)  # a placeholder apply_ufunc can broadcast

    def fit(yv, Xv, sv):
        coef, r2, adj, fitted, resid, n, se, chi2, used = _ols(yv, Xv,
                                                              sv if weighted else None)
        return coef[0], coef[1:], r2, adj, n, fitted, resid, se[0], se[1:], chi2, used

    out = xr.apply_ufunc(
        fit, y, X, sigma,
        input_core_dims=[[dim], [dim, "term"], [dim]],
        output_core_dims=[[], ["term"], [], [], [], [dim], [dim], [], ["term"], [], [dim]],
        vectorize=True,
    )
    intercept, coef, r2, adj, n, fitted, resid, intercept_se, coef_se, chi2, used = out
    coef = coef.assign_coords(term=list(names))
    coef_se = coef_se.assign_coords(term=list(names))
    why = _why(y, X, names, sigma if weighted else None, response, explain or {})
    return Regression(response=response, terms=names,
                      intercept=intercept, coef=coef, r2=r2, adj_r2=adj, n=n,
                      fitted=fitted, residuals=resid, dim=dim, intercept_se=intercept_se,
                      coef_se=coef_se, weighted=weighted, chi2_red=chi2,
                      used=used.astype(bool), why=why)


def _measure(ds, name):
    if name not in ds:
        raise RRMError(f"texture measure {name!r} is not in the result (measures found: "
                       f"{', '.join(m for m in ('mpd', 'etd', 'rsk', 'rku', 'rms_slope', 'rq') if m in ds) or 'none'}).")
    return ds[name]


def texture_regression(ds, measures=MPD_ONLY, *, var="crr", sel=None,
                       weights=None) -> Regression:
    """Regression of Crr on texture measures across profiles (the paper's Figures 6-7).

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result, or any Dataset with ``var`` and the measures over ``profile``.
    measures : sequence of str
        Per-profile variables: ``MPD_ONLY`` (``("mpd",)``) or ``MPD_RSK_SLOPE``
        (``("mpd", "rsk", "rms_slope")``). MPD is in m, so the slope is per m.
    var : str
        Response variable, default ``crr``.
    sel : dict, optional
        A cell to select first (see :func:`select_cell`); unselected dims give one fit
        per cell.
    weights : {None, "sem"}
        ``"sem"``: weighted least squares with weights 1 / crr_sem^2 (``{var}_sem``),
        profiles without an error bar (NaN) left out. Off by default, because crr_sem
        is the wrong yardstick for this fit in most results: it measures only how far a
        finite profile's mean Crr is from the long-profile one, while the scatter of
        Crr about a texture regression is mostly systematic (the texture the measures
        do not capture). Weighting then hands the fit to the profiles whose Crr
        fluctuates least (the smooth ones, and long scans) instead of treating the
        surfaces alike.
        ``chi2_red`` of a weighted fit says which case holds: near 1 the scatter is
        noise and the weights are right (several profiles of one surface, short
        profiles, differing lengths); far above 1 keep the unweighted fit and read
        crr_sem as error bars (see sweeps/energy/results.md for numbers).

    Returns
    -------
    Regression
    """
    ds = select_cell(ds, sel)
    if var not in ds:
        raise RRMError(f"variable {var!r} is not in the result.")
    if weights not in (None, "sem"):
        raise RRMError(f"weights = {weights!r}: use None or 'sem'.")
    preds = {m: _measure(ds, m) for m in measures}
    sigma = sem_variable(ds, var, required=True) if weights == "sem" else None
    return regress(ds[var], preds, dim="profile", response=var, sigma=sigma,
                   explain=_explain(ds, measures, var))


def _explain(ds, measures, var) -> dict:
    """Why a profile of a sweep result is left out of a texture fit: a measure undefined
    (with the profile's ``texture_note``), ``var`` NaN (with the cell's status), or no
    ``{var}_sem``."""
    explain = {}
    notes = ds["texture_note"] if "texture_note" in ds else None
    for m in measures:
        if notes is None or "profile" not in notes.dims:
            explain[m] = f"{m} undefined"
            continue
        explain[m] = xr.DataArray(
            [f"{m} undefined: {n}" if str(n) else f"{m} undefined" for n in notes.values],
            dims="profile", coords={"profile": notes["profile"].values})
    status = ds["status"] if "status" in ds and var == "crr" else None
    if status is not None and status.dims == ds[var].dims:
        meanings = str(status.attrs.get("flag_meanings", "ok wedge_locked failed")).split()
        flags = [int(f) for f in np.atleast_1d(status.attrs.get("flag_values",
                                                                range(len(meanings))))]
        # one text per flag, referenced by every cell (a grid can have a million)
        table = np.full(max(flags) + 2, f"{var} is NaN", dtype=object)
        for flag, meaning in zip(flags, meanings):
            table[flag] = f"{var} is NaN ({meaning})"
        values = status.values.astype(np.int64)
        values = np.where((values >= 0) & (values <= max(flags)), values, -1)
        explain[var] = status.copy(data=table[values])
    explain["sigma"] = f"no {var}_sem (NaN)"
    return explain


def variance_explained(ds, *, var="crr", sel=None,
                       models=(MPD_ONLY, MPD_RSK_SLOPE), weights=None) -> xr.Dataset:
    """R^2 and adjusted R^2 of several texture models, over the grid.

    Returns a Dataset with ``r2`` and ``adj_r2`` over a ``model`` dim whose labels are the
    terms joined by ``+`` (``"mpd"``, ``"mpd+rsk+rms_slope"``). ``weights`` as for
    :func:`texture_regression` (weighted R^2).
    """
    fits = [texture_regression(ds, m, var=var, sel=sel, weights=weights) for m in models]
    label = xr.DataArray(["+".join(m) for m in models], dims="model", name="model")
    return xr.Dataset({"r2": xr.concat([f.r2 for f in fits], dim=label),
                       "adj_r2": xr.concat([f.adj_r2 for f in fits], dim=label)})
