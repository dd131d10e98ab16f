"""Calibration: the K, C, mu_loc (or any swept parameters) that best reproduce
measured values, on the grid and refined between its cells.

:func:`misfit` defines the distance between model and measured values once;
:func:`calibrate` minimises it, first over the grid's cells, then (``refine``) by
Nelder-Mead on the interpolated grid or on re-simulations of the stored profiles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from ..errors import RRMError
from .measured import align_measured, align_sem
from .results import (cell_parameters, format_value, is_numeric, profile_heights, scalar,
                      select_cell)
from .surfaces import surface_labels

__all__ = ["Calibration", "misfit", "calibrate", "axis_transform"]

_MISFITS = ("rmse", "rel", "log")
_WEIGHTS = (None, "sem")


def _misfit_values(model, measured, kind, axis=-1, sem=None):
    """Misfit along ``axis``: rmse [units of y], rel [1] or log [1]; NaN model -> NaN.

    The one definition of the misfit: :func:`misfit` applies it at the grid's cells and
    the optimiser of :func:`calibrate` between them. With ``sem`` (the model's standard
    errors, like ``model``) each error is weighted by 1 / sigma^2, sigma the standard
    error of that error (sem for rmse, sem / |measured| for rel, sem / |model| for log),
    and the mean is the weighted one; a NaN or zero sem gives NaN.
    """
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
    if sem is None:
        return np.sqrt(np.mean(err ** 2, axis=axis))
    scale = {"rmse": 1.0, "rel": np.abs(measured), "log": np.abs(model)}[kind]
    with np.errstate(invalid="ignore", divide="ignore"):
        sigma = np.asarray(sem, dtype=float) / scale
        w = np.where(np.isfinite(sigma) & (sigma > 0), 1.0 / sigma ** 2, np.nan)
        return np.sqrt(np.sum(w * err ** 2, axis=axis) / np.sum(w, axis=axis))


def misfit(ds, measured, *, var="crr", by=None, kind="rmse", sel=None,
           weights=None) -> xr.DataArray:
    """Misfit between model and measured values at every cell of the grid.

    Parameters
    ----------
    ds, measured, var, by
        The result, the measured values per profile or per surface, the model variable
        (default ``crr``) and how to match names, as for :func:`correlate`.
    kind : {"rmse", "rel", "log"}
        ``rmse`` root-mean-square difference [units of y]; ``rel`` root-mean-square
        relative difference [1]; ``log`` root-mean-square of ln(model / measured) [1],
        which weighs a smooth surface (Crr ~ 1e-3) like a rough one (Crr ~ 1e-1); a cell
        with a model value <= 0 then has an infinite misfit.
    sel : dict, optional
        A cell (or some dims) to select first.
    weights : {None, "sem"}
        ``"sem"``: weigh each profile's (or surface's) error by the inverse square of
        its standard error, taken from the model's ``crr_sem`` (per surface, the error of
        the mean over its profiles) and carried through the misfit (sem for rmse,
        sem / measured for rel, sem / model for log), and take the weighted mean
        sqrt(sum w e^2 / sum w). The misfit keeps its units; only the relative weights
        of the profiles change, so a cell is not favoured for being noisy as a sum of
        (e / sem)^2 would favour it. A NaN crr_sem (a profile too short for an error
        bar) makes the cell's misfit NaN. None (default): every profile alike.

    Returns
    -------
    xarray.DataArray
        ``misfit`` over the grid's dims. A cell with any NaN (wedge-locked, failed) has
        misfit NaN.
    """
    ds = select_cell(ds, sel)
    model, meas, by = align_measured(ds, measured, var, by)
    return _misfit_grid(model, meas, by, kind, _weights_sem(ds, model, var, weights))


def _weights_sem(ds, model, var, weights):
    """The standard errors a ``weights`` option asks for, aligned like ``model``."""
    if weights not in _WEIGHTS:
        raise RRMError(f"weights = {weights!r}: use None or 'sem'.")
    return align_sem(ds, model, var, required=True) if weights == "sem" else None


def _misfit_grid(model, meas, by, kind, sem=None):
    """:func:`misfit` of values already aligned (:func:`calibrate` keeps them to refine)."""
    if sem is None:
        return xr.apply_ufunc(lambda m, d: _misfit_values(m, d, kind), model, meas,
                              input_core_dims=[[by], [by]]).rename("misfit")
    return xr.apply_ufunc(lambda m, d, e: _misfit_values(m, d, kind, sem=e), model, meas,
                          sem, input_core_dims=[[by], [by], [by]]).rename("misfit")


def axis_transform(values) -> str:
    """How to scale a parameter axis: ``"log"`` if it is geometrically spaced.

    Parameters
    ----------
    values : array_like
        The axis values, in grid order.

    Returns
    -------
    str
        ``"log"`` for positive values that are evenly spaced in log (and not also evenly
        spaced linearly), or two positive values a decade or more apart; else
        ``"linear"``. The calibration interpolates in that coordinate, the plots scale
        their x axis by it.
    """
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
    by : str
        ``profile`` or ``surface``.
    fixed : dict
        The dims held fixed (``sel``).
    weights : str or None
        The misfit's weighting (``"sem"`` or None).
    model_sem : xarray.DataArray or None
        Standard errors of the model values at the best grid cell (``crr_sem``; per
        surface, of the mean), over ``by``; None when the result has none.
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
    weights: str | None = None
    model_sem: xr.DataArray | None = None

    @property
    def best(self) -> dict:
        """The refined optimum if there is one, else the best grid cell."""
        return self.optimum if self.optimum is not None else self.grid_best

    def __repr__(self):
        lines = [f"Calibration on {self.measured.sizes[self.by]} {self.by}s, misfit "
                 f"{self.kind!r}" + (" weighted by 1/sem^2" if self.weights else "")
                 + f", {self.misfit.size} cells; {self.method}"]
        if self.fixed:
            lines.append("  fixed: " + ", ".join(f"{k}={format_value(v)}"
                                                 for k, v in self.fixed.items()))
        lines.append(f"  {'':>12} {'grid cell':>12} {'refined':>12}")
        for p in self.grid_best:
            opt = self.optimum.get(p) if self.optimum else None
            lines.append(f"  {p:>12} {format_value(self.grid_best[p]):>12} "
                         f"{format_value(opt) if opt is not None else '-':>12}")
        opt = f"{self.optimum_misfit:.4g}" if self.optimum_misfit is not None else "-"
        lines.append(f"  {'misfit':>12} {self.grid_misfit:12.4g} {opt:>12}")
        sem = self.model_sem
        lines.append(f"  {self.by:>12} {'measured':>12} {'model':>12}"
                     + (f" {'sem (grid)':>10}" if sem is not None else ""))
        sems = sem.values if sem is not None else [None] * self.model.size
        for k, m, v, e in zip(self.measured[self.by].values, self.measured.values,
                              self.model.values, sems):
            lines.append(f"  {str(k):>12} {m:12.4g} {v:12.4g}"
                         + (f" {e:10.2g}" if e is not None else ""))
        return "\n".join(lines)


def calibrate(ds, measured, *, var="crr", by=None, kind="rmse", sel=None,
              refine="interp", maxiter=400, weights=None) -> Calibration:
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
    weights : {None, "sem"}
        Weigh the profiles by their standard errors, as :func:`misfit` does. The
        refinement keeps the standard errors of the best grid cell: they change slowly
        with the parameters, and letting them move would steer the optimiser towards
        parameters where the model is noisier instead of closer.

    Returns
    -------
    Calibration
        With ``model_sem``, the model's standard errors at the best grid cell, whenever
        the result carries ``crr_sem``.
    """
    from scipy import optimize

    fixed = dict(sel or {})
    ds = select_cell(ds, fixed)
    if refine not in ("interp", "simulate", None):
        raise RRMError(f"refine = {refine!r}: use 'interp', 'simulate' or None.")
    model, meas, by = align_measured(ds, measured, var, by)
    sem = _weights_sem(ds, model, var, weights)
    mis = _misfit_grid(model, meas, by, kind, sem)
    values = np.where(np.isfinite(mis.values), mis.values, np.inf)
    if not np.isfinite(values).any():
        raise RRMError("every cell has an undefined misfit (NaN Crr, or Crr <= 0 with "
                       "misfit 'log'" + (", or a NaN crr_sem with weights='sem'"
                                         if weights else "")
                       + "): widen the grid or use misfit='rmse'.")
    idx = np.unravel_index(int(np.argmin(values)), values.shape)
    best_cell = {d: i for d, i in zip(mis.dims, idx)}
    grid_model = model.isel(best_cell)
    reported_sem = sem if sem is not None else align_sem(ds, model, var)
    grid_sem = reported_sem.isel(best_cell) if reported_sem is not None else None
    points_mode = "point" in mis.dims
    grid_best = {}
    for d, i in best_cell.items():
        grid_best[d] = int(i) if d == "point" else scalar(mis[d].values[i])
    if points_mode:  # report the parameters of the point too
        for name in list(mis.coords):
            c = mis.coords[name]
            if c.dims == ("point",) and name != "point":
                grid_best[name] = scalar(c.values[best_cell["point"]])
    grid_misfit = float(values[idx])

    # Axes the optimiser moves along: numeric grid dims with >= 2 values.
    axes = [d for d in mis.dims if d != "point" and is_numeric(mis[d]) and mis.sizes[d] > 1]
    optimum = None
    optimum_misfit = None
    best_model = grid_model
    method = "best grid cell"
    if points_mode and refine is not None:
        method = "best point (points mode: no refinement)"
    elif refine is not None and axes:
        transforms = {d: axis_transform(mis[d].values) for d in axes}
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
            f = _misfit_values(m, meas.values, kind,
                               sem=grid_sem.values if sem is not None else None)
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
                       fixed=fixed, weights=weights, model_sem=grid_sem)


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
    surfaces = surface_labels(ds) or profiles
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
    from ..model import simulate

    try:
        return float(np.atleast_1d(simulate(z, dx, **kwargs)["crr"].values)[0])
    except RRMError:
        return np.nan
