"""Readers: every format, malformed input, NetCDF round trip."""

import sys

import numpy as np
import pytest

from helpers import raises, warns
from rrm_fast.errors import CleaningWarning, ProfileError, RRMError
from rrm_fast.profiles import Profile, captif_paths, load_profile, sine_profile
from rrm_fast.profiles.io import detect_format, read_raw


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_profile_error_is_in_the_family():
    assert issubclass(ProfileError, RRMError) and issubclass(ProfileError, ValueError)


@pytest.mark.parametrize("sep", [",", ";", "\t", " ", "   "])
@pytest.mark.parametrize("header", [True, False])
def test_text_delimiters_and_optional_header(tmp_path, sep, header):
    x = np.arange(50) * 0.1  # mm
    z = 0.01 * np.sin(x)
    lines = (["x_mm" + sep + "z_mm"] if header else []) + [f"{a}{sep}{b}" for a, b in zip(x, z)]
    p = write(tmp_path, "p.csv", "\n".join(lines) + "\n")
    xr, zr, fmt = read_raw(p)
    assert fmt == "text"
    np.testing.assert_allclose(xr, x * 1e-3)
    np.testing.assert_allclose(zr, z * 1e-3)


def test_text_units_apply_to_both_columns(tmp_path):
    p = write(tmp_path, "p.txt", "0 1\n1 2\n2 4\n")
    x, z, _ = read_raw(p, units="m")
    np.testing.assert_array_equal(x, [0, 1, 2])
    np.testing.assert_array_equal(z, [1, 2, 4])
    x, z, _ = read_raw(p, units="um")
    np.testing.assert_allclose(z, [1e-6, 2e-6, 4e-6])
    with raises(ProfileError, match="unknown units 'inch'"):
        read_raw(p, units="inch")


def test_text_comments_blank_lines_nan_and_empty_fields(tmp_path):
    p = write(tmp_path, "p.csv", "# a comment\nx,z\n\n0,1\n1,\n2,nan\n3,NaN\n4,5\n")
    x, z, _ = read_raw(p)
    assert np.isnan(z).sum() == 3 and x.size == 5


def test_empty_file(tmp_path):
    with raises(ProfileError, match="empty"):
        load_profile(write(tmp_path, "e.csv", ""))
    with raises(ProfileError, match="no data rows"):
        load_profile(write(tmp_path, "h.csv", "x,z\n"))


def test_single_column_names_line(tmp_path):
    with raises(ProfileError, match=r"s\.txt, line 2: expected 2 columns \(x, z\), found 1"):
        load_profile(write(tmp_path, "s.txt", "x\n1\n2\n3\n"))
    with raises(ProfileError, match="line 3: expected 2 columns"):
        load_profile(write(tmp_path, "t.csv", "0,1\n1,2\n2,3,4\n"))


def test_text_in_numeric_column_names_line(tmp_path):
    with raises(ProfileError, match=r"b\.csv, line 4: column z holds 'abc', not a number"):
        load_profile(write(tmp_path, "b.csv", "x,z\n0,1\n1,2\n2,abc\n"))
    with raises(ProfileError, match="line 3: column x holds 'oops'"):
        load_profile(write(tmp_path, "c.csv", "0,1\n1,2\noops,3\n"))


def test_missing_distance_is_an_error(tmp_path):
    with raises(ProfileError, match="line 2: column x is empty or NaN"):
        load_profile(write(tmp_path, "d.csv", "0,1\n,2\n2,3\n"))


def test_all_nan_heights(tmp_path):
    with raises(ProfileError, match="every height is NaN"):
        load_profile(write(tmp_path, "n.csv", "0,nan\n1,nan\n2,nan\n"))


def test_single_row(tmp_path):
    with raises(ProfileError, match="only 1 data row"):
        load_profile(write(tmp_path, "one.csv", "0,1\n"))


def test_binary_garbage_is_refused(tmp_path):
    p = tmp_path / "g.txt"
    p.write_bytes(b"\xff\xfe\x00\x81garbage")
    with raises(ProfileError, match="not a text file"):
        load_profile(p)


def test_missing_file_and_directory(tmp_path):
    with raises(ProfileError, match="no such file"):
        load_profile(tmp_path / "nope.csv")
    with raises(ProfileError, match="directory"):
        load_profile(tmp_path, fmt="text")


def test_unknown_format(tmp_path):
    with raises(ProfileError, match="unknown format 'xls'"):
        load_profile(write(tmp_path, "a.csv", "0,1\n1,2\n"), fmt="xls")


def test_decreasing_x_is_sorted_or_refused(tmp_path):
    x = np.arange(100)[::-1] * 0.1
    text = "\n".join(f"{a},{np.sin(a)}" for a in x)
    p = write(tmp_path, "dec.csv", text)
    with warns(CleaningWarning, "cleaning step sort: 100 of 100 samples .* were out of distance order"):
        prof = load_profile(p, despike=False, detrend=False)
    steps = {s.name: s for s in prof.report}
    assert steps["sort"].touched == 100  # every point moved (odd middle would stay)
    np.testing.assert_allclose(prof.z, 1e-3 * np.sin(np.arange(100) * 0.1), atol=1e-15)
    with raises(ProfileError, match="does not increase at sample 1.*sort=True"):
        load_profile(p, sort=False)


def test_captif_reader_and_sign_convention():
    path = captif_paths()["station_0"]
    x, z, fmt = read_raw(path)
    assert fmt == "captif" and detect_format(path) == "captif"
    assert x.size == 51067
    # First data row: "1.000  0.000  -3.015" -> depth is height, no sign change.
    assert x[0] == 0.0 and z[0] == pytest.approx(-3.015e-3)
    assert np.isnan(z).sum() == int(round(0.08563260030939746 * 51067))


def test_captif_paths_are_bundled():
    paths = captif_paths()
    assert set(paths) == {"station_0", "station_1", "station_10"}
    for p in paths.values():
        assert p.is_file() and p.parent.name == "captif"
    assert (paths["station_0"].parent / "LICENSE").is_file()
    assert (paths["station_0"].parent / "README.md").is_file()


def _captif_text(rows):
    head = ["Road Name\tCAPTIF\t", "Ref Station\t0\t", "Start Pos (m)\t0\t", "End Pos (m)\t0\t",
            "Direction\tincreasing\t", "Wheel Path\tLeft\t", "Date\t11/10/2021\t", "File No.\t0\t",
            "Current Pos\t0.0\t", "*****DATA*****\t\t", "Data Point No:\tDistance (mm)\tDepth (mm)"]
    return "\r\n".join(head + rows) + "\r\n"


def test_captif_malformed_row_names_line(tmp_path):
    rows = [f"{i + 1}.000\t{0.037 * i:.3f}\t{np.sin(i):.3f}" for i in range(20)]
    rows[5] = "6.000\t0.185\tdeep"
    p = write(tmp_path, "bad.dat", _captif_text(rows))
    with raises(ProfileError, match=r"bad\.dat, line 17: column depth holds 'deep'"):
        load_profile(p)
    rows[5] = "6.000\t0.185"
    p = write(tmp_path, "short.dat", _captif_text(rows))
    with raises(ProfileError, match="line 17: expected 3 columns"):
        load_profile(p)


def test_captif_without_marker_is_refused(tmp_path):
    p = write(tmp_path, "plain.dat", "0\t1\n1\t2\n")
    assert detect_format(p) == "text"
    with raises(ProfileError, match=r"no '\*\*\*\*\*DATA\*\*\*\*\*' line"):
        load_profile(p, fmt="captif")


def test_captif_header_only(tmp_path):
    with raises(ProfileError, match="no data rows"):
        load_profile(write(tmp_path, "h.dat", _captif_text([])))


def test_npy_one_and_two_columns(tmp_path):
    z = np.sin(np.arange(200) * 0.1)  # mm
    p1 = tmp_path / "z.npy"
    np.save(p1, z)
    with raises(ProfileError, match="needs its spacing: pass dx="):
        load_profile(p1)
    prof = load_profile(p1, dx=1e-4, detrend=False, despike=False)
    assert prof.dx == 1e-4 and prof.n == 200
    np.testing.assert_allclose(prof.z, z * 1e-3)
    p2 = tmp_path / "xz.npy"
    np.save(p2, np.column_stack([np.arange(200) * 0.1, z]))
    prof2 = load_profile(p2, detrend=False, despike=False)
    assert prof2.dx == pytest.approx(1e-4)
    np.testing.assert_allclose(prof2.z, z * 1e-3)


@pytest.mark.parametrize(
    "arr, match",
    [
        (np.zeros((3, 3, 3)), r"shape \(3, 3, 3\)"),
        (np.zeros((5, 3)), r"shape \(5, 3\)"),
        (np.array(["a", "b"]), "not numbers"),
        (np.zeros(0), "empty array"),
        (np.zeros((0, 2)), "empty array"),
    ],
)
def test_npy_malformed(tmp_path, arr, match):
    p = tmp_path / "bad.npy"
    np.save(p, arr)
    with raises(ProfileError, match=match):
        load_profile(p, dx=1e-4)


def test_npy_corrupt(tmp_path):
    p = tmp_path / "c.npy"
    p.write_bytes(b"not an npy file at all")
    with raises(ProfileError, match="not a readable .npy"):
        load_profile(p)


def test_netcdf_round_trip(tmp_path, captif_profiles):
    prof = captif_profiles["station_1"]
    path = tmp_path / "p.nc"
    prof.to_netcdf(path)
    back = load_profile(path)
    assert back.sha256 == prof.sha256 and back.name == "station_1" and back.dx == prof.dx
    np.testing.assert_array_equal(back.z, prof.z)
    np.testing.assert_array_equal(back.dropouts, prof.dropouts)
    assert back.report[0].name == "netcdf"
    s = sine_profile(0.05, 1e-4, amplitude=1e-4, wavelength=5e-3)
    s.to_netcdf(tmp_path / "s.nc")
    assert load_profile(tmp_path / "s.nc").sha256 == s.sha256


def test_netcdf_not_ours(tmp_path):
    xr = pytest.importorskip("xarray")
    p = tmp_path / "other.nc"
    xr.Dataset({"h": ("x", np.zeros(5))}).to_netcdf(p, engine="netcdf4")
    with raises(ProfileError, match="not a profile written by Profile.to_netcdf"):
        load_profile(p)
    q = tmp_path / "junk.nc"
    q.write_text("junk")
    with raises(ProfileError, match="cannot read as NetCDF"):
        load_profile(q)


def test_surfacetopography_formats(tmp_path):
    st = pytest.importorskip("SurfaceTopography")
    heights = np.outer(np.sin(np.arange(400) * 0.05), np.ones(8))  # [um]
    topo = st.Topography(heights, (4.0, 0.08), unit="mm")  # 0.01 mm spacing along x
    path = tmp_path / "t.x3p"
    topo.to_x3p(str(path))
    prof = load_profile(path, despike=False, detrend=False)
    assert prof.n == 400 and prof.dx == pytest.approx(1e-5)
    np.testing.assert_allclose(prof.z, 1e-3 * heights[:, 4], rtol=1e-6, atol=1e-12)


def test_surfacetopography_missing_gives_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "SurfaceTopography", None)
    p = tmp_path / "t.x3p"
    p.write_bytes(b"PK")
    with raises(ProfileError, match=r"SurfaceTopography.*not installed.*pip install"):
        load_profile(p)


def test_profile_validation():
    with raises(ProfileError, match="NaN or infinite"):
        Profile(z=np.array([0.0, np.nan, 1.0]), dx=1e-4)
    with raises(ProfileError, match="positive finite"):
        Profile(z=np.zeros(4), dx=0.0)
    with raises(ProfileError, match="1-D"):
        Profile(z=np.zeros((2, 2)), dx=1e-4)
    with raises(ProfileError, match="at least 2"):
        Profile(z=np.zeros(1), dx=1e-4)


def test_profile_properties_and_checksum():
    import hashlib

    z = np.arange(10, dtype=float) * 1e-5
    p = Profile(z=z, dx=2e-4, name="r")
    assert p.n == 10 and p.length == pytest.approx(2e-3)
    np.testing.assert_allclose(p.x, np.arange(10) * 2e-4)
    want = hashlib.sha256(z.tobytes() + np.float64(2e-4).tobytes()).hexdigest()
    assert p.sha256 == want
    assert not p.z.flags.writeable
    with pytest.raises(AttributeError):
        p.dx = 1.0
