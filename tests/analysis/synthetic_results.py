"""Synthetic result Datasets in the layout of rrm_fast.sweep.run, for the analysis tests.

``planted`` builds a grid whose Crr is a known function of the parameters and the texture
measures (the analysis must find that function back); ``simulated`` loops
rrm_fast.simulate over a small grid, so plots and the report can re-simulate its cells.
"""

import numpy as np
import xarray as xr
import yaml

import rrm_fast
from rrm_fast import metadata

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


def layout(crr, coords, profiles, measures, zs, dx, sets=None, fixed=None, status=None):
    """A Dataset with the sweep's layout around a crr array (profile, *axes, mu_loc)."""
    dims = ("profile", *coords)
    n = len(profiles)
    crr = np.asarray(crr, dtype=float)
    if status is None:
        status = np.where(np.isfinite(crr), 0, 1).astype(np.int8)
    no_mu = dims[:-1]
    shape_no_mu = crr.shape[:-1]
    length = max(z.size for z in zs)
    zpad = np.full((n, length), np.nan)
    for i, z in enumerate(zs):
        zpad[i, : z.size] = z
    ds = xr.Dataset(
        {
            "crr": (dims, crr),
            "crr_std": (dims, np.abs(crr) * 0.1),
            "locked_steps": (dims, (status == 1).astype(np.int64) * 5),
            "status": (dims, status),
            "crr_moment": (no_mu, np.zeros(shape_no_mu)),
            "contact_fraction": (no_mu, np.ones(shape_no_mu)),
            "delta_mean": (no_mu, np.full(shape_no_mu, 5e-4)),
            "half_slots": (no_mu, np.full(shape_no_mu, 135, dtype=np.int64)),
            "n_avg": (no_mu, np.full(shape_no_mu, 1000, dtype=np.int64)),
            "profile_set": ("profile", list(sets or profiles)),
            "dx": ("profile", np.full(n, dx)),
            "length": ("profile", np.array([z.size * dx for z in zs])),
            "sha256": ("profile", ["0" * 64] * n),
            "z": (("profile", "sample"), zpad),
            **{m: ("profile", np.asarray(v, dtype=float)) for m, v in measures.items()},
        },
        coords={"profile": list(profiles), **coords},
    )
    for key, value in (fixed or {}).items():
        ds = ds.assign_coords({key: value})
    ds.attrs["config"] = yaml.safe_dump({"model": {"mu_loc": [float(m) for m in coords["mu_loc"]]}})
    return metadata.annotate(ds, with_failed=True)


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


