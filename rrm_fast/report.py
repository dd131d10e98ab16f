"""Command line: summarise a sweep result and draw its figures.

::

    python -m rrm_fast.report RESULT.nc                      # table + standard figures
    python -m rrm_fast.report summary RESULT.nc --no-figures  # table only
    python -m rrm_fast.report plot crr-mpd RESULT.nc --sel K=3e8 --sel C=1e4
    python -m rrm_fast.report plot contact RESULT.nc --profile M1 --step 1500

Measured values (for Figure 5 and the correlation line) come from a CSV file:
``--measured table.csv --column crr_ws [--key surface]``. User errors print one message
and exit with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from . import analysis
from .errors import RRMError

__all__ = ["main", "summary_table", "standard_figures", "read_measured"]

STANDARD = ("crr-mpd", "crr-measured", "crr-params", "contact", "crr-t")
PLOT_NAMES = STANDARD + ("crr-texture",)


def read_measured(path, column, key=None) -> dict:
    """Measured values from a CSV file: ``{key column: value column}``.

    Parameters
    ----------
    path : str or Path
    column : str
        The value column (e.g. ``crr_ws``).
    key : str, optional
        The name column; default the first column.
    """
    path = Path(path)
    if not path.is_file():
        raise RRMError(f"measured-values file {str(path)!r} does not exist.")
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise RRMError(f"{str(path)!r} has no rows.")
    names = list(rows[0])
    key = key or names[0]
    for need in (key, column):
        if need not in names:
            raise RRMError(f"{str(path)!r} has no column {need!r}; columns: {', '.join(names)}.")
    out = {}
    for i, row in enumerate(rows, start=2):
        try:
            out[row[key].strip()] = float(row[column])
        except ValueError:
            raise RRMError(f"{str(path)!r} line {i}: {column} = {row[column]!r} is not a "
                           "number.") from None
    return out


def _parse_sel(items) -> dict:
    sel = {}
    for item in items or ():
        if "=" not in item:
            raise RRMError(f"--sel {item!r}: write NAME=VALUE, e.g. --sel K=3e8.")
        name, value = item.split("=", 1)
        try:
            sel[name.strip()] = float(value)
        except ValueError:
            sel[name.strip()] = value.strip()
    return sel


def _cell_label(cell: dict) -> str:
    return " ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                    for k, v in cell.items())


def summary_table(ds, sel=None, measured=None, max_columns=6) -> str:
    """The summary of a result as text: per profile MPD, Rsk, Crr, status counts, fits.

    With at most ``max_columns`` parameter sets Crr is shown for each; otherwise at the
    chosen cell (``sel``, defaults as in :func:`rrm_fast.plot.default_cell`), with its
    standard error crr_sem when the result has one, and as min, median and max over the
    grid. The fits give their slopes with standard errors; with crr_sem also the fit
    weighted by 1 / crr_sem^2 and its chi^2 per degree of freedom (near 1: the scatter
    about the line is what the finite profiles explain; far above: it is texture).
    """
    from .plot import default_cell

    crr = ds["crr"]
    pdims = analysis.parameter_dims(crr) + (("point",) if "point" in crr.dims else ())
    stacked = crr.stack(cell=pdims) if pdims else crr.expand_dims(cell=[0])
    n_cells = stacked.sizes["cell"]
    names = [str(p) for p in ds["profile"].values]
    lines = [f"{len(names)} profiles x {n_cells} parameter sets"
             + (f" ({', '.join(f'{d}: {crr.sizes[d]}' for d in pdims)})" if pdims else "")]
    fixed = [f"{c}={analysis.format_value(analysis.scalar(ds[c].values))}"
             for c in analysis.SIMULATE_PARAMETERS
             if c in ds.coords and ds[c].ndim == 0
             and analysis.scalar(ds[c].values) is not None]
    if fixed:
        lines.append("fixed: " + ", ".join(fixed))
    counts = analysis.status_counts(ds)
    has_sem = analysis.sem_variable(ds) is not None
    head = f"{'profile':>10} {'set':>8} {'MPD[mm]':>8} {'Rsk':>6} {'RMSslope':>8}"
    if n_cells <= max_columns:
        labels = [_cell_label(dict(zip(pdims, c if isinstance(c, tuple) else (c,))))
                  for c in stacked["cell"].values] if pdims else ["Crr"]
        cols = [f"{'Crr ' + str(i + 1):>10}" for i in range(n_cells)]
        lines.append("Crr columns: " + "; ".join(f"{i + 1}: {label}"
                                                 for i, label in enumerate(labels)))
        cell = None
    else:
        cell = default_cell(ds, sel)
        lines.append(f"Crr at the cell {_cell_label(cell)}, and over the grid")
        cols = [f"{'Crr(cell)':>10}", *([f"{'sem':>8}"] if has_sem else []),
                f"{'min':>10}", f"{'median':>10}", f"{'max':>10}"]
    lines.append(head + " " + " ".join(cols) + f" {'ok':>5} {'locked':>6} {'failed':>6}")
    sets = analysis.surface_labels(ds) or names
    at_cell = _squeezed(analysis.select_cell(
        ds.isel(point=int(cell["point"])) if cell and "point" in cell else ds,
        {k: v for k, v in (cell or {}).items() if k != "point"}))
    for i, name in enumerate(names):
        row = (f"{name:>10} {sets[i]:>8} {_num(ds, 'mpd', i, 1e3):>8} "
               f"{_num(ds, 'rsk', i):>6} {_num(ds, 'rms_slope', i):>8}")
        values = stacked.isel(profile=i).values
        if cell is None:
            row += " " + " ".join(f"{v:10.4g}" for v in values)
        else:
            here = float(at_cell["crr"].isel(profile=i))
            sem = (f" {float(at_cell['crr_sem'].isel(profile=i)):8.2g}" if has_sem else "")
            spread = ((np.nanmin(values), np.nanmedian(values), np.nanmax(values))
                      if np.isfinite(values).any() else (np.nan,) * 3)
            row += f" {here:10.4g}{sem} " + " ".join(f"{v:10.4g}" for v in spread)
        row += (f" {int(counts['ok'][i]):5d} {int(counts['wedge_locked'][i]):6d} "
                f"{int(counts['failed'][i]):6d}")
        lines.append(row)
    cell = default_cell(ds, sel)
    one = _squeezed(at_cell if n_cells > max_columns else analysis.select_cell(
        ds.isel(point=int(cell["point"])) if "point" in cell else ds,
        {k: v for k, v in cell.items() if k != "point"}))
    lines.append(f"at {_cell_label(cell) or 'the only cell'}:")
    lines += _fit_lines(one, measured)
    return "\n".join(lines)


def _squeezed(ds):
    """``ds`` without its one-valued parameter dims (an axis of one value): one cell."""
    return ds.squeeze([d for d in analysis.parameter_dims(ds["crr"]) if ds.sizes[d] == 1],
                      drop=False)


def _fit_lines(one, measured) -> list[str]:
    """The fits of the summary at one cell; every fit gets its line, made or not.

    Each names the profiles it left out and why (a measure undefined, with the profile's
    texture_note; Crr NaN, with the cell's status; no crr_sem), a reason already given
    for that profile as "as above". A fit with too few profiles for an error bar (or an
    R^2) prints "-" and says so.
    """
    lines, said = [], {}

    def add(what, fit, made):
        n, k = int(fit.n), len(fit.terms) + 1
        if n > k:
            lines.append(f"  {what}: {made(fit)}")
        elif n == k:
            lines.append(f"  {what}: - (exact through its {n} usable profiles: no R^2 or "
                         f"error bar, they need {k + 1})")
        else:
            lines.append(f"  {what}: - ({n} usable profile{'' if n == 1 else 's'}; the fit "
                         f"of {k} coefficients needs at least {k})")
        parts = []
        for name, why in fit.left_out().items():
            parts.append(f"{name} ({'as above' if said.get(name) == why else why})")
            said[name] = why
        if parts:
            lines.append(f"    left out: {'; '.join(parts)}")

    if "mpd" not in one:
        return ["  no texture fits: the result has no per-profile mpd"]
    add("Crr on MPD", analysis.texture_regression(one),
        lambda f: f"R^2 = {float(f.r2):.3f}, slope = {float(f.slope) * 1e-3:.4g} +- "
                  f"{float(f.slope_se) * 1e-3:.2g} per mm MPD ({int(f.n)} profiles)")
    if analysis.sem_variable(one) is not None:
        add("weighted by 1/crr_sem^2", analysis.texture_regression(one, weights="sem"),
            lambda f: f"slope = {float(f.slope) * 1e-3:.4g} +- "
                      f"{float(f.slope_se) * 1e-3:.2g} per mm MPD, chi^2/dof = "
                      f"{float(f.chi2_red):.3g}")
    missing = [m for m in analysis.MPD_RSK_SLOPE if m not in one]
    if missing:
        lines.append(f"  Crr on MPD + Rsk + RMS slope: - (no {', '.join(missing)} in the "
                     "result)")
    else:
        add("Crr on MPD + Rsk + RMS slope",
            analysis.texture_regression(one, analysis.MPD_RSK_SLOPE),
            lambda f: f"R^2 = {float(f.r2):.3f} (adjusted {float(f.adj_r2):.3f}; "
                      f"{int(f.n)} profiles)")
    if measured:
        c = analysis.correlate(one, measured)
        shown = [str(v) for v in c.measured[c.by].values]
        lines.append(f"  Crr against measured ({c.by}s): R^2 = {float(c.r2):.3f}, "
                     f"mean ratio model/measured = {float(c.ratio):.3g} "
                     f"({len(shown)} {c.by}s with a measured value)")
        labels = ((analysis.surface_labels(one) or []) if c.by == "surface"
                  else [str(p) for p in one["profile"].values])
        without = [v for v in dict.fromkeys(labels) if v not in shown]
        if without:
            lines.append(f"    without a measured value: {', '.join(without)}")
    return lines


def _num(ds, name, i, scale=1.0):
    if name not in ds:
        return "-"
    return f"{float(ds[name].values[i]) * scale:.3g}"


def standard_figures(ds, result_path, sel=None, measured=None, measured_label="measured Crr",
                     profile=None, outdir=None) -> list[Path]:
    """Write the standard figures next to ``result_path`` (or in ``outdir``)."""
    from matplotlib import pyplot as plt

    from . import plot

    result_path = Path(result_path)
    outdir = Path(outdir) if outdir else result_path.parent
    stem = result_path.stem
    written = []
    for name in STANDARD:
        if name == "crr-measured" and not measured:
            continue
        if name == "crr-params" and ("point" in ds["crr"].dims or not any(
                ds["crr"].sizes[d] > 1 and analysis.is_numeric(ds["crr"][d])
                for d in analysis.parameter_dims(ds["crr"]))):
            continue
        if name in ("contact", "crr-t") and "z" not in ds:
            continue
        which = profile
        if name == "contact":
            which = _line_profile(ds, profile)
            if which is None:  # one line at a time: an areal strip has no such plot
                shown = plot._profile_choice(ds, profile)
                print(f"rrm_fast.report: contact figure skipped: profile {shown} is an "
                      f"areal strip of {plot.areal_rows(ds, shown)} rows (the contact plot "
                      "draws line profiles; --profile NAME picks one)", file=sys.stderr)
                continue
        fig = _draw(name, ds, sel=sel, measured=measured, measured_label=measured_label,
                    profile=which)
        written += plot.save(fig, outdir / f"{stem}_{name.replace('-', '_')}")
        plt.close(fig)
    return written


def _line_profile(ds, profile):
    """The profile the contact figure draws: ``profile`` if it is a line, else (when
    none was given) the last line profile of the result; None if there is none."""
    from . import plot

    if profile is not None:
        return None if plot.areal_rows(ds, profile) else profile
    lines = [str(p) for p in ds["profile"].values if not plot.areal_rows(ds, p)]
    return lines[-1] if lines else None


def _draw(name, ds, *, sel, measured, measured_label, profile=None, step=None,
          measure="rsk"):
    from . import plot

    if name == "crr-mpd":
        return plot.crr_mpd(ds, sel, measured=measured, measured_label=measured_label)
    if name == "crr-measured":
        if not measured:
            raise RRMError("crr-measured needs measured values: --measured FILE.csv "
                           "--column NAME.")
        return plot.crr_measured(ds, measured, sel, measured_label=measured_label)
    if name == "crr-params":
        return plot.crr_parameters(ds, sel)
    if name == "crr-texture":
        return plot.crr_texture(ds, measure, sel)
    if name == "contact":
        chosen = plot._profile_choice(ds, profile)
        rows = plot.areal_rows(ds, chosen)
        if rows:
            raise RRMError(f"profile {chosen} is an areal strip of {rows} rows: the contact "
                           "plot draws line profiles; pick one with --profile NAME, or draw "
                           "crr-t for the areal cell.")
        return plot.contact(ds, profile, sel, step=step)
    if name == "crr-t":
        return plot.crr_series(ds, profile, sel)
    raise RRMError(f"unknown plot {name!r}; choose one of {', '.join(PLOT_NAMES)}.")


def _parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--sel", action="append", metavar="NAME=VALUE",
                        help="the cell to show, one per swept parameter (repeatable; "
                             "numbers within 10 %% of a grid value snap to it, farther is an "
                             "error; unset numeric axes take their middle value, mu_loc "
                             "the value nearest 1e-3, kinematics and geometry their first "
                             "value, e.g. patch)")
    common.add_argument("--measured", metavar="CSV",
                        help="measured values per profile or surface (CSV with a header)")
    common.add_argument("--column", default=None,
                        help="value column of --measured (e.g. crr_ws)")
    common.add_argument("--key", default=None,
                        help="name column of --measured (default: the first column)")
    common.add_argument("--label", default=None,
                        help="name of the measured values in plots (default: --column)")
    common.add_argument("--profile", default=None,
                        help="profile for the contact and crr-t plots (default: the last)")

    parser = argparse.ArgumentParser(
        prog="python -m rrm_fast.report",
        description="Summarise an rrm_fast sweep result and draw its figures. "
                    "'python -m rrm_fast.report RESULT.nc' is 'summary RESULT.nc'.",
        epilog="plots: crr-mpd (Crr vs MPD, fit, R^2; with --measured also measured vs "
               "MPD), crr-measured (model vs measured, Figure 5), crr-params (Crr vs each "
               "swept parameter), crr-texture (Crr vs --measure, by surface), contact (profile, contact window and pressure at "
               "--step), crr-t (Crr at each step). contact and crr-t re-simulate the cell "
               "from the heights stored in the file.",
    )
    sub = parser.add_subparsers(dest="command", metavar="{summary,plot}")
    s = sub.add_parser("summary", parents=[common],
                       help="print the summary table and write the standard figures")
    s.add_argument("result", help="result file (NetCDF) written by rrm_fast.sweep")
    s.add_argument("--no-figures", action="store_true", help="print the table only")
    s.add_argument("--outdir", default=None,
                   help="directory for the figures (default: next to RESULT)")
    p = sub.add_parser("plot", parents=[common], help="draw one figure (PNG and SVG)")
    p.add_argument("name", choices=PLOT_NAMES, help="which figure")
    p.add_argument("result", help="result file (NetCDF) written by rrm_fast.sweep")
    p.add_argument("--step", type=int, default=None,
                   help="time step of the contact plot (default: the middle)")
    p.add_argument("--measure", default="rsk",
                   help="texture measure of crr-texture: mpd, etd, rsk, rku, rms_slope, rq")
    p.add_argument("-o", "--output", default=None,
                   help="output path without suffix (default: RESULT_NAME next to RESULT)")
    return parser


def main(argv=None) -> int:
    """Entry point; returns the exit status (0, or 2 on a user error)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in ("summary", "plot", "-h", "--help"):
        argv = ["summary", *argv]
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return _run(args)
    except RRMError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _run(args) -> int:
    from matplotlib import pyplot as plt

    from . import plot

    ds = analysis.open_result(args.result)
    try:
        sel, notes = analysis.snap_selection(ds, _parse_sel(args.sel))
    except RRMError as exc:
        raise RRMError(f"--sel {exc}") from None
    for note in notes:  # say which cell is shown, not the one asked for
        print(f"rrm_fast.report: --sel {note}", file=sys.stderr)
    defaults = plot.cell_defaults(ds, sel)
    if defaults:  # the unset axes: say which value the table and figures use
        print("rrm_fast.report: not set by --sel, using " + "; ".join(defaults),
              file=sys.stderr)
    measured = None
    if args.measured:
        if not args.column:
            raise RRMError("--measured needs --column NAME (the value column).")
        measured = read_measured(args.measured, args.column, args.key)
    label = args.label or (args.column or "measured Crr")
    if args.command == "summary":
        print(summary_table(ds, sel, measured))
        if not args.no_figures:
            paths = standard_figures(ds, args.result, sel, measured, label, args.profile,
                                     args.outdir)
            print("figures: " + ", ".join(str(p) for p in paths if p.suffix == ".png"))
        return 0
    fig = _draw(args.name, ds, sel=sel, measured=measured, measured_label=label,
                profile=args.profile, step=args.step, measure=args.measure)
    result = Path(args.result)
    out = Path(args.output) if args.output else result.with_name(
        f"{result.stem}_{args.name.replace('-', '_')}")
    paths = plot.save(fig, out)
    plt.close(fig)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
