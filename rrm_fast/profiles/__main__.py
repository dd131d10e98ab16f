"""Command line: texture measures of road profile files.

    python -m rrm_fast.profiles FILE... [--json] [cleaning options]

(``python -m rrm_fast.texture`` is the same command.) Prints, per file, MPD (ISO 13473-1),
its standard deviation and valid segments, the ISO interval used, ETD, Rq, Rsk, Rku and
the RMS slope. Lengths on the command line and in the output are in millimetres; messages
name the command-line flags (:mod:`rrm_fast.profiles.naming`). On stderr, one line each:
``warning:`` for a cleaning step that touched more than 10 % of a file's samples or an
MPD from fewer than half of the ISO segments (why the others failed, what to change),
``error:`` for a bad option value (exit status 2, as argparse's usage errors: the flag is
named and no file is read), a file that cannot be read (exit status 1) or whose MPD is
undefined because no ISO segment is valid (exit status 3; its other measures are still
printed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path

from rrm_fast.errors import ProfileError, RRMError, RRMWarning
from rrm_fast.profiles import naming
from rrm_fast.profiles.clean import LOUD_FRACTION, CleaningOptions
from rrm_fast.profiles.io import CAPTIF_PLATE_THRESHOLD, MAX_FILE_BYTES, UNITS, load_profile
from rrm_fast.profiles.texture import FEW_VALID, _interval, few_valid, texture_measures

__all__ = ["main", "build_parser", "measure_file", "cleaning_options", "check_options", "EXIT_OK",
           "EXIT_FAILED",
           "EXIT_USAGE", "EXIT_NO_MPD"]

#: One millimetre [m]: the command line's length unit.
MM = 1e-3

#: Exit status: every file measured.
EXIT_OK = 0
#: Exit status: some file could not be read or measured.
EXIT_FAILED = 1
#: Exit status: a usage error (argparse).
EXIT_USAGE = 2
#: Exit status: every file was read, but some has no valid ISO segment (MPD undefined).
EXIT_NO_MPD = 3

_UNIT_CHOICES = [u for u in UNITS if u.isascii()]

# The flags of every cleaning option, in the order of the chain. Each flag's dest is the
# option's name and its default the option's default, so the parsed arguments are the
# options (lengths in mm here); a step that is on by default has a --no-... flag.
_CLEANING_FLAGS = {
    "sort": [("--no-sort", dict(
        action="store_false", help="do not sort by distance: decreasing distance is then an error"))],
    "cut_plates": [
        ("--cut-plates", dict(
            action="store_true", help="cut reference plates at the ends (default: on for CAPTIF .dat only)")),
        ("--no-cut-plates", dict(action="store_false", help="keep the ends even for CAPTIF .dat files")),
    ],
    "plate_threshold": [("--plate-threshold", dict(
        type=float, metavar="MM",
        help=f"heights above this at the ends are plates, in mm (CAPTIF default "
             f"{CAPTIF_PLATE_THRESHOLD / MM:g}); giving it turns plate cutting on"))],
    "x_range": [("--x-range", dict(
        type=float, nargs=2, metavar=("START", "END"), help="keep only this range of distance, in mm"))],
    "interpolate_dropouts": [("--no-dropouts", dict(
        action="store_false", help="do not interpolate dropouts: a NaN height is then an error"))],
    "max_dropout": [("--max-dropout", dict(
        type=float, metavar="FRACTION",
        help="largest allowed fraction of dropouts after cutting plates (default %(default)g)"))],
    "despike": [("--no-despike", dict(
        action="store_false", help="do not remove spikes, neither in cleaning nor in the ISO chain"))],
    "spike_alpha": [("--spike-alpha", dict(
        type=float, metavar="ALPHA",
        help="ISO 13473-1 Annex E spike threshold factor: a jump of ALPHA times the spacing is a "
             "spike (default %(default)g; 6 for chipseal as the CAPTIF software uses)"))],
    "resample": [("--no-resample", dict(
        action="store_false", help="do not resample: uneven spacing is then an error"))],
    "dx": [("--dx", dict(
        type=float, metavar="MM",
        help="uniform spacing to resample to, in mm (default: the median spacing); required for "
             "a 1-D .npy array of heights"))],
    "detrend": [("--no-detrend", dict(action="store_false", help="do not subtract the least-squares line"))],
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (every option documented in ``--help``)."""
    p = argparse.ArgumentParser(
        prog="python -m rrm_fast.profiles",
        description=(
            "Texture measures of road profiles: MPD per ISO 13473-1 (2019), ETD = 0.2 + 0.8 MPD, "
            "Rq, Rsk, Rku, RMS slope. Files are read and cleaned as rrm_fast.profiles.load_profile "
            "does: sort, cut reference plates, interpolate dropouts, remove spikes, resample to a "
            "uniform spacing, detrend. Lengths on the command line are in mm."
        ),
        epilog=(
            f"Exit status: {EXIT_OK} if every file was measured; {EXIT_USAGE} for a usage error or "
            f"a bad option value (e.g. --dx -1, or --spacing finer than a file was measured); "
            f"{EXIT_FAILED} if a file could not "
            f"be read or measured (an 'error:' line on stderr); {EXIT_NO_MPD} if every file was "
            "read but some has no valid ISO 13473-1 segment, so its MPD is undefined (its other "
            "measures are printed, the reason is an 'error:' line, e.g. '0 of 0 segments valid: "
            "the profile is 20 mm long ...'). A cleaning step "
            f"that touches more than {100 * LOUD_FRACTION:g} % of a file's samples, and an MPD "
            f"from fewer than {100 * FEW_VALID:g} % of the segments (the rest too spiky or "
            "holey: the line says which and what to change), print a 'warning:' line and do "
            "not change the status."
        ),
    )
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="profile files: two-column text/CSV (x, z), CAPTIF .dat, .npy, NetCDF "
                        "written by rrm_fast, or any format SurfaceTopography reads (x3p, sdf, ...)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON array with one object per file instead of a table")
    p.add_argument("--format", dest="fmt", default=None,
                   choices=["text", "csv", "captif", "npy", "netcdf", "surfacetopography"],
                   help="file format (default: guessed from the suffix and contents)")
    p.add_argument("--units", default=None, choices=_UNIT_CHOICES,
                   help="length unit of both columns (um is µm); --x-units and --z-units win over "
                        "it. Default: the unit the header names (Distance_m, 'Profile [mm]', "
                        "height_um, ...), else mm. A unit that contradicts the header is an error")
    p.add_argument("--x-units", default=None, choices=_UNIT_CHOICES,
                   help="length unit of the distance column (default: --units, the header, mm)")
    p.add_argument("--z-units", default=None, choices=_UNIT_CHOICES,
                   help="length unit of the height column (default: --units, the header, mm)")
    p.add_argument("--max-bytes", type=float, default=MAX_FILE_BYTES, metavar="BYTES",
                   help=f"refuse files larger than this before reading them (default "
                        f"{MAX_FILE_BYTES} = 1 GiB); raise it for a profile that really is bigger")
    group = p.add_argument_group(
        "cleaning options", "the fields of rrm_fast.profiles.CleaningOptions, lengths in mm")
    defaults = CleaningOptions()
    for name in CleaningOptions.fields():
        flags = _CLEANING_FLAGS[name]
        target = group.add_mutually_exclusive_group() if len(flags) > 1 else group
        for flag, kwargs in flags:
            target.add_argument(flag, dest=name, default=getattr(defaults, name), **kwargs)
    iso = p.add_argument_group("MPD options", "the ISO 13473-1 chain of the mean profile depth")
    iso.add_argument("--spacing", type=float, default=None, metavar="MM",
                     help="interval MPD is computed at, in mm: 0.5 or 1 are ISO 13473-1's; any "
                          "other (at least the spacing the file was measured at) gives an MPD "
                          "marked not ISO in a 'note:' line (default: chosen from the file's "
                          "measured spacing, before --dx resampling: 0.5 when it is 0.5 mm or "
                          "finer, 1.0 when it is at most 1 mm, none beyond; the 'ISO mm' column "
                          "says which was used)")
    iso.add_argument("--max-segment-dropout", type=float, default=0.1, metavar="FRACTION",
                     help="largest dropout ratio of a valid 100 mm segment (default 0.1)")
    iso.add_argument("--max-segment-spikes", type=float, default=0.05, metavar="FRACTION",
                     help="largest spike ratio of a valid 100 mm segment (default 0.05)")
    return p


def cleaning_options(args) -> CleaningOptions:
    """The cleaning options of parsed arguments, lengths converted from mm to metres.

    Raises
    ------
    rrm_fast.errors.ProfileError
        A bad value (e.g. a negative ``--dx``).
    """
    values = {name: getattr(args, name) for name in CleaningOptions.fields()}
    for name in CleaningOptions.lengths():
        v = values[name]
        if v is not None:
            values[name] = tuple(e * MM for e in v) if isinstance(v, list) else v * MM
    return CleaningOptions.from_mapping(values)


class _OptionError(RRMError):
    """A bad option value: the user's command line, not the file, is at fault (exit 2)."""


def check_options(args) -> CleaningOptions:
    """The cleaning options of ``args``, every option value checked before a file is read.

    Raises
    ------
    rrm_fast.errors.ProfileError
        A bad value, the flag named (e.g. ``--dx -1``, ``--max-dropout 5``).
    """
    options = cleaning_options(args)
    if args.spacing is not None:
        _interval(args.spacing * MM)
    for name in ("max_segment_dropout", "max_segment_spikes"):
        v = getattr(args, name)
        if not (math.isfinite(v) and 0 <= v <= 1):
            raise ProfileError(f"{naming.setting(name, v)}: give a fraction from 0 to 1.")
    if not (math.isfinite(args.max_bytes) and args.max_bytes > 0):
        raise ProfileError(f"{naming.setting('max_bytes', args.max_bytes)}: give a positive "
                           "number of bytes.")
    return options


def measure_file(path, args) -> dict:
    """Load, clean and measure one file; lengths in mm in the returned record.

    Parameters
    ----------
    path : str
        The file.
    args : argparse.Namespace
        Parsed options (see :func:`build_parser`).

    Returns
    -------
    dict
        The JSON record of the file.
    """
    options = cleaning_options(args)
    max_bytes = args.max_bytes
    if isinstance(max_bytes, float) and max_bytes.is_integer():
        max_bytes = int(max_bytes)
    profile = load_profile(path, options, fmt=args.fmt, units=args.units, x_units=args.x_units,
                           z_units=args.z_units, max_bytes=max_bytes)
    try:
        t = texture_measures(
            profile,
            spacing=None if args.spacing is None else args.spacing * MM,
            spike_alpha=options.texture_spike_alpha,
            max_segment_dropout=args.max_segment_dropout,
            max_segment_spikes=args.max_segment_spikes,
        )
    except ProfileError as exc:  # the options were checked: a --spacing this file cannot use
        raise _OptionError(str(exc)) from None
    return {
        "file": str(path),
        "name": profile.name,
        "mpd_mm": _num(t.mpd / MM),
        "mpd_std_mm": _num(t.mpd_std / MM),
        "etd_mm": _num(t.etd / MM),
        "rq_mm": _num(t.rq / MM),
        "rsk": _num(t.rsk),
        "rku": _num(t.rku),
        "rms_slope": _num(t.rms_slope),
        "spacing_mm": _num(t.spacing / MM),
        "dx_mm": t.dx / MM,
        "length_mm": t.length / MM,
        "n_segments": t.n_segments,
        "valid_segments": t.valid_segments,
        "dropout_fraction": t.dropout_fraction,
        "spike_fraction": _num(t.spike_fraction),  # null without an interval
        "msd_mm": [_num(v / MM) for v in t.msd],
        "band_wavelength_mm": [v / MM for v in t.band_wavelengths],
        "band_level_db": [_num(v) for v in t.band_levels],
        "note": t.note,
        "source": profile.source,
        "sha256": profile.sha256,
        "cleaning_counts": profile.cleaning_counts,
        "cleaning": [{"step": s.name, "touched": s.touched, "samples": s.samples, "detail": s.detail}
                     for s in profile.report],
    }


def main(argv=None) -> int:
    """Run the command line; returns the exit status (see ``--help``)."""
    args = build_parser().parse_args(argv)
    records = []
    with naming.interface("cli"):
        try:
            check_options(args)
        except RRMError as exc:
            print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
            return EXIT_USAGE
        for path in args.files:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    record = measure_file(path, args)
                except _OptionError as exc:
                    record = {"file": str(path), "error": str(exc), "usage": True}
                except RRMError as exc:
                    record = {"file": str(path), "error": str(exc)}
                except Exception as exc:  # a bug or an unexpected file: still one line, no traceback
                    record = {"file": str(path), "error": f"{type(exc).__name__}: {exc}"}
            record["warnings"] = [_warning_text(w) for w in caught]
            records.append(record)
    for r in records:
        for w in r["warnings"]:
            _say("warning", r["file"], w)
        if r.get("usage"):
            print(f"error: {' '.join(r['error'].split())}", file=sys.stderr)
        elif "error" in r:
            _say("error", r["file"], r["error"])
        elif r["mpd_mm"] is None:
            _say("error", r["file"], r["note"])
        elif r["note"]:
            few = few_valid(r["valid_segments"], r["n_segments"])
            _say("warning" if few else "note", r["file"], r["note"])
    if args.json:
        print(json.dumps(records, indent=2, allow_nan=False))
    else:
        _print_table(records)
    if any(r.get("usage") for r in records):
        return EXIT_USAGE
    if any("error" in r for r in records):
        return EXIT_FAILED
    if any(r["mpd_mm"] is None for r in records):
        return EXIT_NO_MPD
    return EXIT_OK


def _warning_text(w) -> str:
    text = str(w.message)
    return text if issubclass(w.category, RRMWarning) else f"{w.category.__name__}: {text}"


def _say(kind, file, message):
    """One line on stderr: 'kind: file: message' (the file once, whitespace squashed)."""
    msg = " ".join(str(message).split())
    stem = f"{Path(file).stem}: "  # the profile's name, which texture messages start with
    if msg.startswith(stem):
        msg = msg[len(stem):]
    where = "" if msg.startswith(str(file)) else f"{file}: "
    print(f"{kind}: {where}{msg}", file=sys.stderr)


def _num(v):
    """A float for JSON: NaN and infinities become null."""
    v = float(v)
    return v if math.isfinite(v) else None


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def _print_table(records):
    head = ("file", "MPD mm", "sd mm", "valid", "ISO mm", "ETD mm", "Rq mm", "Rsk", "Rku",
            "RMS slope", "dx mm", "length mm", "dropout %")
    rows = []
    for r in records:
        if "error" in r:
            continue  # said on stderr
        rows.append((
            r["file"], _fmt(r["mpd_mm"], ".4f"), _fmt(r["mpd_std_mm"], ".4f"),
            f"{r['valid_segments']}/{r['n_segments']}", _fmt(r["spacing_mm"], ".1f"),
            _fmt(r["etd_mm"], ".4f"),
            _fmt(r["rq_mm"], ".4f"), _fmt(r["rsk"], ".3f"), _fmt(r["rku"], ".3f"),
            _fmt(r["rms_slope"], ".4f"), f"{r['dx_mm']:.4g}", f"{r['length_mm']:.1f}",
            f"{100 * r['dropout_fraction']:.2f}",
        ))
    if not rows:
        return
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(head)]
    print("  ".join(h.ljust(w) if i == 0 else h.rjust(w) for i, (h, w) in enumerate(zip(head, widths))))
    for row in rows:
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))


if __name__ == "__main__":
    sys.exit(main())
