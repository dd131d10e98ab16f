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
from .results import format_value, select_cell

__all__ = ["MPD_ONLY", "MPD_RSK_SLOPE", "Regression", "regress", "texture_regression",
           "variance_explained"]

MPD_ONLY = ("mpd",)
MPD_RSK_SLOPE = ("mpd", "rsk", "rms_slope")


def _ols(y, X):
    """Least squares of y (n,) on [1, X] (n, p), skipping non-finite rows.

    Returns coef (p + 1,) with the intercept first, r2, adj_r2, fitted (n,), residuals
    (n,), n_used. Too few finite rows give NaN.
    """
    y = np.asarray(y, dtype=np.float64)
    X = np.asarray(X, dtype=np.float64).reshape(y.shape[0], -1)
    p = X.shape[1]
    ok = np.isfinite(y) & np.isfinite(X).all(axis=1)
    n = int(ok.sum())
    coef = np.full(p + 1, np.nan)
    fitted = np.full(y.shape, np.nan)
    if n < p + 1:
        return coef, np.nan, np.nan, fitted, fitted.copy(), float(n)
    A = np.column_stack([np.ones(n), X[ok]])
    coef, *_ = np.linalg.lstsq(A, y[ok], rcond=None)
    fitted[ok] = A @ coef
    residuals = y - fitted
    ss_res = float(np.sum(residuals[ok] ** 2))
    ss_tot = float(np.sum((y[ok] - y[ok].mean()) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0.0 else np.nan
    adj = 1.0 - (1.0 - r2) * (n - 1) / (n - p - 1) if n - p - 1 > 0 else np.nan
    return coef, r2, adj, fitted, residuals, float(n)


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

    @property
    def slope(self) -> xr.DataArray:
        """Coefficient of the first term (the slope of a one-term fit)."""
        return self.coef.sel(term=self.terms[0], drop=True)

    def to_dataset(self) -> xr.Dataset:
        """All fields as one Dataset."""
        return xr.Dataset({"intercept": self.intercept, "coef": self.coef, "r2": self.r2,
                           "adj_r2": self.adj_r2, "n": self.n, "fitted": self.fitted,
                           "residuals": self.residuals})

    def __repr__(self):
        head = (f"Regression of {self.response} on {' + '.join(self.terms)} "
                f"over {self.dim}")
        if self.r2.ndim == 0:
            eq = f"{self.response} = {float(self.intercept):.4g}" + "".join(
                f" {'+' if float(c) >= 0 else '-'} {abs(float(c)):.4g} {t}"
                for t, c in zip(self.terms, self.coef.values))
            return (f"{head} (n = {int(self.n)})\n  {eq}\n"
                    f"  R^2 = {float(self.r2):.4f}, adjusted R^2 = {float(self.adj_r2):.4f}\n"
                    f"  residuals: " + ", ".join(
                        f"{k}={v:+.3g}" for k, v in zip(
                            self.residuals[self.dim].values, self.residuals.values)))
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


def regress(y, predictors, *, dim="profile", response=None) -> Regression:
    """Ordinary least squares of ``y`` on several predictors along ``dim``.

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

    Returns
    -------
    Regression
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

    def fit(yv, Xv):
        coef, r2, adj, fitted, resid, n = _ols(yv, Xv)
        return coef[0], coef[1:], r2, adj, n, fitted, resid

    out = xr.apply_ufunc(
        fit, y, X,
        input_core_dims=[[dim], [dim, "term"]],
        output_core_dims=[[], ["term"], [], [], [], [dim], [dim]],
        vectorize=True,
    )
    intercept, coef, r2, adj, n, fitted, resid = out
    coef = coef.assign_coords(term=list(names))
    return Regression(response=response or (y.name or "y"), terms=names,
                      intercept=intercept, coef=coef, r2=r2, adj_r2=adj, n=n,
                      fitted=fitted, residuals=resid, dim=dim)


def _measure(ds, name):
    if name not in ds:
        raise RRMError(f"texture measure {name!r} is not in the result (measures found: "
                       f"{', '.join(m for m in ('mpd', 'etd', 'rsk', 'rku', 'rms_slope', 'rq') if m in ds) or 'none'}).")
    return ds[name]


def texture_regression(ds, measures=MPD_ONLY, *, var="crr", sel=None) -> Regression:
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

    Returns
    -------
    Regression
    """
    ds = select_cell(ds, sel)
    if var not in ds:
        raise RRMError(f"variable {var!r} is not in the result.")
    preds = {m: _measure(ds, m) for m in measures}
    return regress(ds[var], preds, dim="profile", response=var)


def variance_explained(ds, *, var="crr", sel=None,
                       models=(MPD_ONLY, MPD_RSK_SLOPE)) -> xr.Dataset:
    """R^2 and adjusted R^2 of several texture models, over the grid.

    Returns a Dataset with ``r2`` and ``adj_r2`` over a ``model`` dim whose labels are the
    terms joined by ``+`` (``"mpd"``, ``"mpd+rsk+rms_slope"``).
    """
    fits = [texture_regression(ds, m, var=var, sel=sel) for m in models]
    label = xr.DataArray(["+".join(m) for m in models], dims="model", name="model")
    return xr.Dataset({"r2": xr.concat([f.r2 for f in fits], dim=label),
                       "adj_r2": xr.concat([f.adj_r2 for f in fits], dim=label)})
