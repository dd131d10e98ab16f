"""Reader robustness (#11): huge files, encodings, binary data, complex and flat heights."""

import os
import time

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from helpers import assert_in, raises
from rrm_fast.errors import ProfileError
from rrm_fast.profiles import MAX_FILE_BYTES, Profile, load_profile, sine_profile, texture_measures
from rrm_fast.profiles.__main__ import main
from rrm_fast.profiles.clean import clean
from rrm_fast.profiles.io import _parse_rows, read_raw
from rrm_fast.profiles.texture import FLAT_RQ_RELATIVE


def test_a_huge_sparse_file_is_refused_at_once(tmp_path, capsys):
    path = tmp_path / "huge.csv"
    with open(path, "wb") as fh:
        fh.truncate(2 * 2**30)  # 2 GiB of nothing, on disk as (almost) nothing
    assert MAX_FILE_BYTES == 2**30
    t0 = time.perf_counter()
    with raises(ProfileError, match=r"huge\.csv: the file is 2 GiB, more than the readers' limit of 1 GiB"
                                    r".*pass max_bytes=2147483648 to read it"):
        load_profile(path)
    assert time.perf_counter() - t0 < 2
    if os.stat(path).st_blocks * 512 < 2**20:  # the file system kept it sparse
        with raises(ProfileError, match="sparse or preallocated file"):
            load_profile(path)
    assert main([str(path)]) == 1
    assert_in(capsys.readouterr().err, "pass --max-bytes 2147483648")


def test_max_bytes_raises_or_removes_the_limit(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("0,1\n1,2\n2,3\n")
    with raises(ProfileError, match="the file is 12 bytes, more than the readers' limit of 10 bytes"):
        read_raw(path, max_bytes=10)
    assert read_raw(path, max_bytes=None)[0].size == 3
    assert read_raw(path, max_bytes=100)[0].size == 3
    with raises(ProfileError, match="max_bytes=-1 must be a positive number of bytes"):
        read_raw(path, max_bytes=-1)


def test_a_sparse_file_under_the_limit_is_not_text(tmp_path):
    path = tmp_path / "zeros.csv"
    with open(path, "wb") as fh:
        fh.truncate(50 * 2**20)
    t0 = time.perf_counter()
    with raises(ProfileError, match=r"zeros\.csv: not a text file \(it holds NUL bytes"):
        load_profile(path)
    assert time.perf_counter() - t0 < 2


def test_latin1_header_is_read(tmp_path):
    path = tmp_path / "latin1.csv"
    text = "Entfernung (mm);Höhe (µm)\n" + "".join(f"{i * 0.1:.1f};{np.sin(i):.3f}\n" for i in range(50))
    path.write_bytes(text.encode("latin-1"))
    x, z, _ = read_raw(path)
    assert x.size == 50 and x[1] == pytest.approx(1e-4)
    assert z[1] == pytest.approx(np.sin(1) * 1e-6, abs=1e-9)  # µm from the header
    # Latin-1 bytes that are not UTF-8 only after the first lines are read too.
    late = tmp_path / "late.csv"
    late.write_bytes(b"x,z\n" + b"".join(b"%d,1\n" % i for i in range(20000)) + b"# r\xe9sum\xe9\n")
    assert read_raw(late)[0].size == 20000


def test_utf8_with_byte_order_mark(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes("\ufeffDistance_m,Profile_mm\n0,1\n0.001,2\n".encode("utf-8"))
    x, z, _ = read_raw(path)
    np.testing.assert_allclose(x, [0, 1e-3])


@pytest.mark.parametrize("data, match", [
    (b"\x00\x01 not, a\nprofile at all\n", "not a text file (it holds NUL bytes"),
    ("x,z\n0,1\n".encode("utf-16"), "NUL bytes, as UTF-16 text does"),
    (bytes(range(1, 9)) * 20 + b"\n", "control bytes"),
    (b"1" * 70000, "first line is longer than 65536 bytes"),
])
def test_binary_files_are_refused(tmp_path, data, match):
    path = tmp_path / "b.csv"
    path.write_bytes(data)
    with pytest.raises(ProfileError) as info:
        load_profile(path)
    assert_in(str(info.value), "b.csv: ", match)


def test_a_long_line_later_in_the_file(tmp_path):
    path = tmp_path / "long.csv"
    path.write_text("0,1\n1,2\n" + "3," + "4" * 70000 + "\n")
    with raises(ProfileError, match=r"long\.csv, line 3: longer than 65536 characters"):
        load_profile(path)


def test_complex_heights_are_an_error(tmp_path):
    text = tmp_path / "c.csv"
    text.write_text("x,z\n0,1\n1,2+3j\n2,1\n")
    with raises(ProfileError, match=r"c\.csv, line 3: column z holds '2\+3j', a complex number"):
        load_profile(text)
    npy = tmp_path / "c.npy"
    np.save(npy, np.array([1 + 1j, 2, 3]))
    with raises(ProfileError, match=r"c\.npy: the values of the array are complex numbers.*z\.real"):
        load_profile(npy, dx=1e-4)
    with raises(ProfileError, match="Profile 'p': the heights are complex numbers"):
        Profile(z=np.array([1.0, 2.0 + 0j]), dx=1e-4, name="p")
    with raises(ProfileError, match="scan: the heights are complex numbers"):
        clean(np.arange(3.0), np.array([0, 1, 2], dtype=complex), label="scan")
    with raises(ProfileError, match="heights are not numbers"):
        Profile(z=["a", "b"], dx=1e-4)


@pytest.mark.parametrize("offset", [0.0, 5e-3, 1e3])
def test_a_flat_profile_has_no_skewness(tmp_path, offset):
    flat = Profile(z=np.full(4000, offset), dx=5e-5)
    t = texture_measures(flat)
    assert t.rq == 0 and t.rms_slope == 0 and t.mpd == 0
    assert np.isnan(t.rsk) and np.isnan(t.rku)
    assert_in(t.note, "Rsk and Rku undefined: the profile is flat")
    # Read from a file, detrended: the residue is rounding, not texture.
    path = tmp_path / "flat.csv"
    path.write_text("x,z\n" + "".join(f"{i * 0.05:.2f},{offset * 1e3 + 0.01 * i * 0.05}\n" for i in range(4000)))
    t = texture_measures(load_profile(path))
    assert np.isnan(t.rsk) and np.isnan(t.rku) and t.rq == 0
    # The tiniest real texture is still texture.
    tiny = sine_profile(0.2, 5e-5, amplitude=1e-9, wavelength=5e-3)
    assert np.isfinite(texture_measures(tiny).rsk) and 1e-9 > 1e3 * FLAT_RQ_RELATIVE * 5e-5


def test_trailing_comments_and_fields(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("x,z\n0,1 # first\n1,2,\n2,\n3,4\n")
    x, z, _ = read_raw(path)
    np.testing.assert_array_equal(x * 1e3, [0, 1, 2, 3])
    assert np.isnan(z[2]) and z[3] == pytest.approx(4e-3)


_token = st.one_of(
    st.floats(-1e6, 1e6, allow_nan=False).map(repr),
    st.integers(-1000, 1000).map(str),
    st.sampled_from(["nan", "NaN", "", "inf", "-inf"]),
)


@settings(max_examples=60, deadline=None)
@given(rows=st.lists(st.tuples(st.floats(-1e4, 1e4, allow_nan=False).map(repr), _token),
                     min_size=2, max_size=30),
       sep=st.sampled_from([",", ";", "\t", " "]), trailing=st.booleans())
def test_fast_reader_agrees_with_the_row_parser(tmp_path_factory, rows, sep, trailing):
    assume(sep != " " or all(z != "" for _, z in rows))  # an empty field needs a separator
    lines = [f"{x}{sep}{z}{sep if trailing and sep != ' ' else ''}" for x, z in rows]
    path = tmp_path_factory.mktemp("f") / "p.csv"
    path.write_text("x_mm" + sep + "z_mm\n" + "\n".join(lines) + "\n")
    x, z, _ = read_raw(path)
    exact = _parse_rows(path, str(path), "utf-8", 1, ("x", "z"), None if sep == " " else sep)
    np.testing.assert_array_equal(x, exact[:, 0] * 1e-3)
    np.testing.assert_array_equal(z, exact[:, 1] * 1e-3)
    want = [np.nan if t.lower() in ("nan", "", "inf", "-inf") else float(t) for _, t in rows]
    np.testing.assert_array_equal(exact[:, 1], want)
