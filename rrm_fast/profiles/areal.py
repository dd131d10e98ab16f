"""Areal road surfaces: heights on a grid, for the areal (3-D) RRM (rrm_fast.areal).

An :class:`ArealProfile` holds heights ``z[r, j]`` [m], positive up, on a regular grid:
row r across the travel direction at y_r = r dy, sample j along travel at x_j = j dx. Its
rows are road lines; :meth:`ArealProfile.strip` resamples the rows under a tire into the
``n_rows`` lines the areal model rolls over (one per tread row, at the row centres).

- Reading: anything SurfaceTopography reads (x3p, sdf, opd, sur, di, ...:
  :func:`load_areal`, its reader, never a hand-written one), a 2-D ``.npy`` with given dx
  and dy, this package's NetCDF (:meth:`ArealProfile.to_netcdf`), and a stack of parallel
  1-D profile files (laser lines), each read and cleaned by
  :func:`rrm_fast.profiles.load_profile` (:func:`stack_lines`).
- Cleaning (:func:`clean_areal`): per row as for lines (dropouts interpolated along the
  row, spikes of ISO 13473-1 Annex E replaced, optional x range and resampling), then the
  least-squares *plane* a + b x + c y removed (a line per row would remove each row's own
  tilt and with it the cross slope between rows that the areal model sees).
- Texture (:func:`areal_texture`): ISO 25178-2 Sa, Sq, Ssk, Sku, Sdq, Sdr (Sq and Sdq
  through SurfaceTopography when it is installed, else computed here by the same
  formulas) and the ISO 13473-1 MPD of every row (rrm_fast.profiles.texture).
- Synthesis (seeded): band-limited random surfaces, isotropic or anisotropic
  (:func:`synthetic_areal`), longitudinally and transversely tined concrete
  (:func:`tined_surface`), chip seal (:func:`chip_seal_surface`), and the surrogates of the
  paper's seven surfaces extended to two dimensions (:func:`surrogate_areal`).
"""

from __future__ import annotations

import hashlib
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rrm_fast.errors import ProfileError, RRMWarning
from rrm_fast.profiles import naming
from rrm_fast.profiles.clean import CleaningOptions, fill_gaps, spike_mask
from rrm_fast.profiles.profile import CleaningStep, Profile, frozen_mask
from rrm_fast.profiles.surrogates import SURROGATES
from rrm_fast.profiles.synth import skew_shape

__all__ = ["ArealProfile", "ArealTexture", "areal_checksum", "load_areal", "stack_lines",
           "clean_areal", "detrend_plane", "strip", "check_strip_width", "areal_texture",
           "synthetic_areal", "tined_surface", "chip_seal_surface", "surrogate_areal", "UNITS",
           "STRIP_WIDTH_TOLERANCE"]

#: Length units of files and their size [m].
UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "nm": 1e-9, "cm": 1e-2}

_NETCDF_SUFFIXES = {".nc", ".nc4", ".netcdf", ".cdf"}
_KIND = "rrm_fast areal profile"

#: A strip whose extent across travel differs from the tread width by more than this
#: fraction warns (:func:`check_strip_width`): the areal model lays the strip's rows over
#: the tread's width, so the road would be squeezed or stretched across travel [1].
STRIP_WIDTH_TOLERANCE = 0.05


def areal_checksum(z: np.ndarray, dx: float, dy: float) -> str:
    """SHA-256 of the float64 heights' bytes (C order), then of dx and of dy (float64)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(z, dtype=np.float64).tobytes())
    h.update(np.float64(dx).tobytes())
    h.update(np.float64(dy).tobytes())
    return h.hexdigest()


@dataclass(frozen=True, eq=False)
class ArealProfile:
    """A road surface on a regular grid, rows across the travel direction.

    Parameters
    ----------
    z : numpy.ndarray, shape (n_rows, n_samples)
        Heights [m], positive up, finite; row r lies at y = r dy, sample j at x = j dx
        (x along travel). Stored read-only.
    dx : float
        Spacing along travel [m], > 0.
    dy : float
        Spacing across travel, between rows [m], > 0.
    name, source : str
        Short name, and where the heights came from.
    sha256 : str
        :func:`areal_checksum` of z, dx, dy; computed when left empty.
    report : tuple of CleaningStep
        The cleaning steps applied when it was loaded, in order.
    dropouts : numpy.ndarray of bool, optional
        True where a height fills a dropout (same shape as z).
    measured_dx : float or None
        Spacing along travel the heights were measured at [m], before any resampling
        (a stack of lines keeps its lines'); its rows carry it
        (:attr:`Profile.measured_dx <rrm_fast.profiles.Profile.measured_dx>`), so their
        ISO 13473-1 interval is chosen from the measurement. None: ``dx``.
    """

    z: np.ndarray
    dx: float
    dy: float
    name: str = "surface"
    source: str = ""
    sha256: str = ""
    report: tuple = ()
    dropouts: np.ndarray | None = field(default=None, repr=False)
    measured_dx: float | None = None

    def __post_init__(self):
        z = np.array(self.z, dtype=np.float64, copy=True)
        if z.ndim != 2 or z.shape[0] < 1 or z.shape[1] < 2:
            raise ProfileError(
                f"ArealProfile {self.name!r}: heights must be a 2-D array (rows across "
                f"travel, samples along it) with at least 2 samples per row, got shape "
                f"{z.shape}."
            )
        if not np.all(np.isfinite(z)):
            bad = int(np.count_nonzero(~np.isfinite(z)))
            raise ProfileError(
                f"ArealProfile {self.name!r}: {bad} heights are NaN or infinite; clean the "
                "surface first (load_areal and clean_areal interpolate dropouts)."
            )
        for label in ("dx", "dy"):
            value = getattr(self, label)
            if isinstance(value, bool) or not (np.isfinite(float(value)) and float(value) > 0):
                raise ProfileError(
                    f"ArealProfile {self.name!r}: spacing {label} = {value!r} is not a "
                    "positive finite number [m]; give the grid spacing in metres."
                )
            object.__setattr__(self, label, float(value))
        z.flags.writeable = False
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "report", tuple(self.report))
        if self.dropouts is not None:
            object.__setattr__(self, "dropouts", frozen_mask(self.dropouts, z.shape,
                                                             f"ArealProfile {self.name!r}"))
        if not self.sha256:
            object.__setattr__(self, "sha256", areal_checksum(z, self.dx, self.dy))

    @property
    def n_rows(self) -> int:
        """Rows (lines across travel) [1]."""
        return int(self.z.shape[0])

    @property
    def n_samples(self) -> int:
        """Samples per row (along travel) [1]."""
        return int(self.z.shape[1])

    @property
    def x(self) -> np.ndarray:
        """Positions along travel [m], x_j = j dx."""
        return np.arange(self.n_samples) * self.dx

    @property
    def y(self) -> np.ndarray:
        """Row positions across travel [m], y_r = r dy."""
        return np.arange(self.n_rows) * self.dy

    @property
    def length(self) -> float:
        """Extent along travel [m], n_samples dx (as Profile.length)."""
        return self.n_samples * self.dx

    @property
    def breadth(self) -> float:
        """Extent across travel [m], n_rows dy."""
        return self.n_rows * self.dy

    def row(self, r: int) -> Profile:
        """Row r as a 1-D :class:`~rrm_fast.profiles.Profile` (its dropouts kept)."""
        r = int(r)
        if not -self.n_rows <= r < self.n_rows:
            raise ProfileError(f"{self.name}: row {r} is outside 0..{self.n_rows - 1}.")
        r %= self.n_rows
        drop = None if self.dropouts is None else self.dropouts[r]
        return Profile(z=self.z[r], dx=self.dx, name=f"{self.name}[{r}]",
                       source=f"row {r} (y = {r * self.dy:.6g} m) of {self.name}: {self.source}",
                       dropouts=drop, measured_dx=self.measured_dx)

    def rows(self) -> list:
        """Every row as a :class:`~rrm_fast.profiles.Profile`."""
        return [self.row(r) for r in range(self.n_rows)]

    def strip(self, n_rows, *, y_range=None, width=None, centre=None, method="linear",
              tread_width=None):
        """The strip under a tire, resampled to ``n_rows`` lines (see :func:`strip`)."""
        return strip(self, n_rows, y_range=y_range, width=width, centre=centre, method=method,
                     tread_width=tread_width)

    def __repr__(self) -> str:
        return (f"ArealProfile(name={self.name!r}, rows={self.n_rows}, samples={self.n_samples}, "
                f"dx={self.dx:.6g} m, dy={self.dy:.6g} m, sha256={self.sha256[:12]}...)")

    def to_netcdf(self, path) -> None:
        """Write to NetCDF: variable ``z(y, x)`` [m], attributes dx, dy, name, source, ...

        Read it back with :func:`load_areal` (same heights and checksum).
        """
        import xarray as xr

        attrs = {
            "rrm_fast_kind": _KIND, "dx": self.dx, "dy": self.dy, "name": self.name,
            "source": self.source, "sha256": self.sha256,
            "cleaning": "; ".join(f"{s.name}: {s.touched} ({s.detail})" for s in self.report),
            "Conventions": "CF-1.8", "title": f"rrm_fast areal road surface {self.name}",
        }
        data = {"z": (("y", "x"), self.z, {"units": "m", "long_name": "surface height, positive up"})}
        if self.dropouts is not None:
            data["dropout"] = (("y", "x"), self.dropouts.astype(np.int8),
                               {"units": "1", "long_name": "1 where the height fills a dropout"})
        ds = xr.Dataset(data, coords={
            "x": ("x", self.x, {"units": "m", "long_name": "distance along travel"}),
            "y": ("y", self.y, {"units": "m", "long_name": "distance across travel"}),
        }, attrs=attrs)
        ds.to_netcdf(path, engine="netcdf4")


# --- cleaning ------------------------------------------------------------------------------

def detrend_plane(z, dx, dy):
    """Subtract the least-squares plane a + b x + c y over all samples.

    Returns
    -------
    z : numpy.ndarray
    step : CleaningStep
        ``detrend``: every sample touched; the detail gives a [m], b and c [1].
    """
    n_rows, n = z.shape
    x = np.arange(n) * dx
    y = np.arange(n_rows) * dy
    # The normal equations separate once x and y are centred (the grid is a product).
    xc = x - x.mean()
    yc = y - y.mean()
    mean = float(z.mean())
    b = float((z * xc[None, :]).sum() / (n_rows * (xc ** 2).sum())) if n > 1 else 0.0
    c = float((z * yc[:, None]).sum() / (n * (yc ** 2).sum())) if n_rows > 1 else 0.0
    plane = mean + b * xc[None, :] + c * yc[:, None]
    a = mean - b * x.mean() - c * y.mean()
    return z - plane, CleaningStep("detrend", int(z.size),
                                   f"plane removed: a = {a:.6g} m, b = {b:.6g}, c = {c:.6g}")


def clean_areal(z, dx, dy, options: CleaningOptions | None = None, /, *, label="surface",
                dropouts=None, **overrides):
    """Clean a gridded surface: per row as a line, then the least-squares plane.

    Per row, in the order of the 1-D chain: keep ``x_range``, interpolate dropouts (NaN;
    linear inside, nearest at the ends; more than ``max_dropout`` of the surface is an
    error), replace spikes (ISO 13473-1 Annex E at ``spike_alpha``), resample linearly to
    ``dx`` when the options give another one. Then, with ``detrend``, the plane
    a + b x + c y is removed. ``sort``, ``resample`` and ``plate_threshold`` have nothing
    to do on a grid; ``cut_plates=True`` is an error (cut the plates of the lines first).

    Parameters
    ----------
    z : array (n_rows, n_samples)
        Heights [m], NaN for dropouts.
    dx, dy : float
        Grid spacing along and across travel [m].
    options : CleaningOptions, optional
    label : str
        Name in messages.
    dropouts : bool array, optional
        Heights already filled by an earlier step (kept in the mask).
    **overrides
        Options replacing those of ``options``.

    Returns
    -------
    z : numpy.ndarray
    dx : float
    dropouts : numpy.ndarray of bool
    report : tuple of CleaningStep
    """
    opts = (CleaningOptions() if options is None else options).replace(overrides)
    z = np.array(z, dtype=np.float64, copy=True)
    if z.ndim != 2:
        raise ProfileError(f"{label}: a surface is a 2-D array of heights, got shape {z.shape}.")
    if opts.cut_plates:
        raise ProfileError(
            f"{label}: cut_plates=True is for laser lines; a grid has no reference plates. "
            "Cut them from the lines (stack_lines) or give x_range."
        )
    report = []
    mask = np.isnan(z) if dropouts is None else (np.asarray(dropouts, bool) | np.isnan(z))
    x = np.arange(z.shape[1]) * dx
    if opts.x_range is not None:
        lo, hi = opts.x_range
        keep = (x >= lo) & (x <= hi)
        if np.count_nonzero(keep) < 2:
            raise ProfileError(f"{label}: x_range {opts.x_range!r} m keeps fewer than 2 samples "
                               f"of rows spanning 0..{x[-1]!r} m.")
        report.append(CleaningStep("cut_range", int(z.shape[0] * np.count_nonzero(~keep)),
                                   f"kept {lo:.6g} to {hi:.6g} m of every row"))
        z, mask, x = z[:, keep], mask[:, keep], x[keep] - x[keep][0]
    n_bad = int(np.count_nonzero(np.isnan(z)))
    if n_bad:
        if not opts.interpolate_dropouts:
            raise ProfileError(f"{label}: {n_bad} heights are NaN (dropouts) and "
                               "interpolate_dropouts=False; interpolate them.")
        if n_bad / z.size > opts.max_dropout:
            raise ProfileError(
                f"{label}: {100 * n_bad / z.size:.1f} % of the heights are dropouts, above "
                f"the allowed {100 * opts.max_dropout:.1f} %; raise max_dropout or use a "
                "better scan."
            )
        for r in range(z.shape[0]):
            if np.isnan(z[r]).all():
                raise ProfileError(f"{label}: row {r} is all dropouts; drop it or the surface.")
            z[r] = fill_gaps(x, z[r])
    report.append(CleaningStep("dropouts", n_bad, f"{n_bad} dropouts filled along their rows"))
    n_spikes = 0
    if opts.despike:
        for r in range(z.shape[0]):
            spikes = spike_mask(z[r], dx, opts.spike_alpha)
            if spikes.all():
                raise ProfileError(f"{label}: row {r} is all spikes at alpha = "
                                   f"{opts.spike_alpha!r}; check the height units.")
            if spikes.any():
                row = z[r].copy()
                row[spikes] = np.nan
                z[r] = fill_gaps(x, row)
                n_spikes += int(spikes.sum())
    report.append(CleaningStep("spikes", n_spikes,
                               f"{n_spikes} spike samples replaced (alpha = {opts.spike_alpha:g})"
                               if opts.despike else "off"))
    if opts.dx is not None and abs(opts.dx - dx) > 1e-9 * dx:
        n = int(np.floor(x[-1] / opts.dx + 1e-9)) + 1
        xn = np.arange(n) * opts.dx
        z = np.stack([np.interp(xn, x, row) for row in z])
        mask = np.stack([np.interp(xn, x, m.astype(float)) >= 0.5 for m in mask])
        report.append(CleaningStep("resample", int(z.size),
                                   f"rows resampled from {dx:.6g} to {opts.dx:.6g} m (linear)"))
        dx = float(opts.dx)
    if opts.detrend:
        z, step = detrend_plane(z, dx, dy)
    else:
        step = CleaningStep("detrend", 0, "off")
    report.append(step)
    return z, float(dx), mask, tuple(report)


# --- reading -------------------------------------------------------------------------------

def _scale(units, label):
    try:
        return UNITS[str(units)]
    except KeyError:
        raise ProfileError(f"{label}: unknown units {units!r}; use one of {', '.join(UNITS)}.") from None


def load_areal(path, options: CleaningOptions | None = None, *, fmt=None, units="mm",
               dx=None, dy=None, travel="x", name=None, **overrides) -> ArealProfile:
    """Read a measured surface and clean it into an :class:`ArealProfile`.

    Parameters
    ----------
    path : str or os.PathLike
        A file SurfaceTopography reads (x3p, sdf, opd, sur, di, ...; its own reader is
        used, units from the file), a 2-D ``.npy`` array of heights (rows across travel,
        in ``units``; ``dx`` and ``dy`` required), or a NetCDF file written by
        :meth:`ArealProfile.to_netcdf` (returned as stored: already clean). A NetCDF
        file without that method's marker (e.g. SurfaceTopography's own NetCDF) is read
        through SurfaceTopography, as with ``fmt="surfacetopography"``.
    options : CleaningOptions, optional
        The cleaning (:func:`clean_areal`); default ``CleaningOptions()``.
    fmt : {"npy", "netcdf", "surfacetopography"}, optional
        Guessed from the suffix when None; ``netcdf`` is this package's NetCDF only.
    units : str
        Height unit of a ``.npy`` file (``m``, ``mm``, ``um``, ``nm``, ``cm``).
    dx, dy : float, optional
        Grid spacing along and across travel [m] of a ``.npy`` file.
    travel : {"x", "y"}
        The file axis along which the tire travels (SurfaceTopography's x by default).
    name : str, optional
        Default: the file stem (or the stored name).
    **overrides
        Cleaning options replacing those of ``options``.

    Raises
    ------
    rrm_fast.errors.ProfileError
        Missing or unreadable file, a 1-D file, missing spacing, bad cleaning.
    """
    path = Path(path)
    label = str(path)
    if not path.is_file():
        raise ProfileError(f"{label}: no such file; check the path.")
    guessed = fmt is None
    if guessed:
        suffix = path.suffix.lower()
        fmt = "npy" if suffix == ".npy" else "netcdf" if suffix in _NETCDF_SUFFIXES else "surfacetopography"
    if travel not in ("x", "y"):
        raise ProfileError(f"travel = {travel!r} must be 'x' or 'y' (the file axis of travel).")
    foreign_netcdf = False
    if fmt == "netcdf":
        surface = _read_netcdf(path, name)
        if surface is not None:
            return surface
        if not guessed:
            raise ProfileError(
                f"{label}: not a surface written by ArealProfile.to_netcdf (it lacks the "
                f"attribute rrm_fast_kind = {_KIND!r}); for another program's NetCDF, e.g. "
                f"SurfaceTopography's, {naming.use('fmt', 'surfacetopography')}.")
        # someone else's NetCDF (SurfaceTopography writes one): its reader, as fmt= says
        fmt, foreign_netcdf = "surfacetopography", True
    if fmt == "npy":
        try:
            z = np.load(path, allow_pickle=False)
        except Exception as exc:
            raise ProfileError(f"{label}: not a readable .npy array ({exc}).") from None
        if z.ndim != 2 or z.dtype.kind not in "fiu":
            raise ProfileError(f"{label}: holds a {z.dtype} array of shape {z.shape}; an areal "
                               "surface is a 2-D array of heights (rows across travel).")
        if dx is None or dy is None:
            raise ProfileError(f"{label}: a .npy grid needs its spacing: pass dx= and dy= [m].")
        z = z.astype(np.float64) * _scale(units, label)
        if travel == "y":
            z, dx, dy = z.T, dy, dx
        source = f"{os.path.abspath(path)} (npy, {units})"
    elif fmt == "surfacetopography":
        try:
            z, dx, dy = _read_surfacetopography(path, label)
        except ProfileError as exc:
            if not foreign_netcdf:
                raise
            reason = str(exc).removeprefix(f"{label}: ")
            raise ProfileError(
                f"{label}: a NetCDF file not written by ArealProfile.to_netcdf (no attribute "
                f"rrm_fast_kind = {_KIND!r}), so it was read as "
                f"{naming.setting('fmt', 'surfacetopography')}, and that failed: {reason}"
            ) from None
        if travel == "y":
            z, dx, dy = z.T, dy, dx
        source = f"{os.path.abspath(path)} (SurfaceTopography)"
    else:
        raise ProfileError(f"{label}: unknown format {fmt!r}; use npy, netcdf or surfacetopography.")
    z_clean, dx_out, mask, report = clean_areal(z, float(dx), float(dy), options, label=label,
                                                **overrides)
    return ArealProfile(z=z_clean, dx=dx_out, dy=float(dy),
                        name=name if name is not None else path.stem, source=source,
                        report=report, dropouts=mask, measured_dx=float(dx))


def _read_surfacetopography(path, label):
    """Heights (rows across travel, i.e. z[y, x]) [m] and spacing, via SurfaceTopography."""
    from rrm_fast.profiles.io import read_topography_quietly

    topo = read_topography_quietly(path, label, fix="give a .npy grid")
    if topo.dim != 2:
        raise ProfileError(f"{label}: holds a line scan, not an areal map; read it with "
                           "rrm_fast.profiles.load_profile, or several with stack_lines.")
    unit = getattr(topo, "unit", None)
    if unit is None or str(unit) not in UNITS:
        raise ProfileError(f"{label}: the file does not state a known length unit (got {unit!r}).")
    scale = UNITS[str(unit)]
    heights = np.ma.filled(np.ma.asarray(topo.heights(), dtype=float), np.nan)  # [x, y]
    nx, ny = heights.shape
    sx, sy = topo.physical_sizes
    return heights.T * scale, sx / nx * scale, sy / ny * scale


def _read_netcdf(path, name):
    """The surface :meth:`ArealProfile.to_netcdf` wrote to ``path``; None for a NetCDF file
    without its marker (another program's: :func:`load_areal` tries SurfaceTopography)."""
    label = str(path)
    import xarray as xr

    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            if ds.attrs.get("rrm_fast_kind") != _KIND or "z" not in ds.variables:
                if "z" in ds.variables and ds["z"].ndim == 1:  # Profile.to_netcdf's line
                    raise ProfileError(f"{label}: not a surface written by "
                                       "ArealProfile.to_netcdf (a 1-D profile is read by "
                                       "load_profile).")
                return None
            z = np.asarray(ds["z"].values, dtype=np.float64)
            drop = ds["dropout"].values.astype(bool) if "dropout" in ds.variables else None
            attrs = dict(ds.attrs)
    except ProfileError:
        raise
    except Exception as exc:
        raise ProfileError(f"{label}: cannot read as NetCDF ({exc}); for a file of another "
                           f"format under this suffix, give {naming.arg('fmt')} (npy or "
                           "surfacetopography).") from None
    return ArealProfile(z=z, dx=float(attrs["dx"]), dy=float(attrs["dy"]),
                        name=name if name is not None else str(attrs.get("name", path.stem)),
                        source=str(attrs.get("source", "")) or f"{os.path.abspath(path)} (netcdf)",
                        report=(CleaningStep("netcdf", 0, "stored clean surface read as it is"),),
                        dropouts=drop)


def stack_lines(paths, dy, options: CleaningOptions | None = None, *, name="stack",
                **load_kwargs) -> ArealProfile:
    """A surface from parallel laser lines: one 1-D profile file per row, ``dy`` apart.

    Each file is read and cleaned by :func:`rrm_fast.profiles.load_profile` (its formats
    and options; the line detrending is left out), the lines are aligned at their first
    sample and cut to the shortest, then the plane is removed (:func:`clean_areal`).

    Parameters
    ----------
    paths : sequence of path
        The lines, in order across the travel direction.
    dy : float
        Distance between neighbouring lines [m].
    options : CleaningOptions, optional
        Cleaning of every line (its ``detrend`` applies to the plane).
    name : str
    **load_kwargs
        Passed to load_profile (``fmt``, ``units``, ...); cleaning options too.
    """
    from rrm_fast.profiles.io import load_profile

    paths = [Path(p) for p in paths]
    if not paths:
        raise ProfileError("stack_lines needs at least one profile file.")
    opts = (CleaningOptions() if options is None else options)
    option_names = set(CleaningOptions.fields())
    opts = opts.replace({k: v for k, v in load_kwargs.items() if k in option_names})
    reader = {k: v for k, v in load_kwargs.items() if k not in option_names}
    lines = [load_profile(p, opts.replace(detrend=False), **reader) for p in paths]
    spacing = {round(line.dx / lines[0].dx, 9) for line in lines}
    if spacing != {1.0}:
        raise ProfileError(
            f"stack_lines: the lines have different spacings ({', '.join(f'{p.dx:.6g}' for p in lines)} m); "
            "give the cleaning a common dx= [m]."
        )
    n = min(line.n for line in lines)
    z = np.stack([line.z[:n] for line in lines])
    drops = np.stack([np.zeros(n, bool) if line.dropouts is None else line.dropouts[:n]
                      for line in lines])
    cut = sum(line.n - n for line in lines)
    z_clean, dx, mask, report = clean_areal(z, lines[0].dx, dy, opts.replace(
        x_range=None, dx=None, interpolate_dropouts=True), label=name, dropouts=drops)
    steps = (CleaningStep("stack", cut, f"{len(lines)} lines cleaned by load_profile, aligned at "
                          f"their first sample, {cut} samples cut to the shortest ({n})"),)
    return ArealProfile(z=z_clean, dx=dx, dy=float(dy), name=name,
                        source="lines: " + ", ".join(os.path.abspath(p) for p in paths),
                        report=steps + tuple(report), dropouts=mask,
                        measured_dx=max(line.measured_dx for line in lines))


# --- the strip under the tire --------------------------------------------------------------

def strip(profile: ArealProfile, n_rows, *, y_range=None, width=None, centre=None,
          method="linear", tread_width=None) -> ArealProfile:
    """The lines under the tread rows: ``n_rows`` rows across the strip, at their centres.

    The strip is ``y_range`` = (y0, y1) [m], or ``width`` [m] (the tire width) about
    ``centre`` [m] (default the middle of the surface), or the whole surface (default):
    each measured line stands for the band of width ``dy`` about it, so the surface
    reaches half a ``dy`` beyond the outer lines, and any ``n_rows`` can be resampled
    from it (a row centre beyond the outer line takes that line). Tread row r
    sees the road line at y0 + (r + 1/2) (y1 - y0) / n_rows, interpolated across the
    measured rows (``linear``) or taken from the nearest (``nearest``).

    ``tread_width`` [m], the width of the tire the strip is for, checks the strip against
    it (:func:`check_strip_width`): the areal model lays the rows side by side over the
    tread, so a strip more than :data:`STRIP_WIDTH_TOLERANCE` wider or narrower than the
    tread warns (RRMWarning) that its road would be squeezed or stretched.

    Returns
    -------
    ArealProfile
        ``n_rows`` rows, dy = (y1 - y0) / n_rows; ``z`` is what
        :func:`rrm_fast.areal.simulate_areal` takes with ``width = y1 - y0``.
    """
    if isinstance(n_rows, bool) or not isinstance(n_rows, (int, np.integer)) or n_rows < 1:
        raise ProfileError(f"n_rows = {n_rows!r} must be a whole number >= 1 (tread rows).")
    y = profile.y
    if y_range is not None:
        if width is not None or centre is not None:
            raise ProfileError("give either y_range or width (and centre), not both.")
        y0, y1 = (float(v) for v in y_range)
    elif width is not None:
        c = 0.5 * (y[0] + y[-1]) if centre is None else float(centre)
        y0, y1 = c - 0.5 * float(width), c + 0.5 * float(width)
    else:
        y0, y1 = y[0] - 0.5 * profile.dy, y[-1] + 0.5 * profile.dy
    if not y1 > y0:
        raise ProfileError(f"the strip {y0!r}..{y1!r} m is empty; give y0 < y1.")
    centres = y0 + (np.arange(n_rows) + 0.5) * (y1 - y0) / n_rows
    # Each measured line stands for the band of width dy about it: a row centre up to half a
    # dy beyond the outer lines takes the outer line (the clip below); farther is unmeasured.
    reach = 0.5 * profile.dy + 1e-9 * max(profile.dy, abs(y1))
    if centres[0] < y[0] - reach or centres[-1] > y[-1] + reach:
        raise ProfileError(
            f"{profile.name}: the row centres {centres[0]:.6g}..{centres[-1]:.6g} m of the strip "
            f"{y0:.6g}..{y1:.6g} m reach beyond the surface {y[0] - 0.5 * profile.dy:.6g}.."
            f"{y[-1] + 0.5 * profile.dy:.6g} m (the measured rows {y[0]:.6g}..{y[-1]:.6g} m and "
            f"half their spacing dy = {profile.dy:.6g} m beyond each); narrow or move the strip: "
            f"{_widest_strip(y, profile.dy, n_rows)}."
        )
    pos = np.clip((centres - y[0]) / profile.dy, 0.0, profile.n_rows - 1)
    if method == "nearest":
        z = profile.z[np.floor(pos + 0.5).astype(int)]
    elif method == "linear":
        lo = np.minimum(np.floor(pos).astype(int), profile.n_rows - 1)
        hi = np.minimum(lo + 1, profile.n_rows - 1)
        t = (pos - lo)[:, None]
        z = (1.0 - t) * profile.z[lo] + t * profile.z[hi]
    else:
        raise ProfileError(f"method = {method!r} must be 'linear' or 'nearest'.")
    step = CleaningStep("strip", int(z.size), f"{n_rows} rows at the centres of {y0:.6g}..{y1:.6g} m "
                                              f"({method} across the measured rows)")
    out = ArealProfile(z=z, dx=profile.dx, dy=(y1 - y0) / n_rows, name=profile.name,
                       source=f"strip {y0:.6g}..{y1:.6g} m of {profile.name}: {profile.source}",
                       report=profile.report + (step,), measured_dx=profile.measured_dx)
    if tread_width is not None:
        check_strip_width(out, tread_width, surface=profile, centre=0.5 * (y0 + y1),
                          stacklevel=3)
    return out


def check_strip_width(strip_profile: ArealProfile, tread_width, *, surface=None, centre=None,
                      label=None, stacklevel=2) -> bool:
    """Warn (RRMWarning) when a strip does not span the tread it is rolled under.

    The areal model makes each of the strip's rows ``tread_width / n_rows`` wide, so a
    strip whose extent across travel (n_rows dy) differs from ``tread_width`` [m] by more
    than :data:`STRIP_WIDTH_TOLERANCE` has its road squeezed into (or stretched over) the
    tread. The message names a strip that fits: a ``y_range`` as wide as the tread about
    ``centre`` [m] inside ``surface`` (the ArealProfile it was cut from), when given.
    Returns whether it warned.
    """
    breadth = strip_profile.breadth
    try:
        width = math.nan if isinstance(tread_width, bool) else float(tread_width)
    except (TypeError, ValueError):
        width = math.nan
    if not (math.isfinite(width) and width > 0):
        raise ProfileError(f"tread_width = {tread_width!r} must be the tire's width, a "
                           "positive length [m].")
    tread_width = width
    off = (breadth - tread_width) / tread_width
    if not abs(off) > STRIP_WIDTH_TOLERANCE:
        return False
    n = strip_profile.n_rows
    if surface is not None:
        lo = surface.y[0] - 0.5 * surface.dy  # each measured line stands for dy about it
        hi = surface.y[-1] + 0.5 * surface.dy
        if tread_width <= (hi - lo) * (1.0 + 1e-9):
            c = 0.5 * (lo + hi) if centre is None else float(centre)
            y0 = min(max(c - 0.5 * tread_width, lo), hi - tread_width)
            cut = (float(f"{y0:.6g}"), float(f"{y0 + tread_width:.6g}"))
            fix = (f"Cut the strip to the tread: {naming.use('y_range', cut)} (or model the "
                   f"tire the strip fits, {breadth * 1e3:.4g} mm wide).")
        else:
            fix = (f"The surface is only {(hi - lo) * 1e3:.4g} mm wide: measure a wider one, "
                   "or model a tire that fits it.")
    else:
        fix = f"Cut the strip to the tread ({tread_width * 1e3:.4g} mm wide)."
    warnings.warn(RRMWarning(
        f"{label or strip_profile.name}: the strip under the tire spans "
        f"{breadth * 1e3:.4g} mm across travel, {abs(off) * 100:.0f} % "
        f"{'more' if off > 0 else 'less'} than the {tread_width * 1e3:.4g} mm tread: its "
        f"{n} rows of {breadth / n * 1e3:.3g} mm of road are each laid under "
        f"{tread_width / n * 1e3:.3g} mm of tread, {'squeezing' if off > 0 else 'stretching'} "
        f"the road across travel. {fix}"), stacklevel=stacklevel)
    return True


def _widest_strip(y, dy, n_rows) -> str:
    """What y_range to set so that ``n_rows`` row centres stay on the surface."""
    a, b = y[0] - 0.5 * dy, y[-1] + 0.5 * dy  # the surface: half a dy beyond the outer lines
    whole = [float(f"{a:.6g}"), float(f"{b:.6g}")]
    if n_rows == 1:
        return f"give a strip whose middle is within {whole[0]:g}..{whole[1]:g} m"
    half = 0.5 * (b - a) / (n_rows - 1)  # half a row of the widest strip
    widest = [float(f"{a - half:.6g}"), float(f"{b + half:.6g}")]
    return (f"{naming.setting('y_range', widest)} is the widest strip for {n_rows} rows; "
            f"{naming.use('y_range', whole)} (the whole surface, the default) always fits")


# --- texture -------------------------------------------------------------------------------

@dataclass(frozen=True)
class ArealTexture:
    """Areal texture measures, SI units (ISO 25178-2 on the surface as stored).

    Attributes
    ----------
    sa, sq : float
        Arithmetic mean and root-mean-square height about the mean plane's level [m].
    ssk, sku : float
        Skewness and kurtosis of the heights [1].
    sdq : float
        Root-mean-square gradient sqrt(<(dz/dx)^2> + <(dz/dy)^2>) [1].
    sdr : float
        Developed interfacial area ratio: (true area - projected area) / projected [1].
    mpd_rows : tuple of float
        ISO 13473-1 MPD of every row [m] (NaN where a row has no valid segment).
    mpd_mean, mpd_std : float
        Mean and sample standard deviation of the defined row MPDs [m].
    rows_with_mpd : int
        Rows with a defined MPD.
    via : str
        Where Sq and Sdq came from: ``SurfaceTopography`` or ``rrm_fast``.
    """

    sa: float
    sq: float
    ssk: float
    sku: float
    sdq: float
    sdr: float
    mpd_rows: tuple
    mpd_mean: float
    mpd_std: float
    rows_with_mpd: int
    via: str

    def as_dict(self) -> dict:
        """The measures as a plain dict (mpd_rows a list)."""
        out = dict(self.__dict__)
        out["mpd_rows"] = list(self.mpd_rows)
        return out


def _plain_sq_sdq(z, dx, dy):
    """Sq, and Sdq from forward differences on the grid points that have both (the
    (n_rows - 1) x (n_samples - 1) lower-left corners of the cells, as SurfaceTopography's
    rms_gradient takes them); one row: the x differences alone."""
    zc = z - z.mean()
    gx = np.diff(z, axis=1) / dx
    if z.shape[0] > 1:
        gy = np.diff(z, axis=0) / dy
        msq = np.mean(gx[:-1, :] ** 2 + gy[:, :-1] ** 2)
    else:
        msq = np.mean(gx ** 2)
    return float(np.sqrt(np.mean(zc ** 2))), float(np.sqrt(msq))


def areal_texture(profile: ArealProfile, *, spike_alpha=CleaningOptions.spike_alpha,
                  use_surfacetopography=True, **mpd_options) -> ArealTexture:
    """ISO 25178-2 Sa, Sq, Ssk, Sku, Sdq, Sdr and the ISO 13473-1 MPD of every row.

    Heights are taken as stored (the loaders remove the plane; a synthetic surface is
    mean-free): no S- or L-filter is applied. Sdq uses forward differences along each
    axis at the grid points that have both; Sdr takes per grid cell the gradient of the
    bilinear patch at its centre (the mean of the cell's two edge differences in each
    direction), Sdr = mean(sqrt(1 + gx^2 + gy^2) - 1). With SurfaceTopography installed
    (and ``use_surfacetopography``) Sq and Sdq are its rms_height_from_area and
    rms_gradient, which compute the same (the tests hold them to each other).

    Parameters
    ----------
    profile : ArealProfile
    spike_alpha : float or None
        The ISO 13473-1 spike threshold of the row MPDs (None: off).
    use_surfacetopography : bool
        Take Sq and Sdq from SurfaceTopography when it is installed.
    **mpd_options
        More options of :func:`rrm_fast.profiles.texture.mean_profile_depth`.
    """
    from rrm_fast.profiles.texture import mean_profile_depth

    if not isinstance(profile, ArealProfile):
        raise ProfileError(f"areal_texture needs an ArealProfile, got {type(profile).__name__}.")
    z, dx, dy = profile.z, profile.dx, profile.dy
    zc = z - z.mean()
    sq, sdq = _plain_sq_sdq(z, dx, dy)
    via = "rrm_fast"
    if use_surfacetopography and profile.n_rows > 1:
        try:
            from SurfaceTopography import Topography
        except ImportError:
            pass
        else:
            # SurfaceTopography indexes heights [x, y]
            topo = Topography(np.ascontiguousarray(z.T), (profile.length, profile.breadth),
                              periodic=False, unit="m")
            with warnings.catch_warnings():
                # its bibliography wrapper warns that the alias `Sq` is deprecated
                warnings.simplefilter("ignore", DeprecationWarning)
                sq = float(topo.rms_height_from_area())
                sdq = float(topo.rms_gradient())
            via = "SurfaceTopography"
    sa = float(np.mean(np.abs(zc)))
    ssk = float(np.mean(zc ** 3) / sq ** 3) if sq > 0 else math.nan
    sku = float(np.mean(zc ** 4) / sq ** 4) if sq > 0 else math.nan
    if profile.n_rows > 1:
        ex = np.diff(z, axis=1) / dx
        ey = np.diff(z, axis=0) / dy
        gx = 0.5 * (ex[1:, :] + ex[:-1, :])
        gy = 0.5 * (ey[:, 1:] + ey[:, :-1])
        sdr = float(np.mean(np.sqrt(1.0 + gx ** 2 + gy ** 2) - 1.0))
    else:
        sdr = math.nan
    mpd = []
    for row in profile.rows():
        try:
            mpd.append(float(mean_profile_depth(row, spike_alpha=spike_alpha, **mpd_options)[0]))
        except ProfileError:
            mpd.append(math.nan)
    mpd = np.array(mpd)
    good = mpd[np.isfinite(mpd)]
    return ArealTexture(
        sa=sa, sq=sq, ssk=ssk, sku=sku, sdq=sdq, sdr=sdr, mpd_rows=tuple(float(v) for v in mpd),
        mpd_mean=float(good.mean()) if good.size else math.nan,
        mpd_std=float(good.std(ddof=1)) if good.size > 1 else math.nan,
        rows_with_mpd=int(good.size), via=via,
    )


# --- synthesis -----------------------------------------------------------------------------

def _grid(length, dx, label):
    n = int(np.floor(float(length) / float(dx) + 0.5))
    if not (np.isfinite(dx) and dx > 0) or n < 2:
        raise ProfileError(f"{label} = {length!r} m at spacing {dx!r} m gives {n} samples; "
                           "give a positive spacing and at least 2 samples.")
    return n


def _row_mpd_mean(z, dx, spike_alpha):
    from rrm_fast.profiles.texture import mean_profile_depth

    values = [mean_profile_depth(Profile(z=row, dx=dx), spike_alpha=spike_alpha)[0] for row in z]
    values = np.array(values, dtype=float)
    return float(np.nanmean(values)) if np.isfinite(values).any() else math.nan


def _scale_to_mpd(u, dx, mpd, label):
    """u scaled so that the mean of its rows' MPD equals ``mpd`` (MPD is linear in the
    amplitude where no spike is flagged: measured with the spike rule off, then checked
    with it on, as synthetic_profile does)."""
    if not (np.isfinite(mpd) and mpd > 0):
        raise ProfileError(f"mpd = {mpd!r} must be a positive depth [m].")
    unit = _row_mpd_mean(u, dx, None)
    if not (np.isfinite(unit) and unit > 0):
        raise ProfileError(f"{label}: the rows hold no whole 100 mm segment, so MPD is "
                           "undefined; use length >= 0.1 m.")
    z = u * (mpd / unit)
    got = _row_mpd_mean(z, dx, CleaningOptions.spike_alpha)
    if not abs(got / mpd - 1.0) <= 1e-9:
        raise ProfileError(
            f"{label}: target mpd {mpd!r} m makes the ISO spike rule fire (mean row MPD "
            f"{got!r} m measured); lower the MPD or lengthen the shortest wavelength."
        )
    return z


def synthetic_areal(length, breadth, dx, dy, *, mpd, skewness=0.0, spectral_slope=-2.0,
                    band=(1e-3, 50e-3), anisotropy=1.0, seed=0, name=None) -> ArealProfile:
    """A band-limited random surface with a target mean row MPD and skewness.

    Seeded white noise on a grid is shaped in 2-D Fourier space: power ~ k^(slope - 1)
    for an effective wavenumber k = sqrt(kx^2 + (anisotropy ky)^2) inside the band, so
    that an isotropic surface's rows have the 1-D spectral slope ``spectral_slope`` of
    :func:`~rrm_fast.profiles.synthetic_profile` (a 2-D isotropic power k^a has profiles
    of power k^(a + 1)). The heights are then bent to the skewness (the same monotone map
    as the 1-D profiles) and scaled so that the mean MPD of the rows equals ``mpd``.
    Across travel the field is made on a grid fine enough for the band and sampled at the
    rows, so rows are exact samples of one field whatever ``dy``.

    Parameters
    ----------
    length, breadth : float
        Extent along and across travel [m]; rows = round(breadth / dy).
    dx, dy : float
        Spacing along and across travel [m]; dx at most 0.5 mm.
    mpd : float
        Target mean row MPD [m] (ISO 13473-1), met to 1e-9.
    skewness : float
        Target Ssk [1].
    spectral_slope : float
        Slope of the rows' 1-D height power spectrum in wavenumber [1] (isotropic case).
    band : (float, float)
        Shortest and longest textured wavelength [m] (along x; across y times anisotropy).
    anisotropy : float
        Correlation length across travel over that along it [1]: 1 isotropic, > 1 ridges
        across the travel direction, < 1 ridges along it.
    seed : int
    name : str, optional
    """
    nx = _grid(length, dx, "length")
    ny = _grid(breadth, dy, "breadth") if breadth >= 2 * dy else 1
    lo, hi = (float(v) for v in band)
    if not 0 < lo < hi:
        raise ProfileError(f"band = {band!r} must be (shortest, longest) wavelength [m], 0 < shortest < longest.")
    if lo < 2 * dx:
        raise ProfileError(f"band shortest wavelength {lo!r} m is below two samples (2 dx = {2 * dx!r} m).")
    if not (np.isfinite(anisotropy) and anisotropy > 0):
        raise ProfileError(f"anisotropy = {anisotropy!r} must be a positive ratio [1].")
    # rows every `sub` lines of a generating grid fine enough for the band across travel
    sub = max(1, int(math.ceil(dy / (0.5 * lo * anisotropy) - 1e-9)))
    ny_gen = ny * sub
    rng = np.random.default_rng(seed)
    white = rng.standard_normal((ny_gen, nx))
    kx = np.fft.rfftfreq(nx, dx)[None, :]
    ky = np.fft.fftfreq(ny_gen, dy / sub)[:, None]
    k = np.sqrt(kx ** 2 + (anisotropy * ky) ** 2)
    inband = (k >= 1.0 / hi) & (k <= 1.0 / lo)
    if not inband.any():
        raise ProfileError(f"band {band!r} m holds no wavelength of this grid; widen it.")
    gain = np.zeros_like(k)
    gain[inband] = k[inband] ** (0.5 * (spectral_slope - 1.0))
    u = np.fft.irfft2(np.fft.rfft2(white) * gain, s=(ny_gen, nx))[::sub]
    u = (u - u.mean()) / u.std()
    if skewness:
        u = skew_shape(u.ravel(), float(skewness)).reshape(u.shape)
    u = u - u.mean()
    label = name if name is not None else f"synthetic_areal(seed={seed})"
    z = _scale_to_mpd(u, dx, mpd, label)
    source = (f"synthetic areal: {nx * dx:.6g} x {ny * dy:.6g} m, dx {dx:.6g} m, dy {dy:.6g} m, "
              f"mean row mpd {mpd:.6g} m, skewness {skewness:g}, profile spectral slope "
              f"{spectral_slope:g}, band {lo:.4g}-{hi:.4g} m, anisotropy {anisotropy:g}, seed {seed}")
    return ArealProfile(z=z, dx=dx, dy=dy, name=label, source=source)


def tined_surface(length, breadth, dx, dy, *, direction, depth=3e-3, groove_width=3e-3,
                  spacing=19e-3, jitter=0.0, roughness=0.0, seed=0, name=None) -> ArealProfile:
    """Tined concrete: rectangular grooves in a flat surface, with a fine random texture.

    Parameters
    ----------
    length, breadth, dx, dy : float
        Extent and spacing along and across travel [m].
    direction : {"longitudinal", "transverse"}
        Grooves along the travel direction (z varies across it only) or across it (z
        varies along it only, every row the same line).
    depth, groove_width : float
        Groove depth and width [m].
    spacing : float
        Mean distance between groove centres [m].
    jitter : float
        Random spread of each spacing, uniform within +- jitter spacing [1] (randomly
        spaced tining, as laid to spread the tyre noise spectrum).
    roughness : float
        Rq of an added fine isotropic texture [m] (0: none), wavelengths 1-5 mm.
    seed : int
    name : str, optional
    """
    nx, ny = _grid(length, dx, "length"), _grid(breadth, dy, "breadth")
    if direction not in ("longitudinal", "transverse"):
        raise ProfileError(f"direction = {direction!r} must be 'longitudinal' or 'transverse'.")
    if not 0 < groove_width < spacing:
        raise ProfileError(f"groove_width = {groove_width!r} m must be positive and below the "
                           f"spacing {spacing!r} m.")
    if not 0 <= jitter < 1 - groove_width / spacing:
        raise ProfileError(f"jitter = {jitter!r} must be in [0, 1 - groove_width / spacing): "
                           "grooves would overlap.")
    rng = np.random.default_rng(seed)
    extent = (ny * dy) if direction == "longitudinal" else (nx * dx)
    centres = []
    pos = rng.uniform(0.0, spacing)
    while pos < extent + spacing:
        centres.append(pos)
        pos += spacing * (1.0 + rng.uniform(-jitter, jitter))
    axis = (np.arange(ny) * dy) if direction == "longitudinal" else (np.arange(nx) * dx)
    groove = np.zeros(axis.size, bool)
    for c in centres:
        groove |= np.abs(axis - c) < 0.5 * groove_width
    line = np.where(groove, -depth, 0.0)
    z = (np.broadcast_to(line[:, None], (ny, nx)) if direction == "longitudinal"
         else np.broadcast_to(line[None, :], (ny, nx))).copy()
    if roughness > 0:
        fine = rng.standard_normal((ny, nx))
        kx = np.fft.rfftfreq(nx, dx)[None, :]
        ky = np.fft.fftfreq(ny, dy)[:, None]
        k = np.sqrt(kx ** 2 + ky ** 2)
        band = (k >= 1 / 5e-3) & (k <= 1 / 1e-3)
        fine = np.fft.irfft2(np.fft.rfft2(fine) * band, s=(ny, nx))
        if fine.std() > 0:
            z += roughness * (fine - fine.mean()) / fine.std()
    z -= z.mean()
    label = name if name is not None else f"{direction}_tined(seed={seed})"
    source = (f"tined concrete, {direction} grooves {depth:.4g} m deep, {groove_width:.4g} m "
              f"wide, spacing {spacing:.4g} m +- {jitter:g}, roughness Rq {roughness:.3g} m, "
              f"seed {seed}")
    return ArealProfile(z=z, dx=dx, dy=dy, name=label, source=source)


def chip_seal_surface(length, breadth, dx, dy, *, chip_size=10e-3, cover=0.7,
                      exposure=0.4, mpd=None, seed=0, name=None) -> ArealProfile:
    """Chip seal: random ellipsoidal chips standing out of a flat binder.

    Chips of mean diameter ``chip_size`` (each axis within +-30 %, random orientation)
    cover the binder with a mean area fraction ``cover``; each stands out by ``exposure``
    times its diameter (within 60-100 %), its top an ellipsoidal cap; where chips overlap
    the higher one shows.

    Parameters
    ----------
    length, breadth, dx, dy : float
        Extent and spacing along and across travel [m].
    chip_size : float
        Mean chip diameter [m].
    cover : float
        Mean area fraction of the chips (counted with overlaps) [1].
    exposure : float
        Height above the binder over chip diameter [1].
    mpd : float, optional
        Scale the heights to this mean row MPD [m].
    seed : int
    name : str, optional
    """
    nx, ny = _grid(length, dx, "length"), _grid(breadth, dy, "breadth")
    if not (0 < cover <= 2 and chip_size > 0 and exposure > 0):
        raise ProfileError("chip_size and exposure must be positive and cover in (0, 2].")
    rng = np.random.default_rng(seed)
    L, B = nx * dx, ny * dy
    r_mean = 0.5 * chip_size
    n_chips = rng.poisson(cover * (L + chip_size) * (B + chip_size) / (math.pi * r_mean ** 2))
    z = np.zeros((ny, nx))
    x = np.arange(nx) * dx
    y = np.arange(ny) * dy
    for _ in range(n_chips):
        cx = rng.uniform(-r_mean, L + r_mean)
        cy = rng.uniform(-r_mean, B + r_mean)
        a, b = r_mean * rng.uniform(0.7, 1.3, size=2)
        angle = rng.uniform(0.0, math.pi)
        top = exposure * (a + b) * rng.uniform(0.6, 1.0)
        reach = max(a, b)
        ix = slice(max(0, int((cx - reach) / dx)), min(nx, int((cx + reach) / dx) + 2))
        iy = slice(max(0, int((cy - reach) / dy)), min(ny, int((cy + reach) / dy) + 2))
        if ix.start >= ix.stop or iy.start >= iy.stop:
            continue
        X, Y = np.meshgrid(x[ix] - cx, y[iy] - cy)
        u = (X * math.cos(angle) + Y * math.sin(angle)) / a
        v = (-X * math.sin(angle) + Y * math.cos(angle)) / b
        cap = top * np.sqrt(np.maximum(0.0, 1.0 - u * u - v * v))
        np.maximum(z[iy, ix], cap, out=z[iy, ix])
    z -= z.mean()
    label = name if name is not None else f"chip_seal(seed={seed})"
    if mpd is not None:
        z = _scale_to_mpd(z, dx, mpd, label)
    source = (f"chip seal: {n_chips} chips of {chip_size:.4g} m, cover {cover:g}, exposure "
              f"{exposure:g}" + (f", scaled to mean row mpd {mpd:.6g} m" if mpd else "")
              + f", seed {seed}")
    return ArealProfile(z=z, dx=dx, dy=dy, name=label, source=source)


def surrogate_areal(name, length=0.2, breadth=0.06, dx=5e-5, dy=1e-3, seed=1,
                    anisotropy=1.0) -> ArealProfile:
    """A 2-D synthetic stand-in for one of the paper's seven surfaces (not a measurement).

    The 1-D surrogate's recipe (:data:`rrm_fast.profiles.SURROGATES`: MPD, skewness, band,
    spectral slope) made isotropic in the plane (:func:`synthetic_areal`), so each row
    has the paper's MPD on average and the 1-D surrogate's skewness and spectrum.

    Parameters
    ----------
    name : str
        One of ``Tile, E1, E2, A, M2, F, M1``.
    length, breadth : float
        Extent along and across travel [m] (0.2 m: two ISO segments; 0.06 m: the WS cone).
    dx, dy : float
        Spacing along and across travel [m]; for the areal model's rows directly, use
        dy = width / n_rows and breadth = width (rows are exact samples of the field).
    seed : int
    anisotropy : float
        As in :func:`synthetic_areal` (1: isotropic).
    """
    try:
        spec = SURROGATES[name]
    except KeyError:
        raise ProfileError(f"no surrogate {name!r}; choose one of {', '.join(SURROGATES)}.") from None
    s = synthetic_areal(length, breadth, dx, dy, mpd=spec.mpd, skewness=spec.skewness,
                        spectral_slope=spec.spectral_slope, band=spec.band,
                        anisotropy=anisotropy, seed=seed, name=spec.name)
    source = (f"SURROGATE (synthetic, not a measurement) for Kane et al. 2021 surface {spec.name} "
              f"({spec.description}) in 2-D: {spec.rationale}; {s.source}")
    return ArealProfile(z=s.z, dx=s.dx, dy=s.dy, name=spec.name, source=source, sha256=s.sha256)
