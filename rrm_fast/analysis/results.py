"""Reading a sweep result and picking one cell of it.

A result is the Dataset that :func:`rrm_fast.sweep.run` writes: dims ``profile``, the
sweep axes in config order and ``mu_loc`` last (or ``profile, point, mu_loc`` for a list
of points), the fixed parameters as 0-d coordinates. These functions open it, select a
cell, turn a cell back into :func:`rrm_fast.simulate` arguments and re-run it; the
small value helpers (:func:`is_numeric`, :func:`scalar`, :func:`format_value`) are the
ones the plots and the report share.
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path

import numpy as np
import xarray as xr

from ..errors import RRMError

__all__ = ["SIMULATE_PARAMETERS", "open_result", "parameter_dims", "is_numeric",
           "select_cell", "scalar", "format_value", "cell_parameters", "rubber_parameters",
           "profile_heights", "simulate_cell", "status_counts", "sem_variable"]

# The keyword arguments of rrm_fast.simulate a result file carries as coordinates, as
# they stood before rrm_fast.params declared them; used only when it does not.
_FALLBACK_SIMULATE_PARAMETERS = (
    "radius", "width", "load", "speed", "K", "C", "K_static", "contact_length",
    "groove_pitch", "groove_width", "kinematics", "geometry",
)

# Dimensions that are not model parameters.
_NON_PARAMETER_DIMS = ("profile", "point", "surface", "sample", "step")


def _simulate_parameters() -> tuple[str, ...]:
    """The parameter names of the registry in rrm_fast.params, or the fallback tuple."""
    try:
        from ..params import PARAMETERS
    except ImportError:
        return _FALLBACK_SIMULATE_PARAMETERS
    # mu_loc is always a dimension of a result: cell_parameters reads it on its own.
    return tuple(name for name in PARAMETERS if name != "mu_loc")


SIMULATE_PARAMETERS = _simulate_parameters()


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


def is_numeric(coord) -> bool:
    """Whether the values of a coordinate (or any array) are numbers.

    Parameters
    ----------
    coord : xarray.DataArray or array_like

    Returns
    -------
    bool
        True for integer and float dtypes, False for strings and objects
        (``kinematics``, ``geometry``), which are selected by label, not snapped.
    """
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
        if is_numeric(coord) and not isinstance(value, str):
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


def snap_selection(obj, sel: dict | None, *, rel_tol: float = 0.1) -> tuple[dict, list[str]]:
    """The grid values :func:`select_cell` would use for ``sel``, and a note per snap.

    A numeric value snaps to the nearest grid value when it lies inside the axis range
    and within ``rel_tol`` of that value (relative to the larger magnitude of the two);
    a value farther off is an error listing the axis values, as is a name that is not a
    swept dimension or a label not on a categorical axis.

    Parameters
    ----------
    obj : xarray.Dataset or xarray.DataArray
        A sweep result.
    sel : dict
        ``{dim: value}``.
    rel_tol : float
        The largest relative distance to the nearest grid value that still snaps.

    Returns
    -------
    snapped : dict
        ``sel`` with every numeric value replaced by the nearest grid value.
    notes : list of str
        One sentence for each value that was not on the grid, naming the value used.

    Raises
    ------
    RRMError
        For an unknown dimension, a far-off number or a label not on the axis.
    """
    snapped, notes = {}, []
    # the dims of crr: a result's other dims (row, cleaning_step, sample) are not cells
    crr = obj["crr"] if isinstance(obj, xr.Dataset) and "crr" in obj else obj
    selectable = [d for d in crr.dims if d in parameter_dims(crr) or d == "point"]
    for name, value in (sel or {}).items():
        if name not in selectable:
            close = difflib.get_close_matches(name, selectable, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise RRMError(f"{name} is not a swept parameter of the result{hint}; choose "
                           f"from {', '.join(selectable) or 'none: the result has one cell'}"
                           ".")
        coord = obj[name]
        if is_numeric(coord) and not isinstance(value, str):
            grid = np.asarray(coord.values, dtype=float)
            value = float(value)
            got = float(grid[int(np.argmin(np.abs(grid - value)))])
            if math.isclose(got, value, rel_tol=1e-9, abs_tol=0.0):
                snapped[name] = got
                continue
            span = float(grid.max() - grid.min())
            slack = 1e-9 * span
            off = abs(value - got) / max(abs(value), abs(got))
            outside = value < grid.min() - slack or value > grid.max() + slack
            if outside or (off > rel_tol and abs(value - got) > slack):
                where = ("outside the axis range" if outside
                         else f"{off:.0%} off the nearest grid value {got:g}")
                raise RRMError(f"{name}={value:g} is {where}; {name} takes "
                               f"{', '.join(f'{v:g}' for v in grid)}.")
            notes.append(f"{name} = {value:g} is not on the grid; using the nearest, "
                         f"{name} = {got:g}.")
            snapped[name] = got
        else:
            values = [str(v) for v in coord.values]
            if str(value) not in values:
                close = difflib.get_close_matches(str(value), values, n=1)
                hint = f" (did you mean {close[0]}?)" if close else ""
                raise RRMError(f"{name}={value} is not on the grid{hint}; {name} takes "
                               f"{', '.join(values)}.")
            snapped[name] = value
    return snapped, notes


def scalar(value):
    """A plain Python scalar from a 0-d array; NaN and empty strings become None.

    A result stores a parameter left to the model (``contact_length``, ``K_static``) as
    NaN; a text coordinate may hold ``""`` or ``"None"`` instead. All read as "not given".

    Parameters
    ----------
    value : object
        A 0-d array, a numpy scalar, bytes or a Python value.

    Returns
    -------
    int, float, str, None or the value itself
        ``None`` for NaN, ``""``, ``"None"`` and ``"none"``.
    """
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


def format_value(value) -> str:
    """A coordinate value as text: floats to 4 significant digits, others with ``str``.

    Parameters
    ----------
    value : object

    Returns
    -------
    str
    """
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.4g}"
    return str(value)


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
        value = scalar(var.values)
        if value is not None:
            kwargs[name] = value
    mu = cell["mu_loc"].values
    kwargs["mu_loc"] = float(mu) if mu.ndim == 0 else [float(v) for v in mu]
    kwargs.update(rubber_parameters(ds))
    kwargs.update(overrides)
    missing = [p for p in ("radius", "width", "load", "speed", "K", "C") if p not in kwargs]
    if missing:
        raise RRMError(f"the result does not carry {', '.join(missing)} as coordinates: "
                       "it cannot be re-simulated.")
    return kwargs


def rubber_parameters(ds) -> dict:
    """The rubber model of a sweep result as :func:`rrm_fast.simulate` keywords.

    ``prony`` from the attributes ``rubber_prony_K`` and ``rubber_prony_tau`` (the arms at
    the shift law's reference temperature), ``wlf`` or ``arrhenius`` from
    ``rubber_wlf``/``rubber_arrhenius``; {} for a Kelvin-Voigt result.
    """
    attrs = ds.attrs
    out = {}
    if "rubber_prony_K" in attrs:
        out["prony"] = [(float(k), float(t)) for k, t in zip(
            np.atleast_1d(attrs["rubber_prony_K"]), np.atleast_1d(attrs["rubber_prony_tau"]))]
    for law in ("wlf", "arrhenius"):
        if f"rubber_{law}" in attrs:
            out[law] = tuple(float(v) for v in np.atleast_1d(attrs[f"rubber_{law}"]))
    return out


def profile_heights(ds, profile) -> tuple[np.ndarray, float]:
    """The cleaned heights z [m] (padding removed) and spacing dx [m] of one profile.

    z is (M,) for a line and (rows, M) for an areal strip (rrm_fast.simulate takes both).
    """
    names = [str(p) for p in ds["profile"].values]
    if str(profile) not in names:
        raise RRMError(f"profile {profile!r} is not in the result; profiles: "
                       f"{', '.join(names)}.")
    if "z" not in ds:
        raise RRMError("the result does not store the profile heights z: it cannot be "
                       "re-simulated.")
    one = ds.isel(profile=names.index(str(profile)))
    z = np.asarray(one["z"].values, dtype=np.float64)
    if z.ndim == 2:  # a result with areal profiles: z(row, sample), a line in row 0
        areal = "dy" in one and np.isfinite(float(one["dy"]))
        z = z[:int(one["n_rows"])] if areal else z[0]
    z = z[:, np.isfinite(z).all(axis=0)] if z.ndim == 2 else z[np.isfinite(z)]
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
        Parameters to change (e.g. ``mu_loc=0.0``; ``self_heating=None`` runs a
        self-heating sweep's cell at its ambient temperature).

    Returns
    -------
    xarray.Dataset
        What ``rrm_fast.simulate`` returns.
    """
    from ..model import simulate

    z, dx = profile_heights(ds, profile)
    # a self-heating sweep's cell solves its balance again (self_heating=None: ambient)
    kwargs = {**_heating_parameters(ds), **cell_parameters(ds, sel, **overrides)}
    return simulate(z, dx, timeseries=timeseries, **kwargs)


def _heating_parameters(ds) -> dict:
    """``{"self_heating": {h_c, tol, max_iter}}`` of a self-heating sweep result (its
    attributes ``self_heating_h_c``, ``_tol``, ``_max_iter``), else {}."""
    attrs = ds.attrs
    if "self_heating_h_c" not in attrs:
        return {}
    return {"self_heating": {"h_c": float(attrs["self_heating_h_c"]),
                             "tol": float(attrs["self_heating_tol"]),
                             "max_iter": int(attrs["self_heating_max_iter"])}}


def sem_variable(ds, var="crr", *, required=False):
    """The standard error of the mean of ``var`` that a result carries, or None.

    A sweep result (and :func:`rrm_fast.simulate`) carries ``crr_sem``, the batch-means
    standard error of the mean Crr (MODEL.md "Energy audit and error bars"); another
    variable ``v`` may carry ``v_sem``. Results written before the energy audit have
    none, and a profile too short for two blocks has NaN.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result, or any Dataset with ``var``.
    var : str
        The variable whose error is wanted, default ``crr``.
    required : bool
        Raise instead of returning None when the result has no usable error.

    Returns
    -------
    xarray.DataArray or None
        ``{var}_sem`` [units of ``var``], or None if the Dataset has no such variable or
        it is NaN everywhere.

    Raises
    ------
    RRMError
        With ``required=True``, if there is no usable standard error.
    """
    name = f"{var}_sem"
    sem = ds[name] if isinstance(ds, xr.Dataset) and name in ds else None
    if sem is not None and not np.isfinite(np.asarray(sem.values, dtype=float)).any():
        sem = None
    if sem is None and required:
        raise RRMError(f"weights = 'sem' needs the standard error {name} of {var} in the "
                       f"result, and it {'is NaN everywhere' if name in ds else 'is missing'}"
                       ": results of rrm_fast >= the energy audit carry crr_sem for "
                       "profiles of at least two blocks of n_warm steps after the warm-up; "
                       "rerun the sweep (longer profiles) or leave weights=None.")
    return sem


def status_counts(ds) -> xr.Dataset:
    """Number of cells per status flag (ok, wedge_locked, failed) for each profile."""
    from ..metadata import STATUS_MEANINGS

    st = ds["status"]
    dims = [d for d in st.dims if d != "profile"]
    return xr.Dataset({name: (st == i).sum(dims) for i, name in enumerate(STATUS_MEANINGS)})
