"""Profiles grouped into surfaces: the ``profile_set`` of a sweep profile entry.

Several profiles measured on one road surface share its name in ``profile_set``;
measured values (Wehner/Schulze Crr) are often known per surface, not per profile.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..errors import RRMError

__all__ = ["surface_labels", "by_surface"]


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


def by_surface(ds, *, var="crr", measures=("mpd", "rsk", "rms_slope")) -> xr.Dataset:
    """Group the profiles of a result into surfaces (``profile_set``): mean and spread.

    Returns
    -------
    xarray.Dataset
        Over ``surface`` (and the grid's dims): ``{var}_mean``, ``{var}_std`` (sample
        standard deviation over the surface's profiles, NaN for one profile),
        ``{var}_min``, ``{var}_max``, ``count``, and ``{m}_mean`` for each measure.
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
    for m in measures:
        if m in ds:
            out[f"{m}_mean"] = ds[m].assign_coords(surface=group).groupby("surface").mean()
    return out
