"""Readers for measured road profiles, and :func:`load_profile`, which reads and cleans.

Formats
-------
``text``
    Two columns x, z (comma, semicolon, tab or blank separated, sniffed from the first
    data line); an optional header line; ``#`` comments; ``nan`` or an empty field marks a
    dropout. ``units`` applies to both columns.
``captif``
    The CAPTIF stationary laser profilometer ``.dat`` file: header lines, the line
    ``*****DATA*****``, a column header, then rows "point, distance (mm), depth (mm)". The
    depth is the height, positive up, as the instrument's own software reads it.
``npy``
    A 1-D array of heights (``dx`` needed) or an (n, 2) array of x, z, in ``units``.
``netcdf``
    A profile written by :meth:`Profile.to_netcdf` (variable ``z`` [m], attribute ``dx``).
``surfacetopography``
    Anything the optional ``SurfaceTopography`` library reads (x3p, sdf, sur, opd, di, ...;
    ``pip install rrm_fast[formats]``). An areal map gives its middle row along x.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

import numpy as np

from rrm_fast.errors import ProfileError
from rrm_fast.profiles.clean import CleaningOptions, clean
from rrm_fast.profiles.profile import CleaningStep, Profile

__all__ = ["load_profile", "read_raw", "captif_paths", "UNITS", "CAPTIF_PLATE_THRESHOLD"]

#: Length units accepted by ``units`` and their size [m].
UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "nm": 1e-9, "cm": 1e-2}

#: Heights above this are the CAPTIF instrument's reference plates [m] (its makers' 30 mm).
CAPTIF_PLATE_THRESHOLD = 30e-3

_CAPTIF_MARKER = "*****DATA*****"
_TEXT_SUFFIXES = {".txt", ".csv", ".tsv", ".xyz", ".asc", ".prn", ".dat"}
_NETCDF_SUFFIXES = {".nc", ".nc4", ".netcdf", ".cdf"}
_FORMATS = ("text", "captif", "npy", "netcdf", "surfacetopography")
# The reader's own keyword arguments of load_profile (the sweep's profile entries take them
# beside the cleaning options).
READER_OPTIONS = ("fmt", "units")


def captif_paths() -> dict:
    """Paths of the three bundled CAPTIF chipseal profiles (real measurements).

    Returns
    -------
    dict
        ``{"station_0": Path, "station_1": Path, "station_10": Path}``.
    """
    root = resources.files("rrm_fast").joinpath("data", "captif")
    return {s: Path(str(root.joinpath(f"{s}.dat"))) for s in ("station_0", "station_1", "station_10")}


def detect_format(path) -> str:
    """Guess the format of ``path`` from its suffix (and, for ``.dat``, its contents).

    Returns
    -------
    str
        One of ``text``, ``captif``, ``npy``, ``netcdf``, ``surfacetopography``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        return "npy"
    if suffix in _NETCDF_SUFFIXES:
        return "netcdf"
    if suffix == ".dat":
        with open(path, "r", encoding="utf-8", errors="replace") as fh:
            head = [fh.readline() for _ in range(40)]
        if any(line.strip() == _CAPTIF_MARKER for line in head):
            return "captif"
        return "text"
    if suffix in _TEXT_SUFFIXES:
        return "text"
    return "surfacetopography"


def read_raw(path, *, fmt=None, units="mm", dx=None):
    """Read positions and heights as they are in the file, converted to metres.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    fmt : str, optional
        Format (see the module docstring); guessed from the suffix when None.
    units : str
        Length unit of the file's columns (``m``, ``mm``, ``um``, ``nm``, ``cm``).
    dx : float, optional
        Sample spacing [m] of a 1-D ``.npy`` array of heights.

    Returns
    -------
    x : numpy.ndarray
        Positions [m], as read (maybe unsorted, uneven).
    z : numpy.ndarray
        Heights [m]; NaN marks a dropout.
    fmt : str
        The format used.
    """
    path = Path(path)
    label = str(path)
    if not path.exists():
        raise ProfileError(f"{label}: no such file; check the path.")
    if path.is_dir():
        raise ProfileError(f"{label}: is a directory, not a profile file.")
    fmt = detect_format(path) if fmt is None else str(fmt).lower()
    if fmt == "csv":
        fmt = "text"
    if fmt not in _FORMATS:
        raise ProfileError(f"{label}: unknown format {fmt!r}; use one of {', '.join(_FORMATS)}.")
    scale = _unit_scale(units, label)
    if fmt == "text":
        x, z = _read_text(path)
        x, z = x * scale, z * scale
    elif fmt == "captif":
        x, z = _read_captif(path)
        x, z = x * 1e-3, z * 1e-3
    elif fmt == "npy":
        x, z = _read_npy(path, dx)
        if x is None:
            x = np.arange(z.size) * float(dx)
            z = z * scale
        else:
            x, z = x * scale, z * scale
    elif fmt == "surfacetopography":
        x, z = _read_surfacetopography(path)
    else:
        raise ProfileError(f"{label}: NetCDF profiles are read by load_profile, not read_raw.")
    return x, z, fmt


def load_profile(
    path,
    options: CleaningOptions | None = None,
    *,
    fmt=None,
    units="mm",
    name=None,
    **overrides,
) -> Profile:
    """Read a measured profile and clean it into a uniform, detrended :class:`Profile`.

    The chain, each step reported in ``Profile.report`` with the points it touched:
    sort by distance, cut reference plates (and/or keep ``x_range``), interpolate dropouts
    (linear inside, nearest at the ends), remove spikes (ISO 13473-1 Annex E, threshold
    ``spike_alpha``), resample linearly to a uniform ``dx`` and subtract the least-squares
    line (MODEL.md, "Inputs"). Every step can be switched off (:class:`CleaningOptions`).
    A NetCDF file written by :meth:`Profile.to_netcdf` holds a profile that is already
    clean: it is returned as stored (same checksum) and the cleaning options are not
    applied again.

    Parameters
    ----------
    path : str or os.PathLike
        The file (see :mod:`rrm_fast.profiles.io` for the formats).
    options : CleaningOptions, optional
        The cleaning; default ``CleaningOptions()``. Its ``dx`` [m] is also the spacing
        of a 1-D ``.npy`` array of heights, where it is required. Plate cutting left
        automatic (``cut_plates=None``) is on for CAPTIF files, threshold 30 mm.
    fmt : str, optional
        ``text`` (or ``csv``), ``captif``, ``npy``, ``netcdf`` or ``surfacetopography``;
        guessed from the suffix when None.
    units : str
        Length unit of the file's columns, both x and z (default ``mm``). CAPTIF files are
        always mm; NetCDF files carry metres.
    name : str, optional
        Profile name; default the file stem.
    **overrides
        Cleaning options that replace those of ``options``, e.g. ``spike_alpha=6.0``,
        ``dx=5e-5`` [m], ``cut_plates=False`` (the fields of :class:`CleaningOptions`).

    Returns
    -------
    Profile
        Heights [m] on a uniform grid from x = 0, with the cleaning report and checksum.

    Raises
    ------
    rrm_fast.errors.ProfileError
        Unreadable or malformed file (file, line and problem named), a cleaning the
        profile cannot survive, or an unknown or bad cleaning option.
    """
    opts = (CleaningOptions() if options is None else options).replace(overrides)
    path = Path(path)
    label = str(path)
    fmt_used = detect_format(path) if (fmt is None and path.is_file()) else fmt
    if fmt_used is not None and str(fmt_used).lower() == "netcdf":
        return _read_netcdf(path, name)
    x, z, fmt_used = read_raw(path, fmt=fmt, units=units, dx=opts.dx)
    if x.size == 0:
        raise ProfileError(f"{label}: no data rows; the file holds no profile.")
    if x.size < 2:
        raise ProfileError(f"{label}: only {x.size} data row; a profile needs at least 2.")
    if fmt_used == "captif" and opts.cut_plates is not False and opts.plate_threshold is None:
        # The CAPTIF instrument scans a reference plate at each end: cut them unless told not to.
        opts = opts.replace(cut_plates=True, plate_threshold=CAPTIF_PLATE_THRESHOLD)
    z_clean, dx_out, dropouts, report = clean(x, z, opts, label=label)
    return Profile(
        z=z_clean,
        dx=dx_out,
        name=name if name is not None else path.stem,
        source=f"{os.path.abspath(path)} ({fmt_used})",
        report=report,
        dropouts=dropouts,
    )


# --- readers -------------------------------------------------------------------------


def _unit_scale(units, label):
    try:
        return UNITS[str(units)]
    except KeyError:
        raise ProfileError(
            f"{label}: unknown units {units!r}; use one of {', '.join(UNITS)}."
        ) from None


def _read_lines(path):
    label = str(path)
    try:
        with open(path, "r", encoding="utf-8-sig", errors="strict", newline=None) as fh:
            return fh.read().splitlines()
    except UnicodeDecodeError as exc:
        raise ProfileError(
            f"{label}: not a text file (byte {exc.start} is not UTF-8); give fmt= for a "
            "binary format."
        ) from None


def _sniff_delimiter(line):
    for d in (",", ";", "\t"):
        if d in line:
            return d
    return None  # runs of blanks


def _parse_value(token, label, lineno, column, *, allow_nan):
    t = token.strip()
    if t == "" or t.lower() in ("nan", "na", "-nan"):
        if allow_nan:
            return np.nan
        raise ProfileError(
            f"{label}, line {lineno}: column {column} is empty or NaN; every row needs a "
            "distance (only heights may be missing)."
        )
    try:
        v = float(t)
    except ValueError:
        raise ProfileError(
            f"{label}, line {lineno}: column {column} holds {t!r}, not a number; fix or "
            "remove that row (only one header line is allowed)."
        ) from None
    if not np.isfinite(v):
        if allow_nan:
            return np.nan
        raise ProfileError(f"{label}, line {lineno}: column {column} is {t!r}; distances must be finite.")
    return v


def _parse_rows(lines, first, label, ncols, names, delimiter, *, header_allowed):
    """Parse data rows; columns ``names`` ... ; returns an (n, ncols) float array."""
    rows = []
    header_seen = not header_allowed
    for i in range(first, len(lines)):
        raw = lines[i]
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        tokens = s.split(delimiter) if delimiter is not None else s.split()
        if delimiter is not None and len(tokens) > ncols and all(t.strip() == "" for t in tokens[ncols:]):
            tokens = tokens[:ncols]  # trailing separators
        lineno = i + 1
        if not header_seen:
            header_seen = True
            if not _looks_numeric(tokens[0]):
                continue  # the header line
        if len(tokens) != ncols:
            raise ProfileError(
                f"{label}, line {lineno}: expected {ncols} columns ({', '.join(names)}), "
                f"found {len(tokens)}; give exactly one {' and one '.join(names)} per row."
            )
        rows.append(
            [
                _parse_value(tok, label, lineno, names[j], allow_nan=(j == ncols - 1))
                for j, tok in enumerate(tokens)
            ]
        )
    if not rows:
        raise ProfileError(f"{label}: no data rows; the file holds no profile.")
    return np.array(rows, dtype=np.float64)


def _looks_numeric(token):
    t = token.strip()
    if t.lower() in ("nan", ""):
        return True
    try:
        float(t)
        return True
    except ValueError:
        return False


def _read_text(path):
    label = str(path)
    lines = _read_lines(path)
    first_data = None
    for i, raw in enumerate(lines):
        s = raw.strip()
        if s and not s.startswith("#"):
            first_data = i
            break
    if first_data is None:
        raise ProfileError(f"{label}: the file is empty (no data rows); give x, z rows.")
    # Sniff the delimiter from the first row that is not a header.
    sample = lines[first_data]
    for raw in lines[first_data:first_data + 3]:
        s = raw.strip()
        if s and not s.startswith("#"):
            d = _sniff_delimiter(s)
            toks = s.split(d) if d else s.split()
            if _looks_numeric(toks[0]):
                sample = s
                break
    delimiter = _sniff_delimiter(sample)
    data = _parse_rows(lines, first_data, label, 2, ("x", "z"), delimiter, header_allowed=True)
    return data[:, 0], data[:, 1]


def _read_captif(path):
    label = str(path)
    lines = _read_lines(path)
    marker = next((i for i, line in enumerate(lines) if line.strip() == _CAPTIF_MARKER), None)
    if marker is None:
        raise ProfileError(
            f"{label}: no '{_CAPTIF_MARKER}' line, so not a CAPTIF .dat file; pass fmt='text' "
            "for a two-column file."
        )
    if marker + 1 >= len(lines) or "distance" not in lines[marker + 1].lower():
        raise ProfileError(
            f"{label}, line {marker + 2}: expected the column header 'Data Point No: "
            "Distance (mm) Depth (mm)' after the data marker."
        )
    data = _parse_rows(
        lines, marker + 2, label, 3, ("point", "distance", "depth"), "\t", header_allowed=False
    )
    return data[:, 1], data[:, 2]


def _read_npy(path, dx):
    label = str(path)
    try:
        a = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises ValueError/OSError/EOFError for bad files
        raise ProfileError(f"{label}: not a readable .npy array ({exc}); save it with numpy.save.") from None
    if not isinstance(a, np.ndarray) or a.dtype.kind not in "fiu":
        raise ProfileError(f"{label}: .npy holds {getattr(a, 'dtype', type(a))}, not numbers; save a float array.")
    a = a.astype(np.float64)
    if a.ndim == 1:
        if a.size == 0:
            raise ProfileError(f"{label}: empty array; the file holds no profile.")
        if dx is None:
            raise ProfileError(
                f"{label}: a 1-D array of heights needs its spacing: pass dx= [m] (or save an "
                "(n, 2) array of x, z)."
            )
        if not (np.isfinite(dx) and dx > 0):
            raise ProfileError(f"{label}: dx = {dx!r} must be a positive spacing [m].")
        return None, a
    if a.ndim == 2 and a.shape[1] == 2:
        if a.shape[0] == 0:
            raise ProfileError(f"{label}: empty array; the file holds no profile.")
        bad = np.flatnonzero(~np.isfinite(a[:, 0]))
        if bad.size:
            raise ProfileError(f"{label}, row {bad[0]}: distance x is not finite; every row needs a distance.")
        return a[:, 0], a[:, 1]
    raise ProfileError(
        f"{label}: array of shape {a.shape}; give a 1-D array of heights (with dx) or an "
        "(n, 2) array of x, z."
    )


def _read_netcdf(path, name):
    label = str(path)
    if not path.exists():
        raise ProfileError(f"{label}: no such file; check the path.")
    try:
        import xarray as xr
    except ImportError:  # pragma: no cover - xarray is a dependency
        raise ProfileError(f"{label}: reading NetCDF needs xarray and netCDF4 (pip install xarray netCDF4).") from None
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            if "z" not in ds.variables or "dx" not in ds.attrs:
                raise ProfileError(
                    f"{label}: not a profile written by Profile.to_netcdf (needs variable 'z' "
                    "and attribute 'dx')."
                )
            z = np.asarray(ds["z"].values, dtype=np.float64)
            dx = float(ds.attrs["dx"])
            drop = ds["dropout"].values.astype(bool) if "dropout" in ds.variables else None
            stored_name = str(ds.attrs.get("name", path.stem))
            source = str(ds.attrs.get("source", ""))
    except ProfileError:
        raise
    except Exception as exc:
        raise ProfileError(f"{label}: cannot read as NetCDF ({exc}).") from None
    return Profile(
        z=z,
        dx=dx,
        name=name if name is not None else stored_name,
        source=source or f"{os.path.abspath(path)} (netcdf)",
        report=(CleaningStep("netcdf", 0, "stored clean profile read as it is; cleaning not repeated"),),
        dropouts=drop,
    )


def _read_surfacetopography(path):
    label = str(path)
    try:
        from SurfaceTopography import read_topography
    except ImportError:
        raise ProfileError(
            f"{label}: this format is read through the optional SurfaceTopography library, "
            "which is not installed: pip install 'rrm_fast[formats]' (or give a text, .npy, "
            "CAPTIF .dat or NetCDF file)."
        ) from None
    try:
        topo = read_topography(str(path))
    except Exception as exc:
        raise ProfileError(f"{label}: SurfaceTopography cannot read it ({type(exc).__name__}: {exc}).") from None
    unit = getattr(topo, "unit", None)
    if unit is None or str(unit) not in UNITS:
        raise ProfileError(f"{label}: the file does not state a known length unit (got {unit!r}).")
    scale = UNITS[str(unit)]
    if topo.dim == 1:
        x, z = topo.positions_and_heights()
        x, z = np.asarray(x, float), np.ma.filled(np.ma.asarray(z, dtype=float), np.nan)
    else:
        heights = np.ma.filled(np.ma.asarray(topo.heights(), dtype=float), np.nan)
        nx, ny = heights.shape
        sx = topo.physical_sizes[0]
        z = heights[:, ny // 2]  # the middle line along x
        x = np.arange(nx) * (sx / nx)
    return x * scale, z * scale
