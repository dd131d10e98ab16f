"""Readers for measured road profiles, and :func:`load_profile`, which reads and cleans.

Formats
-------
``text``
    Two columns x, z (comma, semicolon, tab or blank separated, sniffed from the first
    data line); an optional header line; ``#`` comments; ``nan`` or an empty field marks a
    dropout. UTF-8 (with or without a byte-order mark), else Latin-1.
``captif``
    The CAPTIF stationary laser profilometer ``.dat`` file: header lines, the line
    ``*****DATA*****``, a column header, then rows "point, distance (mm), depth (mm)". The
    depth is the height, positive up, as the instrument's own software reads it.
``npy``
    A 1-D array of heights (``dx`` needed) or an (n, 2) array of x, z.
``netcdf``
    A profile written by :meth:`Profile.to_netcdf` (variable ``z`` [m], attribute ``dx``).
``surfacetopography``
    Anything the optional ``SurfaceTopography`` library reads (x3p, sdf, sur, opd, di, ...;
    ``python -m pip install -e ".[formats]"``). An areal map gives its middle row along x.

Units
-----
Each column has its own length unit: ``x_units`` for the distances, ``z_units`` for the
heights; ``units`` sets both (``x_units``/``z_units`` win over it). A header line that
names a unit is read: a suffix (``Distance_m``, ``height_um``, ``x mm``) or a bracket
(``Distance (m)``, ``Profile [mm]``, ``z [µm]``); ``m``, ``cm``, ``mm``, ``um``/``µm``,
``nm``, ``km`` and their spelled-out names. A unit given explicitly that contradicts the
header is an error, and so is a header unit that is not a length (``Time (s)``, ``x [in]``)
unless the unit is given explicitly. Without either, a column is in :data:`DEFAULT_UNITS`
(mm). CAPTIF files are in mm (their column header says so), NetCDF files in metres, and
SurfaceTopography files say their unit.

Limits
------
A file larger than :data:`MAX_FILE_BYTES` (1 GiB) is refused before anything is read
(``max_bytes=`` raises the limit, None removes it): a road profile is rarely a tenth of
that, and a file that big is more often a mistake (a sparse or preallocated file, the
wrong file). Text is streamed, never read whole; a file with NUL bytes is not text.
"""

from __future__ import annotations

import codecs
import os
import re
import warnings
from array import array
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from rrm_fast.errors import ProfileError
from rrm_fast.profiles import naming
from rrm_fast.profiles.clean import CleaningOptions, clean
from rrm_fast.profiles.profile import CleaningStep, Profile, real_heights

__all__ = [
    "load_profile",
    "read_raw",
    "captif_paths",
    "detect_format",
    "UNITS",
    "DEFAULT_UNITS",
    "MAX_FILE_BYTES",
    "READER_OPTIONS",
    "CAPTIF_PLATE_THRESHOLD",
    "KNOWN_FORMATS",
    "measured_spacing",
]

#: Length units accepted by ``units``, ``x_units`` and ``z_units``, and their size [m].
UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "nm": 1e-9, "cm": 1e-2,
         "km": 1e3}

#: The unit of a column that neither the call nor the file's header gives.
DEFAULT_UNITS = "mm"

#: Largest file the readers open [bytes] unless told otherwise (``max_bytes=``): 1 GiB.
MAX_FILE_BYTES = 1 << 30

#: Heights above this are the CAPTIF instrument's reference plates [m] (its makers' 30 mm).
CAPTIF_PLATE_THRESHOLD = 30e-3

# The reader's own keyword arguments of load_profile (the sweep's profile entries take them
# beside the cleaning options).
READER_OPTIONS = ("fmt", "units", "x_units", "z_units", "max_bytes")

_CAPTIF_MARKER = "*****DATA*****"
_TEXT_SUFFIXES = {".txt", ".csv", ".tsv", ".xyz", ".asc", ".prn", ".dat"}
_NETCDF_SUFFIXES = {".nc", ".nc4", ".netcdf", ".cdf"}
_FORMATS = ("text", "captif", "npy", "netcdf", "surfacetopography")
_ENCODINGS = ("utf-8-sig", "latin-1")  # Latin-1 decodes any byte: the last resort for text
_HEAD_BYTES = 1 << 16  # what is looked at to tell text from binary
_MAX_LINE = 1 << 16  # characters; no profile row is anywhere near
# Header spellings of the length units (lower case), and units that are not lengths.
_UNIT_NAMES = {
    "m": "m", "meter": "m", "meters": "m", "metre": "m", "metres": "m",
    "mm": "mm", "millimeter": "mm", "millimeters": "mm", "millimetre": "mm", "millimetres": "mm",
    "cm": "cm", "km": "km", "nm": "nm",
    "um": "um", "µm": "um", "μm": "um", "micron": "um", "microns": "um",
    "micrometer": "um", "micrometers": "um", "micrometre": "um", "micrometres": "um",
}
_NOT_LENGTHS = {"in", "inch", "inches", "ft", "feet", "mil", "mils", "s", "sec", "ms", "px", "deg"}
_BRACKETED = re.compile(r"[\[(<{]\s*([^\[\]()<>{}]{1,16}?)\s*[\])>}]$")
_SUFFIXED = re.compile(r"[_\-\s./:]([A-Za-zµμ]{1,12})$")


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
    """Guess the format of ``path`` from its suffix (and, for ``.dat``, its first 64 KiB).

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
        with open(path, "rb") as fh:
            head = fh.read(_HEAD_BYTES).decode("latin-1").splitlines()[:40]
        if any(line.strip() == _CAPTIF_MARKER for line in head):
            return "captif"
        return "text"
    if suffix in _TEXT_SUFFIXES:
        return "text"
    return "surfacetopography"


def read_raw(path, *, fmt=None, units=None, x_units=None, z_units=None, dx=None,
             max_bytes=MAX_FILE_BYTES):
    """Read positions and heights as they are in the file, converted to metres.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    fmt : str, optional
        Format (see the module docstring); guessed from the suffix when None.
    units : str, optional
        Length unit of both columns (``m``, ``cm``, ``mm``, ``um``, ``nm``, ``km``).
    x_units, z_units : str, optional
        Length unit of the distances / the heights; they win over ``units``. Default:
        what the header says, else :data:`DEFAULT_UNITS` (mm).
    dx : float, optional
        Sample spacing [m] of a 1-D ``.npy`` array of heights.
    max_bytes : int or None
        Refuse files larger than this [bytes] (default :data:`MAX_FILE_BYTES`); None: no
        limit.

    Returns
    -------
    x : numpy.ndarray
        Positions [m], as read (maybe unsorted, uneven).
    z : numpy.ndarray
        Heights [m]; NaN marks a dropout.
    fmt : str
        The format used.

    Raises
    ------
    rrm_fast.errors.ProfileError
        A missing, oversized, binary or malformed file, unknown or contradicting units.
    """
    raw = _read(path, fmt=fmt, units=units, x_units=x_units, z_units=z_units, dx=dx,
                max_bytes=max_bytes)
    return raw.x, raw.z, raw.fmt


def load_profile(
    path,
    options: CleaningOptions | None = None,
    *,
    fmt=None,
    units=None,
    x_units=None,
    z_units=None,
    max_bytes=MAX_FILE_BYTES,
    name=None,
    **overrides,
) -> Profile:
    """Read a measured profile and clean it into a uniform, detrended :class:`Profile`.

    The chain, each step reported in ``Profile.report`` with the points it touched
    (summed up in ``Profile.cleaning_counts``): sort by distance, cut reference plates
    (and/or keep ``x_range``), interpolate dropouts (linear inside, nearest at the ends),
    remove spikes (ISO 13473-1 Annex E, threshold ``spike_alpha``), resample linearly to a
    uniform ``dx`` and subtract the least-squares line (MODEL.md, "Inputs"). Every step can
    be switched off (:class:`CleaningOptions`). A step that touches more than 10 % of the
    samples warns (:class:`~rrm_fast.errors.CleaningWarning`,
    :data:`~rrm_fast.profiles.clean.LOUD_FRACTION`). A NetCDF file written by
    :meth:`Profile.to_netcdf` holds a profile that is already clean: it is returned as
    stored (same checksum) and the cleaning options are not applied again.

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
    units : str, optional
        Length unit of both columns, x and z: ``m``, ``cm``, ``mm``, ``um``, ``nm`` or
        ``km``.
    x_units, z_units : str, optional
        Length unit of the distances / the heights; they win over ``units``. Default: the
        unit the header line names (``Distance_m``, ``Profile [mm]``, ...), else mm. An
        explicit unit that contradicts the header is an error.
    max_bytes : int or None
        Refuse a file larger than this [bytes] before reading it (default
        :data:`MAX_FILE_BYTES`, 1 GiB); None: no limit.
    name : str, optional
        Profile name; default the file stem.
    **overrides
        Cleaning options that replace those of ``options``, e.g. ``spike_alpha=6.0``,
        ``dx=5e-5`` [m], ``cut_plates=False`` (the fields of :class:`CleaningOptions`).

    Returns
    -------
    Profile
        Heights [m] on a uniform grid from x = 0, with the cleaning report and checksum;
        ``source`` names the file, its format and the unit of each column.

    Raises
    ------
    rrm_fast.errors.ProfileError
        Unreadable, oversized or malformed file (file, line and problem named), units
        that contradict the header, a cleaning the profile cannot survive, or an unknown
        or bad cleaning option.

    Warns
    -----
    rrm_fast.errors.CleaningWarning
        A cleaning step touched more than 10 % of the samples.
    """
    opts = (CleaningOptions() if options is None else options).replace(overrides)
    path = Path(path)
    label = str(path)
    _check_file(path, label, max_bytes)
    fmt_used = detect_format(path) if fmt is None else _format(fmt, label)
    if fmt_used == "netcdf":
        _resolve_units(label, _Header(("m", "m"), where="the NetCDF file (metres)"),
                       units=units, x_units=x_units, z_units=z_units)
        return _read_netcdf(path, name)
    raw = _read(path, fmt=fmt, units=units, x_units=x_units, z_units=z_units, dx=opts.dx,
                max_bytes=max_bytes)
    x, z = raw.x, raw.z
    if x.size == 0:
        raise ProfileError(f"{label}: no data rows; the file holds no profile.")
    if x.size < 2:
        raise ProfileError(f"{label}: only {x.size} data row; a profile needs at least 2.")
    if raw.fmt == "captif" and opts.cut_plates is not False and opts.plate_threshold is None:
        # The CAPTIF instrument scans a reference plate at each end: cut them unless told not to.
        opts = opts.replace(cut_plates=True, plate_threshold=CAPTIF_PLATE_THRESHOLD)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        z_clean, dx_out, dropouts, report = clean(x, z, opts, label=label)
    for w in caught:  # again, pointing at the caller's line
        warnings.warn(w.message, stacklevel=2)
    return Profile(
        z=z_clean,
        dx=dx_out,
        name=name if name is not None else path.stem,
        source=f"{os.path.abspath(path)} ({raw.fmt}{'; ' + raw.units if raw.units else ''})",
        report=report,
        dropouts=dropouts,
        measured_dx=_positive_or_none(measured_spacing(x)),
    )


def _positive_or_none(v):
    return v if np.isfinite(v) and v > 0 else None


def measured_spacing(x) -> float:
    """The spacing of a measurement [m]: the median step between its distinct positions.

    Parameters
    ----------
    x : numpy.ndarray
        Positions as read [m] (unsorted and repeated positions allowed).

    Returns
    -------
    float
        [m]; NaN with fewer than two distinct positions.
    """
    steps = np.diff(np.unique(np.asarray(x, dtype=np.float64)))
    return float(np.median(steps)) if steps.size else float("nan")


# --- files, sizes, formats --------------------------------------------------------------


@dataclass(frozen=True)
class _Raw:
    x: np.ndarray
    z: np.ndarray
    fmt: str
    units: str = ""  # how each column's unit was decided, for Profile.source


@dataclass(frozen=True)
class _Header:
    """What a file says about the units of its x and z columns."""

    units: tuple = (None, None)  # canonical unit of x and of z, or None
    labels: tuple = (None, None)  # the header text of each column
    where: str = "the header"
    problems: tuple = ("", "")  # why the header's x / z unit cannot be used (not a length, ambiguous)


def _check_file(path, label, max_bytes):
    if not path.exists():
        raise ProfileError(f"{label}: no such file; check the path.")
    if path.is_dir():
        raise ProfileError(f"{label}: is a directory, not a profile file.")
    if max_bytes is not None and not (
        isinstance(max_bytes, (int, float)) and not isinstance(max_bytes, bool) and max_bytes > 0
    ):
        raise ProfileError(
            f"{naming.setting('max_bytes', max_bytes)} must be a positive number of bytes "
            f"(or None for no limit)."
        )
    st = path.stat()
    if max_bytes is not None and st.st_size > max_bytes:
        raise ProfileError(
            f"{label}: the file is {_size(st.st_size)}, more than the readers' limit of "
            f"{_size(max_bytes)}{_sparse_note(st)}. A road profile is rarely that large (1 km "
            "at 0.1 mm is about 250 MiB of text); if this file really is one profile, "
            f"{naming.use('max_bytes', int(st.st_size))} to read it, or split it."
        )


def _sparse_note(st) -> str:
    blocks = getattr(st, "st_blocks", None)
    if blocks is None or st.st_size == 0:
        return ""
    on_disk = 512 * blocks
    if on_disk < st.st_size / 8:
        return (f" (only {_size(on_disk)} of it is on disk: a sparse or preallocated file, "
                "most likely not a profile)")
    return ""


def _size(n) -> str:
    n = float(n)
    for unit, size in (("GiB", 2.0**30), ("MiB", 2.0**20), ("KiB", 2.0**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} bytes"


def _format(fmt, label) -> str:
    fmt = str(fmt).lower()
    if fmt == "csv":
        fmt = "text"
    if fmt not in _FORMATS:
        raise ProfileError(
            f"{label}: unknown format {fmt!r}; {naming.name('fmt')} is one of {', '.join(_FORMATS)}."
        )
    return fmt


def _read(path, *, fmt, units, x_units, z_units, dx, max_bytes) -> _Raw:
    path = Path(path)
    label = str(path)
    _check_file(path, label, max_bytes)
    guessed = fmt is None
    fmt = detect_format(path) if fmt is None else _format(fmt, label)
    for arg, value in (("units", units), ("x_units", x_units), ("z_units", z_units)):
        if value is not None:
            _canonical_unit(arg, value, label)
    if fmt == "text":
        x, z, header = _read_text(path, label)
    elif fmt == "captif":
        x, z, header = _read_captif(path, label)
    elif fmt == "npy":
        x, z = _read_npy(path, dx)
        header = _Header()
        if x is None:  # heights only, at spacing dx [m]
            (_, zs), (_, note) = _resolve_units(label, header, units=units, x_units=None,
                                                z_units=z_units)
            return _Raw(np.arange(z.size) * float(dx), z * zs, fmt, note)
    elif fmt == "surfacetopography":
        x, z, unit = _read_surfacetopography(path, guessed=guessed)
        header = _Header((unit, unit), where=f"the file (its unit is {unit})")
    else:
        raise ProfileError(f"{label}: NetCDF profiles are read by load_profile, not read_raw.")
    (xs, zs), notes = _resolve_units(label, header, units=units, x_units=x_units, z_units=z_units)
    return _Raw(x * xs, z * zs, fmt, ", ".join(notes))


# --- units ----------------------------------------------------------------------------


def _canonical_unit(arg, value, label) -> str:
    """The UNITS key of an explicit unit argument, or a ProfileError naming the argument."""
    key = str(value).strip()
    if key in UNITS:
        return "um" if UNITS[key] == 1e-6 else key
    raise ProfileError(
        f"{label}: unknown {naming.name(arg)} {value!r}; use one of "
        f"{', '.join(k for k in UNITS if k != 'μm')}."
    )


def _resolve_units(label, header, *, units, x_units, z_units):
    """Scales [m per file unit] of x and z, and a note per column on where its unit came from.

    An explicit unit (``x_units`` or ``z_units``, else ``units``) wins, but must agree with
    the header; a header unit comes next; then :data:`DEFAULT_UNITS`.
    """
    scales, notes = [], []
    for i, (column, specific) in enumerate((("x", x_units), ("z", z_units))):
        arg, given = (f"{column}_units", specific) if specific is not None else ("units", units)
        found = header.units[i]
        if given is not None:
            unit = _canonical_unit(arg, given, label)
            if found is not None and found != unit:
                named = f" ({header.labels[i]!r})" if header.labels[i] else ""
                raise ProfileError(
                    f"{label}: {naming.setting(arg, given)} contradicts {header.where}, which "
                    f"gives the {column} column{named} in {found}; drop "
                    f"{naming.name(arg)} to read the file's unit, or correct the header."
                )
            origin = "given"
        elif header.problems[i]:
            raise ProfileError(header.problems[i])
        elif found is not None:
            unit = found
            origin = f"header {header.labels[i]!r}" if header.labels[i] else header.where
        else:
            unit, origin = DEFAULT_UNITS, "by default"
        scales.append(UNITS[unit])
        notes.append(f"{column} in {unit} ({origin})")
    return tuple(scales), tuple(notes)


def _label_unit(text):
    """The length unit a column label names ('Distance_m' -> 'm'), None, or ('bad', unit)."""
    t = text.strip().strip("\"'").strip()
    m = _BRACKETED.search(t)
    if m:
        word = m.group(1).strip().lower()
        if word in _UNIT_NAMES:
            return _UNIT_NAMES[word]
        if word in _NOT_LENGTHS:
            return ("bad", m.group(1).strip())
        return None
    m = _SUFFIXED.search(t)
    if m and m.group(1).lower() in _UNIT_NAMES:
        return _UNIT_NAMES[m.group(1).lower()]
    return None


def _header_units(line, delimiter, ncols, columns, label, lineno, where="the header"):
    """The units a header line names for its columns ``columns`` (indices of x and z)."""
    if delimiter is None:
        tokens = []
        for tok in line.split():
            if tokens and tok[:1] in "([<{":
                tokens[-1] += " " + tok  # "Distance (m)" split at the blank
            else:
                tokens.append(tok)
    else:
        tokens = [t.strip() for t in line.split(delimiter)]
        while len(tokens) > ncols and tokens[-1] == "":
            tokens.pop()
    where = f"{where} (line {lineno})"
    found = [_label_unit(t) for t in tokens]
    if len(tokens) != ncols:
        named = [(t, u) for t, u in zip(tokens, found) if u is not None]
        if not named:
            return _Header(where=where)
        if len(named) != ncols:
            problem = (
                f"{label}, line {lineno}: the header {line.strip()!r} names {len(named)} unit(s) "
                f"for {ncols} columns, so which column is in which unit is not clear; give "
                f"{naming.arg('x_units')} and {naming.arg('z_units')}, or one label per column."
            )
            return _Header(where=where, problems=(problem, problem))
        tokens, found = [t for t, _ in named], [u for _, u in named]
    units, labels, problems = [], [], []
    for column, i in zip(("x", "z"), columns):
        u = found[i]
        problems.append("")
        if isinstance(u, tuple):
            problems[-1] = (
                f"{label}, line {lineno}: the header gives the {column} column "
                f"({tokens[i]!r}) in {u[1]!r}, which is not a length unit this reader knows; "
                f"convert it to one of m, cm, mm, um, nm, km, or give "
                f"{naming.arg(column + '_units')} to say which it is."
            )
            u = None
        units.append(u)
        labels.append(tokens[i])
    return _Header(tuple(units), tuple(labels), where, tuple(problems))


# --- text -----------------------------------------------------------------------------


def _check_text(path, label):
    """Refuse a binary file from its first 64 KiB: NUL bytes, control bytes, no line end."""
    with open(path, "rb") as fh:
        head = fh.read(_HEAD_BYTES)
    if b"\x00" in head:
        utf16 = head[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)
        raise ProfileError(
            f"{label}: not a text file (it holds NUL bytes"
            f"{', as UTF-16 text does' if utf16 else ''}{_sparse_note(path.stat())}); give "
            f"{naming.arg('fmt')} for a binary format (npy, netcdf, surfacetopography), or save "
            "the profile as UTF-8 or Latin-1 text."
        )
    controls = sum(head.count(bytes([c])) for c in (*range(1, 9), *range(14, 32), 127) if c != 26)
    if controls > 0.01 * len(head):
        raise ProfileError(
            f"{label}: not a text file ({controls} control bytes in its first "
            f"{_size(len(head))}); give {naming.arg('fmt')} for a binary format."
        )
    if len(head) == _HEAD_BYTES and b"\n" not in head and b"\r" not in head:
        raise ProfileError(
            f"{label}: its first line is longer than {_HEAD_BYTES} bytes, so it is not a "
            "profile text file (one x, z pair per line)."
        )


def _lines(path, label, encoding):
    """(line number, text) of every line, read lazily; a line too long is an error."""
    with open(path, "r", encoding=encoding, errors="strict", newline=None) as fh:
        lineno = 0
        while True:
            line = fh.readline(_MAX_LINE + 1)
            if not line:
                return
            lineno += 1
            if len(line) > _MAX_LINE:
                raise ProfileError(
                    f"{label}, line {lineno}: longer than {_MAX_LINE} characters; not a "
                    "profile text file (one row of numbers per line)."
                )
            yield lineno, line


def _content(path, label, encoding, first=0, n=None):
    """The first ``n`` lines after line ``first`` that are neither blank nor comments."""
    out = []
    for lineno, line in _lines(path, label, encoding):
        s = line.strip()
        if lineno > first and s and not s.startswith("#"):
            out.append((lineno, line.strip(" \r\n")))  # a trailing tab is a separator
            if n is not None and len(out) >= n:
                break
    return out


def _sniff_delimiter(line):
    for d in (",", ";", "\t"):
        if d in line:
            return d
    return None  # runs of blanks


def _split(line, delimiter):
    return line.split(delimiter) if delimiter is not None else line.split()


def _looks_numeric(token):
    t = token.strip()
    if t.lower() in ("nan", ""):
        return True
    try:
        float(t)
        return True
    except ValueError:
        return False


def _show(token):
    """A token for a message, cut short (a corrupt file can have megabyte-long 'tokens')."""
    return repr(token if len(token) <= 40 else token[:40] + "...")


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
        if _is_complex(t):
            raise ProfileError(
                f"{label}, line {lineno}: column {column} holds {_show(t)}, a complex number; "
                "profile values are real: write the part you mean (the real part or the "
                "magnitude)."
            ) from None
        raise ProfileError(
            f"{label}, line {lineno}: column {column} holds {_show(t)}, not a number; fix or "
            "remove that row (only one header line is allowed)."
        ) from None
    if not np.isfinite(v):
        if allow_nan:
            return np.nan
        raise ProfileError(f"{label}, line {lineno}: column {column} is {_show(t)}; distances must be finite.")
    return v


def _is_complex(token):
    try:
        return complex(token.replace("i", "j")).imag != 0
    except ValueError:
        return False


def _read_table(path, label, encoding, skip, names, delimiter):
    """The rows after line ``skip`` as an (n, len(names)) array; NaN heights are dropouts.

    numpy reads a clean file fast; on anything it rejects (an empty field, a bad row, a
    trailing separator) the exact row parser reads it again, and either accepts it or
    names the line and the problem.
    """
    ncols = len(names)
    try:
        with open(path, "r", encoding=encoding, errors="strict", newline=None) as fh:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # numpy warns on an empty input
                data = np.loadtxt(fh, dtype=np.float64, delimiter=delimiter, comments="#",
                                  skiprows=skip, ndmin=2)
        fast = (data.shape[0] > 0 and data.shape[1] == ncols
                and bool(np.isfinite(data[:, :-1]).all()))
    except UnicodeDecodeError:
        raise
    except (ValueError, IndexError, OverflowError):
        fast = False
    if not fast:
        data = _parse_rows(path, label, encoding, skip, names, delimiter)
    data[~np.isfinite(data[:, -1]), -1] = np.nan
    return data


def _parse_rows(path, label, encoding, skip, names, delimiter):
    """The exact row parser: every row after line ``skip``, or an error naming its line."""
    ncols = len(names)
    columns = [array("d") for _ in range(ncols)]
    for lineno, raw in _lines(path, label, encoding):
        if lineno <= skip:
            continue
        s = raw.split("#", 1)[0]
        if not s.strip():
            continue
        # Keep a trailing tab: "x<TAB>" is a row with an empty (dropout) height.
        s = s.strip() if delimiter is None else s.strip(" \r\n\f\v")
        tokens = _split(s, delimiter)
        if delimiter is not None and len(tokens) > ncols and all(t.strip() == "" for t in tokens[ncols:]):
            tokens = tokens[:ncols]  # trailing separators
        if len(tokens) != ncols:
            raise ProfileError(
                f"{label}, line {lineno}: expected {ncols} columns ({', '.join(names)}), "
                f"found {len(tokens)}; give exactly one {' and one '.join(names)} per row."
            )
        for j, tok in enumerate(tokens):
            columns[j].append(_parse_value(tok, label, lineno, names[j], allow_nan=(j == ncols - 1)))
    if not len(columns[0]):
        raise ProfileError(f"{label}: no data rows; the file holds no profile.")
    return np.column_stack([np.frombuffer(c, dtype=np.float64) for c in columns])


def _decoded(read, path, label):
    """Run ``read(encoding)`` as UTF-8, and again as Latin-1 if the file is not UTF-8."""
    _check_text(path, label)
    for encoding in _ENCODINGS[:-1]:
        try:
            return read(encoding)
        except UnicodeDecodeError:
            continue
    return read(_ENCODINGS[-1])


def _read_text(path, label):
    def read(encoding):
        head = _content(path, label, encoding, n=3)
        if not head:
            raise ProfileError(f"{label}: the file is empty (no data rows); give x, z rows.")
        # Sniff the delimiter from the first row that is not a header.
        sample = head[0][1]
        for _, s in head:
            toks = _split(s, _sniff_delimiter(s))
            if toks and _looks_numeric(toks[0]):
                sample = s
                break
        delimiter = _sniff_delimiter(sample)
        lineno, first = head[0]
        is_header = not _looks_numeric(_split(first, delimiter)[0])
        header = (_header_units(first, delimiter, 2, (0, 1), label, lineno) if is_header
                  else _Header())
        data = _read_table(path, label, encoding, lineno if is_header else lineno - 1,
                           ("x", "z"), delimiter)
        return data[:, 0], data[:, 1], header

    return _decoded(read, path, label)


def _read_captif(path, label):
    def read(encoding):
        marker = None
        for lineno, line in _lines(path, label, encoding):
            if marker is None:
                if line.strip() == _CAPTIF_MARKER:
                    marker = lineno
            else:
                columns = line
                break
        if marker is None:
            raise ProfileError(
                f"{label}: no '{_CAPTIF_MARKER}' line, so not a CAPTIF .dat file; pass "
                f"{naming.setting('fmt', 'text')} for a two-column file."
            )
        if lineno == marker or "distance" not in columns.lower():
            raise ProfileError(
                f"{label}, line {marker + 1}: expected the column header 'Data Point No: "
                "Distance (mm) Depth (mm)' after the data marker."
            )
        header = _header_units(columns.strip(), "\t", 3, (1, 2), label, marker + 1,
                               where="the CAPTIF column header")
        if header.units == (None, None) and not any(header.problems):
            header = _Header(("mm", "mm"), where="the CAPTIF format (mm)")
        data = _read_table(path, label, encoding, marker + 1, ("point", "distance", "depth"), "\t")
        return data[:, 1], data[:, 2], header

    return _decoded(read, path, label)


# --- other formats ----------------------------------------------------------------------


def _read_npy(path, dx):
    label = str(path)
    try:
        a = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises ValueError/OSError/EOFError for bad files
        raise ProfileError(f"{label}: not a readable .npy array ({exc}); save it with numpy.save.") from None
    if isinstance(a, np.ndarray) and a.dtype.kind == "c":
        real_heights(a, "values of the array", label)  # the error: complex is not a profile
    if not isinstance(a, np.ndarray) or a.dtype.kind not in "fiu":
        raise ProfileError(f"{label}: .npy holds {getattr(a, 'dtype', type(a))}, not numbers; save a float array.")
    a = a.astype(np.float64)
    if a.ndim == 1:
        if a.size == 0:
            raise ProfileError(f"{label}: empty array; the file holds no profile.")
        if dx is None:
            raise ProfileError(
                f"{label}: a 1-D array of heights needs its spacing: pass "
                f"{naming.arg('dx')} [{naming.length_unit()}] (or save an (n, 2) array of x, z)."
            )
        if not (np.isfinite(dx) and dx > 0):
            raise ProfileError(f"{label}: {naming.setting('dx', dx)} must be a positive spacing.")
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
            z = real_heights(ds["z"].values, "heights", label)
            dx = float(ds.attrs["dx"])
            drop = ds["dropout"].values.astype(bool) if "dropout" in ds.variables else None
            stored_name = str(ds.attrs.get("name", path.stem))
            measured = float(ds.attrs["measured_dx"]) if "measured_dx" in ds.attrs else None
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
        report=(CleaningStep("netcdf", 0, "stored clean profile read as it is; cleaning not repeated", z.size),),
        dropouts=drop,
        measured_dx=measured,
    )


#: The formats the readers know, for the message about a file none of them reads.
KNOWN_FORMATS = (
    "two-column text/CSV (.txt, .csv, .tsv, .dat, ...), CAPTIF .dat, .npy, NetCDF written "
    "by rrm_fast (.nc), and the surface formats SurfaceTopography reads (x3p, sdf, sur, "
    "opd, di, ...)"
)


def read_topography_quietly(path, label, *, guessed=False, fix="give a text, .npy, CAPTIF .dat "
                            "or NetCDF file"):
    """``SurfaceTopography.read_topography(path)``, its import and probing kept quiet.

    Importing SurfaceTopography warns about optional parts (mpi4py), and a file no reader
    takes gives one failure per reader; neither is the user's business. A file whose format
    was guessed from an unknown suffix is refused in one paragraph naming the known formats
    and ``fmt``.

    Raises
    ------
    rrm_fast.errors.ProfileError
        The library is missing, or no reader takes the file.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # third-party import warnings (mpi4py, ...)
        try:
            from SurfaceTopography import read_topography
        except ImportError:
            raise ProfileError(
                f"{label}: this format is read through the optional SurfaceTopography library, "
                f"which is not installed: python -m pip install -e \".[formats]\" in the rrm_fast "
                f"folder (or {fix})."
            ) from None
        try:
            return read_topography(str(path))
        except Exception as exc:
            if guessed:
                suffix = Path(path).suffix or "(none)"
                raise ProfileError(
                    f"{label}: unknown file format (suffix {suffix}); the known formats are "
                    f"{KNOWN_FORMATS}. If the file is one of them under another suffix, give "
                    f"{naming.arg('fmt')} (text, captif, npy, netcdf or surfacetopography)."
                ) from None
            reason = " ".join(str(exc).split())
            if len(reason) > 200:
                reason = reason[:200] + "..."
            raise ProfileError(
                f"{label}: SurfaceTopography cannot read it ({type(exc).__name__}: {reason})."
            ) from None


def _read_surfacetopography(path, guessed=False):
    """Positions, heights (in the file's unit) and that unit (a UNITS key)."""
    label = str(path)
    topo = read_topography_quietly(path, label, guessed=guessed)
    unit = getattr(topo, "unit", None)
    if unit is None or str(unit) not in UNITS:
        raise ProfileError(f"{label}: the file does not state a known length unit (got {unit!r}).")
    if topo.dim == 1:
        x, z = topo.positions_and_heights()
        x, z = real_heights(x, "positions", label), _masked_heights(z, label)
    else:
        heights = _masked_heights(topo.heights(), label)
        nx, ny = heights.shape
        sx = topo.physical_sizes[0]
        z = heights[:, ny // 2]  # the middle line along x
        x = np.arange(nx) * (sx / nx)
    return x, z, _canonical_unit("units", unit, label)


def _masked_heights(values, label):
    """Heights as floats, masked values (no measurement) as NaN; complex is an error."""
    if np.iscomplexobj(values):
        real_heights(values, "heights", label)
    return np.ma.filled(np.ma.asarray(values, dtype=float), np.nan)
