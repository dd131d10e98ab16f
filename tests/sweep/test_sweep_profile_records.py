"""Issue #10 in the sweep's records of a measured profile: the cleaning warnings as the
command line prints them, the cleaning counts and texture notes in the NetCDF, the texture
measures kept when MPD is undefined, and every warning of a cell. Small synchronous
sweeps over generated files, a second or two each."""

import subprocess
import sys
import warnings

import numpy as np
import xarray as xr

import rrm_fast.sweep as sweep
from rrm_fast.errors import CleaningWarning
from rrm_fast.profiles import CLEANING_STEPS, load_profile

from conftest import profiles_config, write_text_profile
from helpers import assert_in, squash

DX_MM = 0.05


def measured_file(path, length_mm=200.0, dx_mm=DX_MM, dropout_every=None, spike_every=None,
                  steps_mm=None):
    """A measured-looking profile (``x_mm,z_mm``): a 0.3 mm sine of 6 mm wavelength with
    noise, NaN rows every ``dropout_every`` samples (laser dropouts), +3 mm spikes every
    ``spike_every``, or ``steps_mm`` high plateaux every 5 mm (edges that the ISO chain
    flags as spikes after the cleaning)."""
    x = np.arange(int(round(length_mm / dx_mm))) * dx_mm
    rng = np.random.default_rng(0)
    z = 0.3 * np.sin(2 * np.pi * x / 6.0) + 0.05 * rng.standard_normal(x.size)
    if steps_mm is not None:
        z = np.where((x // 5.0) % 2 == 0, 0.0, steps_mm) + 0.01 * np.sin(x)
    if spike_every:
        z[5::spike_every] += 3.0
    if dropout_every:
        z[::dropout_every] = np.nan
    with open(path, "w") as f:
        f.write("x_mm,z_mm\n")
        for xi, zi in zip(x, z):
            f.write(f"{xi:.4f},{zi:.5f}\n")  # a dropout is a 'nan' row
    return path


def run_quietly(config):
    """sweep.run with the cleaning's warnings silenced (the CLI test covers them)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CleaningWarning)
        return sweep.run(config)


# --- 1. the command line prints a warning as one paragraph, no file, line or source ------

def test_cli_prints_a_cleaning_warning_as_one_paragraph(tmp_path, write_config, cli):
    path = measured_file(tmp_path / "holey.csv", dropout_every=7)  # 14.3 % dropouts
    config = write_config(profiles_config(tmp_path, [{"name": "holey", "file": str(path)}]))
    done = cli(config)
    assert done.returncode == 0, done.stderr
    assert "CleaningWarning" not in done.stderr and "Warning:" not in done.stderr
    assert ".py:" not in done.stderr and "load_profile(" not in done.stderr  # no file:line
    assert squash(done.stderr).count("warning: ") == 1  # (the texture note is the summary's)
    # --quiet: the warning alone, one paragraph of 88 columns (a long path on its own line)
    done = cli(config, "--quiet")
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    assert all(len(line) <= 88 or " " not in line for line in lines), lines
    assert lines[0].startswith("warning:")
    assert squash(done.stderr) == squash(
        f"warning: {path}: cleaning step dropouts: 572 of 4000 samples (14.3 %) were "
        "dropouts (NaN heights) and were filled by interpolation; a valid ISO 13473-1 "
        "segment has at most 10 % (max_dropout is the limit for the whole profile) (warned "
        "above 10 % of the samples).")


def test_cli_warnings_follow_the_python_filters(tmp_path, write_config, cli):
    path = measured_file(tmp_path / "holey.csv", dropout_every=7)
    config = write_config(profiles_config(tmp_path, [{"name": "holey", "file": str(path)}]))
    done = subprocess.run([sys.executable, "-W", "ignore::UserWarning", "-m",
                           "rrm_fast.sweep", str(config), "--quiet"], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""  # --quiet on success, the warning filtered out


# --- 2. cleaning_touched: the counts of load_profile's report ----------------------------

def test_cleaning_touched_holds_the_counts_of_the_report(tmp_path):
    dirty = measured_file(tmp_path / "dirty.csv", dropout_every=20, spike_every=150)
    clean = write_text_profile(tmp_path / "clean.csv", n=4000)
    ds = run_quietly(profiles_config(tmp_path, [
        {"name": "dirty", "file": str(dirty)},
        {"name": "clean", "file": str(clean), "units": "mm"},
        {"name": "e1", "surrogate": "E1", "length": 0.2, "dx": 1e-4, "seed": 1},
    ]))
    report = {}
    for step in load_profile(dirty).report:
        report[step.name] = report.get(step.name, 0) + step.touched
    assert report["dropouts"] == 200 and report["spikes"] > 0  # the file is as meant
    on_disk = xr.open_dataset(tmp_path / "grid.nc")
    assert list(on_disk.cleaning_step.values) == list(CLEANING_STEPS)
    for data in (ds, on_disk):
        touched = data.cleaning_touched.sel(profile="dirty")
        assert {s: int(touched.sel(cleaning_step=s)) for s in CLEANING_STEPS} == \
            {s: report.get(s, 0) for s in CLEANING_STEPS}
    clean_counts = ds.cleaning_touched.sel(profile="clean")
    assert int(clean_counts.sel(cleaning_step="dropouts")) == 0
    assert int(clean_counts.sel(cleaning_step="spikes")) == 0
    assert int(ds.cleaning_touched.sel(profile="e1").sum()) == 0  # synthetic: not cleaned
    assert ds.cleaning_touched.attrs["units"] == "1"


# --- 3. the texture note says the real cause ----------------------------------------------

def test_texture_note_names_the_cause_not_a_generic_spike_hint(tmp_path):
    short = measured_file(tmp_path / "short.csv", length_mm=90.0)
    holey = measured_file(tmp_path / "holey.csv", dropout_every=7)
    steps = measured_file(tmp_path / "steps.csv", length_mm=250.0, steps_mm=2.0)
    ds = run_quietly(profiles_config(tmp_path, [
        {"name": "short", "file": str(short)},
        {"name": "holey", "file": str(holey)},
        {"name": "steps", "file": str(steps)},
    ]))
    note = {p: str(ds.texture_note.sel(profile=p).item()) for p in ("short", "holey", "steps")}
    assert np.isnan(ds.mpd.values).all()
    assert_in(note["short"], "MPD undefined: 0 of 0 segments valid: the profile is 90 mm "
                             "long, shorter than one 100 mm segment of ISO 13473-1")
    assert_in(note["holey"], "MPD undefined: 0 of 2 segments valid: 2 have more than 10 % "
                             "dropouts; use a scan with fewer dropouts")
    for p in ("short", "holey"):  # spikes are not the cause: no hint about them
        assert "spike" not in note[p], note[p]
    # the spikes of the ISO chain are: its hint, in the words of a profile entry
    assert_in(note["steps"], "MPD undefined: 0 of 2 segments valid: 2 have more than 5 % "
                             "spikes (alpha = 3); raise spike_alpha (spike_alpha: 6 for "
                             "chipseal)")
    assert "dropouts" not in note["steps"]
    on_disk = xr.open_dataset(tmp_path / "grid.nc")
    assert [str(v) for v in on_disk.texture_note.values] == list(note.values())


# --- 4. Rq, Rsk, Rku and the RMS slope where MPD is undefined -----------------------------

def test_texture_measures_without_segments_are_kept_when_mpd_is_nan(tmp_path):
    short = measured_file(tmp_path / "short.csv", length_mm=90.0)
    coarse = measured_file(tmp_path / "coarse.csv", length_mm=300.0, dx_mm=2.0)
    ds = run_quietly(profiles_config(tmp_path, [
        {"name": "short", "file": str(short)},
        {"name": "coarse", "file": str(coarse), "dx": 5e-5},  # measured at 2 mm
    ]))
    on_disk = xr.open_dataset(tmp_path / "grid.nc")
    for data in (ds, on_disk):
        assert np.isnan(data.mpd.values).all()
        for k in ("rq", "rsk", "rku", "rms_slope"):
            assert np.isfinite(data[k].values).all(), (k, data[k].values)
    assert_in(str(ds.texture_note.sel(profile="coarse").item()),
              "measured at a spacing of 2 mm")
    # the values are the texture module's, in SI
    from rrm_fast.profiles import texture_measures

    t = texture_measures(load_profile(short))
    sel = ds.sel(profile="short")
    assert (float(sel.rq), float(sel.rsk), float(sel.rku), float(sel.rms_slope)) == \
        (t.rq, t.rsk, t.rku, t.rms_slope)
    assert 0.1e-3 < float(sel.rq) < 0.5e-3  # metres, not mm
    assert ds.rq.attrs["units"] == "m" and ds.rku.attrs["units"] == "1"
    assert ds.rq.attrs["long_name"] and ds.rku.attrs["long_name"]


# --- 5. every distinct warning of a cell --------------------------------------------------

def test_a_cell_keeps_every_distinct_warning(tmp_path):
    # 6 mm at 5 mm: heights in range, RMS slope 5.3 (implausible); C = 1e5: Crr = 2.7
    steep = write_text_profile(tmp_path / "steep.csv", n=4000, amplitude=6e-3)
    c = profiles_config(tmp_path, [{"name": "steep", "file": str(steep), "units": "mm",
                                    "despike": False}],
                        rubber={"K": 3.0e8, "C": 1.0e5}, sweep={"mu_loc": [1e-3, 2e-3]})
    ds = sweep.run(c)
    assert float(ds.crr.max()) > 1
    text = str(ds.warning.sel(profile="steep").item())
    heights, crr = text.index("the profile does not look like a road in metres"), \
        text.index("|Crr| = ")
    assert heights == 0 and crr > heights  # in the order raised, joined with "; "
    assert text[:crr].endswith("; ")
    assert text.count("does not look like a road") == 1 and text.count("|Crr| = ") == 1
    assert str(xr.open_dataset(tmp_path / "grid.nc").warning.sel(profile="steep").item()) \
        == text


def test_compute_cells_joins_distinct_warnings_once_each(tmp_path):
    from rrm_fast.sweep.grid import compute_cells

    z = write_text_profile(tmp_path / "steep.csv", n=4000, amplitude=6e-3)
    z = np.loadtxt(z, delimiter=",", skiprows=1)[:, 1] * 1e-3
    from rrm_fast.params import PARAMETERS

    params = {**{n: p.default for n, p in PARAMETERS.items()},  # as Grid.cell_params
              **dict(radius=0.029, width=0.06, load=130.67, speed=4.31, K=3e8, C=1e5,
                     mu_loc=[1e-3])}
    plain = dict(params, C=0.0)  # no damping: Crr below 1
    out = compute_cells(z, 5e-5, [params, params, plain], np.arange(3))
    assert out["crr"][0, 0] > 1 > out["crr"][2, 0]
    for w in out["warning"][:2]:  # each cell its own, each warning once
        parts = str(w).split("; |Crr| = ")
        assert len(parts) == 2 and parts[0].startswith("the profile does not look like")
        assert "does not look like" not in parts[1]
    assert str(out["warning"][2]).startswith("the profile does not look like")
    assert "|Crr|" not in str(out["warning"][2])  # the heights' warning only
