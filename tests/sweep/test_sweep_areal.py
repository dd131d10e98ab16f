"""Issue #15 in the sweep: areal profiles in ``profiles:`` (surface, lines, generate with
rows and y_range), G as an axis, and the per-row results crr_row(row) and load_row(row).
Small synchronous sweeps on 0.1 m strips of a few rows, a second or two each."""

import warnings

import numpy as np
import pytest
import xarray as xr

import rrm_fast.sweep as sweep
from rrm_fast.areal import simulate_areal
from rrm_fast.errors import ConfigError, ProfileError, RRMError, RRMWarning
from rrm_fast.model import plan_cell
from rrm_fast.sweep.grid import COUPLED_COST, build_grid, estimate_costs, resolve_profiles

from conftest import WS, profiles_config as config
from helpers import assert_in, raises, warns

DX = 1.0e-4
N = 1000  # 0.1 m
VALUES = ("crr", "crr_std", "crr_moment", "contact_fraction", "delta_mean")


def line_heights():
    x = np.arange(N) * DX
    return 0.2e-3 * np.sin(2 * np.pi * x / 5e-3) + 0.05e-3 * np.sin(2 * np.pi * x / 1.3e-3)


@pytest.fixture
def identical(tmp_path):
    """A line as a text file (m) and the same line 4 times as a .npy surface, uncleaned."""
    z = line_heights()
    np.savetxt(tmp_path / "line.csv", np.column_stack([np.arange(N) * DX, z]), delimiter=",",
               header="x_m,z_m", comments="", fmt="%.18e")
    np.save(tmp_path / "surface.npy", np.tile(z, (4, 1)))
    raw = {"detrend": False, "despike": False}
    return [{"name": "line", "file": str(tmp_path / "line.csv"), **raw},
            {"name": "surface", "surface": str(tmp_path / "surface.npy"), "units": "m",
             "dx": DX, "dy": 0.015, "rows": 4, **raw}]


def generated(name="m1", rows=4, **extra):
    """A seeded 2-D surrogate of M1, 0.1 m x 0.06 m on 4 measured rows."""
    return {"name": name, "generate": {"kind": "surrogate", "name": "M1", "length": 0.1,
                                       "breadth": 0.06, "dx": DX, "dy": 0.015, "seed": 1},
            "rows": rows, **extra}


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300))


def test_identical_rows_give_the_1d_sweep(tmp_path, identical):
    c = config(tmp_path, identical, sweep={"kinematics": ["patch", "rolling"],
                                           "C": [0.0, 1.0e4], "mu_loc": [0.0, 1.0e-3]})
    ds = sweep.run(c)
    line, surface = ds.sel(profile="line"), ds.sel(profile="surface")
    for name in VALUES:
        assert rel(surface[name], line[name]) <= 1e-12, name
    assert (ds.status == 0).all()
    # four rows of a quarter of the load each; a line is one row carrying it all
    np.testing.assert_allclose(surface.load_row, WS["load"] / 4, rtol=1e-9)
    np.testing.assert_allclose(line.load_row.sel(row=0), WS["load"], rtol=1e-9)
    np.testing.assert_array_equal(line.crr_row.sel(row=0), line.crr)
    assert line.crr_row.sel(row=slice(1, None)).isnull().all()  # rows a line has not
    np.testing.assert_array_equal(ds.n_rows, [1, 4])
    assert ds.crr_row.dims == ("profile", "kinematics", "C", "row", "mu_loc")
    assert ds.load_row.dims == ("profile", "kinematics", "C", "row")


def test_g_axis_runs_and_row_variables_sum_to_crr(tmp_path):
    c = config(tmp_path, [generated()], sweep={"G": [0.0, 1.0e4], "mu_loc": [0.0, 1.0e-3]})
    ds = sweep.run(c)
    assert (ds.status == 0).all() and (ds.error == "").all()
    np.testing.assert_allclose(ds.crr_row.sum("row"), ds.crr, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ds.load_row.sum("row"), WS["load"], rtol=1e-9)
    # the shear layer changes the field; each cell is simulate_areal on the stored strip
    assert rel(ds.crr.sel(G=1.0e4), ds.crr.sel(G=0.0)) > 1e-3
    z = ds.z.sel(profile="m1").values
    dx = float(ds.dx.sel(profile="m1"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = simulate_areal(z, dx, G=1.0e4, K=3.0e8, C=1.0e4, mu_loc=[0.0, 1.0e-3], **WS)
    np.testing.assert_array_equal(ds.crr.sel(profile="m1", G=1.0e4), ref.crr)
    np.testing.assert_array_equal(ds.crr_row.sel(profile="m1", G=1.0e4), ref.crr_row)
    np.testing.assert_array_equal(ds.load_row.sel(profile="m1", G=1.0e4), ref.load_row)
    # the file holds what the run returned, annotated
    on_disk = xr.open_dataset(tmp_path / "grid.nc")
    np.testing.assert_array_equal(on_disk.crr_row, ds.crr_row)
    assert on_disk.crr_row.attrs["units"] == "1" and on_disk.load_row.attrs["units"] == "N"
    assert on_disk.G.attrs["units"] == "N m-1"


def test_rows_differ_between_profiles_nan_only_where_a_row_is_missing(tmp_path, identical):
    profiles = [identical[0], generated("two", rows=2), generated("four", rows=4)]
    ds = sweep.run(config(tmp_path, profiles))
    assert ds.sizes["row"] == 4
    np.testing.assert_array_equal(ds.n_rows, [1, 2, 4])
    for name, n in (("line", 1), ("two", 2), ("four", 4)):
        rows = ds.crr_row.sel(profile=name)
        assert rows.sel(row=slice(0, n - 1)).notnull().all(), name
        assert rows.sel(row=slice(n, None)).isnull().all(), name
        assert ds.z.sel(profile=name).isel(row=slice(n, None)).isnull().all()
    assert_in(ds.crr_row.attrs["comment"], "NaN where the profile has no such row")
    np.testing.assert_allclose(ds.dy.sel(profile="two"), 0.06 / 2)
    assert np.isnan(ds.dy.sel(profile="line"))
    # the areal strip's texture: the mean of its rows' (0.5 mm from the data)
    assert np.isfinite(ds.mpd.sel(profile="four")) and ds.mpd_spacing.sel(profile="four") == 5e-4


def test_cells_redraw_from_the_file(tmp_path, identical):
    """rrm_fast.analysis gives the stored heights back: a strip as (rows, M), a line 1-D."""
    from rrm_fast.analysis import profile_heights, simulate_cell

    ds = sweep.run(config(tmp_path, [identical[0], generated("two", rows=2)],
                          sweep={"C": [0.0, 1e4]}))
    z, _ = profile_heights(ds, "two")
    assert z.shape == (2, N)
    z, _ = profile_heights(ds, "line")
    assert z.shape == (N,)
    for name in ("line", "two"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            again = simulate_cell(ds, name, {"C": 1e4})
        np.testing.assert_array_equal(again.crr, ds.crr.sel(profile=name, C=1e4))


def test_y_range_and_lines_entries(tmp_path):
    z = line_heights()
    lines = tmp_path / "lines"
    lines.mkdir()
    for r in range(3):  # three parallel lines, each shifted along travel
        np.savetxt(lines / f"l{r}.csv", np.column_stack([np.arange(N) * DX, np.roll(z, 7 * r)]),
                   delimiter=",", header="x_m,z_m", comments="", fmt="%.18e")
    stack = {"name": "stack", "lines": str(lines / "*.csv"), "dy": 0.02}
    half = generated("half", rows=None, y_range=["0 mm", "30 mm"])  # 2 of the 4 rows
    with warns(RRMWarning, r"profiles\[1\] \(half, width 0.06 m\): the strip under the tire "
                           r"spans 30 mm across travel, 50 % less than the 60 mm tread"):
        ds = sweep.run(config(tmp_path, [stack, half]))
    np.testing.assert_array_equal(ds.n_rows, [3, 2])
    assert (ds.status == 0).all()
    np.testing.assert_allclose(ds.crr_row.sum("row"), ds.crr, rtol=1e-12, atol=1e-15)


def strip_warnings(tmp_path, profiles, **changes):
    """The strip-width warnings of resolving ``profiles`` (RRMWarning texts)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        resolve_profiles(sweep.load_config(config(tmp_path, profiles, **changes)))
    return [str(w.message) for w in caught
            if issubclass(w.category, RRMWarning) and "across travel" in str(w.message)]


def test_a_strip_that_does_not_span_the_tread_warns(tmp_path):
    """A 70 mm scan under the 60 mm WS tire would be squeezed into the tread: a warning
    naming the entry, both widths and the y_range that fits; a fitting strip is quiet."""
    wide = generated("wide", rows=None)
    wide["generate"].update(breadth=0.07, dy=0.0175)  # 4 rows, 70 mm: y -8.75..61.25 mm
    (msg,) = strip_warnings(tmp_path, [wide])
    assert_in(msg, "profiles[0] (wide, width 0.06 m): the strip under the tire spans 70 mm "
              "across travel, 17 % more than the 60 mm tread",
              "squeezing the road across travel. Cut the strip to the tread: set y_range: "
              "[-0.00375, 0.05625]")
    # the y_range it names fits (within STRIP_WIDTH_TOLERANCE), as does the 60 mm default
    assert strip_warnings(tmp_path, [dict(wide, y_range=[-0.00375, 0.05625])]) == []
    assert strip_warnings(tmp_path, [generated()]) == []
    assert strip_warnings(tmp_path, [dict(generated(), y_range=[-0.0075, 0.0545])]) == []
    # a tire wider than the surface: no strip fits
    (msg,) = strip_warnings(tmp_path, [generated()], tire=dict(WS, width=0.08))
    assert_in(msg, "25 % less than the 80 mm tread", "The surface is only 60 mm wide")
    # every width of an axis is checked, each warning once
    msgs = strip_warnings(tmp_path, [generated()], sweep={"width": [0.05, 0.06, 0.061]})
    assert len(msgs) == 1 and "width 0.05 m" in msgs[0], msgs
    msgs = strip_warnings(tmp_path, [generated()], points=[{"width": 0.06}, {"width": 0.07}])
    assert len(msgs) == 1 and "width 0.07 m" in msgs[0], msgs
    # a 1-D profile has no strip to check
    assert strip_warnings(tmp_path, [{"surrogate": "E1", "length": 0.1, "dx": 1e-4}],
                          tire=dict(WS, width=0.2)) == []


def test_a_dry_run_counts_the_rows(tmp_path):
    p = sweep.plan(sweep.load_config(config(tmp_path, [generated()], sweep={"G": [0, 1e4]})),
                   probe=False)
    assert_in(p.describe(), "x tread rows")
    line = sweep.plan(sweep.load_config(config(tmp_path, [generated(rows=1)])), probe=False)
    one = line.costs[0]
    np.testing.assert_array_equal(p.costs, [4 * one, 4 * COUPLED_COST * one])


def scalar_costs(grid):
    """Each cell planned by rrm_fast.model.plan_cell alone, times its rows (and the
    coupled kernel's factor)."""
    costs = np.zeros(grid.n_cells)
    kinds = [""] * grid.n_cells
    for i in range(grid.n_cells):
        p, params = grid.cell(i)
        sp = grid.profiles[p]
        params = {k: v for k, v in params.items() if k != "mu_loc"}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                window, _, _ = plan_cell(sp.n_samples, sp.profile.dx, params)
        except RRMError as exc:
            kinds[i] = type(exc).__name__
            continue
        factor = COUPLED_COST if params["G"] > 0 and sp.n_rows > 1 else 1.0
        costs[i] = float(window.n_steps(sp.n_samples)) * window.n_slots * sp.n_rows * factor
    return costs, kinds


def test_vectorised_plan_equals_plan_cell_on_areal_profiles(tmp_path):
    c = config(tmp_path, [generated("two", rows=2), generated("four", rows=4)],
               sweep={"G": [0.0, 1e4], "C": [0.0, 1e4, 3e6], "groove_width": [0.0, 2e-3]},
               tread={"groove_pitch": 1e-3})
    cfg = sweep.load_config(c)
    grid = build_grid(cfg, resolve_profiles(cfg))
    costs, rejected = estimate_costs(grid)
    want_costs, want_kinds = scalar_costs(grid)
    np.testing.assert_array_equal(costs, want_costs)
    assert [rejected.KINDS[k] for k in rejected.kind] == want_kinds
    assert any(want_kinds) and not all(want_kinds)


# --- bad keys: config errors naming the key ------------------------------------------------

@pytest.mark.parametrize("profiles, changes, match", [
    ([{"surrogate": "E1", "length": 0.1, "dx": 1e-4}], {"rubber": {"K": 3e8, "C": 1e4,
                                                                  "G": 1e4}},
     r"rubber.G = 10000.0 N m-1, a shear layer .* profiles\[0\] is a 1-D line"),
    ([generated(), {"surrogate": "E1", "length": 0.1, "dx": 1e-4}], {"sweep": {"G": [0, 1e4]}},
     r"sweep.G has 10000.0 N m-1, .* profiles\[1\] is a 1-D line .* areal profiles only"),
    ([{"surrogate": "E1", "rows": 4}], {}, r"profiles\[0\]: rows applies to areal profiles"),
    ([{"name": "s", "file": "x.csv", "y_range": [0, 0.01]}], {},
     r"profiles\[0\]: y_range applies to areal profiles"),
    ([generated(rows=0)], {}, r"profiles\[0\]\.rows: Input should be greater than or equal to 1"),
    ([generated(y_range=[0.03, 0.01])], {}, r"y_range = \[0.03, 0.01\]: .* y0 < y1"),
    ([generated(y_range=[0.0])], {}, r"y_range = \[0.0\]: give \[y0, y1\]"),
    ([{"name": "l", "lines": "lines/*.csv"}], {}, r"a 'lines' entry needs 'dy'"),
    ([{"lines": "lines/*.csv", "dy": 0.01}], {}, r"a 'lines' entry needs a 'name'"),
    ([{"surface": "s.npy", "x_units": "mm"}], {}, r"x_units applies to 1-D profile files"),
    ([{"surface": "s.npy", "travel": "z"}], {}, r"profiles\[0\]\.travel"),
    ([{"surface": "s.npy", "generate": {"kind": "tined"}}], {},
     r"exactly one of .* it has surface, generate"),
    ([{"generate": {"kind": "tinned"}}], {}, r"did you mean 'tined'\? allowed: surrogate, "
                                             r"synthetic, tined, chip_seal"),
    ([{"generate": {"kind": "synthetic", "length": 0.1}}], {},
     r"a synthetic surface needs breadth, dx, dy, mpd"),
    ([{"generate": {"kind": "surrogate", "name": "M1", "colour": 3}}], {},
     r"generate.colour: unknown key 'colour'.*keywords of rrm_fast.profiles.surrogate_areal"),
    ([{"generate": {"kind": "surrogate", "name": "M1", "length": 10.0, "dx": 1e-5}}], {},
     r"more than the limit of 10000000"),
    ([{"generate": {"kind": "surrogate", "name": "M1"}, "dx": 1e-4}], {},
     r"dx applies to measured surfaces"),
])
def test_bad_areal_keys_are_config_errors(tmp_path, profiles, changes, match):
    with raises(ConfigError, match):
        sweep.load_config(config(tmp_path, profiles, **changes))


def test_points_with_g_over_lines_are_refused(tmp_path):
    c = config(tmp_path, [{"surrogate": "E1", "length": 0.1, "dx": 1e-4}],
               points=[{"G": 0.0, "K": 3e8}, {"G": 5.0, "K": 3e8}])
    with raises(ConfigError, r"points has G = 5.0 N m-1"):
        sweep.load_config(c)


def test_strip_and_files_problems_name_the_entry(tmp_path):
    with raises(ProfileError, r"profiles\[0\] \(y_range, rows\): .* reach beyond the surface"):
        sweep.plan(sweep.load_config(config(tmp_path, [generated(y_range=[0.0, 0.5])])),
                   probe=False)
    with raises(ProfileError, r"profiles\[0\]: the surface file .*nope.npy' does not exist"):
        sweep.plan(sweep.load_config(config(tmp_path, [{"surface": "nope.npy"}])), probe=False)
    with raises(ConfigError, r"profiles\[0\]: 'lines' matches no file"):
        sweep.plan(sweep.load_config(config(tmp_path, [{"name": "l", "lines": "no/*.csv",
                                                        "dy": 0.01}])), probe=False)
    with raises(ConfigError, r"profiles\[0\].generate: .*mpd"):
        bad = generated()
        bad["generate"] = {"kind": "synthetic", "length": 0.1, "breadth": 0.06, "dx": DX,
                           "dy": 0.015, "mpd": -1.0}
        sweep.plan(sweep.load_config(config(tmp_path, [bad])), probe=False)
