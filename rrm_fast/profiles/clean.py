"""Cleaning of measured profiles: from scattered laser readings to a uniform grid.

Each step takes positions ``x`` [m] and heights ``z`` [m] (NaN marks a laser dropout)
and returns the new arrays with a :class:`~rrm_fast.profiles.profile.CleaningStep` that
says how many points it touched. :func:`clean` chains them in the order of MODEL.md
("Inputs") and ISO 13473-1: sort, cut reference plates, interpolate dropouts, remove
spikes (Annex E), resample to a uniform spacing, detrend by least squares. Which steps run,
and with what thresholds, is a :class:`CleaningOptions`.

Loud cleaning: a step that moves, merges, removes or replaces more than
:data:`LOUD_FRACTION` (10 %) of the samples it is given raises a
:class:`~rrm_fast.errors.CleaningWarning` naming the file, the step, the count and the
likely fix (wrong column units, a wrong threshold). ``resample`` and ``detrend`` touch
every sample by design and ``cut_range`` removes exactly what the user asked for, so
they never warn (:data:`QUIET_STEPS`). The counts of every step are in
:attr:`Profile.cleaning_counts <rrm_fast.profiles.Profile.cleaning_counts>`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
import warnings
from collections.abc import Mapping

import numpy as np

from rrm_fast.errors import CleaningWarning, ProfileError
from rrm_fast.profiles import naming
from rrm_fast.profiles.profile import CleaningStep, real_heights

__all__ = [
    "CleaningOptions",
    "clean",
    "sort_by_distance",
    "find_plates",
    "cut_plates",
    "cut_range",
    "interpolate_dropouts",
    "fill_gaps",
    "spike_mask",
    "despike",
    "resample_uniform",
    "detrend",
    "loud_steps",
    "PLATE_BUFFER",
    "LOUD_FRACTION",
    "QUIET_STEPS",
]

#: Distance kept clear of a reference plate's edge [m] (the CAPTIF instrument's 2 mm).
PLATE_BUFFER = 2e-3

#: A cleaning step that touches more than this fraction of the samples it is given warns
#: (:class:`~rrm_fast.errors.CleaningWarning`) [1]. 10 % is ISO 13473-1's dropout limit of
#: a valid segment; a sound laser scan stays below it (the bundled CAPTIF scans lose 5-7 %
#: to dropouts and 5-6 % to their reference plates, which must stay quiet for a warning to
#: mean something), while a misread file (wrong units, wrong threshold) touches far more.
LOUD_FRACTION = 0.10

#: Steps that never warn: they touch every sample by design (``resample``: the new grid,
#: ``detrend``: the least-squares line) or remove exactly the range the user gave
#: (``cut_range``).
QUIET_STEPS = ("cut_range", "resample", "detrend")

# Metadata of the options whose values are lengths [m] (a command line may take them in mm).
_LENGTH = {"unit": "m"}


@dataclasses.dataclass(frozen=True)
class CleaningOptions:
    """Which cleaning steps :func:`clean` runs, and their thresholds.

    The defaults are those of :func:`~rrm_fast.profiles.load_profile`. Every step can be
    switched off; a step that is off is reported with 0 points touched. The values are
    checked when the options are made (:meth:`validate`). Make them with keywords,
    ``CleaningOptions(spike_alpha=6.0)``, or from a mapping with :meth:`from_mapping`
    (unknown names are a ProfileError); change some with :meth:`replace`.

    Parameters
    ----------
    sort : bool
        Sort by distance and merge repeated positions (False: decreasing or repeated
        distance is an error).
    cut_plates : bool or None
        Cut the reference plates at the ends (heights above ``plate_threshold``). None:
        cut when ``plate_threshold`` is given; load_profile also cuts CAPTIF files'
        plates (threshold 30 mm).
    plate_threshold : float or None
        Heights above this at the ends are plates [m].
    x_range : (float, float) or None
        Keep only ``start <= x <= end`` [m], after cutting the plates.
    interpolate_dropouts : bool
        Fill NaN heights, linear inside, nearest at the ends (False: a NaN is an error).
    max_dropout : float
        Largest allowed fraction of dropouts in the part kept after cutting [1].
    despike : bool
        Replace spikes (ISO 13473-1 Annex E) by interpolation.
    spike_alpha : float
        Spike threshold factor alpha [1]: a jump of alpha times the spacing between
        neighbours is a spike (6 for chipseal, as the CAPTIF software uses).
    resample : bool
        Resample linearly to a uniform spacing (False: uneven spacing is an error).
    dx : float or None
        Spacing of the uniform grid [m]; None: the median spacing.
    detrend : bool
        Subtract the least-squares line a + b x.
    """

    sort: bool = True
    cut_plates: bool | None = None
    plate_threshold: float | None = dataclasses.field(default=None, metadata=_LENGTH)
    x_range: tuple[float, float] | None = dataclasses.field(default=None, metadata=_LENGTH)
    interpolate_dropouts: bool = True
    max_dropout: float = 0.2
    despike: bool = True
    spike_alpha: float = 3.0
    resample: bool = True
    dx: float | None = dataclasses.field(default=None, metadata=_LENGTH)
    detrend: bool = True

    def __post_init__(self):
        self.validate()
        # Canonical types, so that equal options compare (and hash) equal: 6 and 6.0,
        # numpy and Python bools, a list and a tuple for x_range.
        for name in self.fields():
            v = getattr(self, name)
            if isinstance(v, (bool, np.bool_)):
                v = bool(v)
            elif isinstance(v, numbers.Real):
                v = float(v)
            elif v is not None:
                v = tuple(float(e) for e in v)
            object.__setattr__(self, name, v)

    @classmethod
    def fields(cls) -> tuple:
        """The option names, in the order of the cleaning chain."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def lengths(cls) -> tuple:
        """The names of the options whose values are lengths [m]."""
        return tuple(f.name for f in dataclasses.fields(cls) if f.metadata.get("unit") == "m")

    @classmethod
    def from_mapping(cls, mapping=None, /, **options) -> CleaningOptions:
        """The defaults with the options of ``mapping`` and the keywords applied.

        Parameters
        ----------
        mapping : Mapping, optional
            Option name -> value (e.g. a config entry's cleaning options).
        **options
            More options; they win over ``mapping``.

        Raises
        ------
        rrm_fast.errors.ProfileError
            An unknown option name (the known ones are listed) or a bad value.
        """
        return cls().replace(mapping, **options)

    def replace(self, mapping=None, /, **changes) -> CleaningOptions:
        """A copy with the options of ``mapping`` and the keywords changed.

        Raises
        ------
        rrm_fast.errors.ProfileError
            An unknown option name (the known ones are listed) or a bad value.
        """
        if mapping is not None and not isinstance(mapping, Mapping):
            raise ProfileError(
                f"cleaning options must be a mapping of option names to values, got "
                f"{type(mapping).__name__}; pass a dict or keywords."
            )
        changes = {**(mapping or {}), **changes}
        for name in changes:
            if name not in self.fields():
                near = difflib.get_close_matches(str(name), self.fields(), n=1)
                hint = f"did you mean {near[0]!r}? " if near else ""
                raise ProfileError(
                    f"unknown cleaning option {name!r}; {hint}the options are "
                    f"{', '.join(self.fields())}."
                )
        return dataclasses.replace(self, **changes) if changes else self

    def validate(self) -> None:
        """Check every value (done when the options are made).

        Raises
        ------
        rrm_fast.errors.ProfileError
            Naming the first bad option, its value and what is allowed.
        """
        for option in ("sort", "cut_plates", "interpolate_dropouts", "despike", "resample", "detrend"):
            v = getattr(self, option)
            auto = option == "cut_plates" and v is None
            _require(auto or isinstance(v, (bool, np.bool_)), option, v,
                     "True or False" + (" (or None: automatic)" if option == "cut_plates" else ""))
        _require(self.plate_threshold is None or _finite(self.plate_threshold), "plate_threshold",
                 self.plate_threshold, "a finite height [m] or None", "a finite height [mm]")
        r = self.x_range
        pair = isinstance(r, (tuple, list, np.ndarray)) and len(r) == 2 and all(map(_finite, r))
        _require(r is None or (pair and r[0] < r[1]), "x_range", r,
                 "(start, end) with start < end [m], or None", "START END with START < END [mm]")
        _require(_finite(self.max_dropout) and 0 <= self.max_dropout <= 1, "max_dropout",
                 self.max_dropout, "a fraction in [0, 1]")
        _require(_finite(self.spike_alpha) and self.spike_alpha > 0, "spike_alpha",
                 self.spike_alpha, "a positive factor [1] (ISO 13473-1 Annex E uses 3)")
        _require(self.dx is None or (_finite(self.dx) and self.dx > 0), "dx", self.dx,
                 "a positive spacing [m], or None (the median spacing)",
                 "a positive spacing [mm] (leave --dx out for the median spacing)")

    @property
    def texture_spike_alpha(self) -> float | None:
        """Spike threshold alpha [1] for the ISO chain of the texture measures.

        ``spike_alpha``, or None when ``despike`` is off: a profile's MPD treats spikes as
        its cleaning did (:func:`~rrm_fast.profiles.texture_measures` takes it).
        """
        return self.spike_alpha if self.despike else None


def _finite(v) -> bool:
    """A real number (not a bool), finite."""
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) and math.isfinite(v)


def _require(ok, option, value, allowed, cli_allowed=None):
    if not ok:
        raise ProfileError(naming.choose(
            f"cleaning option {option} = {value!r} must be {allowed}.",
            cli=f"{naming.setting(option, value)} must be {cli_allowed or allowed}.",
        ))


def sort_by_distance(x, z, *, sort=True, label="profile"):
    """Put the samples in increasing distance and average samples at the same distance.

    Parameters
    ----------
    x, z : numpy.ndarray
        Positions [m] and heights [m].
    sort : bool
        False: decreasing or repeated positions are an error instead.
    label : str
        Name of the input in error messages.

    Returns
    -------
    x, z : numpy.ndarray
    steps : list of CleaningStep
        ``sort`` (points moved) and ``duplicates`` (points merged away).
    """
    steps = []
    increasing = np.all(np.diff(x) > 0)
    if not sort:
        if not increasing:
            i = int(np.argmax(np.diff(x) <= 0)) + 1
            raise ProfileError(
                f"{label}: distance does not increase at sample {i} "
                f"(x = {x[i - 1]!r} then {x[i]!r} m); {naming.use('sort', True)} to sort it."
            )
        return x, z, [CleaningStep("sort", 0, "off; distances already increasing", x.size)]
    order = np.argsort(x, kind="stable")
    moved = int(np.count_nonzero(order != np.arange(x.size)))
    x, z = x[order], z[order]
    steps.append(CleaningStep("sort", moved, f"{moved} points moved into increasing distance", x.size))
    uniq, start, counts = np.unique(x, return_index=True, return_counts=True)
    given = x.size
    merged = int(x.size - uniq.size)
    if merged:
        # Mean of the finite heights at each repeated position; all-NaN stays a dropout.
        finite = np.isfinite(z)
        sums = np.add.reduceat(np.where(finite, z, 0.0), start)
        nfin = np.add.reduceat(finite.astype(np.int64), start)
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(nfin > 0, sums / np.maximum(nfin, 1), np.nan)
        x = uniq
    steps.append(
        CleaningStep("duplicates", merged, f"{merged} repeated positions merged (mean height)", given)
    )
    return x, z, steps


def find_plates(x, z, threshold, *, buffer=PLATE_BUFFER):
    """Find the reference plates at the ends of a scan: heights above ``threshold``.

    The usable profile starts ``buffer`` past the first sample after the plate of the first
    half and ends ``buffer`` before the last sample ahead of the plate of the second half
    (the CAPTIF instrument software's rule). A
    dropout inside a plate keeps the height before it (the laser loses the plate edge).

    Parameters
    ----------
    x, z : numpy.ndarray
        Sorted positions [m] and heights [m] (NaN = dropout).
    threshold : float
        Height above which a sample is a plate [m].
    buffer : float
        Clearance from the plate edge [m].

    Returns
    -------
    start, end : float or None
        Keep ``start <= x < end`` [m]; None where there is no plate at that end.
    """
    filled = _forward_fill(z)
    plate = filled > threshold
    half = int(np.ceil(x.size / 2))
    first = np.flatnonzero(plate[:half])
    second = np.flatnonzero(plate[half:])
    start = end = None
    if first.size and first[-1] + 1 < x.size:
        start = float(x[first[-1] + 1] + buffer)
    if second.size and half + second[0] >= 1:
        end = float(x[half + second[0] - 1] - buffer)
    return start, end


def cut_plates(x, z, threshold, *, buffer=PLATE_BUFFER, label="profile"):
    """Remove the reference plates found by :func:`find_plates`.

    Returns
    -------
    x, z : numpy.ndarray
    step : CleaningStep
        ``cut_plates``: number of samples removed.
    """
    start, end = find_plates(x, z, threshold, buffer=buffer)
    keep = np.ones(x.size, dtype=bool)
    # A 1 pm tolerance so that a sample exactly at the edge (in the file's mm) is treated
    # the same whatever the rounding of the conversion to metres.
    if start is not None:
        keep &= x >= start - 1e-12
    if end is not None:
        keep &= x < end - 1e-12
    removed = int(np.count_nonzero(~keep))
    where = (
        f"kept {_mm(start) if start is not None else 'start'} to "
        f"{_mm(end) if end is not None else 'end'} (plates: heights > {_mm(threshold)})"
    )
    if np.count_nonzero(keep) < 2:
        raise ProfileError(
            f"{label}: cutting reference plates (heights > {_mm(threshold)}) leaves no "
            f"profile; raise {naming.name('plate_threshold')} or {naming.use('cut_plates', False)}."
        )
    return x[keep], z[keep], CleaningStep("cut_plates", removed, where, x.size)


def cut_range(x, z, x_range, *, label="profile"):
    """Keep only ``x_range[0] <= x <= x_range[1]`` [m].

    Returns
    -------
    x, z : numpy.ndarray
    step : CleaningStep
        ``cut_range``: number of samples removed.
    """
    lo, hi = (float(v) for v in x_range)
    if not lo < hi:
        raise ProfileError(f"{label}: x_range {x_range!r} must be (start, end) with start < end [m].")
    keep = (x >= lo) & (x <= hi)
    if np.count_nonzero(keep) < 2:
        raise ProfileError(naming.choose(
            f"{label}: x_range ({lo!r}, {hi!r}) m keeps fewer than 2 samples of a profile "
            f"spanning {x[0]!r}..{x[-1]!r} m; give a range inside it (in metres).",
            cli=f"{label}: {naming.setting('x_range', (lo, hi))} keeps fewer than 2 samples of a profile "
                f"spanning {_mm(x[0])} to {_mm(x[-1])}; give a range inside it (in mm).",
        ))
    removed = int(np.count_nonzero(~keep))
    return x[keep], z[keep], CleaningStep("cut_range", removed, f"kept {_mm(lo)} to {_mm(hi)}", x.size)


def fill_gaps(x, z):
    """Fill NaN heights: linear inside the profile, the nearest valid height at the ends.

    Parameters
    ----------
    x, z : numpy.ndarray
        Positions [m] and heights [m], at least one finite.

    Returns
    -------
    numpy.ndarray
        Heights without NaN (a new array).
    """
    bad = np.isnan(z)
    if not bad.any():
        return z.copy()
    good = ~bad
    out = z.copy()
    # np.interp holds the end values outside the valid range: "nearest" at both ends.
    out[bad] = np.interp(x[bad], x[good], z[good])
    return out


def interpolate_dropouts(x, z, *, max_dropout=0.2, label="profile"):
    """Interpolate over laser dropouts (NaN heights), refusing too holey a profile.

    Parameters
    ----------
    x, z : numpy.ndarray
        Sorted positions [m] and heights [m].
    max_dropout : float
        Largest allowed fraction of dropouts [1] (of the samples kept after cutting).
    label : str
        Name of the input in error messages.

    Returns
    -------
    z : numpy.ndarray
        Filled heights.
    mask : numpy.ndarray of bool
        True where a dropout was filled.
    step : CleaningStep
        ``dropouts``: number of samples filled.
    """
    mask = np.isnan(z)
    n_bad = int(np.count_nonzero(mask))
    if n_bad == z.size:
        raise ProfileError(
            f"{label}: every height is NaN (all {z.size} samples are dropouts); "
            "check the height column and the file."
        )
    fraction = n_bad / z.size
    if fraction > max_dropout:
        raise ProfileError(
            f"{label}: {100 * fraction:.1f} % of the heights are dropouts, above the "
            f"allowed {100 * max_dropout:.1f} %; raise {naming.name('max_dropout')} or use a better scan."
        )
    filled = fill_gaps(x, z)
    step = CleaningStep(
        "dropouts", n_bad, f"{n_bad} dropouts ({100 * fraction:.2f} %) filled, linear inside, nearest at the ends",
        z.size,
    )
    return filled, mask, step


def spike_mask(z, spacing, alpha):
    """Spikes per ISO 13473-1 Annex E: both samples of a jump of ``alpha * spacing`` or more.

    Parameters
    ----------
    z : numpy.ndarray
        Heights [m] without NaN.
    spacing : float
        Sampling interval [m] (the mean spacing for an uneven profile).
    alpha : float
        Threshold factor [1]: a jump between neighbours of at least ``alpha * spacing``
        (a slope of ``alpha``) marks both neighbours as spikes.

    Returns
    -------
    numpy.ndarray of bool
    """
    # The 1e-9 lets a jump of exactly alpha * spacing count despite rounding (in mm the
    # instrument software rounds the threshold to 1e-6 mm for the same reason).
    jump = np.abs(np.diff(z)) >= alpha * spacing * (1.0 - 1e-9)
    mask = np.zeros(z.size, dtype=bool)
    mask[1:] |= jump
    mask[:-1] |= jump
    return mask


def despike(x, z, *, alpha=CleaningOptions.spike_alpha, label="profile"):
    """Replace spikes (:func:`spike_mask`) by interpolation, as for dropouts.

    Returns
    -------
    z : numpy.ndarray
    mask : numpy.ndarray of bool
        True where a spike was replaced.
    step : CleaningStep
        ``spikes``: number of samples replaced.
    """
    spacing = float(np.mean(np.diff(x)))
    mask = spike_mask(z, spacing, alpha)
    n = int(np.count_nonzero(mask))
    if n == z.size:
        raise ProfileError(
            f"{label}: every sample is a spike at alpha = {alpha!r} (a jump of {_mm(alpha * spacing)} "
            f"or more between neighbours); check the column units ({naming.name('x_units')}, "
            f"{naming.name('z_units')}), raise {naming.name('spike_alpha')} or {naming.use('despike', False)}."
        )
    if n:
        z = z.copy()
        z[mask] = np.nan
        z = fill_gaps(x, z)
    return z, mask, CleaningStep(
        "spikes", n, f"{n} spike samples interpolated (alpha = {alpha:g}, jump >= {_mm(alpha * spacing)})", z.size)


def resample_uniform(x, z, dropouts=None, *, dx=None, label="profile"):
    """Linear interpolation onto ``x0 + k dx``; ``dx`` defaults to the median spacing.

    Parameters
    ----------
    x, z : numpy.ndarray
        Sorted, distinct positions [m] and finite heights [m].
    dropouts : numpy.ndarray of bool, optional
        Dropout flags at ``x``; carried to the new grid (a new sample is a dropout when
        the interpolated flag is at least one half).
    dx : float, optional
        New spacing [m].

    Returns
    -------
    z : numpy.ndarray
        Heights on the uniform grid.
    dx : float
    dropouts : numpy.ndarray of bool or None
    step : CleaningStep
        ``resample``: number of samples on the new grid (0 when the input was already
        uniform at that spacing and was kept as it is).
    """
    steps = np.diff(x)
    median = float(np.median(steps))
    new_dx = median if dx is None else float(dx)
    if not (np.isfinite(new_dx) and new_dx > 0):
        raise ProfileError(f"{label}: resampling spacing dx = {dx!r} must be a positive number [m].")
    uniform = np.all(np.abs(steps - new_dx) <= 1e-6 * new_dx)
    if uniform:
        return z.copy(), new_dx, dropouts, CleaningStep("resample", 0, f"already uniform at {_mm(new_dx)}", z.size)
    n = int(np.floor((x[-1] - x[0]) / new_dx + 1e-9)) + 1
    if n < 2:
        raise ProfileError(
            f"{label}: the resampling spacing {naming.setting('dx', new_dx)} is longer than the profile "
            f"({_mm(x[-1] - x[0])}); give a smaller {naming.name('dx')}."
        )
    xn = x[0] + np.arange(n) * new_dx
    zn = np.interp(xn, x, z)
    dn = None
    if dropouts is not None:
        dn = np.interp(xn, x, dropouts.astype(np.float64)) >= 0.5
    detail = f"spacing {_mm(steps.min())}..{_mm(steps.max())} -> uniform {_mm(new_dx)} (linear)"
    return zn, new_dx, dn, CleaningStep("resample", n, detail, n)


def detrend(z, dx):
    """Subtract the least-squares line over all samples: z <- z - (a + b x) (MODEL.md).

    A profile that is that line to rounding (the residue's RMS at most 1000 machine epsilons
    of the line's largest height) comes out as exact zeros: the residue is the rounding of
    the subtraction, not texture, and would otherwise give noise for skewness.

    Returns
    -------
    z : numpy.ndarray
    step : CleaningStep
        ``detrend``: every sample is touched; the detail gives a [m] and b [1].
    """
    x = np.arange(z.size) * dx
    b, a = np.polyfit(x, z, 1)
    line = a + b * x
    out = z - line
    detail = f"removed a = {a:.6g} m, b = {b:.6g}"
    if np.sqrt(np.mean(out**2)) <= _ROUNDING * np.abs(line).max():
        out = np.zeros_like(out)
        detail += "; the profile is that line to rounding: heights set to 0"
    return out, CleaningStep("detrend", int(z.size), detail, z.size)


def clean(x, z, options: CleaningOptions | None = None, *, label="profile", **overrides):
    """Run the cleaning chain on raw readings (see :func:`~rrm_fast.profiles.load_profile`).

    Parameters
    ----------
    x, z : numpy.ndarray
        Positions [m] (finite) and heights [m] (NaN = dropout).
    options : CleaningOptions, optional
        Which steps run and their thresholds; default ``CleaningOptions()``.
    label : str
        Name of the input in error messages.
    **overrides
        Options that replace those of ``options`` (any :class:`CleaningOptions` field,
        e.g. ``despike=False``).

    Returns
    -------
    z : numpy.ndarray
        Clean heights on the uniform grid [m].
    dx : float
        Their spacing [m].
    dropouts : numpy.ndarray of bool
        True where a height fills a dropout.
    report : tuple of CleaningStep

    Warns
    -----
    rrm_fast.errors.CleaningWarning
        For every step that touched more than :data:`LOUD_FRACTION` of its samples
        (:func:`loud_steps`), with the count and the likely fix.
    """
    opts = (CleaningOptions() if options is None else options).replace(overrides)
    x = real_heights(x, "distances", label)
    z = real_heights(z, "heights", label)
    if x.shape != z.shape or x.ndim != 1:
        raise ProfileError(
            f"{label}: distances of shape {x.shape} and heights of shape {z.shape}; give two "
            "1-D arrays of the same length."
        )
    report = []
    x, z, steps = sort_by_distance(x, z, sort=opts.sort, label=label)
    report += steps
    cut = opts.cut_plates if opts.cut_plates is not None else opts.plate_threshold is not None
    if cut:
        if opts.plate_threshold is None:
            raise ProfileError(
                f"{label}: {naming.setting('cut_plates', True)} needs {naming.name('plate_threshold')} "
                f"[{naming.length_unit()}] (heights above it at the ends are plates); give it, or use "
                f"{naming.name('x_range')}."
            )
        x, z, step = cut_plates(x, z, opts.plate_threshold, label=label)
    else:
        step = CleaningStep("cut_plates", 0, "off", x.size)
    report.append(step)
    if opts.x_range is not None:
        x, z, step = cut_range(x, z, opts.x_range, label=label)
        report.append(step)
    if x.size < 2:
        raise ProfileError(f"{label}: fewer than 2 samples left; give a longer profile.")
    if opts.interpolate_dropouts:
        z, dropouts, step = interpolate_dropouts(x, z, max_dropout=opts.max_dropout, label=label)
    else:
        dropouts = np.isnan(z)
        if dropouts.any():
            raise ProfileError(
                f"{label}: {int(dropouts.sum())} heights are NaN (dropouts) and "
                f"{naming.setting('interpolate_dropouts', False)}; interpolate them or remove them from the file."
            )
        step = CleaningStep("dropouts", 0, "off", z.size)
    report.append(step)
    if opts.despike:
        z, spikes, step = despike(x, z, alpha=opts.spike_alpha, label=label)
    else:
        step = CleaningStep("spikes", 0, "off", z.size)
    report.append(step)
    if opts.resample:
        z, dx_out, dropouts, step = resample_uniform(x, z, dropouts, dx=opts.dx, label=label)
    else:
        spacings = np.diff(x)
        dx_out = float(np.median(spacings)) if opts.dx is None else opts.dx
        if not np.all(np.abs(spacings - dx_out) <= 1e-6 * dx_out):
            raise ProfileError(
                f"{label}: spacing is not uniform ({_mm(spacings.min())}..{_mm(spacings.max())}) "
                f"and {naming.setting('resample', False)}; {naming.use('resample', True)}."
            )
        step = CleaningStep("resample", 0, "off", z.size)
    report.append(step)
    if opts.detrend:
        z, step = detrend(z, dx_out)
    else:
        step = CleaningStep("detrend", 0, "off", z.size)
    report.append(step)
    report = tuple(report)
    for step in loud_steps(report):
        warnings.warn(CleaningWarning(_loud_message(step, label, opts)), stacklevel=2)
    return z, dx_out, dropouts, report


def loud_steps(report, fraction=LOUD_FRACTION) -> list:
    """The steps of ``report`` that touched more than ``fraction`` of their samples.

    Parameters
    ----------
    report : sequence of CleaningStep
    fraction : float
        Threshold [1]; default :data:`LOUD_FRACTION`.

    Returns
    -------
    list of CleaningStep
        Steps not in :data:`QUIET_STEPS` with ``touched > fraction * samples``.
    """
    return [s for s in report
            if s.name not in QUIET_STEPS and s.samples and s.touched > fraction * s.samples]


def _loud_message(step, label, opts) -> str:
    """The warning of a loud step: what happened, how much, and what to check."""
    share = f"{step.touched} of {step.samples} samples ({100 * step.fraction:.1f} %)"
    flags = f"({naming.name('x_units')}, {naming.name('z_units')})"
    units = f"the column units {flags}"
    what = {
        "sort": f"{share} were out of distance order and were sorted; check the distance "
                f"column ({naming.use('sort', False)} to make this an error)",
        "duplicates": f"{share} repeated a distance already read and were averaged into it; "
                      f"check the distance column and {units}",
        "cut_plates": f"cutting the reference plates removed {share} ({step.detail}); check "
                      f"{naming.name('plate_threshold')} and {units}, or {naming.use('cut_plates', False)}",
        "dropouts": f"{share} were dropouts (NaN heights) and were filled by interpolation; a "
                    f"valid ISO 13473-1 segment has at most 10 % ({naming.name('max_dropout')} is the "
                    f"limit for the whole profile)",
        "spikes": f"{share} were spikes (a jump of at least alpha = {opts.spike_alpha:g} times the "
                  f"spacing, ISO 13473-1 Annex E) and were replaced by interpolation; so many "
                  f"usually means wrong column units {flags} or a texture steeper than the threshold "
                  f"allows ({naming.use('spike_alpha', 6.0)} for chipseal)",
    }.get(step.name, f"{share} were changed ({step.detail})")
    return (f"{label}: cleaning step {step.name}: {what} "
            f"(warned above {100 * LOUD_FRACTION:g} % of the samples).")


# Rounding level of a difference of floats near a value v: this many epsilons of |v|.
_ROUNDING = 1000 * np.finfo(np.float64).eps


def _forward_fill(z):
    """Replace each NaN by the last finite value before it (leading NaN stay NaN)."""
    idx = np.where(np.isnan(z), 0, np.arange(z.size))
    np.maximum.accumulate(idx, out=idx)
    out = z[idx]
    return out


def _mm(v):
    return f"{1e3 * v:.4g} mm"
