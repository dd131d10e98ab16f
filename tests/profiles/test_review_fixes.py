"""User review items 3-7 of the profiles package: the MPD interval from the measured
spacing (4), one meaning of ``spacing`` (5), an unknown file format in one paragraph (6),
bad option values as usage errors (7), a stack of lines resampled to other row counts (3)."""

import json

import numpy as np
import pytest

from helpers import assert_in, raises
from rrm_fast import ProfileError
from rrm_fast.profiles import iso_spacing, load_profile, naming, sine_profile, texture_measures
from rrm_fast.profiles.__main__ import EXIT_FAILED, EXIT_NO_MPD, EXIT_OK, EXIT_USAGE, main
from rrm_fast.profiles.areal import stack_lines


def coarse_csv(path, dx=2e-3, length=0.6):
    """A profile measured every ``dx`` [m], x in m and z in mm (header says so)."""
    x = np.arange(int(round(length / dx))) * dx
    z = 0.5e-3 * np.sin(2 * np.pi * x / 40e-3) + 0.2e-3 * np.sin(2 * np.pi * x / 13e-3)
    np.savetxt(path, np.column_stack([x, 1e3 * z]), delimiter=",",
               header="Distance_m,Profile_mm", comments="")
    return path


# --- 4: the interval from the measured spacing ---------------------------------------

def test_upsampling_a_coarse_profile_does_not_make_its_mpd_iso(tmp_path):
    path = coarse_csv(tmp_path / "coarse.csv")
    p = load_profile(path, dx=5e-5)
    assert p.dx == pytest.approx(5e-5) and p.measured_dx == pytest.approx(2e-3)
    t = texture_measures(p)
    assert np.isnan(t.mpd) and np.isnan(t.spacing)
    assert_in(t.note, "measured at a spacing of 2 mm (resampled to dx = 0.05 mm, which adds "
                      "no detail)", "pass spacing=0.002 to compute it anyway (not ISO)")
    with raises(ProfileError, match="measured at a spacing of 2 mm"):
        iso_spacing(p)
    # the measured spacing survives a NetCDF round trip
    p.to_netcdf(tmp_path / "p.nc")
    assert load_profile(tmp_path / "p.nc").measured_dx == pytest.approx(2e-3)


def test_cli_refuses_mpd_of_an_upsampled_coarse_file_and_its_advice_works(tmp_path, capsys):
    path = coarse_csv(tmp_path / "coarse.csv")
    assert main([str(path), "--dx", "0.05", "--json"]) == EXIT_NO_MPD
    out = capsys.readouterr()
    (record,) = json.loads(out.out)
    assert record["mpd_mm"] is None and record["spacing_mm"] is None
    assert_in(out.err, "pass --spacing 2 to compute it anyway (not ISO)")
    # the suggested option exists: MPD at 2 mm, marked not ISO
    assert main([str(path), "--dx", "0.05", "--spacing", "2", "--json"]) == EXIT_OK
    out = capsys.readouterr()
    (record,) = json.loads(out.out)
    assert record["spacing_mm"] == 2.0 and record["mpd_mm"] > 0
    assert_in(record["note"], "MPD not ISO 13473-1", "--spacing 2")
    assert_in(out.err, "note: ", "not ISO")


# --- 5: one meaning of spacing ---------------------------------------------------------

def test_spacing_takes_unit_strings_and_marks_non_iso_intervals():
    p = sine_profile(0.4, 1e-4, amplitude=1e-4, wavelength=8e-3)
    assert texture_measures(p, spacing="1 mm").spacing == pytest.approx(1e-3)
    assert texture_measures(p, spacing="1 mm").note == ""
    odd = texture_measures(p, spacing=0.7e-3)
    assert odd.spacing == pytest.approx(0.7e-3) and np.isfinite(odd.mpd)
    assert_in(odd.note, "MPD not ISO 13473-1: computed at an interval of 0.7 mm (spacing=0.0007)")
    with raises(ProfileError, match=r"spacing = 'one mm' cannot be read as a number with units"):
        texture_measures(p, spacing="one mm")
    with raises(ProfileError, match=r"spacing='1 kg'|spacing = '1 kg' has the dimension"):
        texture_measures(p, spacing="1 kg")
    with raises(ProfileError, match=r"spacing=-0.001: the MPD interval must be a positive length"):
        texture_measures(p, spacing=-1e-3)
    with naming.interface("config"):
        with raises(ProfileError, match=r"spacing: 0: the MPD interval must be a positive length"):
            texture_measures(p, spacing=0.0)


# --- 6: a file no reader knows --------------------------------------------------------

def test_unknown_format_is_one_short_paragraph(tmp_path, capsys):
    path = tmp_path / "s1.yaml"
    path.write_text("output: out/s1.nc\nprofiles: []\n")
    assert main([str(path)]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) < 700, err
    assert "Warning" not in err and "mpi4py" not in err
    assert_in(err, "error: ", "unknown file format (suffix .yaml)", "--format", "CAPTIF .dat")
    with raises(ProfileError, match=r"unknown file format .* give fmt="):
        load_profile(path)


# --- 7: bad option values are usage errors --------------------------------------------

@pytest.mark.parametrize("argv, flag", [
    (["--dx", "-1"], "--dx -1"),
    (["--spike-alpha", "-3"], "--spike-alpha -3"),
    (["--x-range", "10", "5"], "--x-range 10 5"),
    (["--max-dropout", "5"], "--max-dropout 5"),
    (["--spacing", "-1"], "--spacing -1"),
    (["--max-segment-spikes", "2"], "--max-segment-spikes 2"),
])
def test_bad_option_values_exit_2_naming_the_flag(tmp_path, capsys, argv, flag):
    path = coarse_csv(tmp_path / "good.csv", dx=0.5e-3)
    assert main([str(path), *argv]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.startswith(f"error: {flag}") and str(path) not in err, err


def test_a_missing_file_is_still_exit_1(tmp_path, capsys):
    assert main([str(tmp_path / "missing.csv")]) == EXIT_FAILED
    capsys.readouterr()


# --- 3: a stack of lines resampled to other row counts --------------------------------

def test_stack_of_lines_takes_any_row_count_with_the_default_strip(tmp_path):
    paths = []
    for r in range(5):
        x = np.arange(400) * 0.5e-3
        z = 0.3e-3 * np.sin(2 * np.pi * x / 10e-3 + r)
        paths.append(tmp_path / f"line{r}.csv")
        np.savetxt(paths[-1], np.column_stack([1e3 * x, 1e3 * z]), delimiter=",")
    surface = stack_lines(paths, dy=0.015, despike=False)
    assert surface.measured_dx == pytest.approx(0.5e-3)
    assert surface.strip(5).dy == pytest.approx(0.015)  # rows on the lines: as before
    for rows in (4, 8, 10):
        s = surface.strip(rows)  # the whole surface, half a dy beyond the outer lines
        assert s.n_rows == rows and s.dy * rows == pytest.approx(0.075)
        assert s.row(0).measured_dx == pytest.approx(0.5e-3)
    s8 = surface.strip(8)
    np.testing.assert_array_equal(s8.z[0], surface.z[0])  # beyond the outer line: that line
    lo, hi = surface.z.min(axis=0), surface.z.max(axis=0)  # between neighbouring lines
    assert np.all((s8.z >= lo - 1e-15) & (s8.z <= hi + 1e-15))
    assert surface.strip(8, y_range=(-0.0075, 0.0675)).dy == pytest.approx(s8.dy)
    with naming.interface("config"):
        with raises(ProfileError, match=r"set y_range: \[-0\.0075, 0\.0675\] \(the whole surface"):
            surface.strip(8, y_range=(-0.02, 0.08))
    with raises(ProfileError, match=r"y_range=\[-0\.0128571, 0\.0728571\] is the widest strip"):
        surface.strip(8, y_range=(-0.02, 0.08))
