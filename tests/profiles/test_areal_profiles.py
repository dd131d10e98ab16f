"""Areal profiles: the type, the readers (round trips), cleaning, the strip under the tire,
ISO 25178 texture measures on planted surfaces, and the seeded synthetic surfaces."""

import math

import numpy as np
import pytest

from rrm_fast import ProfileError, RRMWarning
from rrm_fast.profiles import Profile
from rrm_fast.profiles.areal import (ArealProfile, areal_texture, chip_seal_surface,
                                     clean_areal, detrend_plane, load_areal, stack_lines,
                                     strip, surrogate_areal, synthetic_areal, tined_surface)
from rrm_fast.profiles.texture import mean_profile_depth

from helpers import raises, warns

DX, DY = 1e-4, 5e-4


def grid(n_rows=12, n=1200, dx=DX, dy=DY):
    return np.arange(n) * dx, np.arange(n_rows) * dy


def bumpy(n_rows=12, n=1200, seed=0):
    rng = np.random.default_rng(seed)
    z = 3e-4 * rng.standard_normal((n_rows, n))
    return (z + np.roll(z, 1, axis=1) + np.roll(z, -1, axis=1)) / 3


# --- the type ----------------------------------------------------------------------------

def test_type_checks_and_keeps_its_heights():
    z = bumpy()
    p = ArealProfile(z=z, dx=DX, dy=DY, name="s")
    assert (p.n_rows, p.n_samples) == z.shape
    assert p.length == pytest.approx(1200 * DX) and p.breadth == pytest.approx(12 * DY)
    assert not p.z.flags.writeable and p.sha256 == ArealProfile(z=z.copy(), dx=DX, dy=DY).sha256
    assert ArealProfile(z=z, dx=DX, dy=2 * DY).sha256 != p.sha256
    row = p.row(3)
    assert isinstance(row, Profile) and np.array_equal(row.z, z[3]) and row.dx == DX
    assert len(p.rows()) == 12
    with raises(ProfileError, match="2-D array"):
        ArealProfile(z=np.zeros(10), dx=DX, dy=DY)
    with raises(ProfileError, match="NaN or infinite"):
        ArealProfile(z=np.full((2, 5), np.nan), dx=DX, dy=DY)
    with raises(ProfileError, match="spacing dy = -1"):
        ArealProfile(z=np.zeros((2, 5)), dx=DX, dy=-1)


# --- readers: round trips ----------------------------------------------------------------

def test_netcdf_round_trip(tmp_path):
    z = bumpy()
    drop = np.zeros(z.shape, bool)
    drop[2, 5] = True
    p = ArealProfile(z=z, dx=DX, dy=DY, name="nc", source="test", dropouts=drop)
    p.to_netcdf(tmp_path / "s.nc")
    q = load_areal(tmp_path / "s.nc")
    assert np.array_equal(q.z, p.z) and q.sha256 == p.sha256 and (q.dx, q.dy) == (DX, DY)
    assert q.name == "nc" and q.source == "test" and np.array_equal(q.dropouts, drop)
    # a 1-D profile's NetCDF is not a surface
    Profile(z=z[0], dx=DX).to_netcdf(tmp_path / "line.nc")
    with raises(ProfileError, match="not a surface written by ArealProfile.to_netcdf"):
        load_areal(tmp_path / "line.nc")


def test_npy_grid_in_mm_with_its_spacing(tmp_path):
    x, y = grid()
    plane = 0.2 + 0.01 * x[None, :] * 1e3 + 0.03 * y[:, None] * 1e3  # mm
    z_mm = bumpy() * 1e3 + plane
    np.save(tmp_path / "g.npy", z_mm)
    raw = load_areal(tmp_path / "g.npy", dx=DX, dy=DY, detrend=False, despike=False)
    np.testing.assert_allclose(raw.z, z_mm * 1e-3, rtol=1e-15)
    clean = load_areal(tmp_path / "g.npy", dx=DX, dy=DY, despike=False)
    np.testing.assert_allclose(clean.z, detrend_plane(z_mm * 1e-3, DX, DY)[0], atol=1e-18)
    assert [s.name for s in clean.report][-1] == "detrend"
    along_y = load_areal(tmp_path / "g.npy", dx=DY, dy=DX, travel="y", detrend=False,
                         despike=False)
    np.testing.assert_allclose(along_y.z, raw.z.T) and (along_y.dx, along_y.dy) == (DX, DY)
    with raises(ProfileError, match="pass dx= and dy="):
        load_areal(tmp_path / "g.npy", dx=DX)
    np.save(tmp_path / "line.npy", z_mm[0])
    with raises(ProfileError, match="2-D array of heights"):
        load_areal(tmp_path / "line.npy", dx=DX, dy=DY)


@pytest.mark.parametrize("writer", ["x3p", "netcdf"])
def test_surfacetopography_formats(tmp_path, writer):
    """Written by SurfaceTopography, read through its reader: heights [x, y] become rows."""
    Topography = pytest.importorskip("SurfaceTopography").Topography
    nx, ny = 300, 7
    z_um = bumpy(ny, nx).T * 1e6  # [x, y], micrometres
    topo = Topography(z_um, (nx * 2.0, ny * 10.0), unit="um", periodic=False)  # sizes in um
    path = tmp_path / ("s.x3p" if writer == "x3p" else "s_st.nc")
    (topo.to_x3p if writer == "x3p" else topo.to_netcdf)(str(path))
    p = load_areal(path, fmt="surfacetopography", detrend=False, despike=False)
    assert p.z.shape == (ny, nx)
    assert p.dx == pytest.approx(2e-6) and p.dy == pytest.approx(10e-6)
    np.testing.assert_allclose(p.z, z_um.T * 1e-6, rtol=1e-12, atol=1e-18)


def test_a_surfacetopography_netcdf_is_read_by_its_reader(tmp_path):
    """A .nc file without ArealProfile.to_netcdf's marker goes to SurfaceTopography's
    reader (and is cleaned as any measured surface); fmt="netcdf" names the way out."""
    Topography = pytest.importorskip("SurfaceTopography").Topography
    from rrm_fast.profiles import naming

    nx, ny = 300, 7
    z_um = bumpy(ny, nx).T * 1e6  # [x, y], micrometres
    topo = Topography(z_um, (nx * 2.0, ny * 10.0), unit="um", periodic=False)
    path = tmp_path / "scan.nc"
    topo.to_netcdf(str(path))
    p = load_areal(path, detrend=False, despike=False)
    ref = load_areal(path, fmt="surfacetopography", detrend=False, despike=False)
    assert np.array_equal(p.z, ref.z) and (p.dx, p.dy) == (ref.dx, ref.dy)
    np.testing.assert_allclose(p.z, z_um.T * 1e-6, rtol=1e-12, atol=1e-18)
    assert p.name == "scan" and p.source.endswith("(SurfaceTopography)")
    assert [s.name for s in load_areal(path, despike=False).report][-1] == "detrend"
    with raises(ProfileError, match="not a surface written by ArealProfile.to_netcdf .* "
                                    "pass fmt='surfacetopography'"):
        load_areal(path, fmt="netcdf")
    with naming.interface("config"), raises(ProfileError, match="set fmt: surfacetopography"):
        load_areal(path, fmt="netcdf")
    # a NetCDF file that neither reads: both attempts named
    import xarray as xr

    xr.Dataset({"a": (("p", "q"), np.zeros((3, 4)))}).to_netcdf(tmp_path / "other.nc")
    with raises(ProfileError, match="not written by ArealProfile.to_netcdf .* read as "
                                    "fmt='surfacetopography', and that failed: "
                                    "SurfaceTopography cannot read it"):
        load_areal(tmp_path / "other.nc")
    (tmp_path / "text.nc").write_text("not NetCDF at all")
    with raises(ProfileError, match="cannot read as NetCDF .* give fmt= "):
        load_areal(tmp_path / "text.nc")


def test_stack_of_laser_lines(tmp_path):
    z = bumpy(4, 900)
    x = np.arange(900) * DX
    paths = []
    for r in range(4):
        zr = z[r].copy()
        if r == 1:
            zr[100] = np.nan  # a dropout
        n = 900 - 10 * r  # lines of different length: cut to the shortest
        path = tmp_path / f"line{r}.csv"
        np.savetxt(path, np.column_stack([x[:n] * 1e3, zr[:n] * 1e3]), delimiter=",",
                   header="x,z", comments="")
        paths.append(path)
    p = stack_lines(paths, dy=2e-3, units="mm", despike=False, detrend=False, name="lines")
    assert p.z.shape == (4, 870) and p.dy == 2e-3 and p.dx == pytest.approx(DX)
    want = z[:, :870].copy()
    want[1, 100] = 0.5 * (z[1, 99] + z[1, 101])  # linear fill
    np.testing.assert_allclose(p.z, want, rtol=1e-9, atol=1e-15)
    assert p.dropouts[1, 100] and p.dropouts.sum() == 1
    assert p.report[0].name == "stack" and p.report[0].touched == 60
    planed = stack_lines(paths, dy=2e-3, units="mm", despike=False)
    np.testing.assert_allclose(planed.z, detrend_plane(p.z, p.dx, 2e-3)[0], atol=1e-15)


# --- cleaning ----------------------------------------------------------------------------

def test_plane_not_line_detrending():
    x, y = grid()
    z = bumpy()
    tilted = z + 1e-4 + 0.02 * x[None, :] - 0.05 * y[:, None]
    out, step = detrend_plane(tilted, DX, DY)
    np.testing.assert_allclose(out, detrend_plane(z, DX, DY)[0], atol=1e-17)
    assert step.name == "detrend" and "c = " in step.detail
    # the cross slope between rows survives a per-row line but not the plane
    rows_only = np.array([r - np.polyval(np.polyfit(x, r, 1), x) for r in tilted])
    assert np.ptp(rows_only.mean(axis=1)) < 1e-15 < np.ptp(out.mean(axis=1)) + 1e-15


def test_cleaning_per_row():
    z = bumpy()
    z[3, 50:53] = np.nan
    z[5, 200] += 0.05  # a spike: 50 mm over one sample
    out, dx, mask, report = clean_areal(z, DX, DY, detrend=False)
    names = [s.name for s in report]
    assert names == ["dropouts", "spikes", "detrend"]
    assert mask[3, 50:53].all() and mask.sum() == 3
    np.testing.assert_allclose(out[3, 50:53], np.interp([50, 51, 52], [49, 53], z[3, [49, 53]]))
    assert abs(out[5, 200]) < 2e-3 and report[1].touched >= 2
    crop, dx2, _, rep = clean_areal(bumpy(), DX, DY, x_range=(0.01, 0.05), dx=2e-4,
                                    despike=False)
    assert dx2 == 2e-4 and crop.shape == (12, 201) and "cut_range" in [s.name for s in rep]
    with raises(ProfileError, match="cut_plates=True is for laser lines"):
        clean_areal(z, DX, DY, cut_plates=True, plate_threshold=0.03)
    holey = np.full((2, 10), np.nan)
    holey[0, 0] = 0.0
    with raises(ProfileError, match="dropouts, above the allowed"):
        clean_areal(holey, DX, DY)


# --- the strip under the tire --------------------------------------------------------------

def test_strip_rows_at_the_tread_row_centres():
    x, y = grid(n_rows=21)
    z = (1e-3 * y[:, None] + 0 * x[None, :]) + np.sin(x / 7e-4)[None, :] * 1e-5
    p = ArealProfile(z=z, dx=DX, dy=DY)
    s = strip(p, 4, y_range=(0.001, 0.009))
    centres = 0.001 + (np.arange(4) + 0.5) * 0.002
    # linear in y: linear interpolation is exact
    np.testing.assert_allclose(s.z, 1e-3 * centres[:, None] + np.sin(x / 7e-4)[None, :] * 1e-5,
                               rtol=1e-12)
    assert s.dy == pytest.approx(0.002) and s.n_rows == 4 and s.report[-1].name == "strip"
    near = p.strip(4, y_range=(0.001, 0.009), method="nearest")
    np.testing.assert_array_equal(near.z, z[np.round(centres / DY).astype(int)])
    middle = p.strip(3, width=0.006)
    np.testing.assert_allclose(middle.z[1], z[10])  # the middle row of 21 at y = 5 mm
    whole = p.strip(21)
    np.testing.assert_allclose(whole.z, z, rtol=1e-12)
    with raises(ProfileError, match="reach beyond the surface"):
        p.strip(4, width=0.02)
    with raises(ProfileError, match="n_rows = 0"):
        p.strip(0)


def test_strip_checks_the_tread_width_it_is_for():
    """tread_width: a strip more than STRIP_WIDTH_TOLERANCE off the tread warns, naming a
    y_range that fits; one that fits (within 5 %) is quiet."""
    import warnings

    from rrm_fast.profiles import naming
    from rrm_fast.profiles.areal import STRIP_WIDTH_TOLERANCE, check_strip_width

    p = ArealProfile(z=bumpy(n_rows=70, n=300), dx=DX, dy=1e-3)  # 70 mm: y -0.5..69.5 mm
    with warns(RRMWarning, r"surface: the strip under the tire spans 70 mm across travel, "
                           r"17 % more than the 60 mm tread: its 16 rows of 4.38 mm of road "
                           r"are each laid under 3.75 mm of tread, squeezing .* pass "
                           r"y_range=\(0.0045, 0.0645\)"):
        p.strip(16, tread_width=0.06)
    with naming.interface("config"), warns(RRMWarning, r"set y_range: \[0.0045, 0.0645\]"):
        strip(p, 16, tread_width=0.06)
    with warns(RRMWarning, r"12 % less than the 80 mm tread.*stretching.*The surface is only "
                           r"70 mm wide"):
        strip(p, 16, tread_width=0.08)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        strip(p, 16, width=0.06, tread_width=0.06)
        strip(p, 16, y_range=(0.0045, 0.0645), tread_width=0.06)
        strip(p, 16, y_range=(0.0, 0.0625), tread_width=0.06)  # 4 % wider: within tolerance
        assert STRIP_WIDTH_TOLERANCE == 0.05
        assert not check_strip_width(strip(p, 4, width=0.0615), 0.06)
    with raises(ProfileError, match="tread_width = -0.06 must be the tire's width"):
        strip(p, 16, tread_width=-0.06)


# --- texture on planted surfaces -------------------------------------------------------------

def test_plane_gradient_and_developed_area():
    x, y = grid()
    a, b = 0.03, -0.02
    p = ArealProfile(z=a * x[None, :] + b * y[:, None], dx=DX, dy=DY)
    for use in (True, False):
        t = areal_texture(p, use_surfacetopography=use)
        assert t.sdq == pytest.approx(math.hypot(a, b), rel=1e-12)
        assert t.sdr == pytest.approx(math.sqrt(1 + a * a + b * b) - 1, rel=1e-9)


def test_sine_heights():
    x, _ = grid(n=1000)
    amplitude, wavelength = 2e-4, 5e-3  # whole periods: 20 of 50 samples
    z = np.tile(amplitude * np.sin(2 * np.pi * x / wavelength), (6, 1))
    t = areal_texture(ArealProfile(z=z, dx=DX, dy=DY), spike_alpha=None)
    assert t.sq == pytest.approx(amplitude / math.sqrt(2), rel=1e-12)
    assert t.sa == pytest.approx(2 * amplitude / math.pi, rel=2e-3)
    assert abs(t.ssk) < 1e-9 and t.sku == pytest.approx(1.5, rel=1e-12)
    # forward differences over whole periods (1001 samples, 1000 differences): the rms
    # slope A k / sqrt(2) times sin(k dx / 2) / (k dx / 2)
    x1 = np.arange(1001) * DX
    z1 = np.tile(amplitude * np.sin(2 * np.pi * x1 / wavelength), (6, 1))
    t1 = areal_texture(ArealProfile(z=z1, dx=DX, dy=DY), spike_alpha=None)
    k = 2 * np.pi / wavelength
    assert t1.sdq == pytest.approx(amplitude * k / math.sqrt(2) * np.sinc(DX / wavelength),
                                   rel=1e-9)


def test_egg_crate_gradient():
    x, y = grid(n_rows=200, n=400, dx=5e-5, dy=5e-5)
    kx, ky = 2 * np.pi / 4e-3, 2 * np.pi / 2.5e-3
    A = 1e-4
    z = A * np.sin(kx * x[None, :]) * np.sin(ky * y[:, None])
    t = areal_texture(ArealProfile(z=z, dx=5e-5, dy=5e-5), spike_alpha=None)
    assert t.sdq == pytest.approx(A * math.hypot(kx, ky) / 2, rel=2e-2)
    assert t.sq == pytest.approx(A / 2, rel=1e-2) and abs(t.ssk) < 1e-6


def test_surfacetopography_and_plain_formulas_agree():
    pytest.importorskip("SurfaceTopography")
    p = ArealProfile(z=bumpy(), dx=DX, dy=DY)
    a = areal_texture(p)
    b = areal_texture(p, use_surfacetopography=False)
    assert (a.via, b.via) == ("SurfaceTopography", "rrm_fast")
    assert a.sq == pytest.approx(b.sq, rel=1e-12) and a.sdq == pytest.approx(b.sdq, rel=1e-12)


def test_mpd_of_every_row():
    x, _ = grid(n_rows=5, n=2000)
    base = Profile(z=1e-4 * np.sin(2 * np.pi * x / 7e-3) ** 3, dx=DX)
    m0 = mean_profile_depth(base, spike_alpha=None)[0]
    z = np.stack([(r + 1) * base.z for r in range(5)])  # MPD is linear in amplitude
    t = areal_texture(ArealProfile(z=z, dx=DX, dy=DY), spike_alpha=None)
    np.testing.assert_allclose(t.mpd_rows, m0 * np.arange(1, 6), rtol=1e-12)
    assert t.mpd_mean == pytest.approx(3 * m0, rel=1e-12)
    assert t.mpd_std == pytest.approx(m0 * np.std(np.arange(1, 6), ddof=1), rel=1e-12)
    assert t.rows_with_mpd == 5


# --- synthetic surfaces ------------------------------------------------------------------

def test_synthetic_areal_is_seeded_and_meets_its_targets():
    kw = dict(mpd=0.4e-3, skewness=-0.6, band=(1e-3, 30e-3))
    a = synthetic_areal(0.1, 0.012, DX, 1e-3, seed=4, **kw)
    assert a.sha256 == synthetic_areal(0.1, 0.012, DX, 1e-3, seed=4, **kw).sha256
    assert a.sha256 != synthetic_areal(0.1, 0.012, DX, 1e-3, seed=5, **kw).sha256
    t = areal_texture(a)
    assert t.mpd_mean == pytest.approx(0.4e-3, rel=1e-9) and t.ssk == pytest.approx(-0.6, abs=1e-9)
    assert a.z.shape == (12, 1000) and abs(a.z.mean()) < 1e-18


def test_rows_are_samples_of_one_field():
    """Any dy samples the same field: rows 2 mm apart are every other row 1 mm apart."""
    fine = synthetic_areal(0.1, 0.012, DX, 1e-3, mpd=0.4e-3, seed=2)
    coarse = synthetic_areal(0.1, 0.012, DX, 2e-3, mpd=0.4e-3, seed=2)
    sampled = fine.z[::2] - fine.z[::2].mean()  # the generator makes each grid mean-free
    ratio = coarse.z / sampled
    np.testing.assert_allclose(ratio, ratio.flat[0], rtol=1e-8)


def test_anisotropy_stretches_the_texture_across_travel():
    def corr_across(p):  # correlation of neighbouring rows
        z = p.z
        return np.mean(z[1:] * z[:-1]) / np.mean(z * z)
    kw = dict(mpd=0.4e-3, band=(1e-3, 20e-3), seed=1)
    iso = synthetic_areal(0.1, 0.02, DX, 5e-4, **kw)
    ridges = synthetic_areal(0.1, 0.02, DX, 5e-4, anisotropy=8.0, **kw)
    assert corr_across(ridges) > 0.95 > corr_across(iso)


def test_tined_concrete():
    lon = tined_surface(0.1, 0.06, DX, 1e-3, direction="longitudinal", jitter=0.2, seed=3)
    assert np.ptp(lon.z, axis=1).max() == 0.0  # every row is flat along travel
    assert np.unique(np.round(lon.z[:, 0], 12)).size == 2  # lands and grooves
    tra = tined_surface(0.1, 0.06, DX, 1e-3, direction="transverse", seed=3)
    assert np.ptp(tra.z, axis=0).max() == 0.0  # every row is the same line
    groove_share = np.mean(tra.z[0] < tra.z[0].max() - 1e-3)
    assert groove_share == pytest.approx(3 / 19, abs=0.03)
    rough = tined_surface(0.1, 0.06, DX, 1e-3, direction="longitudinal", roughness=5e-5)
    assert np.ptp(rough.z, axis=1).max() > 1e-4
    with raises(ProfileError, match="direction"):
        tined_surface(0.1, 0.06, DX, 1e-3, direction="diagonal")


def test_chip_seal_stands_out_of_its_binder():
    c = chip_seal_surface(0.12, 0.04, DX, 5e-4, chip_size=8e-3, seed=1)
    t = areal_texture(c, spike_alpha=None)
    assert t.ssk > 0 and 0.5e-3 < t.mpd_mean < 4e-3
    scaled = chip_seal_surface(0.12, 0.04, DX, 5e-4, chip_size=8e-3, seed=1, mpd=1e-3)
    assert areal_texture(scaled, spike_alpha=None).mpd_mean == pytest.approx(1e-3, rel=1e-6)


def test_surrogates_in_two_dimensions():
    s = surrogate_areal("M1", length=0.1, breadth=0.01, dx=DX, dy=1e-3)
    assert s.name == "M1" and s.source.startswith("SURROGATE")
    t = areal_texture(s)
    assert t.mpd_mean == pytest.approx(0.69e-3, rel=1e-9) and t.ssk == pytest.approx(-0.6, abs=1e-9)
    with raises(ProfileError, match="no surrogate 'X'"):
        surrogate_areal("X")
