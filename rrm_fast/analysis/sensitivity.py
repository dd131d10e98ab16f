"""Which parameter matters: local slopes on a grid, Sobol indices of a points sweep.

:func:`local_sensitivity` differentiates a grid result along its axes;
:func:`sobol_points` writes a SALib Sobol sample as the ``points:`` of a sweep config and
:func:`sobol_indices` analyses the result. SALib is optional.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..errors import MissingDependencyError, RRMError
from .results import is_numeric, parameter_dims, select_cell

__all__ = ["MissingDependencyError", "Sensitivity", "local_sensitivity", "sobol_points",
           "sobol_indices"]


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
        parameters = [d for d in parameter_dims(y) if is_numeric(y[d]) and y.sizes[d] > 1]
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
            'Sobol indices need SALib, which is not installed: python -m pip install -e '
            '".[salib]" in the rrm_fast folder (or pip install SALib).'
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
