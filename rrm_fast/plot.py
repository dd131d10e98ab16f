"""Figures of sweep results, one function per figure, each writing PNG and SVG.

- :func:`crr_mpd`: Crr against MPD with the fit line and R^2 (the paper's Figure 6; with
  measured values also Figure 7, measured Crr against MPD).
- :func:`crr_texture`: Crr against any texture measure (Rsk, RMS slope, ...), by surface.
- :func:`crr_measured`: model Crr against measured Crr (the paper's Figure 5).
- :func:`crr_parameters`: Crr against each swept parameter, one line per profile.
- :func:`contact`: a profile, its contact window and the pressure under the tire at one
  step (re-simulated from the heights stored in the result).
- :func:`crr_series`: Crr_n along the profile (re-simulated likewise).

Every function takes the result Dataset and a cell (``sel``, a dict of swept
parameter values; unset ones default to the middle of their axis), returns the matplotlib
Figure and, given ``path``, writes ``path.png`` and ``path.svg``. Where the result carries
``crr_sem`` (the standard error of each mean Crr, MODEL.md "Energy audit and error
bars"), model Crr is drawn with error bars of one standard error; results without it, or
points whose crr_sem is NaN (profiles too short for two blocks), get plain markers.
The command line is ``python -m rrm_fast.report plot NAME RESULT.nc``. Without a display
the Agg backend is used.
"""

from __future__ import annotations

import difflib
import os
import re
from pathlib import Path

import matplotlib

if not os.environ.get("DISPLAY") and "MPLBACKEND" not in os.environ:
    matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from . import analysis  # noqa: E402
from .errors import RRMError  # noqa: E402
from .metadata import VARIABLES  # noqa: E402

__all__ = ["PLOTS", "default_cell", "cell_defaults", "save", "crr_mpd", "crr_texture", "crr_measured",
           "crr_parameters",
           "contact", "crr_series"]

FORMATS = ("png", "svg")
PANEL_TITLE_CHARS = 58  # a line of a crr-params panel's title (4.6 in at 8 pt)

# How parameters read on axes and in titles: symbol, unit as printed.
_LABELS = {
    "K": ("K", "N m$^{-3}$"),
    "C": ("C", "N s m$^{-3}$"),
    "mu_loc": (r"$\mu_{loc}$", ""),
    "K_static": ("$K_s$", "N m$^{-3}$"),
    "radius": ("R", "m"),
    "width": ("l", "m"),
    "load": ("W", "N"),
    "speed": ("V", "m s$^{-1}$"),
    "contact_length": ("$L_c$", "m"),
    "groove_pitch": ("groove pitch", "m"),
    "groove_width": ("groove width", "m"),
    "G": ("G", "N m$^{-1}$"),
    "temperature": ("T", "K"),
}


def _superscripts(unit):
    """A UDUNITS unit as printed on axes: ``"N m-1"`` -> ``"N m$^{-1}$"``."""
    return re.sub(r"(?<=[A-Za-z])(-?\d+)", r"$^{\1}$", unit)


def _symbol_unit(name):
    """Symbol and printed unit of a parameter or variable (_LABELS, else the parameter
    registry, else the result's variable table); the unit is "" when dimensionless."""
    if name in _LABELS:
        symbol, unit = _LABELS[name]
    else:
        try:
            from .params import PARAMETERS
        except ImportError:  # pragma: no cover - the registry is part of the package
            PARAMETERS = {}
        spec = PARAMETERS.get(name)
        symbol = name
        unit = (spec.unit if spec is not None else VARIABLES.get(name, ("", ""))[0]) or ""
        unit = _superscripts(unit)
    return symbol, ("" if unit in ("1", "") else unit)


def _label(name):
    symbol, unit = _symbol_unit(name)
    return f"{symbol} [{unit}]" if unit else symbol


def _value(name, value):
    symbol, unit = _symbol_unit(name)
    text = f"{value:.3g}" if isinstance(value, (float, int, np.floating)) else str(value)
    return f"{symbol} = {text}" + (f" {unit}" if unit else "")


def default_cell(ds, sel=None) -> dict:
    """A full cell: ``sel``, and a default for every other swept dim.

    A numeric axis defaults to its middle value, ``mu_loc`` to the value nearest 1e-3
    (the WS-cone preset's), a categorical axis (``kinematics``, ``geometry``) to its
    default when it is on the axis (``patch``, the energy-consistent reading of MODEL.md
    "Step 2", and ``deformed``), else to its first value. In points mode the default is
    ``point=0``.
    :func:`cell_defaults` says which values were filled in.
    """
    sel = dict(sel or {})
    crr = ds["crr"]
    for d in analysis.parameter_dims(crr):
        if d in sel or crr.sizes[d] == 1:
            continue
        values = crr[d].values
        if d == "mu_loc":
            sel[d] = float(values[int(np.argmin(np.abs(values - 1e-3)))])
        elif analysis.is_numeric(values):
            v = values[values.size // 2]
            sel[d] = v.item() if hasattr(v, "item") else v
        else:
            labels = [str(v) for v in values]
            model = _model_default(d)
            sel[d] = model if model in labels else labels[0]
    if "point" in crr.dims and "point" not in sel:
        sel["point"] = 0
    return sel


def _model_default(name):
    """The default of a categorical parameter in rrm_fast.params (``patch``,
    ``deformed``), or None."""
    from .params import PARAMETERS

    spec = PARAMETERS.get(name)
    return str(spec.default) if spec is not None and spec.choices else None


def cell_defaults(ds, sel=None) -> list[str]:
    """One phrase per value :func:`default_cell` filled in, e.g. ``kinematics = patch
    (the model's default of patch, rolling)``; [] when ``sel`` names the whole cell."""
    sel = dict(sel or {})
    crr = ds["crr"]
    out = []
    for name, value in default_cell(ds, sel).items():
        if name in sel:
            continue
        if name == "point":
            out.append("point = 0 (the first point)")
            continue
        values = crr[name].values
        if name == "mu_loc":
            why = "the value nearest 1e-3"
        elif analysis.is_numeric(values):
            why = "the middle of the axis"
        else:
            why = ("the model's default" if value == _model_default(name) else "the first")
            why += f" of {', '.join(str(v) for v in values)}"
        shown = f"{value:g}" if isinstance(value, (int, float)) else str(value)
        out.append(f"{name} = {shown} ({why})")
    return out


def _select(ds, cell):
    cell = dict(cell)
    point = cell.pop("point", None)
    out = ds.isel(point=int(point)) if point is not None else ds
    return analysis.select_cell(out, cell)


def _title_of(ds, cell, skip=(), width=None):
    parts = []
    if ds.attrs.get("rubber"):  # the compound of a rubber-model sweep (RUBBERS name)
        parts.append(f"rubber {ds.attrs['rubber']}")
    one = _select(ds, cell)
    for name in ("kinematics", "geometry"):
        if name in one.coords and one[name].ndim == 0 and name not in skip:
            parts.append(str(one[name].values))
    for name in ("K", "C", "mu_loc"):  # fixed in the result: 0-d or a single value
        if name not in cell and name not in skip and name in one.coords \
                and one[name].size == 1:
            parts.append(_value(name, float(one[name].values.ravel()[0])))
    for name, value in cell.items():
        if name in skip or name in ("kinematics", "geometry"):
            continue
        if name == "point":
            for c in one.coords:
                if one[c].ndim == 0 and ds[c].dims == ("point",):
                    parts.append(_value(c, float(one[c])))
            continue
        parts.append(_value(name, float(one[name]) if np.ndim(one[name]) == 0
                            and analysis.is_numeric(one[name]) else value))
    return _lines(parts, width) if width else ", ".join(parts)


def _shown(text):
    """About how many characters ``text`` shows: its mathtext markup left out, a command
    such as \\mu one character."""
    return len(re.sub(r"\\[A-Za-z]+", "c", text)) - sum(text.count(c) for c in "${}^_")


def _lines(parts, width):
    """``parts`` joined by ", ", a new line before a part that would take the line past
    ``width`` shown characters."""
    lines = [parts[0]] if parts else [""]
    for part in parts[1:]:
        if _shown(lines[-1]) + 2 + _shown(part) > width:
            lines[-1] += ","
            lines.append(part)
        else:
            lines[-1] += ", " + part
    return "\n".join(lines)


def save(fig, path, formats=FORMATS) -> list[Path]:
    """Write ``fig`` as ``path`` with each suffix in ``formats``; returns the paths."""
    path = Path(path)
    if path.suffix.lower() in (".png", ".svg", ".pdf"):
        path = path.with_suffix("")
    path.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for fmt in formats:
        p = path.with_name(path.name + "." + fmt)
        fig.savefig(p, dpi=150, bbox_inches="tight")
        out.append(p)
    return out


def _finish(fig, path):
    if path is not None:
        save(fig, path)
    return fig


def _fit_line(ax, x, y, fit, color, label_prefix, scale_x=1.0):
    xs = np.linspace(np.nanmin(x), np.nanmax(x), 50)
    ys = float(fit.intercept) + float(fit.slope) * xs
    ax.plot(xs * scale_x, ys, "--", color=color, lw=1.2,
            label=f"{label_prefix}fit, $R^2$ = {float(fit.r2):.3f}")


def _sem_values(obj, shape=None):
    """crr_sem of ``obj`` (a Dataset, or the error DataArray itself) as an array reshaped
    to ``shape``; None when there is none."""
    sem = analysis.sem_variable(obj) if hasattr(obj, "data_vars") else obj
    if sem is None:
        return None
    values = np.asarray(sem.values, dtype=float)
    return values.reshape(shape) if shape is not None else values


def _points(ax, x, y, yerr, fmt, **style):
    """Markers (and lines) with error bars of ``yerr`` where it is finite, else plain.

    Error bars are the one-standard-error bars of crr_sem: a NaN error (no error bar
    for that profile) draws nothing, and without any finite error the call is a plain
    ``plot``, so figures of results without crr_sem look as they always did.
    """
    if yerr is not None and np.isfinite(yerr).any():
        return ax.errorbar(x, y, yerr=np.where(np.isfinite(yerr), yerr, np.nan), fmt=fmt,
                           capsize=2.0, elinewidth=0.8, **style)
    return ax.plot(x, y, fmt, **style)


# Label offsets [points] tried in turn, so labels of close points do not overlap.
_OFFSETS = ((4, 4), (4, -11), (-6, 8), (-6, -13), (6, 14), (6, -20), (-10, 18), (-10, -24))


def _annotate_points(ax, x, y, names):
    """Name each finite point; a label is moved to the first offset of _OFFSETS whose
    box (about 5 points a character, 10 high, on a 300 x 220 point axes) is clear of
    the labels already placed."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.any():
        return
    span_x = max(float(np.ptp(x[ok])), 1e-300) * 1.3
    span_y = max(float(np.ptp(y[ok])), 1e-300) * 1.3
    placed = []  # label boxes in points: (x0, y0, x1, y1)
    for xi, yi, name in sorted(zip(x[ok], y[ok], names), key=lambda t: (t[0], t[1])):
        px, py = xi / span_x * 300.0, yi / span_y * 220.0
        width = 5.0 * len(str(name))
        for dx_, dy_ in _OFFSETS:
            x0 = px + dx_ if dx_ >= 0 else px + dx_ - width
            box = (x0, py + dy_, x0 + width, py + dy_ + 10.0)
            if not any(box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3]
                       for b in placed):
                break
        placed.append(box)
        ax.annotate(str(name), (xi, yi), textcoords="offset points",
                    xytext=(box[0] - px, dy_), fontsize=8)


def crr_mpd(ds, sel=None, *, measured=None, measured_label="measured Crr", path=None):
    """Crr against MPD with the least-squares line and its R^2 (paper Figure 6).

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result.
    sel : dict, optional
        The cell (see :func:`default_cell`).
    measured : dict, optional
        Measured Crr per profile or surface; adds a panel of measured Crr against MPD
        (paper Figure 7).
    measured_label : str
        Name of the measured values in labels (e.g. ``"Crr_WS"``).
    path : str or Path, optional
        Write ``path.png`` and ``path.svg``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    cell = default_cell(ds, sel)
    one = _select(ds, cell)
    panels = 2 if measured is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(5.2 * panels, 4.2), squeeze=False)
    ax = axes[0, 0]
    mpd = one["mpd"].values
    crr = one["crr"].values
    fit = analysis.texture_regression(one)
    sem = _sem_values(one, crr.shape)
    _points(ax, mpd * 1e3, crr, sem, "o", color="C0",
            label="model (RRM)" + (r" $\pm$ crr_sem" if sem is not None
                                   and np.isfinite(sem).any() else ""))
    _annotate_points(ax, mpd * 1e3, crr, one["profile"].values)
    if np.isfinite(fit.r2):
        _fit_line(ax, mpd, crr, fit, "C0", "", scale_x=1e3)
    ax.set_xlabel("MPD [mm]")
    ax.set_ylabel("Crr, model")
    ax.set_title("Model Crr against MPD", fontsize=10)
    ax.margins(0.12)
    ax.legend(fontsize=8, loc="upper left")
    if measured is not None:
        ax2 = axes[0, 1]
        mpd_b, meas, by = analysis.align_measured(one, measured, "mpd", None)
        x = mpd_b.values
        fit2 = analysis.regress(meas, {"mpd": mpd_b}, dim=by, response="measured")
        ax2.plot(x * 1e3, meas.values, "s", color="C1", label=measured_label)
        _annotate_points(ax2, x * 1e3, meas.values, meas[by].values)
        if np.isfinite(fit2.r2):
            _fit_line(ax2, x, meas.values, fit2, "C1", "", scale_x=1e3)
        ax2.set_xlabel("MPD [mm]")
        ax2.set_ylabel(measured_label)
        ax2.set_title(f"{measured_label} against MPD", fontsize=10)
        ax2.margins(0.12)
        ax2.legend(fontsize=8, loc="upper left")
    for a in axes.ravel():
        a.grid(alpha=0.3)
    fig.suptitle(_title_of(ds, cell), fontsize=9)
    fig.tight_layout()
    return _finish(fig, path)


_MEASURES = {"mpd": ("MPD [mm]", 1e3), "etd": ("ETD [mm]", 1e3), "rsk": ("skewness Rsk", 1.0),
             "rku": ("kurtosis Rku", 1.0), "rms_slope": ("RMS slope", 1.0),
             "rq": ("Rq [mm]", 1e3)}


def crr_texture(ds, measure="rsk", sel=None, *, path=None):
    """Crr against one texture measure, coloured by surface (profile_set), with the fit.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result.
    measure : str
        ``mpd``, ``etd``, ``rsk``, ``rku``, ``rms_slope`` or ``rq``.
    sel : dict, optional
        The cell.
    path : str or Path, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    if measure not in ds or "profile" not in ds[measure].dims:
        known = [m for m in _MEASURES if m in ds] or list(_MEASURES)
        close = difflib.get_close_matches(str(measure), known, n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise RRMError(f"texture measure {measure!r} is not in the result{hint}; the "
                       f"result has {', '.join(known)}.")
    label, scale = _MEASURES.get(measure, (measure, 1.0))
    cell = default_cell(ds, sel)
    one = _select(ds, cell)
    x = one[measure].values
    y = one["crr"].values.reshape(x.size, -1)[:, 0]
    sem = _sem_values(one, (x.size, -1))
    sem = sem[:, 0] if sem is not None else None
    sets = analysis.surface_labels(one) or [str(p) for p in one["profile"].values]
    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    for i, group in enumerate(dict.fromkeys(sets)):
        mask = np.array([s == group for s in sets])
        _points(ax, x[mask] * scale, y[mask], sem[mask] if sem is not None else None, "o",
                color=f"C{i % 10}", label=group)
    fit = analysis.texture_regression(one, (measure,))
    if np.isfinite(fit.r2):
        _fit_line(ax, x, y, fit, "0.3", "all profiles: ", scale_x=scale)
    ax.set_xlabel(label)
    ax.set_ylabel("Crr, model")
    ax.set_title(_title_of(ds, cell), fontsize=9)
    ax.margins(0.08)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return _finish(fig, path)


def crr_measured(ds, measured, sel=None, *, measured_label="measured Crr", path=None):
    """Model Crr against measured Crr, with the fit line, R^2 and a 1:1 line (Figure 5)."""
    cell = default_cell(ds, sel)
    one = _select(ds, cell)
    c = analysis.correlate(one, measured)
    fig, ax = plt.subplots(figsize=(5.4, 4.4))
    x, y = c.measured.values, c.model.values
    _points(ax, x, y, _sem_values(c.model_sem), "o", color="C0",
            label=f"model against {measured_label}")
    _annotate_points(ax, x, y, c.measured[c.by].values)
    xs = np.linspace(np.nanmin(x), np.nanmax(x), 50)
    ax.plot(xs, float(c.intercept) + float(c.slope) * xs, "--", color="C0", lw=1.2,
            label=f"fit, $R^2$ = {float(c.r2):.3f}")
    lo = min(np.nanmin(x), np.nanmin(y))
    hi = max(np.nanmax(x), np.nanmax(y))
    ax.plot([lo, hi], [lo, hi], ":", color="0.5", lw=1, label="1:1")
    ax.set_xlabel(measured_label)
    ax.set_ylabel("Crr, model")
    ax.set_title(_title_of(ds, cell), fontsize=9)
    ax.margins(0.12)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return _finish(fig, path)


def crr_parameters(ds, sel=None, *, parameters=None, path=None):
    """Crr against each swept parameter, one line per profile, the others at the cell.

    Parameters
    ----------
    ds : xarray.Dataset
        A grid result.
    sel : dict, optional
        Values of the parameters held fixed in each panel (default: middle of the axis).
    parameters : sequence of str, optional
        Default: every numeric swept dim with >= 2 values.
    path : str or Path, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    crr = ds["crr"]
    if "point" in crr.dims:
        raise RRMError("crr-params needs a grid result; a points sweep has no axes.")
    if parameters is None:
        parameters = [d for d in analysis.parameter_dims(crr)
                      if analysis.is_numeric(crr[d]) and crr.sizes[d] > 1]
    if not parameters:
        raise RRMError("the result has no swept numeric parameter with >= 2 values.")
    cell = default_cell(ds, sel)
    n = len(parameters)
    cols = min(n, 3)
    rows = -(-n // cols)
    sem = analysis.sem_variable(ds)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.8 * rows), squeeze=False)
    for ax, p in zip(axes.ravel(), parameters):
        others = {k: v for k, v in cell.items() if k != p}
        line = analysis.select_cell(crr, others)
        err = analysis.select_cell(sem, others) if sem is not None else None
        x = line[p].values.astype(float)
        for name in line["profile"].values:
            _points(ax, x, line.sel(profile=name).values,
                    _sem_values(err.sel(profile=name)) if err is not None else None, "o-",
                    ms=3, lw=1.2, label=str(name))
        if np.all(x > 0) and (analysis.axis_transform(x) == "log" or x.max() / x.min() >= 10):
            ax.set_xscale("log")
        elif np.all(x >= 0) and x.max() / max(x[x > 0].min(), 1e-300) >= 100:
            ax.set_xscale("symlog", linthresh=float(x[x > 0].min()))
        else:
            ax.xaxis.set_major_locator(MaxNLocator(nbins=5))
        ax.set_xlabel(_label(p))
        ax.set_ylabel("Crr")
        ax.set_title(_title_of(ds, others, width=PANEL_TITLE_CHARS), fontsize=8)
        ax.grid(alpha=0.3, which="both")
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    fig.legend(handles, labels, title="profile", loc="center left",
               bbox_to_anchor=(1.0, 0.5), fontsize=8)
    fig.tight_layout()
    return _finish(fig, path)


def _profile_choice(ds, profile):
    names = [str(p) for p in ds["profile"].values]
    if profile is None:
        return names[-1]
    if str(profile) not in names:
        raise RRMError(f"profile {profile!r} is not in the result; profiles: {', '.join(names)}.")
    return str(profile)


def contact(ds, profile=None, sel=None, *, step=None, path=None):
    """The profile, its contact window and the pressure under the tire at one step.

    The cell is re-simulated (:func:`rrm_fast.simulate.contact_forces`, the numpy
    reference) from the heights ``z`` stored in the result.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result holding ``z`` and ``dx``.
    profile : str, optional
        Default: the last profile.
    sel : dict, optional
        The cell.
    step : int, optional
        Time step; default the middle of the profile.
    path : str or Path, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .model import contact_forces

    profile = _profile_choice(ds, profile)
    cell = default_cell(ds, sel)
    cell.pop("mu_loc", None)
    z, dx = analysis.profile_heights(ds, profile)
    if z.ndim == 2:
        raise RRMError(areal_note(profile, z.shape[0]))
    kwargs = analysis.cell_parameters(_point(ds, cell), _no_point(cell))
    out = contact_forces(z, dx, step, **kwargs)
    step = out["step"]
    x_mm = np.arange(z.size) * dx * 1e3
    xw = out["x"] * 1e3
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.0),
                             gridspec_kw={"height_ratios": [1.0, 1.4, 1.2]})
    ax = axes[0]
    ax.plot(x_mm, z * 1e3, lw=0.6, color="0.3")
    ax.axvspan(xw[0], xw[-1], color="C1", alpha=0.3, label="contact window")
    ax.set_xlabel("x along the profile [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title(f"profile {profile}: {z.size * dx * 1e3:.0f} mm, tire at step {step}",
                 fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    ax = axes[1]
    ax.plot(xw, out["road"] * 1e3, color="0.2", lw=1.0, label="road z")
    # The tread's undeformed surface in road heights is h_k - delta: slot k is
    # compressed by the road wherever z is above it (MODEL.md step 2, g_k > w_free).
    ax.plot(xw, out["tire"] * 1e3, color="C0", lw=1.2, label="undeformed tread surface")
    touching = out["force"] > 0
    ax.fill_between(xw, out["tire"] * 1e3, out["road"] * 1e3, where=touching,
                    color="C1", alpha=0.5, step="mid", label="in contact (F > 0)")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("height [mm]")
    ax.set_title("contact window: road and tread", fontsize=9)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=3)
    ax = axes[2]
    ax.fill_between(xw, out["pressure"] / 1e6, step="mid", color="C3", alpha=0.6)
    ax.plot(xw, out["pressure"] / 1e6, drawstyle="steps-mid", color="C3", lw=0.8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("pressure [MPa]")
    frac = touching.mean()
    ax.set_title(f"pressure under the tire ({frac:.0%} of the slots in contact, "
                 f"sum F = {out['force'].sum():.1f} N)", fontsize=9)
    for a in axes:
        a.grid(alpha=0.3)
    fig.suptitle(_title_of(ds, cell), fontsize=9)
    fig.tight_layout()
    return _finish(fig, path)


def areal_rows(ds, profile) -> int:
    """The number of rows of an areal profile of a result, 0 for a line profile."""
    names = [str(p) for p in ds["profile"].values]
    if str(profile) not in names or "dy" not in ds or "n_rows" not in ds:
        return 0
    one = ds.isel(profile=names.index(str(profile)))
    return int(one["n_rows"]) if np.isfinite(float(one["dy"])) else 0


def areal_note(profile, rows) -> str:
    """Why the contact plot does not draw an areal profile."""
    return (f"profile {profile!r} is an areal strip of {rows} rows: the contact plot "
            "draws a line profile (its pressure under a 1-D tire); choose a line profile, "
            "or see crr-t for the areal cell.")


def _point(ds, cell):
    return ds.isel(point=int(cell["point"])) if "point" in cell else ds


def _no_point(cell):
    return {k: v for k, v in cell.items() if k != "point"}


def crr_series(ds, profile=None, sel=None, *, path=None):
    """Crr_n at each step along the profile, with the warm-up and the mean (re-simulated).

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result holding ``z`` and ``dx``.
    profile : str, optional
        Default: the last profile.
    sel : dict, optional
        The cell; ``mu_loc`` unset plots every mu_loc of the result.
    path : str or Path, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    profile = _profile_choice(ds, profile)
    cell = default_cell(ds, sel)
    if sel is None or "mu_loc" not in sel:
        cell.pop("mu_loc", None)
    out = analysis.simulate_cell(_point(ds, cell), profile, _no_point(cell), timeseries=True)
    z, dx = analysis.profile_heights(ds, profile)
    x_mm = out["x"].values * 1e3
    n_warm = int(out.attrs["n_warm"])
    fig, axes = plt.subplots(2, 1, figsize=(8.0, 6.0), sharex=True,
                             gridspec_kw={"height_ratios": [2.0, 1.0]})
    ax = axes[0]
    sems = _sem_values(out)
    for i, mu in enumerate(np.atleast_1d(out["mu_loc"].values)):
        series = out["crr_t"].isel(mu_loc=i).values
        mean = float(np.atleast_1d(out["crr"].values)[i])
        sem = float(np.atleast_1d(sems)[i]) if sems is not None else np.nan
        text = rf" $\pm$ {sem:.2g}" if np.isfinite(sem) else ""
        ax.plot(x_mm, series, lw=0.6, color=f"C{i}", alpha=0.8,
                label=rf"$\mu_{{loc}}$ = {mu:.3g}: Crr = {mean:.4g}{text}")
        ax.hlines(mean, x_mm[n_warm], x_mm[-1], colors=f"C{i}", linestyles="--", lw=1.2)
        if np.isfinite(sem):  # the mean's error bar (crr_sem), over the averaged steps
            ax.fill_between([x_mm[n_warm], x_mm[-1]], mean - sem, mean + sem,
                            color=f"C{i}", alpha=0.25, lw=0)
    ax.axvspan(x_mm[0], x_mm[n_warm], color="0.85", label=f"warm-up ({n_warm} steps, "
               "discarded)")
    ax.set_ylabel("Crr$_n$")
    ax.set_title(f"profile {profile}: {_title_of(ds, cell)}", fontsize=9)
    ax.legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.07), ncol=2)
    ax = axes[1]
    if z.ndim == 2:  # an areal strip: every row faint, their mean in dark grey
        x_road = np.arange(z.shape[1]) * dx * 1e3
        ax.plot(x_road, z.T * 1e3, lw=0.4, color="0.75")
        ax.plot(x_road, z.mean(axis=0) * 1e3, lw=0.6, color="0.2")
        ax.set_title(f"areal strip of {z.shape[0]} rows (grey; their mean dark); "
                     "Crr is the whole strip's", fontsize=8)
    else:
        ax.plot(np.arange(z.size) * dx * 1e3, z * 1e3, lw=0.6, color="0.3")
    ax.set_xlabel("tire-centre position x [mm]")
    ax.set_ylabel("road z [mm]")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return _finish(fig, path)


# name on the command line -> plot function
PLOTS = {
    "crr-mpd": crr_mpd,
    "crr-measured": crr_measured,
    "crr-texture": crr_texture,
    "crr-params": crr_parameters,
    "contact": contact,
    "crr-t": crr_series,
}
