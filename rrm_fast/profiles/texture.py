"""Texture measures of a profile: MPD and ETD per ISO 13473-1 (2019), roughness, spectrum.

MPD follows the standard's own processing chain, on top of the cleaned profile:

1. resample to the standard's spacing by averaging the samples in each interval (bins
   from x = 0): 0.5 mm when the profile was measured at 0.5 mm or finer, 1.0 mm when it
   was measured coarser but at most 1 mm (:func:`iso_spacing`). The measured spacing is
   :attr:`Profile.measured_dx` (the file's, before any resampling: resampling a 2 mm scan
   to 0.05 mm adds no detail), or ``dx`` when that is coarser. ``spacing=`` overrides the
   choice: 0.5 or 1 mm is ISO; any other interval (at least the measured spacing) is
   computed too and marked non-ISO in ``note``;
2. spikes (Annex E): both neighbours of a jump of ``alpha * spacing`` or more are replaced
   by linear interpolation;
3. low-pass filter (Annex D): the 2nd-order Butterworth with its cut-off at 2.4 mm
   wavelength, applied zero-phase (forward and backward, gain ``|H|^2``);
4. 100 mm segments from the start of the profile (whole segments only); slope suppression
   by a least-squares line per segment (spot / laboratory profiles);
5. MSD = mean of the peaks of the two 50 mm halves minus the segment mean;
6. a segment is valid when at most 10 % of its samples were dropouts and at most 5 % of
   its resampled values were spikes; MPD = mean of the valid MSDs.

ETD = 0.2 mm + 0.8 MPD. The roughness measures Rq, Rsk, Rku and the RMS slope are taken
on the cleaned profile itself at its own spacing; the spectrum gives one-third-octave band
levels in the style of ISO 13473-4 (dB re 1e-6 m).

Where a measure is undefined it is NaN and :attr:`TextureMeasures.note` says why: MPD
without a valid segment (too short a profile, too many spikes or dropouts, a spacing
coarser than 1 mm), Rsk and Rku on a flat profile (Rq at rounding level,
:data:`FLAT_RQ_RELATIVE`). The measures that need no segment (Rq, Rsk, Rku, RMS slope,
the spectrum) are computed whether MPD is defined or not.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from rrm_fast.errors import ProfileError
from rrm_fast.profiles import naming
from rrm_fast.profiles.clean import CleaningOptions, fill_gaps, spike_mask
from rrm_fast.profiles.profile import Profile

__all__ = [
    "TextureMeasures",
    "texture_measures",
    "mean_profile_depth",
    "iso_spacing",
    "is_iso_spacing",
    "detail_spacing",
    "iso_resample",
    "iso_lowpass",
    "segment_msd",
    "third_octave_levels",
    "LOWPASS_CUTOFF_WAVELENGTH",
    "SEGMENT_LENGTH",
    "ISO_SPACINGS",
    "FLAT_RQ_RELATIVE",
]

#: Cut-off wavelength of the ISO 13473-1 low-pass filter [m].
LOWPASS_CUTOFF_WAVELENGTH = 2.4e-3
#: Segment (baseline) length of ISO 13473-1 [m].
SEGMENT_LENGTH = 0.1
#: Reference of the texture level, ISO 13473-4 [m].
LEVEL_REFERENCE = 1e-6
#: The resampling intervals ISO 13473-1 allows [m], finest first.
ISO_SPACINGS = (0.5e-3, 1.0e-3)
#: A profile whose Rq is at most this fraction of its spacing is flat [1]: heights a
#: billionth of the spacing (1e-12 m at 1 mm) are rounding (of detrending, of a mean), not
#: texture; Rq, the RMS slope and MPD are then 0, and Rsk and Rku undefined (NaN).
FLAT_RQ_RELATIVE = 1e-9
#: With fewer valid segments than this share of them, MPD is kept and ``note`` says from
#: how many and why the others failed [1] (a chipseal at the default spike threshold
#: keeps 1 to 10 of its 18; at spike_alpha 6, 14 to 17).
FEW_VALID = 0.5
# Rounding of heights far from zero (an undetrended profile): Rq below this many machine
# epsilons of the largest |z| is also flat.
_FLAT_EPS = 1000 * np.finfo(np.float64).eps


@dataclass(frozen=True)
class TextureMeasures:
    """Texture measures of one profile, SI units.

    Attributes
    ----------
    mpd : float
        Mean profile depth [m] (NaN when no segment is valid).
    mpd_std : float
        Sample standard deviation of the valid MSDs [m] (NaN with fewer than two).
    etd : float
        Estimated texture depth, 0.2 mm + 0.8 MPD [m].
    n_segments : int
        Whole 100 mm segments in the profile [1].
    valid_segments : int
        Segments passing the dropout and spike limits [1].
    rq : float
        Root-mean-square height about the mean [m].
    rsk : float
        Skewness mean(z^3) / Rq^3 [1]: positive for peaks, negative for pores/plateaux.
    rku : float
        Kurtosis mean(z^4) / Rq^4 [1].
    rms_slope : float
        Root-mean-square of the first differences dz/dx [1].
    dropout_fraction : float
        Fraction of the profile's samples that filled dropouts [1].
    spike_fraction : float
        Fraction of the resampled values flagged as spikes [1].
    dx : float
        Profile spacing [m].
    length : float
        Profile length [m].
    spacing : float
        Interval MPD was computed at [m]: 0.5e-3 or 1e-3 as chosen from the measured
        spacing (:func:`iso_spacing`), or the one given (``note`` says when it is not an
        ISO interval); NaN when no ISO interval applies and none was given.
    msd : tuple of float
        Mean segment depth of every segment [m].
    segment_valid : tuple of bool
        Validity of every segment.
    band_wavelengths : tuple of float
        Centre wavelengths of the one-third-octave bands [m].
    band_levels : tuple of float
        Texture level in each band [dB re 1e-6 m].
    note : str
        Why a measure is NaN, e.g. ``"MPD undefined: 0 of 0 segments valid: the profile is
        20 mm long, ..."``, or what qualifies a defined one (MPD at an interval that is not
        ISO's; MPD from fewer than :data:`FEW_VALID` of the segments, with why the others
        failed); empty when every measure is defined and plain.
    """

    mpd: float
    mpd_std: float
    etd: float
    n_segments: int
    valid_segments: int
    rq: float
    rsk: float
    rku: float
    rms_slope: float
    dropout_fraction: float
    spike_fraction: float
    dx: float
    length: float
    spacing: float
    msd: tuple
    segment_valid: tuple
    band_wavelengths: tuple
    band_levels: tuple
    note: str = ""

    def as_dict(self) -> dict:
        """The measures as a plain dict (tuples become lists), SI units."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d


def texture_measures(
    profile: Profile,
    *,
    spacing=None,
    spike_alpha=CleaningOptions.spike_alpha,
    max_segment_dropout=0.1,
    max_segment_spikes=0.05,
) -> TextureMeasures:
    """MPD, ETD (ISO 13473-1), Rq, Rsk, Rku, RMS slope and band levels of a profile.

    A measure that is undefined is NaN with the reason in ``note``; the others are still
    computed (Rq, Rsk, Rku, the RMS slope and the spectrum need no ISO segment).

    Parameters
    ----------
    profile : Profile
        A cleaned profile on a uniform grid.
    spacing : float, str or None
        The interval MPD is computed at [m], or a length with its unit (``"1 mm"``).
        None (default): chosen from the measured spacing (:func:`iso_spacing`: 0.5e-3
        when it is at most 0.5 mm, 1e-3 when at most 1 mm; coarser profiles get MPD = NaN
        with a note). A value is used as given and must be at least the measured spacing;
        one other than 0.5 or 1 mm is not ISO 13473-1, and ``note`` says so.
    spike_alpha : float or None
        Spike threshold factor alpha [1] on the resampled profile (ISO Annex E); default
        the cleaning's (:class:`~rrm_fast.profiles.CleaningOptions`); None switches spike
        handling off (``CleaningOptions.texture_spike_alpha`` follows the cleaning).
    max_segment_dropout : float
        Largest dropout ratio of a valid segment [1].
    max_segment_spikes : float
        Largest spike ratio of a valid segment [1].

    Returns
    -------
    TextureMeasures

    Raises
    ------
    rrm_fast.errors.ProfileError
        Not a Profile, or a ``spacing`` finer than the measured spacing or not a
        positive length.
    """
    if not isinstance(profile, Profile):
        raise ProfileError(f"texture_measures needs a Profile, got {type(profile).__name__}; use load_profile().")
    dx = profile.dx
    notes = []
    zc = profile.z - profile.z.mean()
    rq = float(np.sqrt(np.mean(zc**2)))
    flat = rq <= max(FLAT_RQ_RELATIVE * dx, _FLAT_EPS * float(np.abs(profile.z).max()))
    if flat:
        # Zero texture: measure exact zeros, so that nothing reports the rounding.
        profile = Profile(z=np.zeros(profile.n), dx=dx, name=profile.name, source=profile.source,
                          dropouts=profile.dropouts)
        notes.append(
            f"Rsk and Rku undefined: the profile is flat (Rq = {rq:.3g} m, at most "
            f"{FLAT_RQ_RELATIVE:g} of the spacing: rounding, not texture); Rq and the RMS "
            "slope are taken as 0"
        )
    z = profile.z
    detail = detail_spacing(profile)
    used = _spacing_for(detail, _interval(spacing), profile.name, dx)
    if used is None:
        msd, valid, spikes = np.zeros(0), np.zeros(0, bool), float("nan")
        mpd = mpd_std = float("nan")
        notes.append(f"MPD undefined: {_too_coarse(detail, dx)}")
    else:
        if not is_iso_spacing(used):
            notes.append(
                f"MPD not ISO 13473-1: computed at an interval of {used / 1e-3:.4g} mm "
                f"({naming.setting('spacing', used)}); ISO 13473-1 uses 0.5 or 1 mm"
            )
        chain = _iso_chain(profile, used, spike_alpha, max_segment_dropout, max_segment_spikes)
        msd, valid, spikes = chain["msd"], chain["valid"], chain["spike_fraction"]
        mpd, mpd_std = _mean_and_std(msd[valid])
        if not valid.any():
            notes.append("MPD undefined: " + _no_segment_reason(
                profile, chain, spike_alpha, max_segment_dropout, max_segment_spikes))
        elif few_valid(np.count_nonzero(valid), valid.size):
            notes.append(
                f"MPD from {np.count_nonzero(valid)} of {valid.size} segments only: "
                + _invalid_segments(chain, spike_alpha, max_segment_dropout,
                                    max_segment_spikes))
    if flat:
        rq, rsk, rku, rms_slope = 0.0, float("nan"), float("nan"), 0.0
    else:
        rsk = float(np.mean(zc**3) / rq**3)
        rku = float(np.mean(zc**4) / rq**4)
        rms_slope = float(np.sqrt(np.mean((np.diff(z) / dx) ** 2)))
    wl, lv = third_octave_levels(z, dx)
    drop = float(profile.dropouts.mean()) if profile.dropouts is not None else 0.0
    return TextureMeasures(
        mpd=mpd,
        mpd_std=mpd_std,
        etd=0.2e-3 + 0.8 * mpd,
        n_segments=len(msd),
        valid_segments=int(np.count_nonzero(valid)),
        rq=rq,
        rsk=rsk,
        rku=rku,
        rms_slope=rms_slope,
        dropout_fraction=drop,
        spike_fraction=spikes,
        dx=dx,
        length=profile.length,
        spacing=float("nan") if used is None else float(used),
        msd=tuple(float(v) for v in msd),
        segment_valid=tuple(bool(v) for v in valid),
        band_wavelengths=tuple(float(v) for v in wl),
        band_levels=tuple(float(v) for v in lv),
        note="; ".join(notes),
    )


def few_valid(valid_segments: int, n_segments: int) -> bool:
    """Whether an MPD from ``valid_segments`` of ``n_segments`` (at least one) is from fewer
    than :data:`FEW_VALID` of them: ``note`` then says so."""
    return 0 < valid_segments < FEW_VALID * n_segments


def detail_spacing(profile: Profile) -> float:
    """The spacing that limits a profile's detail [m]: its measured spacing or ``dx``.

    The coarser of :attr:`Profile.measured_dx` (the file's spacing before resampling) and
    ``dx``: resampling to a finer grid interpolates, it measures nothing new.
    """
    return max(float(profile.measured_dx), float(profile.dx))


def is_iso_spacing(spacing) -> bool:
    """Whether ``spacing`` [m] is one of ISO 13473-1's intervals (0.5 or 1 mm)."""
    return any(abs(float(spacing) - c) <= 1e-9 * c for c in ISO_SPACINGS)


def iso_spacing(dx, spacing=None, *, label="profile") -> float:
    """The MPD interval for a profile measured at spacing ``dx`` [m].

    Parameters
    ----------
    dx : float or Profile
        The measured spacing [m]; given a Profile (or ArealProfile), its
        :func:`detail_spacing`: the interval is chosen from the data as measured, not as
        resampled.
    spacing : float, str or None
        None: 0.5e-3 when ``dx`` is at most 0.5 mm, 1e-3 when it is at most 1 mm. A value
        [m] (or a length with its unit, ``"1 mm"``) is checked (positive, at least ``dx``)
        and returned; one other than 0.5 or 1 mm is not ISO (:func:`is_iso_spacing`).
    label : str
        The profile, for messages.

    Returns
    -------
    float
        The interval [m].

    Raises
    ------
    rrm_fast.errors.ProfileError
        ``dx`` coarser than 1 mm (no ISO interval applies), or a ``spacing`` that cannot
        be used.
    """
    if hasattr(dx, "dx"):  # a Profile (or ArealProfile): its measured spacing
        label = dx.name if label == "profile" else label
        dx = max(float(getattr(dx, "measured_dx", None) or dx.dx), float(dx.dx))
    used = _spacing_for(float(dx), _interval(spacing), label)
    if used is None:
        raise ProfileError(f"{label}: {_too_coarse(float(dx))}.")
    return used


def _resampled(detail, dx) -> str:
    """' (resampled to dx = ... mm, which adds no detail)' when the grid is finer."""
    if dx is None or dx >= detail * (1 - 1e-9):
        return ""
    return f" (resampled to dx = {dx / 1e-3:.4g} mm, which adds no detail)"


def _too_coarse(detail, dx=None) -> str:
    return (
        f"the profile was measured at a spacing of {detail / 1e-3:.4g} mm{_resampled(detail, dx)}, "
        "coarser than ISO 13473-1 allows for MPD (an interval of 0.5 mm, or 1.0 mm for a "
        "profile measured at 1 mm or finer); measure at 1 mm or finer, or "
        f"{naming.use('spacing', float(f'{detail:.6g}'))} to compute it anyway (not ISO)"
    )


def _interval(spacing):
    """``spacing`` as a positive length [m] or None; a string may carry a unit ("1 mm")."""
    if spacing is None:
        return None
    value = float("nan")
    if isinstance(spacing, str):
        from rrm_fast.errors import ParameterError
        from rrm_fast.params import quantity

        try:
            value = quantity(spacing, "m", naming.name("spacing"), "the MPD interval")
        except ParameterError as exc:
            raise ProfileError(str(exc)) from None
    elif not isinstance(spacing, (bool, np.bool_)):
        try:
            value = float(spacing)
        except (TypeError, ValueError):
            pass
    if not (np.isfinite(value) and value > 0):
        examples = naming.choose("0.0005 or 0.001 [m], or a length such as '1 mm'",
                                 cli="0.5 or 1 [mm]", config="0.0005 or 0.001 [m], or \"1 mm\"")
        raise ProfileError(
            f"{naming.setting('spacing', spacing)}: the MPD interval must be a positive length "
            f"(ISO 13473-1: {examples}; another interval gives an MPD marked not ISO)."
        )
    return value


def _spacing_for(detail, value, label, dx=None):
    """The interval to use [m]; None when ``value`` is None and ``detail`` exceeds 1 mm.

    ``detail`` is the measured spacing (:func:`detail_spacing`), ``value`` the interval
    asked for (:func:`_interval`), ``dx`` the grid's spacing (for the message).
    """
    if value is None:
        for candidate in ISO_SPACINGS:
            if detail <= candidate * (1 + 1e-9):
                return candidate
        return None
    if value < detail * (1 - 1e-9):
        fits = [c for c in ISO_SPACINGS if detail <= c * (1 + 1e-9)]
        fix = (f"{naming.use('spacing', fits[0])} (ISO allows 0.5 or 1.0 mm)" if fits
               else f"{naming.use('spacing', float(f'{detail:.6g}'))} (coarser than ISO allows)")
        auto = naming.choose(f"{naming.use('spacing', None)} to choose it from the data",
                             cli=f"leave out {naming.name('spacing')} to choose it from the data",
                             config="leave out spacing: to choose it from the data")
        raise ProfileError(
            f"{label}: the profile was measured at a spacing of {detail / 1e-3:.4g} mm"
            f"{_resampled(detail, dx)}, coarser than the interval "
            f"{naming.setting('spacing', value)}; {fix}, {auto}, or use a finer measurement."
        )
    return value


def _mean_and_std(good):
    mpd = float(good.mean()) if good.size else float("nan")
    mpd_std = float(good.std(ddof=1)) if good.size >= 2 else float("nan")
    return mpd, mpd_std


def _no_segment_reason(profile, chain, spike_alpha, max_dropout, max_spikes) -> str:
    """Why no segment is valid: '0 of N segments valid: ...' and what to do."""
    n = chain["msd"].size
    seg_mm = SEGMENT_LENGTH / 1e-3
    if n == 0:
        return (
            f"0 of 0 segments valid: the profile is {profile.length / 1e-3:.4g} mm long, "
            f"shorter than one {seg_mm:g} mm segment of ISO 13473-1; measure a longer profile "
            f"(or check {naming.name('x_units')}: distances in m read as mm are 1000 times too "
            "short)"
        )
    return f"0 of {n} segments valid: " + _invalid_segments(chain, spike_alpha, max_dropout,
                                                             max_spikes)


def _invalid_segments(chain, spike_alpha, max_dropout, max_spikes) -> str:
    """How many segments failed which limit, and what to do: '16 have more than ...'."""
    spiky = int(np.count_nonzero(chain["spike_ratio"] > max_spikes))
    holey = int(np.count_nonzero(chain["drop_ratio"] > max_dropout))
    parts = []
    if spiky:
        parts.append(f"{spiky} have more than {100 * max_spikes:g} % spikes (alpha = {spike_alpha:g})")
    if holey:
        parts.append(f"{holey} {'' if spiky else 'have '}more than {100 * max_dropout:g} % "
                     "dropouts")
    fixes = []
    if spiky:
        fixes.append(f"raise {naming.name('spike_alpha')} ({naming.setting('spike_alpha', 6.0)} "
                     f"for chipseal) or check {naming.name('z_units')}")
    if holey:
        fixes.append(f"use a scan with fewer dropouts or raise {naming.name('max_segment_dropout')}")
    return f"{', '.join(parts)}; {'; '.join(fixes)}"


def mean_profile_depth(
    profile: Profile,
    *,
    spacing=None,
    spike_alpha=CleaningOptions.spike_alpha,
    max_segment_dropout=0.1,
    max_segment_spikes=0.05,
):
    """MPD of a profile by the ISO 13473-1 chain (module docstring, steps 1-6).

    Parameters
    ----------
    profile : Profile
    spacing, spike_alpha, max_segment_dropout, max_segment_spikes
        As in :func:`texture_measures`; ``spacing=None`` chooses it with
        :func:`iso_spacing`, which raises for a profile coarser than 1 mm.

    Returns
    -------
    mpd : float
        [m], NaN when no segment is valid.
    mpd_std : float
        [m], sample standard deviation of the valid MSDs.
    msd : numpy.ndarray
        MSD of every whole segment [m].
    valid : numpy.ndarray of bool
    spike_fraction : float
        Fraction of resampled values that were spikes [1].
    """
    used = iso_spacing(detail_spacing(profile), spacing, label=profile.name)
    chain = _iso_chain(profile, used, spike_alpha, max_segment_dropout, max_segment_spikes)
    mpd, mpd_std = _mean_and_std(chain["msd"][chain["valid"]])
    return mpd, mpd_std, chain["msd"], chain["valid"], chain["spike_fraction"]


def _iso_chain(profile, spacing, spike_alpha, max_segment_dropout, max_segment_spikes) -> dict:
    """Steps 1-6 at interval ``spacing`` [m]: MSD, validity and ratios of every segment."""
    zr, bins_of_sample = iso_resample(profile.z, profile.dx, spacing, label=profile.name)
    per_segment = int(round(SEGMENT_LENGTH / spacing))
    n_seg = zr.size // per_segment
    if zr.size < 2:
        empty = np.zeros(0)
        return {"msd": empty, "valid": np.zeros(0, bool), "spike_ratio": empty,
                "drop_ratio": empty, "spike_fraction": 0.0}
    if spike_alpha is not None:
        spikes = spike_mask(zr, spacing, float(spike_alpha))
        if spikes.any() and not spikes.all():  # all spikes: nothing to fill from; all invalid
            zs = zr.copy()
            zs[spikes] = np.nan
            zr = fill_gaps(np.arange(zr.size, dtype=np.float64), zs)
    else:
        spikes = np.zeros(zr.size, dtype=bool)
    zf = iso_lowpass(zr, spacing)
    msd = segment_msd(zf[: n_seg * per_segment], per_segment)
    # Segment validity: dropout ratio on the profile's own samples, spike ratio on the
    # resampled values (ISO 13473-1, 7.3 and 7.5).
    spike_ratio = spikes[: n_seg * per_segment].reshape(n_seg, per_segment).mean(axis=1) if n_seg else np.zeros(0)
    if profile.dropouts is not None and n_seg:
        seg_of_sample = bins_of_sample // per_segment
        inside = (bins_of_sample >= 0) & (seg_of_sample < n_seg)
        counts = np.bincount(seg_of_sample[inside], minlength=n_seg)
        drops = np.bincount(seg_of_sample[inside], weights=profile.dropouts[inside], minlength=n_seg)
        drop_ratio = drops / np.maximum(counts, 1)
    else:
        drop_ratio = np.zeros(n_seg)
    valid = (drop_ratio <= max_segment_dropout) & (spike_ratio <= max_segment_spikes)
    return {"msd": msd, "valid": valid, "spike_ratio": spike_ratio, "drop_ratio": drop_ratio,
            "spike_fraction": float(spikes.mean())}


def iso_resample(z, dx, spacing, *, label="profile"):
    """Average the samples in each interval of ``spacing`` from x = 0 (whole intervals only).

    Parameters
    ----------
    z : numpy.ndarray
        Heights [m] at ``j dx``.
    dx : float
        Spacing [m].
    spacing : float
        New interval [m]; at least ``dx``.
    label : str
        The profile, for messages.

    Returns
    -------
    zr : numpy.ndarray
        Mean height in each whole interval [m].
    bin_of_sample : numpy.ndarray of int
        Interval index of every input sample (``>= zr.size`` for a partial last interval).
    """
    ratio = spacing / dx
    if ratio < 1 - 1e-9:
        _spacing_for(dx, float(spacing), label)  # raises, naming the fix
    n = z.size
    if abs(ratio - round(ratio)) <= 1e-9 * ratio:
        # Whole number of samples per interval: exact integer binning.
        r = int(round(ratio))
        bins = np.arange(n) // r
        nb = n // r
        zr = z[: nb * r].reshape(nb, r).mean(axis=1)
        return zr, bins
    bins = np.floor(np.arange(n) * (dx / spacing) + 1e-9).astype(np.int64)
    nb = int(np.floor(n * dx / spacing + 1e-9))
    inside = bins < nb
    counts = np.bincount(bins[inside], minlength=nb)
    sums = np.bincount(bins[inside], weights=z[inside], minlength=nb)
    return sums / counts, bins


def iso_lowpass(z, spacing, cutoff_wavelength=LOWPASS_CUTOFF_WAVELENGTH):
    """Zero-phase 2nd-order Butterworth low-pass (ISO 13473-1 Annex D), cut-off 2.4 mm.

    The filter is applied in the frequency domain with the gain ``|H|^2`` of a forward and
    backward pass, to the profile minus its least-squares line, mirrored at its ends; the
    line is added back. A constant or a linear trend therefore passes unchanged, and the
    result of a reversed profile is the reversed result (the edge handling is symmetric).

    Parameters
    ----------
    z : numpy.ndarray
        Heights [m] at interval ``spacing``.
    spacing : float
        Sampling interval [m].
    cutoff_wavelength : float
        -3 dB wavelength of one pass [m].

    Returns
    -------
    numpy.ndarray
    """
    n = z.size
    if n < 3:
        return z.copy()
    wn = 2.0 * spacing / cutoff_wavelength  # fraction of Nyquist
    if wn >= 1.0:
        return z.copy()  # the cut-off is beyond the sampled band
    t = np.arange(n, dtype=np.float64) - (n - 1) / 2.0
    b = np.dot(t, z) / np.dot(t, t)
    a = z.mean()
    resid = z - (a + b * t)
    ext = np.concatenate([resid, resid[::-1]])
    w = np.pi * np.arange(n + 1) / n  # rfft frequencies of length 2n [rad/sample]
    # |H|^2 of the order-2 Butterworth made digital by the prewarped bilinear transform
    # (scipy.signal.butter's design, to 3e-13 in the gain; the closed form spares the
    # second that importing scipy.signal takes): 1 / (1 + (tan(w/2) / tan(w_c/2))^4)
    ratio = np.tan(w / 2.0) / np.tan(np.pi * wn / 2.0)
    gain = 1.0 / (1.0 + ratio**4)
    out = np.fft.irfft(np.fft.rfft(ext) * gain, 2 * n)[:n]
    return out + (a + b * t)


def segment_msd(z, per_segment):
    """Mean segment depth of consecutive segments after least-squares slope suppression.

    Parameters
    ----------
    z : numpy.ndarray
        Filtered heights [m], a whole number of segments.
    per_segment : int
        Samples per segment.

    Returns
    -------
    numpy.ndarray
        MSD = (peak of first half + peak of second half) / 2 - mean, per segment [m].
    """
    if z.size == 0:
        return np.zeros(0)
    seg = z.reshape(-1, per_segment)
    t = np.arange(per_segment, dtype=np.float64) - (per_segment - 1) / 2.0
    slope = seg @ t / np.dot(t, t)
    seg = seg - seg.mean(axis=1, keepdims=True) - slope[:, None] * t[None, :]
    half = per_segment // 2
    peaks = 0.5 * (seg[:, :half].max(axis=1) + seg[:, half:].max(axis=1))
    return peaks - seg.mean(axis=1)


def third_octave_levels(z, dx):
    """Texture levels in one-third-octave bands, ISO 13473-4 style.

    The level of a band is ``10 log10(P / (1e-6 m)^2)`` with ``P`` the mean-square height
    in the band from the periodogram of the mean-removed profile (the band powers add up
    to the variance). Bands have exact centres ``10^(k/10)`` cycles per metre and edges
    ``10^(+-1/20)`` times the centre; only bands between two wavelengths per profile
    length and two samples per wavelength that hold a spectral line are returned.

    Parameters
    ----------
    z : numpy.ndarray
        Heights [m].
    dx : float
        Spacing [m].

    Returns
    -------
    wavelengths : numpy.ndarray
        Band centre wavelengths [m], decreasing.
    levels : numpy.ndarray
        Band levels [dB re 1e-6 m] (-inf for a band without texture).
    """
    n = z.size
    zc = z - z.mean()
    spec = np.abs(np.fft.rfft(zc)) ** 2 / n**2
    spec[1:] *= 2.0
    if n % 2 == 0:
        spec[-1] /= 2.0  # the Nyquist line appears once
    f = np.arange(spec.size) / (n * dx)  # [1/m]
    length = n * dx
    k_lo = int(np.ceil(10 * np.log10(2.0 / length) + 0.5))
    k_hi = int(np.floor(10 * np.log10(1.0 / (2.0 * dx)) - 0.5))
    wl, lv = [], []
    for k in range(k_lo, k_hi + 1):
        fc = 10.0 ** (k / 10.0)
        lo, hi = fc * 10.0 ** (-0.05), fc * 10.0 ** 0.05
        sel = (f >= lo) & (f < hi)
        if not sel.any():
            continue
        p = spec[sel].sum()
        wl.append(1.0 / fc)
        with np.errstate(divide="ignore"):
            lv.append(10.0 * np.log10(p / LEVEL_REFERENCE**2))
    return np.array(wl), np.array(lv)
