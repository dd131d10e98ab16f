"""Analysis of sweep results: texture regressions, correlation with measurements,
calibration, sensitivity and grouping of profiles into surfaces.

Everything here works on the Dataset that :func:`rrm_fast.sweep.run` writes (dims
``profile``, the sweep axes in config order, ``mu_loc`` last, or ``profile, point,
mu_loc`` for a list of points) and on plain xarray objects of the same shape. Results
are xarray objects or small dataclasses whose ``repr`` reads as a table.

The questions of the paper (Kane, Riahi, Do 2021) map onto these functions:

- Figures 6-7, Crr against MPD: :func:`texture_regression` (MPD alone, or MPD with
  Rsk and RMS slope, the paper's "beyond the macrotexture").
- Figure 5, Crr_RRM against Crr_WS: :func:`correlate`.
- The unknown K, C, mu_loc of the paper: :func:`calibrate`.
- Which parameter matters: :func:`local_sensitivity`, :func:`sobol_indices`.
- Several profiles of one surface: :func:`by_surface`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from .errors import ConfigError, RRMError

__all__ = [
    "MPD_ONLY", "MPD_RSK_SLOPE", "SIMULATE_PARAMETERS", "Regression", "Correlation",
    "Calibration", "Sensitivity", "MissingDependencyError", "open_result", "parameter_dims",
    "select_cell", "cell_parameters", "profile_heights", "simulate_cell", "regress",
    "texture_regression", "variance_explained", "correlate", "misfit", "calibrate",
    "local_sensitivity", "sobol_points", "sobol_indices", "by_surface", "status_counts",
]

MPD_ONLY = ("mpd",)
MPD_RSK_SLOPE = ("mpd", "rsk", "rms_slope")

# The keyword arguments of rrm_fast.simulate that a result file carries as coordinates.
SIMULATE_PARAMETERS = (
    "radius", "width", "load", "speed", "K", "C", "K_static", "contact_length",
    "groove_pitch", "groove_width", "kinematics", "geometry",
)

# Dimensions that are not model parameters.
_NON_PARAMETER_DIMS = ("profile", "point", "surface", "sample", "step")

_MISFITS = ("rmse", "rel", "log")


class MissingDependencyError(RRMError, ImportError):
    """An optional dependency (SALib) is needed for this analysis and is not installed."""


# ---------------------------------------------------------------------------------------
# Reading a result and picking a cell
# ---------------------------------------------------------------------------------------

def open_result(path) -> xr.Dataset:
    """Read a sweep result file (NetCDF) fully into memory.

    Parameters
    ----------
    path : str or Path
        A file written by ``rrm_fast.sweep.run``.

    Returns
    -------
    xarray.Dataset

    Raises
    ------
    RRMError
        If the file is missing, unreadable or has no ``crr`` over ``profile``.
    """
    path = Path(path)
    if not path.is_file():
        raise RRMError(f"result file {str(path)!r} does not exist: give the NetCDF file "
                       "that rrm_fast.sweep wrote (e.g. results/grid.nc).")
    try:
        with xr.open_dataset(path) as ds:
            ds = ds.load()
    except Exception as exc:  # netCDF4/h5 raise several unrelated types
        raise RRMError(f"result file {str(path)!r} cannot be read as NetCDF: {exc}") from None
    if "crr" not in ds or "profile" not in ds["crr"].dims:
        raise RRMError(f"result file {str(path)!r} has no variable crr over a profile "
                       "dimension: it is not an rrm_fast sweep result.")
    return ds


def parameter_dims(obj) -> tuple[str, ...]:
    """The dimensions of ``obj`` that are model parameters (not profile, point, ...)."""
    return tuple(d for d in obj.dims if d not in _NON_PARAMETER_DIMS)


def _is_numeric(coord) -> bool:
    return np.issubdtype(np.asarray(coord).dtype, np.number)


def select_cell(obj, sel: dict | None = None, *, strict: bool = False):
    """Select one value of some dimensions; numeric values snap to the nearest grid value.

    Parameters
    ----------
    obj : xarray.Dataset or xarray.DataArray
    sel : dict
        ``{dim: value}``; a dimension not in ``obj`` is an error, a value off the grid
        snaps to the nearest one (``strict=True`` makes that an error too).

    Returns
    -------
    Same type as ``obj``, with the selected dimensions dropped.
    """
    if not sel:
        return obj
    out = obj
    for name, value in sel.items():
        if name not in out.dims:
            raise RRMError(f"cannot select {name} = {value!r}: {name} is not a dimension of "
                           f"the result (dimensions: {', '.join(obj.dims)}).")
        coord = out[name]
        if _is_numeric(coord) and not isinstance(value, str):
            picked = out.sel({name: float(value)}, method="nearest")
            got = float(picked[name])
            if strict and not math.isclose(got, float(value), rel_tol=1e-9, abs_tol=0.0):
                raise RRMError(f"{name} = {value!r} is not on the grid; nearest is {got!r}.")
            out = picked
        else:
            values = [str(v) for v in coord.values]
            if str(value) not in values:
                raise RRMError(f"{name} = {value!r} is not on the grid; choose one of "
                               f"{', '.join(values)}.")
            out = out.isel({name: values.index(str(value))})
    return out


def _scalar(value):
    """A plain Python scalar from a 0-d array; NaN and empty strings become None."""
    value = np.asarray(value).item() if np.ndim(value) == 0 else value
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, str) and value in ("", "None", "none"):
        return None
    if isinstance(value, np.generic):
        value = value.item()
    return value


def cell_parameters(ds, sel: dict | None = None, **overrides) -> dict:
    """The :func:`rrm_fast.simulate` keyword arguments of one cell of a result.

    Fixed parameters come from the 0-d coordinates, swept ones from ``sel`` (snapped to
    the grid). ``mu_loc`` is the selected value, or all the grid's values if it is not
    selected (simulate evaluates them in one pass). In points mode give ``point=i``.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result.
    sel : dict
        One value for every swept dimension except ``profile`` and (optionally) ``mu_loc``.
    **overrides
        Parameters to set instead (a swept one given here needs no value in ``sel``).

    Returns
    -------
    dict
        Keyword arguments of ``rrm_fast.simulate`` (without ``z``, ``dx``).
    """
    sel = dict(sel or {})
    ds = ds.isel({d: 0 for d in overrides if d in ds.dims and d not in sel})
    point = sel.pop("point", None)
    cell = ds
    if point is not None:
        if "point" not in ds.dims:
            raise RRMError("point = ... given but the result has no point dimension.")
        cell = cell.isel(point=int(point))
    cell = select_cell(cell, sel)
    cell = cell.isel({d: 0 for d in cell.dims if cell.sizes[d] == 1
                      and d not in ("profile", "sample", "mu_loc")})
    kwargs = {}
    for name in SIMULATE_PARAMETERS:
        if name not in cell.coords and name not in cell.data_vars:
            continue
        var = cell[name]
        extra = [d for d in var.dims if d != "profile"]
        if extra:
            raise RRMError(f"the cell is not fully selected: {name} still varies over "
                           f"{', '.join(extra)}; give a value for each of them.")
        if "profile" in var.dims:  # a per-profile parameter: the caller picks the profile
            continue
        value = _scalar(var.values)
        if value is not None:
            kwargs[name] = value
    mu = cell["mu_loc"].values
    kwargs["mu_loc"] = float(mu) if mu.ndim == 0 else [float(v) for v in mu]
    kwargs.update(overrides)
    missing = [p for p in ("radius", "width", "load", "speed", "K", "C") if p not in kwargs]
    if missing:
        raise RRMError(f"the result does not carry {', '.join(missing)} as coordinates: "
                       "it cannot be re-simulated.")
    return kwargs


def profile_heights(ds, profile) -> tuple[np.ndarray, float]:
    """The cleaned heights z [m] (padding removed) and spacing dx [m] of one profile."""
    names = [str(p) for p in ds["profile"].values]
    if str(profile) not in names:
        raise RRMError(f"profile {profile!r} is not in the result; profiles: "
                       f"{', '.join(names)}.")
    if "z" not in ds:
        raise RRMError("the result does not store the profile heights z: it cannot be "
                       "re-simulated.")
    one = ds.isel(profile=names.index(str(profile)))
    z = np.asarray(one["z"].values, dtype=np.float64)
    z = z[np.isfinite(z)]
    return z, float(one["dx"])


def simulate_cell(ds, profile, sel: dict | None = None, *, timeseries=False, **overrides):
    """Re-run :func:`rrm_fast.simulate` for one profile and cell of a result.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result with the stored heights ``z`` and spacing ``dx``.
    profile : str
        Profile name.
    sel : dict
        The cell, as for :func:`cell_parameters`.
    timeseries : bool
        Return the per-step series too.
    **overrides
        Parameters to change (e.g. ``mu_loc=0.0``).

    Returns
    -------
    xarray.Dataset
        What ``rrm_fast.simulate`` returns.
    """
    from .model import simulate

    z, dx = profile_heights(ds, profile)
    kwargs = cell_parameters(ds, sel, **overrides)
    return simulate(z, dx, timeseries=timeseries, **kwargs)


# ---------------------------------------------------------------------------------------
# Regression on texture measures
# ---------------------------------------------------------------------------------------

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
            lines.append("  best at " + ", ".join(f"{k}={_fmt(v)}" for k, v in cell.items()))
        return "\n".join(lines)


def _fmt(value):
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.4g}"
    return str(value)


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


# ---------------------------------------------------------------------------------------
# Measured values: per profile or per surface
# ---------------------------------------------------------------------------------------

def _as_mapping(measured) -> dict:
    if isinstance(measured, xr.DataArray):
        if measured.ndim != 1:
            raise RRMError("measured values must be 1-D (one value per profile or surface).")
        return {str(k): float(v) for k, v in zip(measured[measured.dims[0]].values,
                                                 measured.values)}
    if hasattr(measured, "items"):
        return {str(k): float(v) for k, v in measured.items()}
    raise RRMError("measured values must be a dict {name: value}, a pandas Series or a "
                   "1-D DataArray.")


def _surface_labels(ds):
    if "profile_set" not in ds:
        return None
    return [str(s) for s in np.asarray(ds["profile_set"].values).ravel()]


def _aligned(ds, measured, var, by):
    """The model (over ``by``) and measured values on common labels.

    ``by`` is "profile", "surface" (profiles grouped by profile_set, their mean), or None
    (profile if every key is a profile name, else surface).
    """
    meas = _as_mapping(measured)
    obj = ds[var] if isinstance(ds, xr.Dataset) else ds
    profiles = [str(p) for p in obj["profile"].values]
    surfaces = _surface_labels(ds) if isinstance(ds, xr.Dataset) else None
    if by is None:
        by = "profile" if set(meas) <= set(profiles) else "surface"
    if by == "profile":
        model = obj.assign_coords(profile=profiles)
        known = profiles
    elif by == "surface":
        if surfaces is None:
            raise RRMError("measured values are keyed by surface but the result has no "
                           "profile_set; key them by profile name instead ("
                           f"{', '.join(profiles)}).")
        labels = xr.DataArray(surfaces, dims="profile", name="surface")
        model = obj.assign_coords(profile=profiles).groupby(labels).mean()
        known = sorted(set(surfaces))
    else:
        raise RRMError(f"by = {by!r}: use 'profile', 'surface' or None.")
    unknown = sorted(set(meas) - set(known))
    if unknown:
        raise RRMError(f"measured values for {', '.join(unknown)} match no {by} of the "
                       f"result ({by}s: {', '.join(known)}).")
    keys = [k for k in known if k in meas]
    if len(keys) < 2:
        raise RRMError(f"only {len(keys)} measured value(s) match the result: need >= 2.")
    model = model.sel({by: keys})
    measured_da = xr.DataArray([meas[k] for k in keys], dims=by, coords={by: keys},
                               name="measured")
    return model, measured_da, by


@dataclass(frozen=True, repr=False)
class Correlation:
    """Model values against measured ones (the paper's Figure 5: Crr_RRM vs Crr_WS).

    Attributes
    ----------
    by : str
        ``profile`` or ``surface``.
    model, measured : xarray.DataArray
        Over ``by`` (model also over any grid dims).
    r, r2 : xarray.DataArray
        Pearson correlation and its square, the R^2 of a straight line [1].
    slope, intercept : xarray.DataArray
        Line ``model = intercept + slope * measured``.
    ratio : xarray.DataArray
        mean(model) / mean(measured) [1].
    spearman : xarray.DataArray
        Rank correlation [1].
    """

    by: str
    model: xr.DataArray
    measured: xr.DataArray
    r: xr.DataArray
    r2: xr.DataArray
    slope: xr.DataArray
    intercept: xr.DataArray
    ratio: xr.DataArray
    spearman: xr.DataArray

    def __repr__(self):
        n = self.measured.sizes[self.by]
        if self.r.ndim == 0:
            lines = [f"Correlation of model with measured values over {n} {self.by}s",
                     f"  r = {float(self.r):.4f}, R^2 = {float(self.r2):.4f}, "
                     f"Spearman = {float(self.spearman):.4f}",
                     f"  model = {float(self.intercept):.4g} + {float(self.slope):.4g} "
                     f"* measured; mean model / mean measured = {float(self.ratio):.3g}",
                     f"  {self.by:>10} {'measured':>12} {'model':>12}"]
            for k, m, v in zip(self.measured[self.by].values, self.measured.values,
                               self.model.values):
                lines.append(f"  {str(k):>10} {m:12.4g} {v:12.4g}")
            return "\n".join(lines)
        r2 = self.r2.values
        return (f"Correlation of model with measured values over {n} {self.by}s, "
                f"{r2.size} cells ({', '.join(self.r2.dims)})\n  R^2: min "
                f"{np.nanmin(r2):.4f}, median {np.nanmedian(r2):.4f}, max {np.nanmax(r2):.4f}")


def _spearman(a, b):
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 2:
        return np.nan
    ra = np.argsort(np.argsort(a[ok])).astype(float)
    rb = np.argsort(np.argsort(b[ok])).astype(float)
    return float(np.corrcoef(ra, rb)[0, 1])


def correlate(ds, measured, *, var="crr", by=None, sel=None) -> Correlation:
    """Correlate model values with measured ones given per profile or per surface.

    Parameters
    ----------
    ds : xarray.Dataset or xarray.DataArray
        A sweep result (or ``crr`` over ``profile``).
    measured : dict, pandas.Series or xarray.DataArray
        ``{name: value}``; names are profile names or surfaces (``profile_set``).
    var : str
        Model variable, default ``crr``.
    by : {"profile", "surface", None}
        How to match names; None guesses (profile names first). With ``surface`` the
        model value of a surface is the mean over its profiles.
    sel : dict, optional
        A cell to select first; otherwise one correlation per cell.

    Returns
    -------
    Correlation
    """
    ds = select_cell(ds, sel)
    model, meas, by = _aligned(ds, measured, var, by)
    fit = regress(model, {"measured": meas}, dim=by, response=var)
    r = xr.apply_ufunc(
        lambda a, b: _pearson(a, b), model, meas,
        input_core_dims=[[by], [by]], vectorize=True)
    rho = xr.apply_ufunc(_spearman, model, meas, input_core_dims=[[by], [by]],
                         vectorize=True)
    ratio = model.mean(by) / meas.mean(by)
    return Correlation(by=by, model=model, measured=meas, r=r, r2=fit.r2,
                       slope=fit.slope, intercept=fit.intercept, ratio=ratio, spearman=rho)


def _pearson(a, b):
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 2 or np.std(a[ok]) == 0 or np.std(b[ok]) == 0:
        return np.nan
    return float(np.corrcoef(a[ok], b[ok])[0, 1])


# ---------------------------------------------------------------------------------------
# Calibration
# ---------------------------------------------------------------------------------------

def _misfit_values(model, measured, kind, axis=-1):
    """Misfit along ``axis``: rmse [units of y], rel [1] or log [1]; NaN model -> NaN."""
    if kind == "rmse":
        err = model - measured
    elif kind == "rel":
        err = (model - measured) / measured
    elif kind == "log":
        with np.errstate(invalid="ignore", divide="ignore"):
            err = np.where(model > 0, np.log(np.where(model > 0, model, 1.0) / measured),
                           np.inf)
    else:
        raise RRMError(f"misfit = {kind!r} is not one of {', '.join(map(repr, _MISFITS))}.")
    return np.sqrt(np.mean(err ** 2, axis=axis))


def misfit(ds, measured, *, var="crr", by=None, kind="rmse", sel=None) -> xr.DataArray:
    """Misfit between model and measured values at every cell of the grid.

    ``kind``: ``rmse`` root-mean-square difference [units of y]; ``rel`` root-mean-square
    relative difference [1]; ``log`` root-mean-square of ln(model / measured) [1], which
    weighs a smooth surface (Crr ~ 1e-3) like a rough one (Crr ~ 1e-1); a cell with a
    model value <= 0 then has an infinite misfit. A cell with any NaN (wedge-locked,
    failed) has misfit NaN.
    """
    ds = select_cell(ds, sel)
    model, meas, by = _aligned(ds, measured, var, by)
    return xr.apply_ufunc(lambda m, d: _misfit_values(m, d, kind), model, meas,
                          input_core_dims=[[by], [by]]).rename("misfit")


def _axis_transform(values):
    """'log' for a positive, geometrically spaced axis, else 'linear'."""
    v = np.asarray(values, dtype=float)
    if v.size >= 3 and np.all(v > 0):
        lv = np.log(v)
        d = np.diff(lv)
        if np.allclose(d, d[0], rtol=1e-6) and not np.allclose(np.diff(v), np.diff(v)[0],
                                                               rtol=1e-6):
            return "log"
    if v.size == 2 and np.all(v > 0) and v.max() / v.min() >= 10:
        return "log"
    return "linear"


def _forward(values, transform):
    return np.log(values) if transform == "log" else np.asarray(values, dtype=float)


def _backward(t, transform):
    return float(np.exp(t)) if transform == "log" else float(t)


@dataclass(frozen=True, repr=False)
class Calibration:
    """The parameters that best reproduce measured values, on the grid and refined.

    Attributes
    ----------
    parameters : tuple of str
        The fitted parameters (swept dims, ``mu_loc`` included).
    kind : str
        The misfit (see :func:`misfit`).
    misfit : xarray.DataArray
        Misfit at every cell of the grid.
    grid_best : dict
        Coordinates of the best grid cell (parameter -> value); ``point`` in points mode.
    grid_misfit : float
    optimum : dict or None
        Refined optimum within the grid's bounds (None if not refined).
    optimum_misfit : float or None
    model : xarray.DataArray
        Model values at the optimum (or the grid best) over ``by``.
    grid_model : xarray.DataArray
        Model values at the best grid cell.
    measured : xarray.DataArray
    method : str
        How the optimum was found.
    """

    parameters: tuple
    kind: str
    misfit: xr.DataArray
    grid_best: dict
    grid_misfit: float
    optimum: dict | None
    optimum_misfit: float | None
    model: xr.DataArray
    grid_model: xr.DataArray
    measured: xr.DataArray
    method: str
    by: str = "profile"
    fixed: dict = field(default_factory=dict)

    @property
    def best(self) -> dict:
        """The refined optimum if there is one, else the best grid cell."""
        return self.optimum if self.optimum is not None else self.grid_best

    def __repr__(self):
        lines = [f"Calibration on {self.measured.sizes[self.by]} {self.by}s, misfit "
                 f"{self.kind!r}, {self.misfit.size} cells; {self.method}"]
        if self.fixed:
            lines.append("  fixed: " + ", ".join(f"{k}={_fmt(v)}" for k, v in self.fixed.items()))
        lines.append(f"  {'':>12} {'grid cell':>12} {'refined':>12}")
        for p in self.grid_best:
            opt = self.optimum.get(p) if self.optimum else None
            lines.append(f"  {p:>12} {_fmt(self.grid_best[p]):>12} "
                         f"{_fmt(opt) if opt is not None else '-':>12}")
        opt = f"{self.optimum_misfit:.4g}" if self.optimum_misfit is not None else "-"
        lines.append(f"  {'misfit':>12} {self.grid_misfit:12.4g} {opt:>12}")
        lines.append(f"  {self.by:>12} {'measured':>12} {'model':>12}")
        for k, m, v in zip(self.measured[self.by].values, self.measured.values,
                           self.model.values):
            lines.append(f"  {str(k):>12} {m:12.4g} {v:12.4g}")
        return "\n".join(lines)


def calibrate(ds, measured, *, var="crr", by=None, kind="rmse", sel=None,
              refine="interp", maxiter=400) -> Calibration:
    """Find the parameters whose model values best fit measured ones.

    First the best cell of the grid (least misfit), then, with ``refine``, a refined
    optimum inside the grid's bounds, starting from that cell.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result.
    measured : dict, pandas.Series or xarray.DataArray
        Measured values per profile or per surface (see :func:`correlate`).
    var : str
        Model variable, default ``crr``.
    by : {"profile", "surface", None}
        How to match names.
    kind : {"rmse", "rel", "log"}
        The misfit (see :func:`misfit`).
    sel : dict, optional
        Dims to hold fixed (e.g. ``{"kinematics": "patch"}``); all others are fitted.
    refine : {"interp", "simulate", None}
        ``interp``: minimise the misfit of the grid interpolated per profile (pchip or
        linear in each numeric axis, in log for geometrically spaced axes);
        ``simulate``: minimise by re-running the model on the stored profiles (needs
        ``z``); None: grid cell only. String axes (kinematics) and points mode are not
        interpolated: the grid value is kept.
    maxiter : int
        Iterations of the optimiser (Nelder-Mead with bounds).

    Returns
    -------
    Calibration
    """
    from scipy import optimize

    fixed = dict(sel or {})
    ds = select_cell(ds, fixed)
    if refine not in ("interp", "simulate", None):
        raise RRMError(f"refine = {refine!r}: use 'interp', 'simulate' or None.")
    model, meas, by = _aligned(ds, measured, var, by)
    mis = xr.apply_ufunc(lambda m, d: _misfit_values(m, d, kind), model, meas,
                         input_core_dims=[[by], [by]]).rename("misfit")
    values = np.where(np.isfinite(mis.values), mis.values, np.inf)
    if not np.isfinite(values).any():
        raise RRMError("every cell has an undefined misfit (NaN Crr, or Crr <= 0 with "
                       "misfit 'log'): widen the grid or use misfit='rmse'.")
    idx = np.unravel_index(int(np.argmin(values)), values.shape)
    best_cell = {d: i for d, i in zip(mis.dims, idx)}
    grid_model = model.isel(best_cell)
    points_mode = "point" in mis.dims
    grid_best = {}
    for d, i in best_cell.items():
        grid_best[d] = int(i) if d == "point" else _scalar(mis[d].values[i])
    if points_mode:  # report the parameters of the point too
        for name in list(mis.coords):
            c = mis.coords[name]
            if c.dims == ("point",) and name != "point":
                grid_best[name] = _scalar(c.values[best_cell["point"]])
    grid_misfit = float(values[idx])

    # Axes the optimiser moves along: numeric grid dims with >= 2 values.
    axes = [d for d in mis.dims if d != "point" and _is_numeric(mis[d]) and mis.sizes[d] > 1]
    optimum = None
    optimum_misfit = None
    best_model = grid_model
    method = "best grid cell"
    if points_mode and refine is not None:
        method = "best point (points mode: no refinement)"
    elif refine is not None and axes:
        transforms = {d: _axis_transform(mis[d].values) for d in axes}
        lo = np.array([_forward(mis[d].values, transforms[d]).min() for d in axes])
        hi = np.array([_forward(mis[d].values, transforms[d]).max() for d in axes])
        x0 = np.array([_forward(float(mis[d].values[best_cell[d]]), transforms[d])
                       for d in axes])
        others = {d: best_cell[d] for d in mis.dims if d not in axes}
        if refine == "interp":
            predict, how = _interpolator(model.isel(others), axes, transforms, by)
        else:
            predict = _resimulator(ds.isel(others), axes, transforms, by, meas, var)
            how = "re-simulation of the stored profiles"

        def objective(u):
            t = lo + u * (hi - lo)
            m = predict(t)
            f = _misfit_values(m, meas.values, kind)
            return float(f) if np.isfinite(f) else 1e300

        span = np.where(hi > lo, hi - lo, 1.0)
        u0 = (x0 - lo) / span
        res = optimize.minimize(objective, u0, method="Nelder-Mead",
                                bounds=[(0.0, 1.0)] * len(axes),
                                options={"maxiter": maxiter, "xatol": 1e-4, "fatol": 0.0,
                                         "initial_simplex": _simplex(u0)})
        u = res.x if res.fun <= objective(u0) else u0
        t = lo + u * (hi - lo)
        optimum = dict(grid_best)
        for d, ti in zip(axes, t):
            optimum[d] = _backward(ti, transforms[d])
        optimum_misfit = float(objective(u))
        best_model = xr.DataArray(predict(t), dims=by, coords={by: meas[by].values})
        method = (f"refined by Nelder-Mead on {how} over {', '.join(axes)} "
                  f"({res.nfev} evaluations)")
    return Calibration(parameters=tuple(mis.dims), kind=kind, misfit=mis,
                       grid_best=grid_best, grid_misfit=grid_misfit, optimum=optimum,
                       optimum_misfit=optimum_misfit, model=best_model,
                       grid_model=grid_model, measured=meas, method=method, by=by,
                       fixed=fixed)


def _simplex(u0):
    """A starting simplex of 10 % of each normalised axis around u0, inside [0, 1]."""
    n = u0.size
    pts = [u0]
    for i in range(n):
        p = u0.copy()
        p[i] = u0[i] + 0.1 if u0[i] + 0.1 <= 1.0 else u0[i] - 0.1
        pts.append(p)
    return np.array(pts)


def _interpolator(model, axes, transforms, by):
    """predict(t) -> model values over ``by`` from the grid, in transformed coordinates."""
    from scipy.interpolate import RegularGridInterpolator

    model = model.transpose(*axes, by)
    grid = tuple(_forward(model[d].values, transforms[d]) for d in axes)
    # RegularGridInterpolator wants ascending axes.
    order = [np.argsort(g) for g in grid]
    values = model.values
    for i, o in enumerate(order):
        values = np.take(values, o, axis=i)
    grid = tuple(g[o] for g, o in zip(grid, order))
    method = "pchip" if all(g.size >= 4 for g in grid) else "linear"
    interp = RegularGridInterpolator(grid, values, method=method, bounds_error=False,
                                     fill_value=None)

    def predict(t):
        return interp(np.asarray(t, dtype=float)[None, :])[0]

    return predict, f"{method} interpolation of the grid"


def _resimulator(ds, axes, transforms, by, meas, var):
    """predict(t) -> model values over ``by`` by re-running simulate on stored profiles.

    ``ds`` has every non-fitted dim already selected; the fixed parameters come from it.
    """
    if var != "crr":
        raise RRMError("refine='simulate' calibrates crr only.")
    base = cell_parameters(ds, {d: ds[d].values[0] for d in axes})
    profiles = [str(p) for p in ds["profile"].values]
    surfaces = _surface_labels(ds) or profiles
    wanted = set(meas[by].values)
    heights = {p: profile_heights(ds, p) for p, s in zip(profiles, surfaces)
               if (p if by == "profile" else s) in wanted}

    def predict(t):
        kwargs = dict(base)
        kwargs.update({d: _backward(ti, transforms[d]) for d, ti in zip(axes, t)})
        crr = {p: _simulated_crr(z, dx, kwargs) for p, (z, dx) in heights.items()}
        if by == "profile":
            return np.array([crr[k] for k in meas[by].values])
        groups = {}
        for p, s in zip(profiles, surfaces):
            if p in crr:
                groups.setdefault(s, []).append(crr[p])
        return np.array([np.mean(groups[k]) for k in meas[by].values])

    return predict


def _simulated_crr(z, dx, kwargs):
    """Crr of one simulation at the first mu_loc; NaN where the model refuses the cell."""
    from .model import simulate

    try:
        return float(np.atleast_1d(simulate(z, dx, **kwargs)["crr"].values)[0])
    except RRMError:
        return np.nan


# ---------------------------------------------------------------------------------------
# Sensitivity
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True, repr=False)
class Sensitivity:
    """Normalised local slopes d ln y / d ln p of a result on its grid.

    Attributes
    ----------
    elasticity : xarray.DataArray
        Over ``parameter`` and the grid's dims [1]: the relative change of y per relative
        change of p, by central differences of ln y in ln p along p's axis (one-sided
        at the edges; exact for a power law). Along an axis holding p = 0, or where
        y <= 0, it is (p / y) dy/dp instead: 0 at p = 0, large and meaningless where y
        is near 0.
    response : str
    """

    elasticity: xr.DataArray
    response: str = "crr"

    def summary(self) -> xr.Dataset:
        """Median, 5 % and 95 % quantiles over the grid, per parameter."""
        e = self.elasticity
        dims = [d for d in e.dims if d != "parameter"]
        return xr.Dataset({
            "median": e.median(dims),
            "q05": e.quantile(0.05, dims).drop_vars("quantile"),
            "q95": e.quantile(0.95, dims).drop_vars("quantile"),
        })

    def __repr__(self):
        s = self.summary()
        lines = [f"Local sensitivity d ln {self.response} / d ln p over "
                 f"{', '.join(d for d in self.elasticity.dims if d != 'parameter')}",
                 f"  {'parameter':>12} {'median':>10} {'5 %':>10} {'95 %':>10}"]
        for p in s["parameter"].values:
            lines.append(f"  {p:>12} {float(s['median'].sel(parameter=p)):10.3g} "
                         f"{float(s['q05'].sel(parameter=p)):10.3g} "
                         f"{float(s['q95'].sel(parameter=p)):10.3g}")
        return "\n".join(lines)


def local_sensitivity(ds, *, var="crr", parameters=None, sel=None) -> Sensitivity:
    """The normalised local slope d ln y / d ln p of y along each swept parameter.

    Parameters
    ----------
    ds : xarray.Dataset or xarray.DataArray
        A grid result (not points mode).
    var : str
        The response, default ``crr``.
    parameters : sequence of str, optional
        Default: every numeric parameter dim with at least two values.
    sel : dict, optional
        A cell to select first.

    Returns
    -------
    Sensitivity
    """
    ds = select_cell(ds, sel)
    y = ds[var] if isinstance(ds, xr.Dataset) else ds
    if "point" in y.dims:
        raise RRMError("local slopes need a grid; for a points sweep (a SALib sample) use "
                       "sobol_indices.")
    if parameters is None:
        parameters = [d for d in parameter_dims(y) if _is_numeric(y[d]) and y.sizes[d] > 1]
    if not parameters:
        raise RRMError("no numeric swept parameter with >= 2 values to differentiate along.")
    out = []
    for p in parameters:
        if p not in y.dims or y.sizes[p] < 2:
            raise RRMError(f"{p!r} is not a swept dimension with >= 2 values.")
        coord = y[p].values.astype(float)
        axis = y.dims.index(p)
        log_axis = np.all(coord > 0)
        x = np.log(coord) if log_axis else coord
        v = y.values
        with np.errstate(invalid="ignore", divide="ignore"):
            # ln y against ln p is exact for a power law; where y <= 0 somewhere along
            # the line (or p = 0) fall back to (p / y) dy/dp.
            shape = [1] * y.ndim
            shape[axis] = -1
            factor = np.ones_like(coord) if log_axis else coord
            e = np.gradient(v, x, axis=axis) * factor.reshape(shape) / v
            if log_axis:
                positive = np.all(v > 0, axis=axis, keepdims=True)
                loglog = np.gradient(np.log(np.where(v > 0, v, 1.0)), x, axis=axis)
                e = np.where(positive, loglog, e)
        out.append(y.copy(data=e))
    label = xr.DataArray(list(parameters), dims="parameter", name="parameter")
    elasticity = xr.concat(out, dim=label).rename(f"dln{var}_dlnp")
    elasticity.attrs = {"units": "1", "long_name": f"d ln {var} / d ln p"}
    return Sensitivity(elasticity=elasticity, response=var)


def _salib():
    try:
        from SALib.analyze import sobol as sobol_analyze
        from SALib.sample import sobol as sobol_sample
    except ImportError:
        raise MissingDependencyError(
            "Sobol indices need SALib, which is not installed: pip install "
            "'rrm_fast[salib]' (or pip install SALib)."
        ) from None
    return sobol_sample, sobol_analyze


def sobol_points(problem: dict, n: int, *, calc_second_order=True, seed=0,
                 log=()) -> list[dict]:
    """A SALib Sobol (Saltelli) sample as the ``points:`` list of a sweep config.

    Parameters
    ----------
    problem : dict
        ``{"names": [...], "bounds": [[lo, hi], ...]}`` in natural units.
    n : int
        Base sample size (a power of 2); the sample has n (2D + 2) points (n (D + 2)
        without second order).
    calc_second_order : bool
    seed : int
    log : sequence of str
        Parameters sampled uniformly in log10 between their bounds.

    Returns
    -------
    list of dict
        One ``{name: value}`` per point, in SALib's order (keep it: the analysis needs it).
    """
    sample, _ = _salib()
    names = list(problem["names"])
    bounds = np.asarray(problem["bounds"], dtype=float)
    unknown = set(log) - set(names)
    if unknown:
        raise RRMError(f"log = {sorted(unknown)} are not problem names ({names}).")
    logmask = np.array([nm in log for nm in names])
    if np.any(bounds[logmask] <= 0):
        raise RRMError("a parameter sampled in log needs positive bounds.")
    b = np.where(logmask[:, None], np.log10(np.where(bounds > 0, bounds, 1.0)), bounds)
    X = sample.sample({"num_vars": len(names), "names": names, "bounds": b.tolist()}, n,
                      calc_second_order=calc_second_order, seed=seed)
    X[:, logmask] = 10.0 ** X[:, logmask]
    return [{nm: float(v) for nm, v in zip(names, row)} for row in X]


def sobol_indices(ds, *, var="crr", parameters=None, calc_second_order=True,
                  num_resamples=100, conf_level=0.95, seed=0) -> xr.Dataset:
    """First-order and total Sobol indices of a points sweep that ran a SALib sample.

    The points must be in the order :func:`sobol_points` (SALib's ``sobol.sample``)
    produced them. SALib is optional: without it this raises MissingDependencyError.

    Parameters
    ----------
    ds : xarray.Dataset
        A points-mode result (dim ``point``), the parameters as coordinates on ``point``.
    var : str
        Response, default ``crr``.
    parameters : sequence of str, optional
        The sampled parameters, in sample order; default every coordinate on ``point``
        that varies.
    calc_second_order : bool
        As in the sample.

    Returns
    -------
    xarray.Dataset
        ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` over ``parameter`` and the result's other
        dims (profile, mu_loc) [1]. Any NaN output (a wedge-locked point) gives NaN.
    """
    y = ds[var]
    if "point" not in y.dims:
        raise RRMError("Sobol indices need a points sweep (config 'points:' holding a "
                       "SALib sample, e.g. from analysis.sobol_points).")
    _, analyze = _salib()
    if parameters is None:
        parameters = [c for c in ds.coords if ds[c].dims == ("point",) and c != "point"
                      and np.unique(ds[c].values).size > 1]
    parameters = list(parameters)
    d = len(parameters)
    n_pts = y.sizes["point"]
    per = 2 * d + 2 if calc_second_order else d + 2
    if d == 0 or n_pts % per:
        raise RRMError(f"{n_pts} points do not form a Sobol sample of {d} parameters "
                       f"({parameters}): need a multiple of {per}. Check parameters= and "
                       "calc_second_order=.")
    problem = {"num_vars": d, "names": parameters,
               "bounds": [[float(ds[p].min()), float(ds[p].max())] for p in parameters]}
    y = y.transpose("point", ...)
    rest = [dd for dd in y.dims if dd != "point"]
    flat = y.values.reshape(n_pts, -1)
    keys = ("S1", "S1_conf", "ST", "ST_conf")
    res = {k: np.full((d, flat.shape[1]), np.nan) for k in keys}
    for j in range(flat.shape[1]):
        col = flat[:, j]
        if not np.all(np.isfinite(col)):
            continue
        si = analyze.analyze(problem, col, calc_second_order=calc_second_order,
                             num_resamples=num_resamples, conf_level=conf_level,
                             print_to_console=False, seed=seed)
        for k in keys:
            res[k][:, j] = si[k]
    shape = (d, *[y.sizes[dd] for dd in rest])
    coords = {dd: y[dd].values for dd in rest if dd in y.coords}
    coords["parameter"] = parameters
    out = xr.Dataset({k: (("parameter", *rest), v.reshape(shape)) for k, v in res.items()},
                     coords=coords)
    out.attrs["description"] = (f"Sobol indices of {var} from {n_pts} points "
                                f"(base sample {n_pts // per}), SALib")
    return out


# ---------------------------------------------------------------------------------------
# Surfaces
# ---------------------------------------------------------------------------------------

def by_surface(ds, *, var="crr", measures=("mpd", "rsk", "rms_slope")) -> xr.Dataset:
    """Group the profiles of a result into surfaces (``profile_set``): mean and spread.

    Returns
    -------
    xarray.Dataset
        Over ``surface`` (and the grid's dims): ``{var}_mean``, ``{var}_std`` (sample
        standard deviation over the surface's profiles, NaN for one profile),
        ``{var}_min``, ``{var}_max``, ``count``, and ``{m}_mean`` for each measure.
    """
    labels = _surface_labels(ds)
    if labels is None:
        raise RRMError("the result has no profile_set: every profile is its own surface.")
    group = xr.DataArray(labels, dims="profile", name="surface")
    y = ds[var].assign_coords(surface=group).groupby("surface")
    out = xr.Dataset({
        f"{var}_mean": y.mean(),
        f"{var}_std": y.std(ddof=1),
        f"{var}_min": y.min(),
        f"{var}_max": y.max(),
        "count": xr.DataArray(np.ones(len(labels)), dims="profile")
        .assign_coords(surface=group).groupby("surface").sum().astype(int),
    })
    for m in measures:
        if m in ds:
            out[f"{m}_mean"] = ds[m].assign_coords(surface=group).groupby("surface").mean()
    return out


def status_counts(ds) -> xr.Dataset:
    """Number of cells per status flag (ok, wedge_locked, failed) for each profile."""
    from .metadata import STATUS_MEANINGS

    st = ds["status"]
    dims = [d for d in st.dims if d != "profile"]
    return xr.Dataset({name: (st == i).sum(dims) for i, name in enumerate(STATUS_MEANINGS)})
