"""Command line: texture measures of road profile files.

    python -m rrm_fast.texture FILE... [--json] [cleaning options]

Prints, per file, MPD (ISO 13473-1), its standard deviation and valid segments, ETD,
Rq, Rsk, Rku and the RMS slope. Lengths on the command line and in the output are in
millimetres. A file that cannot be read gets a one-line error (an ``error`` object with
``--json``) and the exit status is 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from rrm_fast.errors import RRMError

__all__ = ["main", "build_parser", "measure_file"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (every option documented in ``--help``)."""
    p = argparse.ArgumentParser(
        prog="python -m rrm_fast.texture",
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
    p.add_argument("--dx", type=float, default=None, metavar="MM",
                   help="uniform spacing to resample to, in mm (default: the median spacing); "
                        "required for a 1-D .npy array of heights")
    p.add_argument("--no-sort", action="store_true",
                   help="do not sort by distance: decreasing distance is then an error")
    plates = p.add_mutually_exclusive_group()
    plates.add_argument("--cut-plates", dest="cut_plates", action="store_true", default=None,
                        help="cut reference plates at the ends (default: on for CAPTIF .dat only)")
    plates.add_argument("--no-cut-plates", dest="cut_plates", action="store_false",
                        help="keep the ends even for CAPTIF .dat files")
    p.add_argument("--plate-threshold", type=float, default=None, metavar="MM",
                   help="heights above this at the ends are plates, in mm (CAPTIF default 30); "
                        "giving it turns plate cutting on")
    p.add_argument("--x-range", type=float, nargs=2, default=None, metavar=("START", "END"),
                   help="keep only this range of distance, in mm")
    p.add_argument("--no-dropouts", action="store_true",
                   help="do not interpolate dropouts: a NaN height is then an error")
    p.add_argument("--max-dropout", type=float, default=0.2, metavar="FRACTION",
                   help="largest allowed fraction of dropouts after cutting plates (default 0.2)")
    p.add_argument("--no-despike", action="store_true",
                   help="do not remove spikes, neither in cleaning nor in the ISO chain")
    p.add_argument("--spike-alpha", type=float, default=3.0, metavar="ALPHA",
                   help="ISO 13473-1 Annex E spike threshold factor: a jump of ALPHA times the "
                        "spacing is a spike (default 3; 6 for chipseal as the CAPTIF software uses)")
    p.add_argument("--no-resample", action="store_true",
                   help="do not resample: uneven spacing is then an error")
    p.add_argument("--no-detrend", action="store_true",
                   help="do not subtract the least-squares line")
    p.add_argument("--spacing", type=float, default=0.5, choices=[0.5, 1.0], metavar="MM",
                   help="ISO resampling interval for MPD, 0.5 or 1.0 mm (default 0.5)")
    p.add_argument("--max-segment-dropout", type=float, default=0.1, metavar="FRACTION",
                   help="largest dropout ratio of a valid 100 mm segment (default 0.1)")
    p.add_argument("--max-segment-spikes", type=float, default=0.05, metavar="FRACTION",
                   help="largest spike ratio of a valid 100 mm segment (default 0.05)")
    return p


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
    from rrm_fast.profiles import load_profile, texture_measures

    mm = 1e-3
    profile = load_profile(
        path,
        fmt=args.fmt,
        units=args.units,
        dx=None if args.dx is None else args.dx * mm,
        sort=not args.no_sort,
        cut_plates=args.cut_plates,
        plate_threshold=None if args.plate_threshold is None else args.plate_threshold * mm,
        x_range=None if args.x_range is None else (args.x_range[0] * mm, args.x_range[1] * mm),
        interpolate_dropouts=not args.no_dropouts,
        max_dropout=args.max_dropout,
        despike=not args.no_despike,
        spike_alpha=args.spike_alpha,
        resample=not args.no_resample,
        detrend=not args.no_detrend,
    )
    t = texture_measures(
        profile,
        spacing=args.spacing * mm,
        spike_alpha=None if args.no_despike else args.spike_alpha,
        max_segment_dropout=args.max_segment_dropout,
        max_segment_spikes=args.max_segment_spikes,
    )
    return {
        "file": str(path),
        "name": profile.name,
        "mpd_mm": _num(t.mpd / mm),
        "mpd_std_mm": _num(t.mpd_std / mm),
        "etd_mm": _num(t.etd / mm),
        "rq_mm": _num(t.rq / mm),
        "rsk": _num(t.rsk),
        "rku": _num(t.rku),
        "rms_slope": _num(t.rms_slope),
        "dx_mm": t.dx / mm,
        "length_mm": t.length / mm,
        "n_segments": t.n_segments,
        "valid_segments": t.valid_segments,
        "dropout_fraction": t.dropout_fraction,
        "spike_fraction": t.spike_fraction,
        "msd_mm": [_num(v / mm) for v in t.msd],
        "band_wavelength_mm": [v / mm for v in t.band_wavelengths],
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
