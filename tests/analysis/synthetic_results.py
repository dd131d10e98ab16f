"""Synthetic sweep results for the analysis tests, built by the sweep's own builder.

``planted`` builds a grid whose Crr is a known function of the parameters and the texture
measures (the analysis must find that function back); ``simulated`` loops
rrm_fast.simulate over a small grid, so plots and the report can re-simulate its cells.
Both go through :func:`rrm_fast.sweep.store.build_dataset` (see :func:`layout`), so they
have the layout, dtypes and attributes of a real result file.
"""

import contextlib

import numpy as np
import pytest

from rrm_fast import metadata
from rrm_fast.profiles import Profile
from rrm_fast.sweep.grid import Axis, Grid, SweepProfile
from rrm_fast.sweep.store import CellResults, build_dataset

DX = 5e-5
FIXED = ("radius", "width", "load", "speed", "K_static", "contact_length",
         "groove_pitch", "groove_width")


def texture(z, dx):
    """Rough texture measures for the synthetic profiles (not ISO: fine for the tests)."""
    z = z - z.mean()
    rq = z.std()
    n = int(round(0.01 / dx))  # 10 mm segments
    segs = z[: z.size // n * n].reshape(-1, n)
    half = n // 2
    msd = (segs[:, :half].max(1) + segs[:, half:].max(1)) / 2 - segs.mean(1)
    mpd = float(msd.mean())
    return dict(mpd=mpd, etd=0.2e-3 + 0.8 * mpd, rsk=float(np.mean(z ** 3) / rq ** 3),
                rms_slope=float(np.sqrt(np.mean(np.diff(z) ** 2)) / dx))


def layout(crr, coords, profiles, measures, zs, dx, sets=None, fixed=None, status=None,
           sem=None, dissipation=None):
    """A sweep result around a crr array over ``(profile, *coords)``, ``mu_loc`` last.

    An adapter to :func:`rrm_fast.sweep.store.build_dataset`, which wants a grid and the
    results of its cells rather than arrays: this builds both from the arrays.

    Parameters
    ----------
    crr : array_like
        Crr over ``(profile, *coords)`` [1].
    coords : dict
        The swept axes in order, ``mu_loc`` last: name -> values.
    profiles : list of str
        Profile names.
    measures : dict
        Texture measures per profile (name -> one value per profile); they replace the
        ISO ones the builder computes, which the short synthetic profiles do not have.
    zs : list of numpy.ndarray
        Heights of each profile [m].
    dx : float
        Spacing of every profile [m].
    sets : list of str, optional
        ``profile_set`` of each profile (default: the profile names).
    fixed : dict, optional
        The fixed parameters (None: left to the model).
    status : array_like of int, optional
        Status flags like crr; default ok where crr is finite, wedge-locked elsewhere.
    sem : array_like, optional
        ``crr_sem`` like crr [1]; default 5 % of |crr| (an error bar on every cell).
    dissipation : array_like, optional
        ``crr_dissipation`` like crr [1]; default crr (energy-consistent).

    Returns
    -------
    xarray.Dataset
    """
    *axes, mu = coords
    assert mu == "mu_loc", "mu_loc must be the last axis"
    crr = np.asarray(crr, dtype=float)
    if status is None:
        status = np.where(np.isfinite(crr), 0, 1).astype(np.int8)
    status = np.asarray(status, dtype=np.int8)
    sem = 0.05 * np.abs(crr) if sem is None else np.broadcast_to(sem, crr.shape)
    dissipation = crr if dissipation is None else np.asarray(dissipation, dtype=float)
    grid = Grid(profiles=[SweepProfile(Profile(z, dx, name=name), s)
                          for z, name, s in zip(zs, profiles, sets or profiles)],
                axes=[Axis(a, {a: [float(v) for v in coords[a]]}) for a in axes],
                mu=[float(m) for m in coords["mu_loc"]], fixed=dict(fixed or {}))
    n, n_mu = grid.n_cells, grid.n_mu
    results = CellResults(n, n_mu)
    results.fill({
        "cells": np.arange(n),
        "crr": crr.reshape(n, n_mu),
        "crr_std": np.abs(crr).reshape(n, n_mu) * 0.1,
        "crr_sem": np.asarray(sem, dtype=float).reshape(n, n_mu),
        "crr_dissipation": dissipation.reshape(n, n_mu),
        "locked_steps": (status == 1).astype(np.int64).reshape(n, n_mu) * 5,
        "status": status.reshape(n, n_mu),
        "crr_moment": np.zeros(n),
        "contact_fraction": np.ones(n),
        "delta_mean": np.full(n, 5e-4),
        "half_slots": np.full(n, 135, dtype=np.int64),
        "n_warm": np.full(n, 286, dtype=np.int64),
        "n_avg": np.full(n, 1000, dtype=np.int64),
        "sem_block": np.full(n, 286, dtype=np.int64),
        "error": [""] * n,
        "warning": [""] * n,
    })
    ds = build_dataset(grid, results, resolved={"model": {"mu_loc": grid.mu}},
                       key="0" * 64, source="tests/analysis/synthetic_results.py")
    ds = ds.assign({m: ("profile", np.asarray(v, dtype=float)) for m, v in measures.items()})
    ds["texture_note"][:] = ""  # the notes explain the builder's NaN measures, now replaced
    return metadata.annotate(ds, with_failed=True)


def flat(text) -> str:
    """``text`` with every run of whitespace made one space (a wrapped message reads the
    same as an unwrapped one)."""
    return " ".join(str(text).split())


@contextlib.contextmanager
def raises(exc_type, text):
    """``pytest.raises(exc_type)`` whose message must contain ``text``, whitespace aside."""
    with pytest.raises(exc_type) as info:
        yield info
    assert flat(text) in flat(info.value)


PROFILES = ["P1", "P2", "P3", "P4", "P5", "P6", "P7"]
MPD = np.array([0.02, 0.27, 0.53, 0.34, 0.35, 0.69, 0.69]) * 1e-3
RSK = np.array([0.1, -0.3, 0.2, -0.8, 0.0, 0.9, -0.2])
SLOPE = np.array([0.05, 0.21, 0.30, 0.25, 0.18, 0.40, 0.33])


def planted_crr(K, C, mu, mpd=MPD, slope=SLOPE):
    """The known Crr of the planted grid: mu + 100 mpd (C/1e4)^0.5 + 0.05 s (K/3e8)^-0.3."""
    K, C, mu = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (K, C, mu)))
    return (mu[None] + 100.0 * mpd.reshape(-1, *[1] * K.ndim) * (C[None] / 1e4) ** 0.5
            + 0.05 * slope.reshape(-1, *[1] * K.ndim) * (K[None] / 3e8) ** -0.3)


def road(seed, amplitude, n=1700, dx=DX):
    """A sine road with seeded noise, in the worked example's style."""
    rng = np.random.default_rng(seed)
    x = np.arange(n) * dx
    z = amplitude * np.sin(2 * np.pi * x / 5e-3) + 0.3 * amplitude * rng.standard_normal(n)
    return z - z.mean()
