"""Model values against measured ones, per profile or per surface (the paper's Figure 5).

:func:`align_measured` matches measured values to the result's profiles or surfaces; the
correlation here and the misfit of :mod:`rrm_fast.analysis.calibration` both start from
it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..errors import RRMError
from .regression import regress
from .results import select_cell, sem_variable
from .surfaces import surface_labels, surface_sem

__all__ = ["Correlation", "align_measured", "align_sem", "correlate"]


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


def align_measured(ds, measured, var, by):
    """The model values and the measured ones, on the labels they have in common.

    Parameters
    ----------
    ds : xarray.Dataset or xarray.DataArray
        A sweep result, or ``var`` over ``profile``.
    measured : dict, pandas.Series or xarray.DataArray
        ``{name: value}``; names are profile names or surfaces (``profile_set``).
    var : str
        The model variable (e.g. ``crr``, or ``mpd`` to set a measure against them).
    by : {"profile", "surface", None}
        ``surface`` groups the profiles by ``profile_set`` and takes their mean; None
        means ``profile`` if every name is a profile, else ``surface``.

    Returns
    -------
    model : xarray.DataArray
        ``var`` over ``by`` (and any other dims of the result), on the matched labels.
    measured : xarray.DataArray
        The measured values over ``by``, same labels and order.
    by : str
        ``"profile"`` or ``"surface"``.

    Raises
    ------
    RRMError
        If a name matches nothing, fewer than two match, or ``by`` is unknown.
    """
    meas = _as_mapping(measured)
    obj = ds[var] if isinstance(ds, xr.Dataset) else ds
    profiles = [str(p) for p in obj["profile"].values]
    surfaces = surface_labels(ds) if isinstance(ds, xr.Dataset) else None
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


def align_sem(ds, model, var="crr", *, required=False):
    """The standard errors of model values that :func:`align_measured` aligned.

    Parameters
    ----------
    ds : xarray.Dataset
        The result the model values come from (already reduced to the same cells).
    model : xarray.DataArray
        The aligned model values, over ``profile`` or ``surface``.
    var : str
        The model variable; its error is ``{var}_sem`` (``crr_sem``).
    required : bool
        Raise if the result has no usable standard error.

    Returns
    -------
    xarray.DataArray or None
        Over the same labels and dims as ``model`` [units of ``var``]; for surfaces the
        error of the mean over the surface's profiles (:func:`surface_sem`). None when
        the result carries no error (or only NaN) and ``required`` is False.
    """
    sem = sem_variable(ds, var, required=required) if isinstance(ds, xr.Dataset) else None
    if sem is None:
        return None
    profiles = [str(p) for p in sem["profile"].values]
    sem = sem.assign_coords(profile=profiles)
    by = "surface" if "surface" in model.dims else "profile"
    if by == "surface":
        sem = surface_sem(sem, surface_labels(ds))
    return sem.sel({by: model[by].values}).broadcast_like(model).transpose(*model.dims)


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
    model_sem : xarray.DataArray or None
        Standard errors of the model values (``crr_sem``; per surface, of the mean over
        its profiles), like ``model``; None when the result has none.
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
    model_sem: xr.DataArray | None = None

    def __repr__(self):
        n = self.measured.sizes[self.by]
        if self.r.ndim == 0:
            lines = [f"Correlation of model with measured values over {n} {self.by}s",
                     f"  r = {float(self.r):.4f}, R^2 = {float(self.r2):.4f}, "
                     f"Spearman = {float(self.spearman):.4f}",
                     f"  model = {float(self.intercept):.4g} + {float(self.slope):.4g} "
                     f"* measured; mean model / mean measured = {float(self.ratio):.3g}",
                     f"  {self.by:>10} {'measured':>12} {'model':>12}"
                     + (f" {'model sem':>10}" if self.model_sem is not None else "")]
            sems = (self.model_sem.values if self.model_sem is not None
                    else [None] * self.model.size)
            for k, m, v, e in zip(self.measured[self.by].values, self.measured.values,
                                  self.model.values, sems):
                lines.append(f"  {str(k):>10} {m:12.4g} {v:12.4g}"
                             + (f" {e:10.2g}" if e is not None else ""))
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
    model, meas, by = align_measured(ds, measured, var, by)
    fit = regress(model, {"measured": meas}, dim=by, response=var)
    r = xr.apply_ufunc(
        lambda a, b: _pearson(a, b), model, meas,
        input_core_dims=[[by], [by]], vectorize=True)
    rho = xr.apply_ufunc(_spearman, model, meas, input_core_dims=[[by], [by]],
                         vectorize=True)
    ratio = model.mean(by) / meas.mean(by)
    return Correlation(by=by, model=model, measured=meas, r=r, r2=fit.r2,
                       slope=fit.slope, intercept=fit.intercept, ratio=ratio, spearman=rho,
                       model_sem=align_sem(ds, model, var) if isinstance(ds, xr.Dataset)
                       else None)


def _pearson(a, b):
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 2 or np.std(a[ok]) == 0 or np.std(b[ok]) == 0:
        return np.nan
    return float(np.corrcoef(a[ok], b[ok])[0, 1])
