"""Cleaning: every step, its count, the defaults on the real CAPTIF files, the options."""

import dataclasses
import inspect

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from helpers import raises, warns
from rrm_fast.errors import CleaningWarning, ProfileError
from rrm_fast.profiles import CleaningOptions, captif_paths, load_profile, texture_measures
from rrm_fast.profiles.clean import (
    clean,
    cut_plates,
    cut_range,
    despike,
    detrend,
    find_plates,
    interpolate_dropouts,
    resample_uniform,
    sort_by_distance,
)
from rrm_fast.profiles.io import read_raw
from rrm_fast.profiles.texture import mean_profile_depth


def test_sort_counts_moved_points():
    x, z, steps = sort_by_distance(np.array([0.0, 2.0, 1.0, 3.0]), np.array([0.0, 2.0, 1.0, 3.0]))
    np.testing.assert_array_equal(x, [0, 1, 2, 3])
    np.testing.assert_array_equal(z, [0, 1, 2, 3])
    assert [(s.name, s.touched) for s in steps] == [("sort", 2), ("duplicates", 0)]


def test_duplicates_are_averaged():
    x, z, steps = sort_by_distance(np.array([0.0, 1.0, 1.0, 2.0]), np.array([0.0, 1.0, 3.0, np.nan]))
    np.testing.assert_array_equal(x, [0, 1, 2])
    np.testing.assert_array_equal(z[:2], [0, 2])
    assert np.isnan(z[2]) and steps[1].touched == 1


def test_unsorted_refused_without_sort():
    with raises(ProfileError, match="sample 2"):
        sort_by_distance(np.array([0.0, 1.0, 1.0]), np.zeros(3), sort=False)


def test_plates_at_both_ends():
    x = np.arange(1000) * 1e-4  # 0.1 mm over 0.1 m
    z = np.zeros(1000)
    z[:100] = 40e-3  # plate up to x = 9.9 mm
    z[950:] = 40e-3  # plate from x = 95 mm
    z[50] = np.nan  # a dropout inside the plate counts as plate
    start, end = find_plates(x, z, 30e-3)
    assert start == pytest.approx(10e-3 + 2e-3) and end == pytest.approx(94.9e-3 - 2e-3)
    xc, zc, step = cut_plates(x, z, 30e-3)
    assert xc[0] >= start - 1e-12 and xc[-1] < end
    assert step.touched == 1000 - xc.size == 120 + 71
    assert np.all(zc == 0)


def test_no_plates_and_all_plate():
    x = np.arange(100) * 1e-4
    xc, _, step = cut_plates(x, np.zeros(100), 30e-3)
    assert step.touched == 0 and xc.size == 100
    with raises(ProfileError, match="leaves no profile"):
        cut_plates(x, np.full(100, 0.05), 30e-3)


def test_x_range():
    x = np.arange(100) * 1e-3
    xc, zc, step = cut_range(x, x.copy(), (0.01, 0.02))
    assert xc[0] == pytest.approx(0.01) and xc[-1] == pytest.approx(0.02) and step.touched == 89
    with raises(ProfileError, match="start < end"):
        cut_range(x, x, (0.02, 0.01))
    with raises(ProfileError, match="fewer than 2 samples"):
        cut_range(x, x, (5.0, 6.0))


def test_dropouts_linear_inside_nearest_at_ends():
    x = np.arange(8) * 1.0
    z = np.array([np.nan, 1.0, np.nan, 3.0, 4.0, np.nan, np.nan, 7.0])
    z[-1] = np.nan
    zf, mask, step = interpolate_dropouts(x, z, max_dropout=0.9)
    np.testing.assert_array_equal(zf, [1, 1, 2, 3, 4, 4, 4, 4])
    assert step.touched == 5 and mask.sum() == 5


def test_dropout_limit():
    z = np.array([0.0, np.nan, np.nan, 1.0, 2.0])
    with raises(ProfileError, match=r"40\.0 % of the heights are dropouts, above the allowed 20\.0 %"):
        interpolate_dropouts(np.arange(5.0), z)
    interpolate_dropouts(np.arange(5.0), z, max_dropout=0.5)


def test_dropout_fraction_is_of_the_part_kept_after_plates():
    x = np.arange(1000) * 1e-4
    z = np.sin(x * 500) * 1e-3
    z[:300] = np.nan  # 30 % dropouts overall ...
    z[300:350] = 40e-3  # ... all of them before the plate edge
    z[400:450] = np.nan  # 5 % of what is kept
    with warns(CleaningWarning, "cleaning step cut_plates: .* removed 370 of 1000 samples"):
        zc, dx, drop, report = clean(x, z, cut_plates=True, plate_threshold=30e-3)
    steps = {s.name: s for s in report}
    assert steps["cut_plates"].touched == 370
    assert steps["dropouts"].touched == 50
    with raises(ProfileError, match="dropouts"):
        clean(x, z, cut_plates=False)


def test_spikes_annex_e():
    # The jump of 0.3 mm >= 3 x 0.1 mm flags both of its samples; the filled profile is flat.
    x = np.arange(5) * 1e-4
    z = np.array([0.1, 0.0, 0.3, 0.0, 0.1]) * 1e-3
    zs, mask, step = despike(x, z, alpha=3.0)
    assert step.touched == 3
    np.testing.assert_allclose(zs, np.full(5, 0.1e-3))
    _, _, quiet = despike(x, np.array([0, 0.1, 0.2, 0.1, -0.1]) * 1e-3, alpha=3.0)
    assert quiet.touched == 0


def test_resample_counts_and_uniform_passthrough():
    x = np.array([0.0, 1.0, 3.0, 4.0, 6.0]) * 1e-3
    z = x.copy()
    zr, dx, _, step = resample_uniform(x, z, dx=1e-3)
    assert dx == 1e-3 and step.touched == 7
    np.testing.assert_allclose(zr, np.arange(7) * 1e-3)
    xu = np.arange(10) * 2e-4
    zu, dxu, _, stepu = resample_uniform(xu, xu.copy())
    assert stepu.touched == 0 and dxu == pytest.approx(2e-4)
    with raises(ProfileError, match="positive"):
        resample_uniform(x, z, dx=-1.0)


def test_resample_default_is_median_spacing():
    steps = np.where(np.arange(100) % 5 < 3, 0.037, 0.038)  # 60 % at 0.037 mm
    x = np.concatenate([[0.0], np.cumsum(steps)]) * 1e-3
    zr, dx, _, _ = resample_uniform(x, np.sin(x * 1e3))
    assert dx == pytest.approx(0.037e-3)


def test_detrend_removes_least_squares_line():
    dx = 1e-4
    xj = np.arange(500) * dx
    wave = 1e-4 * np.sin(2 * np.pi * xj / 5e-3)
    zd, step = detrend(wave + 3e-3 + 0.02 * xj, dx)
    np.testing.assert_allclose(zd, wave - np.polyval(np.polyfit(xj, wave, 1), xj), atol=1e-15)
    assert step.touched == 500
    assert abs(np.polyfit(xj, zd, 1)).max() < 1e-12


def test_every_step_can_be_switched_off(tmp_path):
    x = np.arange(200) * 0.05
    z = np.sin(x) + 0.1 * x
    p = tmp_path / "p.csv"
    p.write_text("\n".join(f"{a},{b}" for a, b in zip(x, z)))
    prof = load_profile(p, sort=False, interpolate_dropouts=False, despike=False, resample=False, detrend=False)
    np.testing.assert_allclose(prof.z, z * 1e-3)
    assert {s.name: s.touched for s in prof.report} == {
        "sort": 0, "cut_plates": 0, "dropouts": 0, "spikes": 0, "resample": 0, "detrend": 0,
    }
    q = tmp_path / "q.csv"
    q.write_text("0,1\n1,nan\n2.5,3\n")
    with raises(ProfileError, match="interpolate_dropouts=False"):
        load_profile(q, interpolate_dropouts=False)
    with raises(ProfileError, match="not uniform.*resample=False"):
        load_profile(q, resample=False, max_dropout=0.5)


def test_plate_threshold_switches_cutting_on_for_text(tmp_path):
    x = np.arange(1000) * 0.1
    z = np.where((x < 10) | (x > 90), 40.0, np.sin(x))
    p = tmp_path / "plates.csv"
    p.write_text("\n".join(f"{a},{b}" for a, b in zip(x, z)))
    with warns(CleaningWarning, r"plates\.csv: cleaning step cut_plates: .* \(24\.0 %\)"):
        prof = load_profile(p, plate_threshold=30e-3)
    cut = {s.name: s for s in prof.report}["cut_plates"]
    assert cut.touched > 0 and prof.z.max() < 2e-3
    with raises(ProfileError, match="needs plate_threshold"):
        load_profile(p, cut_plates=True)
    prof2 = load_profile(p, x_range=(20e-3, 80e-3))
    assert prof2.length == pytest.approx(60e-3, abs=2e-4)


def test_captif_cleaning_counts(captif_profiles):
    """Each step's count on station_0, checked against an independent count from the raw file."""
    prof = captif_profiles["station_0"]
    steps = {s.name: s for s in prof.report}
    assert [s.name for s in prof.report] == ["sort", "duplicates", "cut_plates", "dropouts", "spikes", "resample", "detrend"]
    x, z, _ = read_raw(captif_paths()["station_0"])
    start, end = 62.32e-3, 1870.351e-3  # captif-slp find_plates gives 62.32 and 1870.351 mm
    keep = (x >= start - 1e-9) & (x < end)
    assert steps["sort"].touched == 0  # the file is in distance order
    assert steps["cut_plates"].touched == x.size - keep.sum() == 2839
    assert steps["dropouts"].touched == np.isnan(z[keep]).sum()
    assert steps["spikes"].touched == 686
    assert steps["resample"].touched == prof.n == 48865
    assert steps["detrend"].touched == prof.n
    assert prof.dx == pytest.approx(0.037e-3)
    assert prof.dropouts.mean() == pytest.approx(2328 / keep.sum(), abs=2e-3)


def test_captif_defaults_cut_plates(captif_profiles):
    for key, prof in captif_profiles.items():
        assert prof.z.max() < 20e-3, key  # no 47 mm plate left
        assert {s.name: s for s in prof.report}["cut_plates"].touched > 2000
    kept = load_profile(captif_paths()["station_0"], cut_plates=False, max_dropout=0.5)
    assert kept.z.max() > 30e-3


# --- CleaningOptions ------------------------------------------------------------------

# The defaults load_profile had before CleaningOptions held them (cut_plates None: automatic).
LOAD_PROFILE_DEFAULTS = dict(
    sort=True, cut_plates=None, plate_threshold=None, x_range=None, interpolate_dropouts=True,
    max_dropout=0.2, despike=True, spike_alpha=3.0, resample=True, dx=None, detrend=True,
)


def test_options_defaults_are_load_profiles():
    assert dataclasses.asdict(CleaningOptions()) == LOAD_PROFILE_DEFAULTS
    assert CleaningOptions.fields() == tuple(LOAD_PROFILE_DEFAULTS)
    assert CleaningOptions.lengths() == ("plate_threshold", "x_range", "dx")
    path = captif_paths()["station_0"]
    implicit = load_profile(path)
    for explicit in (load_profile(path, CleaningOptions()), load_profile(path, **LOAD_PROFILE_DEFAULTS)):
        assert explicit.sha256 == implicit.sha256 and explicit.report == implicit.report


def test_spike_alpha_default_is_one_constant():
    alpha = CleaningOptions().spike_alpha
    for func in (texture_measures, mean_profile_depth):
        assert inspect.signature(func).parameters["spike_alpha"].default == alpha
    assert inspect.signature(despike).parameters["alpha"].default == alpha


def test_options_and_keywords_give_the_same_profile():
    path = captif_paths()["station_1"]
    by_keywords = load_profile(path, spike_alpha=6, x_range=(0.2, 1.0), dx=5e-5)
    by_options = load_profile(path, CleaningOptions(spike_alpha=6.0, x_range=[0.2, 1.0], dx=5e-5))
    assert by_keywords.sha256 == by_options.sha256
    # A keyword wins over the options it is given with.
    off = load_profile(path, CleaningOptions(spike_alpha=6.0), despike=False)
    assert {s.name: s.detail for s in off.report}["spikes"] == "off"


def test_clean_takes_options_and_overrides():
    x = np.arange(200) * 1e-4
    z = np.sin(x * 2e3) * 1e-4
    z[[50, 51]] = 5e-3  # a spike
    base = clean(x, z)
    assert clean(x, z, CleaningOptions())[3] == base[3]
    no_spikes = clean(x, z, CleaningOptions(), despike=False)
    assert {s.name: s.touched for s in base[3]}["spikes"] > 0
    assert {s.name: s.touched for s in no_spikes[3]}["spikes"] == 0
    # cut_plates=None: cut when a threshold is given.
    x = np.arange(1000) * 1e-4
    z = np.where((x < 0.01) | (x > 0.09), 40e-3, 0.0)
    with warns(CleaningWarning, "cut_plates"):
        assert {s.name: s.touched for s in clean(x, z, plate_threshold=30e-3)[3]}["cut_plates"] > 0


@pytest.mark.parametrize("call", [
    lambda: CleaningOptions.from_mapping({"spike_alhpa": 6}),
    lambda: CleaningOptions().replace(spike_alhpa=6),
    lambda: load_profile(captif_paths()["station_0"], spike_alhpa=6),
    lambda: clean(np.arange(3.0), np.zeros(3), spike_alhpa=6),
])
def test_unknown_option_is_named_with_a_suggestion(call):
    with pytest.raises(ProfileError) as info:
        call()
    message = " ".join(str(info.value).split())
    assert "unknown cleaning option 'spike_alhpa'; did you mean 'spike_alpha'?" in message
    assert "the options are sort, cut_plates, plate_threshold" in message


def test_options_must_be_a_mapping():
    with raises(ProfileError, match="must be a mapping .* got list"):
        CleaningOptions.from_mapping([("despike", False)])


@pytest.mark.parametrize("name, value, allowed", [
    ("sort", "yes", "True or False"),
    ("cut_plates", 1, "True or False (or None: automatic)"),
    ("plate_threshold", float("nan"), "a finite height [m] or None"),
    ("x_range", (0.2, 0.1), "(start, end) with start < end [m], or None"),
    ("x_range", 0.1, "(start, end) with start < end [m], or None"),
    ("max_dropout", 1.5, "a fraction in [0, 1]"),
    ("max_dropout", True, "a fraction in [0, 1]"),
    ("spike_alpha", 0, "a positive factor [1]"),
    ("dx", -1e-4, "a positive spacing [m], or None"),
])
def test_bad_option_values(name, value, allowed):
    with pytest.raises(ProfileError) as info:
        CleaningOptions(**{name: value})
    message = " ".join(str(info.value).split())
    assert message.startswith(f"cleaning option {name} = {value!r} must be {allowed}")
    with pytest.raises(ProfileError):
        CleaningOptions.from_mapping({name: value})


def test_texture_spike_alpha_follows_despike():
    assert CleaningOptions(spike_alpha=6.0).texture_spike_alpha == 6.0
    assert CleaningOptions(spike_alpha=6.0, despike=False).texture_spike_alpha is None


@given(
    switches=st.lists(st.booleans(), min_size=5, max_size=5),
    cut=st.sampled_from([None, True, False]),
    lo=st.floats(-1.0, 1.0), hi=st.floats(-1.0, 1.0),
    max_dropout=st.floats(0.0, 1.0),
    alpha=st.floats(0.1, 20.0) | st.integers(1, 20),
    dx=st.none() | st.floats(1e-6, 1e-3),
)
def test_options_round_trip_through_a_mapping(switches, cut, lo, hi, max_dropout, alpha, dx):
    assume(lo < hi)
    values = dict(zip(("sort", "interpolate_dropouts", "despike", "resample", "detrend"), switches),
                  cut_plates=cut, x_range=[lo, hi], max_dropout=max_dropout, spike_alpha=alpha, dx=dx)
    opts = CleaningOptions.from_mapping(values)
    again = CleaningOptions.from_mapping(dataclasses.asdict(opts))
    assert again == opts and hash(again) == hash(opts)
    assert opts.x_range == (lo, hi) and type(opts.spike_alpha) is float
