"""Units per column: x_units / z_units / units, header suffixes, contradictions (#10)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import assert_in, raises
from rrm_fast.errors import ProfileError
from rrm_fast.profiles import captif_paths, load_profile, sine_profile
from rrm_fast.profiles.__main__ import main
from rrm_fast.profiles.io import READER_OPTIONS, UNITS, read_raw

ROWS = "0,1\n1,2\n2,4\n"


def write(tmp_path, text, name="p.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize("header, x_scale, z_scale", [
    ("Distance_m,Profile_mm", 1.0, 1e-3),
    ("Distance (m),Profile [mm]", 1.0, 1e-3),
    ("x [mm],z (mm)", 1e-3, 1e-3),
    ("x_mm,height_um", 1e-3, 1e-6),
    ("x_mm,height_µm", 1e-3, 1e-6),
    ("x_mm,height [μm]", 1e-3, 1e-6),  # the Greek mu
    ('"Distance (m)","Height (microns)"', 1.0, 1e-6),
    ("distance_km,z_nm", 1e3, 1e-9),
    ("Distance_M,Profile_MM", 1.0, 1e-3),
    ("x_cm;z_mm", 1e-2, 1e-3),
    ("x/m\tz/mm", 1.0, 1e-3),
    ("x,z", 1e-3, 1e-3),  # no unit: the default, mm
    ("Distance,Profile_um", 1e-3, 1e-6),  # one column named, the other default
    ("x_sum,z_norm", 1e-3, 1e-3),  # words ending in m are not units
])
def test_header_names_the_unit_of_each_column(tmp_path, header, x_scale, z_scale):
    sep = ";" if ";" in header else "\t" if "\t" in header else ","
    p = write(tmp_path, header + "\n" + ROWS.replace(",", sep))
    x, z, _ = read_raw(p)
    np.testing.assert_allclose(x, np.array([0, 1, 2]) * x_scale)
    np.testing.assert_allclose(z, np.array([1, 2, 4]) * z_scale)


@pytest.mark.parametrize("header", ["Distance (m) Profile (mm)", "x_m z_mm", "Distance along (m) Profile (mm)"])
def test_blank_separated_header(tmp_path, header):
    p = write(tmp_path, header + "\n0 1\n1 2\n2 4\n", "p.txt")
    x, z, _ = read_raw(p)
    np.testing.assert_allclose(x, [0, 1, 2])
    np.testing.assert_allclose(z, [1e-3, 2e-3, 4e-3])


def test_explicit_units_and_precedence(tmp_path):
    p = write(tmp_path, "x,z\n" + ROWS)
    x, z, _ = read_raw(p, units="m")
    np.testing.assert_array_equal(z, [1, 2, 4])
    x, z, _ = read_raw(p, x_units="m", z_units="um")
    np.testing.assert_array_equal(x, [0, 1, 2])
    np.testing.assert_allclose(z, [1e-6, 2e-6, 4e-6])
    # x_units / z_units win over the shortcut.
    x, z, _ = read_raw(p, units="m", z_units="mm")
    np.testing.assert_array_equal(x, [0, 1, 2])
    np.testing.assert_allclose(z, [1e-3, 2e-3, 4e-3])
    with raises(ProfileError, match="unknown x_units 'ft'; use one of m, mm, um, µm, nm, cm, km"):
        read_raw(p, x_units="ft")


def test_explicit_unit_agreeing_with_the_header_is_fine(tmp_path):
    p = write(tmp_path, "Distance_m,Profile_mm\n" + ROWS)
    a = load_profile(p, despike=False)
    b = load_profile(p, x_units="m", z_units="mm", despike=False)
    assert a.sha256 == b.sha256
    assert_in(a.source, "x in m (header 'Distance_m')", "z in mm (header 'Profile_mm')")
    assert_in(b.source, "x in m (given)")


def test_contradiction_is_an_error_in_each_interface(tmp_path, capsys):
    p = write(tmp_path, "Distance_m,Profile_mm\n" + ROWS)
    with raises(ProfileError, match=r"p\.csv: units='mm' contradicts the header \(line 1\), which gives "
                                    r"the x column \('Distance_m'\) in m; drop units"):
        load_profile(p, units="mm")
    with raises(ProfileError, match="z_units='um' contradicts the header .* z column .*'Profile_mm'"):
        load_profile(p, z_units="um")
    assert main([str(p), "--x-units", "mm"]) == 1
    err = capsys.readouterr().err
    assert_in(err, "--x-units mm contradicts the header", "drop --x-units")
    assert "x_units=" not in err


def test_header_unit_that_is_not_a_length(tmp_path):
    p = write(tmp_path, "Time (s),z_mm\n" + ROWS)
    with raises(ProfileError, match=r"line 1: the header gives the x column \('Time \(s\)'\) in 's', "
                                    r"which is not a length unit .* give x_units="):
        load_profile(p)
    # Saying what the column is overrides the header.
    x, _, _ = read_raw(p, x_units="m")
    np.testing.assert_array_equal(x, [0, 1, 2])


def test_ambiguous_blank_header(tmp_path):
    p = write(tmp_path, "distance of the scan (m) height\n0 1\n1 2\n", "p.txt")
    with raises(ProfileError, match=r"names 1 unit\(s\) for 2 columns.*give x_units= and z_units="):
        read_raw(p)
    x, z, _ = read_raw(p, x_units="m", z_units="mm")
    np.testing.assert_array_equal(x, [0, 1])


def test_captif_units_come_from_its_column_header():
    path = captif_paths()["station_0"]
    prof = load_profile(path, spike_alpha=6.0)
    assert load_profile(path, spike_alpha=6.0, units="mm").sha256 == prof.sha256
    assert_in(prof.source, "x in mm (header 'Distance (mm)')")
    with raises(ProfileError, match=r"station_0\.dat: units='m' contradicts the CAPTIF column header"):
        load_profile(path, units="m")


def test_npy_and_netcdf_units(tmp_path):
    xz = tmp_path / "xz.npy"
    np.save(xz, np.column_stack([np.arange(5.0), np.arange(5.0)]))
    x, z, _ = read_raw(xz, x_units="m", z_units="um")
    np.testing.assert_allclose(x, np.arange(5.0))
    np.testing.assert_allclose(z, np.arange(5.0) * 1e-6)
    nc = tmp_path / "s.nc"
    s = sine_profile(0.05, 1e-4, amplitude=1e-4, wavelength=5e-3)
    s.to_netcdf(nc)
    assert load_profile(nc, units="m").sha256 == s.sha256
    with raises(ProfileError, match="units='mm' contradicts the NetCDF file"):
        load_profile(nc, units="mm")


def test_reader_options_reach_sweep_profile_entries():
    assert set(READER_OPTIONS) == {"fmt", "units", "x_units", "z_units", "max_bytes"}
    from rrm_fast.sweep.config import CLEANING_KEYS

    assert set(READER_OPTIONS) <= set(CLEANING_KEYS)


_SPELLINGS = {"m": ["m", "metres", "meter"], "mm": ["mm", "millimetres"], "um": ["um", "µm", "micron"],
              "nm": ["nm"], "cm": ["cm"]}


@settings(max_examples=40, deadline=None)
@given(x_unit=st.sampled_from(sorted(_SPELLINGS)), z_unit=st.sampled_from(sorted(_SPELLINGS)),
       data=st.data(), style=st.sampled_from(["_{}", " ({})", " [{}]", "-{}", "/{}"]),
       sep=st.sampled_from([",", ";", "\t"]), name=st.sampled_from(["x", "Distance", "pos"]))
def test_any_spelling_of_a_header_unit(tmp_path_factory, x_unit, z_unit, data, style, sep, name):
    xs = data.draw(st.sampled_from(_SPELLINGS[x_unit]))
    zs = data.draw(st.sampled_from(_SPELLINGS[z_unit]))
    header = name + style.format(xs) + sep + "Height" + style.format(zs)
    p = tmp_path_factory.mktemp("h") / "p.csv"
    p.write_text(header + "\n" + ROWS.replace(",", sep), encoding="utf-8")
    x, z, _ = read_raw(p)
    np.testing.assert_allclose(x, np.array([0, 1, 2]) * UNITS[x_unit])
    np.testing.assert_allclose(z, np.array([1, 2, 4]) * UNITS[z_unit])
