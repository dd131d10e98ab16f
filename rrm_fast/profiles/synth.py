"""Synthetic road profiles: seeded random textures scaled to an exact MPD, and test shapes.

:func:`synthetic_profile` draws white Gaussian noise from a seeded
:class:`numpy.random.Generator`, shapes its spectrum to a power law inside a wavelength
band, bends the heights monotonically to a target skewness and scales them so that the
MPD reported by :func:`~rrm_fast.profiles.texture.texture_measures` equals the target.
The same arguments give the same profile bit for bit.
"""

from __future__ import annotations

import numpy as np

from rrm_fast.errors import ProfileError
from rrm_fast.profiles.profile import Profile
from rrm_fast.profiles.texture import mean_profile_depth

__all__ = ["synthetic_profile", "sine_profile", "square_profile", "chip_profile", "skew_shape"]


def synthetic_profile(
    length,
    dx,
    *,
    mpd,
    skewness=0.0,
    spectral_slope=-2.0,
    band=(1e-3, 50e-3),
    seed=0,
    name=None,
) -> Profile:
    """A band-limited random profile with a target MPD and skewness.

    Parameters
    ----------
    length : float
        Profile length [m]; ``round(length / dx)`` samples. At least one 100 mm segment.
    dx : float
        Spacing [m], at most 1 mm. The MPD is that of the ISO interval chosen from ``dx``
        (0.5 mm up to a 0.5 mm spacing, else 1.0 mm; :func:`~rrm_fast.profiles.texture.iso_spacing`).
    mpd : float
        Target mean profile depth [m], > 0; met to rounding (relative 1e-9).
    skewness : float
        Target Rsk [1]: positive for peaks (chippings), negative for plateaux with pores.
        0 keeps the Gaussian heights. Met by a monotone map ``(exp(s u) - 1) / s``.
    spectral_slope : float
        Exponent of the height power spectral density in wavenumber, ``S(k) ~ k^slope``
        inside the band [1] (-2: the band level rises 3 dB per octave of wavelength).
    band : (float, float)
        Shortest and longest wavelength [m] with texture.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    name : str, optional
        Profile name.

    Returns
    -------
    Profile
        Mean-free heights [m]; not detrended (used as generated, MODEL.md).

    Raises
    ------
    rrm_fast.errors.ProfileError
        Bad arguments, an unreachable skewness, or a target MPD so large that the ISO spike
        rule would fire (the MPD would then not be linear in amplitude).
    """
    n, dx = _grid(length, dx)
    lo, hi = (float(v) for v in band)
    if not (0 < lo < hi):
        raise ProfileError(f"band = {band!r} must be (shortest, longest) wavelength [m] with 0 < shortest < longest.")
    if lo < 2 * dx:
        raise ProfileError(f"band shortest wavelength {lo!r} m is below two samples (2 dx = {2 * dx!r} m); raise it or lower dx.")
    if not (np.isfinite(mpd) and mpd > 0):
        raise ProfileError(f"mpd = {mpd!r} must be a positive depth [m].")
    if dx > 1e-3 * (1 + 1e-9):
        raise ProfileError(
            f"dx = {dx!r} m is coarser than ISO 13473-1 allows for MPD (a profile spacing of at "
            "most 1 mm); use dx <= 1e-3 m."
        )
    rng = np.random.default_rng(seed)
    white = rng.standard_normal(n)
    k = np.fft.rfftfreq(n, dx)  # wavenumber [1/m]
    inband = (k >= 1.0 / hi) & (k <= 1.0 / lo)
    if not inband.any():
        raise ProfileError(f"band {band!r} m holds no wavelength of a {n * dx!r} m profile; widen it or lengthen the profile.")
    gain = np.zeros_like(k)
    gain[inband] = k[inband] ** (0.5 * spectral_slope)
    u = np.fft.irfft(np.fft.rfft(white) * gain, n)
    u = (u - u.mean()) / u.std()
    if skewness:
        u = skew_shape(u, float(skewness))
    u = u - u.mean()
    label = name if name is not None else f"synthetic(seed={seed})"
    source = (
        f"synthetic: length {n * dx:.6g} m, dx {dx:.6g} m, mpd {mpd:.6g} m, skewness {skewness:g}, "
        f"spectral slope {spectral_slope:g}, band {lo:.4g}-{hi:.4g} m, seed {seed}"
    )
    # MPD is linear in amplitude where no spike is flagged: measure the unit shape without
    # the spike rule, rescale, then check with the rule on (as texture_measures reports).
    unit = Profile(z=u, dx=dx, name=label, source=source)
    m_unit = mean_profile_depth(unit, spike_alpha=None)[0]
    if not (np.isfinite(m_unit) and m_unit > 0):
        raise ProfileError(f"length {length!r} m holds no whole 100 mm segment, so MPD is undefined; use length >= 0.1 m.")
    z = u * (mpd / m_unit)
    prof = Profile(z=z, dx=dx, name=label, source=source)
    got = mean_profile_depth(prof)[0]
    if not abs(got / mpd - 1.0) <= 1e-9:
        raise ProfileError(
            f"target mpd {mpd!r} m makes the ISO spike rule fire (MPD {got!r} m measured); lower "
            "the MPD, lengthen the shortest wavelength in band or reduce |skewness|."
        )
    return prof


def skew_shape(u, target):
    """Map standardised heights ``u`` monotonically to a sample skewness ``target``.

    Parameters
    ----------
    u : numpy.ndarray
        Heights, mean 0 and standard deviation 1.
    target : float
        Sample skewness wanted [1].

    Returns
    -------
    numpy.ndarray
        ``(exp(s u) - 1) / s``, standardised, with ``s`` found by bisection.
    """

    def shaped(s):
        v = u if s == 0 else np.expm1(s * u) / s
        return (v - v.mean()) / v.std()

    def excess(s):
        v = shaped(s)
        return float(np.mean(v**3)) - target

    f0 = excess(0.0)
    if f0 == 0.0:
        return shaped(0.0)
    # The skewness grows with s: search outwards on the side that moves towards target.
    s_edge = 0.25 if f0 < 0 else -0.25
    while np.sign(excess(s_edge)) == np.sign(f0):
        s_edge *= 2.0
        if abs(s_edge) > 64:
            raise ProfileError(f"skewness {target!r} cannot be reached by this profile; use |skewness| <= 3.")
    # bisection of the bracket (the excess grows with s): 40-odd halvings to the
    # tolerance, and not the half second that importing scipy.optimize takes
    lo, hi = min(0.0, s_edge), max(0.0, s_edge)
    while True:
        s = 0.5 * (lo + hi)
        if hi - lo <= 1e-14 + 1e-12 * abs(s) or s in (lo, hi):
            break
        if excess(s) > 0.0:
            hi = s
        else:
            lo = s
    return shaped(s)


def sine_profile(length, dx, *, amplitude, wavelength, phase=0.0, name=None) -> Profile:
    """``z = amplitude sin(2 pi x / wavelength + phase)``.

    Parameters
    ----------
    length, dx : float
        Length and spacing [m].
    amplitude : float
        [m]
    wavelength : float
        [m]
    phase : float
        [rad]
    name : str, optional
    """
    n, dx = _grid(length, dx)
    x = np.arange(n) * dx
    z = amplitude * np.sin(2 * np.pi * x / wavelength + phase)
    return Profile(z=z, dx=dx, name=name or "sine", source=f"sine: amplitude {amplitude:g} m, wavelength {wavelength:g} m")


def square_profile(length, dx, *, amplitude, wavelength, duty=0.5, name=None) -> Profile:
    """Square wave: ``+amplitude`` for the first ``duty`` of each period, else ``-amplitude``.

    Parameters
    ----------
    length, dx : float
        Length and spacing [m].
    amplitude : float
        Half the peak-to-valley height [m].
    wavelength : float
        Period [m].
    duty : float
        Fraction of the period that is high [1].
    name : str, optional
    """
    n, dx = _grid(length, dx)
    phase = np.mod(np.arange(n) * dx / wavelength, 1.0)
    z = np.where(phase < duty, amplitude, -amplitude).astype(np.float64)
    return Profile(z=z, dx=dx, name=name or "square", source=f"square: amplitude {amplitude:g} m, wavelength {wavelength:g} m, duty {duty:g}")


def chip_profile(length, dx, *, height, width, pitch, name=None) -> Profile:
    """Triangular chips of base ``width`` and apex ``height`` every ``pitch`` on a flat base.

    Parameters
    ----------
    length, dx : float
        Length and spacing [m].
    height : float
        Chip height above the base [m].
    width : float
        Chip base width [m], at most ``pitch``.
    pitch : float
        Distance between chip centres [m].
    name : str, optional
    """
    if not 0 < width <= pitch:
        raise ProfileError(f"chip width {width!r} m must be positive and at most the pitch {pitch!r} m.")
    n, dx = _grid(length, dx)
    local = np.mod(np.arange(n) * dx, pitch) - 0.5 * pitch
    z = height * np.maximum(0.0, 1.0 - np.abs(local) / (0.5 * width))
    return Profile(z=z, dx=dx, name=name or "chips", source=f"chips: height {height:g} m, width {width:g} m, pitch {pitch:g} m")


def _grid(length, dx):
    length, dx = float(length), float(dx)
    if not (np.isfinite(dx) and dx > 0):
        raise ProfileError(f"dx = {dx!r} must be a positive spacing [m].")
    n = int(np.floor(length / dx + 0.5))
    if n < 2:
        raise ProfileError(f"length {length!r} m at dx {dx!r} m gives {n} samples; a profile needs at least 2.")
    return n, dx
