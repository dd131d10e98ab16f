"""Command line: texture measures of road profile files.

    python -m rrm_fast.profiles FILE... [--json] [cleaning options]

(``python -m rrm_fast.texture`` is the same command.) Prints, per file, MPD (ISO 13473-1),
its standard deviation and valid segments, ETD, Rq, Rsk, Rku and the RMS slope. Lengths on
the command line and in the output are in millimetres. A file that cannot be read gets a
one-line error (an ``error`` object with ``--json``) and the exit status is 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from rrm_fast.errors import RRMError
from rrm_fast.profiles.clean import CleaningOptions
from rrm_fast.profiles.io import CAPTIF_PLATE_THRESHOLD, load_profile
from rrm_fast.profiles.texture import texture_measures

__all__ = ["main", "build_parser", "measure_file", "cleaning_options"]

#: One millimetre [m]: the command line's length unit.
MM = 1e-3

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
        epilog="Exit status: 0 if every file was measured, 1 if any failed, 2 for a usage error.",
    )
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="profile files: two-column text/CSV (x, z), CAPTIF .dat, .npy, NetCDF "
                        "written by rrm_fast, or any format SurfaceTopography reads (x3p, sdf, ...)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON array with one object per file instead of a table")
    p.add_argument("--format", dest="fmt", default=None,
                   choices=["text", "csv", "captif", "npy", "netcdf", "surfacetopography"],
                   help="file format (default: guessed from the suffix and contents)")
    p.add_argument("--units", default="mm", choices=["m", "cm", "mm", "um", "nm"],
                   help="length unit of both columns of text and .npy files (default: mm)")
    group = p.add_argument_group(
        "cleaning options", "the fields of rrm_fast.profiles.CleaningOptions, lengths in mm")
    defaults = CleaningOptions()
    for name in CleaningOptions.fields():
        flags = _CLEANING_FLAGS[name]
        target = group.add_mutually_exclusive_group() if len(flags) > 1 else group
        for flag, kwargs in flags:
            target.add_argument(flag, dest=name, default=getattr(defaults, name), **kwargs)
    iso = p.add_argument_group("MPD options", "the ISO 13473-1 chain of the mean profile depth")
    iso.add_argument("--spacing", type=float, default=0.5, choices=[0.5, 1.0], metavar="MM",
                     help="ISO resampling interval for MPD, 0.5 or 1.0 mm (default 0.5)")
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
    profile = load_profile(path, options, fmt=args.fmt, units=args.units)
    t = texture_measures(
        profile,
        spacing=args.spacing * MM,
        spike_alpha=options.texture_spike_alpha,
        max_segment_dropout=args.max_segment_dropout,
        max_segment_spikes=args.max_segment_spikes,
    )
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
        "dx_mm": t.dx / MM,
        "length_mm": t.length / MM,
        "n_segments": t.n_segments,
        "valid_segments": t.valid_segments,
        "dropout_fraction": t.dropout_fraction,
        "spike_fraction": t.spike_fraction,
        "msd_mm": [_num(v / MM) for v in t.msd],
        "band_wavelength_mm": [v / MM for v in t.band_wavelengths],
        "band_level_db": [_num(v) for v in t.band_levels],
        "sha256": profile.sha256,
        "cleaning": [{"step": s.name, "touched": s.touched, "detail": s.detail} for s in profile.report],
    }


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    records, failed = [], False
    for path in args.files:
        try:
            records.append(measure_file(path, args))
        except RRMError as exc:
            failed = True
            records.append({"file": str(path), "error": str(exc)})
        except Exception as exc:  # a bug or an unexpected file: still one line, no traceback
            failed = True
            records.append({"file": str(path), "error": f"{type(exc).__name__}: {exc}"})
    if args.json:
        print(json.dumps(records, indent=2, allow_nan=False))
    else:
        _print_table(records)
    return 1 if failed else 0


def _num(v):
    """A float for JSON: NaN and infinities become null."""
    v = float(v)
    return v if math.isfinite(v) else None


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def _print_table(records):
    head = ("file", "MPD mm", "sd mm", "valid", "ETD mm", "Rq mm", "Rsk", "Rku", "RMS slope", "dx mm", "length mm", "dropout %")
    rows = []
    for r in records:
        if "error" in r:
            msg = r["error"]
            where = "" if msg.startswith(r["file"]) else f"{r['file']}: "
            print(f"error: {where}{msg}", file=sys.stderr)
            continue
        rows.append((
            r["file"], _fmt(r["mpd_mm"], ".4f"), _fmt(r["mpd_std_mm"], ".4f"),
            f"{r['valid_segments']}/{r['n_segments']}", _fmt(r["etd_mm"], ".4f"),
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
