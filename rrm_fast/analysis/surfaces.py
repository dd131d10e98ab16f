"""Profiles grouped into surfaces: the ``profile_set`` of a sweep profile entry.

Several profiles measured on one road surface share its name in ``profile_set``;
measured values (Wehner/Schulze Crr) are often known per surface, not per profile.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..errors import RRMError
from .results import sem_variable

__all__ = ["surface_labels", "surface_sem", "by_surface"]


def surface_labels(ds) -> list[str] | None:
    """The surface (``profile_set``) of each profile of a result, in profile order.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result.

    Returns
    -------
    list of str or None
        None when the result has no ``profile_set``: each profile is then its own
        surface, and callers fall back to the profile names.
    """
    if "profile_set" not in ds:
        return None
    return [str(s) for s in np.asarray(ds["profile_set"].values).ravel()]


def surface_sem(sem, labels) -> xr.DataArray:
    """Standard error of a surface's mean value from the standard errors of its profiles.

    The profiles of a surface are independent simulations, so the error of their mean
    is sqrt(sum sem_i^2) / n; one NaN makes the surface's NaN.

    Parameters
    ----------
    sem : xarray.DataArray
        Standard errors over ``profile`` (and any grid dims) [units of the variable].
    labels : list of str
        The surface of each profile (:func:`surface_labels`).

    Returns
    -------
    xarray.DataArray
        Over ``surface`` (sorted, as ``groupby`` orders it) and the grid's dims.
    """
    group = xr.DataArray(list(labels), dims="profile", name="surface")
    sq = (sem ** 2).assign_coords(surface=group).groupby("surface")
    count = xr.ones_like(sem).assign_coords(surface=group).groupby("surface").sum()
    # skipna=False: a profile without an error bar leaves its surface without one
    return np.sqrt(sq.sum(skipna=False)) / count


def by_surface(ds, *, var="crr", measures=("mpd", "rsk", "rms_slope")) -> xr.Dataset:
    """Group the profiles of a result into surfaces (``profile_set``): mean and spread.

    Returns
    -------
    xarray.Dataset
        Over ``surface`` (and the grid's dims): ``{var}_mean``, ``{var}_std`` (sample
        standard deviation over the surface's profiles, NaN for one profile),
        ``{var}_min``, ``{var}_max``, ``count``, and ``{m}_mean`` for each measure.
        When the result carries ``{var}_sem`` (``crr_sem``), also ``{var}_mean_sem``,
        the standard error of ``{var}_mean`` from the profiles' own errors
        (:func:`surface_sem`): compare it with ``{var}_std / sqrt(count)`` to see whether
        the profiles of a surface differ by more than their finite length explains.
    """
    labels = surface_labels(ds)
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
    sem = sem_variable(ds, var)
    if sem is not None:
        out[f"{var}_mean_sem"] = surface_sem(sem, labels)
    for m in measures:
        if m in ds:
            out[f"{m}_mean"] = ds[m].assign_coords(surface=group).groupby("surface").mean()
    return out
