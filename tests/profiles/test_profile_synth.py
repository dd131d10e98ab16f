"""Synthetic surfaces and the Kane 2021 surrogates."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import raises
from rrm_fast.errors import ProfileError
from rrm_fast.profiles import (
    SURROGATES,
    chip_profile,
    sine_profile,
    square_profile,
    surrogate,
    synthetic_profile,
    texture_measures,
)

#: Kane, Riahi & Do (2021), Table 1-2 (MPD [mm]); /work/shared/data/kane2021_table2.csv.
PAPER_MPD_MM = {"Tile": 0.02, "E1": 0.27, "E2": 0.53, "A": 0.34, "M2": 0.35, "F": 0.69, "M1": 0.69}


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 2**63),
    mpd=st.floats(0.01e-3, 0.7e-3),
    skew=st.floats(-1.2, 1.2).filter(lambda s: abs(s) > 0.05),
)
def test_synthetic_hits_mpd_and_skewness_sign(seed, mpd, skew):
    # The paper's range of MPD; far beyond it deep pores trip the ISO spike rule, which
    # synthetic_profile reports as an error (see test_synthetic_errors).
    p = synthetic_profile(0.2, 1e-4, mpd=mpd, skewness=skew, band=(2e-3, 40e-3), seed=seed)
    t = texture_measures(p)
    assert t.mpd == pytest.approx(mpd, rel=1e-9)
    assert np.sign(t.rsk) == np.sign(skew)
    assert t.rsk == pytest.approx(skew, abs=1e-6)
    assert abs(p.z.mean()) < 1e-15


def test_same_seed_same_profile_bit_for_bit():
    kw = dict(mpd=0.5e-3, skewness=-0.7, spectral_slope=-2.5, band=(1e-3, 30e-3))
    a = synthetic_profile(0.2, 5e-5, seed=42, **kw)
    b = synthetic_profile(0.2, 5e-5, seed=42, **kw)
    c = synthetic_profile(0.2, 5e-5, seed=43, **kw)
    assert np.array_equal(a.z, b.z) and a.z.tobytes() == b.z.tobytes() and a.sha256 == b.sha256
    assert not np.array_equal(a.z, c.z)
    assert a.n == 4000 and a.dx == 5e-5


def test_spectrum_is_band_limited_for_gaussian():
    p = synthetic_profile(0.4, 5e-5, mpd=0.3e-3, band=(4e-3, 20e-3), seed=7)
    power = np.abs(np.fft.rfft(p.z)) ** 2
    k = np.fft.rfftfreq(p.n, p.dx)
    inside = (k >= 1 / 20e-3) & (k <= 1 / 4e-3)
    assert power[~inside].sum() < 1e-20 * power.sum()


def test_spectral_slope_steepens_the_spectrum():
    flat = synthetic_profile(0.4, 5e-5, mpd=0.3e-3, spectral_slope=0.0, seed=1)
    steep = synthetic_profile(0.4, 5e-5, mpd=0.3e-3, spectral_slope=-3.0, seed=1)
    assert texture_measures(steep).rms_slope < texture_measures(flat).rms_slope


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mpd=-1e-3), "positive depth"),
        (dict(mpd=0.3e-3, band=(5e-3, 1e-3)), "0 < shortest < longest"),
        (dict(mpd=0.3e-3, band=(5e-5, 1e-2)), "below two samples"),
        (dict(mpd=0.3e-3, skewness=40.0), "cannot be reached"),
        (dict(mpd=20e-3, band=(1e-3, 5e-3)), "spike rule"),
    ],
)
def test_synthetic_errors(kwargs, match):
    with raises(ProfileError, match=match):
        synthetic_profile(0.2, 5e-5, seed=0, **kwargs)


def test_synthetic_needs_a_segment_and_fine_dx():
    with raises(ProfileError, match="no whole 100 mm segment"):
        synthetic_profile(0.05, 5e-5, mpd=0.3e-3)
    with raises(ProfileError, match="coarser than ISO 13473-1 allows for MPD"):
        synthetic_profile(0.2, 2e-3, mpd=0.3e-3, band=(8e-3, 40e-3))
    # Up to 1 mm the MPD is that of the 1.0 mm ISO interval, chosen from dx.
    one_mm = synthetic_profile(0.3, 1e-3, mpd=0.3e-3, band=(4e-3, 40e-3))
    t = texture_measures(one_mm)
    assert t.spacing == 1e-3 and t.mpd == pytest.approx(0.3e-3, rel=1e-9)


def test_deterministic_shapes():
    s = sine_profile(0.01, 1e-4, amplitude=2e-4, wavelength=4e-3)
    np.testing.assert_allclose(s.z, 2e-4 * np.sin(2 * np.pi * np.arange(100) * 1e-4 / 4e-3))
    q = square_profile(0.01, 1e-4, amplitude=1e-4, wavelength=2e-3, duty=0.25)
    assert set(np.unique(q.z)) == {-1e-4, 1e-4} and np.mean(q.z > 0) == pytest.approx(0.25)
    c = chip_profile(0.02, 1e-4, height=1e-3, width=2e-3, pitch=5e-3)
    assert c.z.max() == pytest.approx(1e-3) and c.z.min() == 0
    assert np.mean(c.z > 0) == pytest.approx(0.4, abs=0.02)
    with raises(ProfileError, match="at most the pitch"):
        chip_profile(0.02, 1e-4, height=1e-3, width=6e-3, pitch=5e-3)
    with raises(ProfileError, match="at least 2"):
        sine_profile(1e-4, 1e-4, amplitude=1.0, wavelength=1.0)


@pytest.mark.parametrize("name", list(PAPER_MPD_MM))
def test_surrogates_match_paper_mpd_and_texture_type(name):
    p = surrogate(name)
    t = texture_measures(p)
    assert t.n_segments == 2 and t.valid_segments == 2
    assert t.mpd == pytest.approx(PAPER_MPD_MM[name] * 1e-3, rel=1e-9)
    assert "SURROGATE" in p.source and "not a measurement" in p.source
    assert p.name == name and p.dx == 5e-5 and p.n == 4000
    if name in ("A", "M1", "M2"):
        assert t.rsk < -0.3
    elif name == "F":
        assert t.rsk > 0.5
    elif name in ("E1", "E2"):
        assert 0 <= t.rsk <= 0.5
    else:  # Tile: tiny and smooth
        assert abs(t.rsk) < 0.2 and t.rq < 0.02e-3


def test_surrogate_table_and_reproducibility():
    assert list(SURROGATES) == ["Tile", "E1", "E2", "A", "M2", "F", "M1"]
    for name, spec in SURROGATES.items():
        assert spec.mpd == pytest.approx(PAPER_MPD_MM[name] * 1e-3)
    assert surrogate("A").sha256 == surrogate("A").sha256
    assert surrogate("A", seed=2).sha256 != surrogate("A").sha256
    longer = surrogate("E2", length=0.5, dx=1e-4, seed=3)
    assert texture_measures(longer).mpd == pytest.approx(0.53e-3, rel=1e-9)
    with raises(ProfileError, match="no surrogate 'X'; choose one of Tile"):
        surrogate("X")
