"""Texture measures: CAPTIF against captif-slp, closed forms, ISO chain details, properties."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import signal

from helpers import raises
from rrm_fast.errors import ProfileError
from rrm_fast.profiles import (
    Profile,
    TextureMeasures,
    chip_profile,
    sine_profile,
    square_profile,
    synthetic_profile,
    texture_measures,
)
from rrm_fast.profiles.texture import iso_lowpass, iso_resample, segment_msd, third_octave_levels

#: captif-slp 0.22 MPD [mm] (0.5 mm resampling, its plate detection, alpha = 6).
CAPTIF_REFERENCE_MPD_MM = {"station_0": 3.2778, "station_1": 3.0332, "station_10": 3.4202}


@pytest.mark.parametrize("station", sorted(CAPTIF_REFERENCE_MPD_MM))
def test_captif_mpd_matches_captif_slp(captif_profiles, station):
    t = texture_measures(captif_profiles[station], spike_alpha=6.0)
    ref = CAPTIF_REFERENCE_MPD_MM[station] * 1e-3
    assert t.mpd == pytest.approx(ref, rel=0.01)
    assert t.n_segments == 18 and 12 <= t.valid_segments <= 18
    assert t.etd == pytest.approx(0.2e-3 + 0.8 * t.mpd)
    assert t.rsk < 0  # chipseal seen from above: a top surface with deep gaps
    assert 0.04 < t.dropout_fraction < 0.08


def test_sine_mpd_is_its_amplitude():
    # 20 mm waves, 4 mm from the 2.4 mm cut-off; a bin centre on every crest (phase).
    a, lam = 0.5e-3, 20e-3
    p = sine_profile(0.3, 5e-5, amplitude=a, wavelength=lam, phase=np.pi / 2 - 2 * np.pi * 0.25e-3 / lam)
    t = texture_measures(p)
    box = np.sinc(0.5e-3 / lam)  # averaging over 0.5 mm
    lowpass = 1 / (1 + (2.4e-3 / lam) ** 4)  # |H|^2 of the Butterworth (analog approximation)
    # Slope suppression tilts a sine (not orthogonal to a line): a few 1e-3 above.
    assert t.mpd == pytest.approx(a * box * lowpass, rel=5e-3)
    assert t.n_segments == t.valid_segments == 3
    assert t.rq == pytest.approx(a / np.sqrt(2), rel=1e-3)
    assert abs(t.rsk) < 1e-3 and t.rku == pytest.approx(1.5, rel=1e-3)
    assert t.rms_slope == pytest.approx(a * 2 * np.pi / lam / np.sqrt(2), rel=1e-3)
    assert t.mpd_std < 1e-3 * a


def test_square_and_chips():
    t = texture_measures(square_profile(0.2, 5e-5, amplitude=0.3e-3, wavelength=10e-3))
    # The zero-phase low-pass overshoots at the edges of the square wave (~16 %).
    assert 0.3e-3 < t.mpd < 0.36e-3
    c = texture_measures(chip_profile(0.2, 5e-5, height=0.6e-3, width=8e-3, pitch=10e-3))
    # Peak: the apex, rounded by the low-pass; mean: height * width / (2 pitch) = 0.24 mm.
    assert 0.6e-3 - 0.24e-3 - 0.06e-3 < c.mpd < 0.6e-3 - 0.24e-3
    assert c.rsk > 0


def test_short_profile_has_no_segment():
    t = texture_measures(sine_profile(0.05, 5e-5, amplitude=1e-4, wavelength=5e-3))
    assert t.n_segments == 0 and t.valid_segments == 0
    assert np.isnan(t.mpd) and np.isnan(t.mpd_std) and np.isnan(t.etd)
    assert t.rq > 0


def test_whole_segments_only():
    t = texture_measures(sine_profile(0.259, 5e-5, amplitude=1e-4, wavelength=5e-3))
    assert t.n_segments == 2 and len(t.msd) == 2


def test_segment_validity_from_dropouts():
    p = sine_profile(0.3, 5e-5, amplitude=1e-4, wavelength=5e-3)
    mask = np.zeros(p.n, bool)
    mask[2000:2000 + 300] = True  # 15 % of segment 1 (2000 samples per 100 mm)
    mask[4000:4000 + 100] = True  # 5 % of segment 2: still valid
    q = Profile(z=p.z, dx=p.dx, dropouts=mask)
    t = texture_measures(q)
    assert t.segment_valid == (True, False, True) and t.valid_segments == 2
    assert t.dropout_fraction == pytest.approx(400 / p.n)
    assert texture_measures(q, max_segment_dropout=0.2).valid_segments == 3


def test_spikes_are_removed_and_counted():
    p = synthetic_profile(0.2, 5e-5, mpd=0.4e-3, seed=3)
    z = p.z.copy()
    z[1000:1010] += 5e-3  # a 5 mm spike, 0.5 mm wide
    t0 = texture_measures(p)
    t = texture_measures(Profile(z=z, dx=p.dx))
    assert t.spike_fraction > 0 and t0.spike_fraction == 0
    assert t.mpd == pytest.approx(t0.mpd, rel=0.05)
    loud = texture_measures(Profile(z=z, dx=p.dx), spike_alpha=None)
    assert loud.mpd > 2 * t0.mpd


def test_segment_spike_ratio_limit():
    p = sine_profile(0.2, 5e-5, amplitude=1e-4, wavelength=5e-3)
    z = p.z.copy()
    for k in range(100, 2000, 200):  # ten 3 mm spikes, one 0.5 mm bin wide, in segment 0
        z[k:k + 10] += 3e-3
    t = texture_measures(Profile(z=z, dx=p.dx))
    assert t.segment_valid == (False, True)


def test_resample_bins():
    z = np.arange(20, dtype=float)
    zr, bins = iso_resample(z, 0.1, 0.5)
    np.testing.assert_allclose(zr, [2, 7, 12, 17])
    assert bins[4] == 0 and bins[5] == 1
    zr2, _ = iso_resample(np.arange(10, dtype=float), 0.2, 0.5)  # 2.5 samples per bin
    np.testing.assert_allclose(zr2, [1, 3.5, 6, 8.5])
    with raises(ProfileError, match=r"coarser than the interval spacing=0\.0005; pass spacing=0\.001"):
        iso_resample(z, 1e-3, 0.5e-3)


def test_one_mm_profile_gets_the_one_mm_interval():
    p = sine_profile(0.3, 1e-3, amplitude=1e-4, wavelength=20e-3)
    t = texture_measures(p)
    assert t.spacing == 1e-3 and t.n_segments == 3 and t.note == ""
    assert t.mpd == texture_measures(p, spacing=1e-3).mpd
    with raises(ProfileError, match=r"spacing=0\.0005; pass spacing=0\.001 .* spacing=None"):
        texture_measures(p, spacing=0.5e-3)


def test_lowpass_matches_forward_backward_butterworth_inside():
    z = np.random.default_rng(0).standard_normal(2000)
    sos = signal.butter(2, 2 * 0.5 / 2.4, output="sos")
    ref = signal.sosfiltfilt(sos, z)
    ours = iso_lowpass(z, 0.5e-3)
    np.testing.assert_allclose(ours[100:-100], ref[100:-100], atol=1e-12)
    line = 3.0 + 0.01 * np.arange(500)
    np.testing.assert_allclose(iso_lowpass(line, 0.5e-3), line, rtol=1e-12)


def test_msd_definition():
    seg = np.zeros(10)
    seg[0], seg[5] = 1.0, 2.0
    # No slope in this segment? The least-squares line is removed first; check by hand.
    t = np.arange(10.0) - 4.5
    s = seg - seg.mean() - (seg @ t / (t @ t)) * t
    want = 0.5 * (s[:5].max() + s[5:].max()) - s.mean()
    assert segment_msd(seg, 10)[0] == pytest.approx(want)
    assert segment_msd(np.ones(10) * 7 + np.arange(10), 10)[0] == pytest.approx(0, abs=1e-12)


def test_third_octave_levels():
    a, lam = 0.2e-3, 10e-3
    p = sine_profile(0.5, 5e-5, amplitude=a, wavelength=lam)
    wl, lv = third_octave_levels(p.z, p.dx)
    k = int(np.argmax(lv))
    assert wl[k] == pytest.approx(lam, rel=0.12)
    assert lv[k] == pytest.approx(20 * np.log10(a / np.sqrt(2) / 1e-6), abs=0.01)
    assert np.all(np.diff(wl) < 0)
    # The band powers add up to the variance when the texture is inside the bands.
    q = synthetic_profile(0.5, 5e-5, mpd=0.5e-3, band=(2e-3, 50e-3), seed=4)
    wl, lv = third_octave_levels(q.z, q.dx)
    assert np.sum(10 ** (lv / 10)) * 1e-12 == pytest.approx(np.var(q.z), rel=1e-9)


def test_as_dict_and_type():
    t = texture_measures(sine_profile(0.2, 5e-5, amplitude=1e-4, wavelength=5e-3))
    d = t.as_dict()
    assert isinstance(t, TextureMeasures)
    for key in ("mpd", "mpd_std", "etd", "n_segments", "valid_segments", "rq", "rsk", "rku",
                "rms_slope", "dropout_fraction", "msd", "band_levels"):
        assert key in d
    assert isinstance(d["msd"], list)
    with raises(ProfileError, match="needs a Profile"):
        texture_measures(np.zeros(10))


# --- properties (profiles without dropouts or spikes) ---------------------------------

_profiles = st.builds(
    lambda seed, skew, lo: synthetic_profile(0.2, 1e-4, mpd=0.4e-3, skewness=skew, band=(lo, 40e-3), seed=seed),
    seed=st.integers(0, 2**32 - 1),
    skew=st.sampled_from([0.0, -1.0, 0.5, 1.5]),
    lo=st.sampled_from([1e-3, 2e-3, 5e-3]),
)
_fast = settings(max_examples=25, deadline=None)


def _clean_mpd(z, dx):
    t = texture_measures(Profile(z=z, dx=dx))
    assume(t.spike_fraction == 0)
    return t.mpd


@_fast
@given(p=_profiles, scale=st.floats(0.05, 3.0))
def test_mpd_is_linear_in_amplitude(p, scale):
    assert _clean_mpd(scale * p.z, p.dx) == pytest.approx(scale * _clean_mpd(p.z, p.dx), rel=1e-9)


@_fast
@given(p=_profiles, offset=st.floats(-0.1, 0.1), slope=st.floats(-0.05, 0.05))
def test_mpd_ignores_offsets_and_linear_trends(p, offset, slope):
    tilted = p.z + offset + slope * p.x
    assert _clean_mpd(tilted, p.dx) == pytest.approx(_clean_mpd(p.z, p.dx), rel=1e-9, abs=1e-15)


@_fast
@given(p=_profiles)
def test_mpd_is_invariant_to_reversal(p):
    assert p.n * p.dx == pytest.approx(0.2)  # two whole segments
    assert _clean_mpd(p.z[::-1], p.dx) == pytest.approx(_clean_mpd(p.z, p.dx), rel=1e-9)


@pytest.mark.parametrize("holey,caution", [(1, False), (2, False), (3, True)])
def test_mpd_from_fewer_than_half_the_segments_says_so(holey, caution):
    """MPD stays defined from any valid segment; from fewer than half of them the note
    says from how many and why the others failed (here: dropouts in the first ones)."""
    s = sine_profile(0.4, 5e-5, amplitude=0.5e-3, wavelength=20e-3)
    per = s.n // 4
    drops = np.zeros(s.n, dtype=bool)
    for j in range(holey):  # a fifth of the segment: over the 10 % limit
        drops[j * per:j * per + per // 5] = True
    t = texture_measures(Profile(z=s.z, dx=s.dx, dropouts=drops))
    assert (t.n_segments, t.valid_segments) == (4, 4 - holey)
    assert np.isfinite(t.mpd)
    if caution:
        assert t.note == ("MPD from 1 of 4 segments only: 3 have more than 10 % dropouts; "
                          "use a scan with fewer dropouts or raise max_segment_dropout")
    else:
        assert t.note == ""
