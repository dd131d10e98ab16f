"""Issue #10 in the sweep: the texture interval of a profile entry (``spacing``), a
config's ``preset:``, the dry run's worker count from a tcp:// scheduler, an existing
output of another config refused without --overwrite, and a checkpoint key mismatch that
names the sections that changed. Small synchronous sweeps, a second or two each."""

import copy
import json

import numpy as np
import pytest
import xarray as xr
import yaml

import rrm_fast
import rrm_fast.sweep as sweep
from rrm_fast.errors import ConfigError
from rrm_fast.profiles import surrogate, texture_measures
from rrm_fast.sweep import store
from rrm_fast.sweep.__main__ import main
from rrm_fast.sweep.grid import compute_cells

from conftest import WS
from helpers import assert_in, raises


def config(tmp_path, **changes):
    """One short surrogate, K x 2, synchronous; ``changes`` replace top-level keys."""
    c = {
        "output": str(tmp_path / "grid.nc"),
        "model": {"mu_loc": 1.0e-3},
        "tire": dict(WS),
        "rubber": {"K": 3.0e8, "C": 1.0e4},
        "profiles": [{"name": "e1", "surrogate": "E1", "length": 0.2, "dx": 1.0e-4,
                      "seed": 1}],
        "sweep": {"K": [2.0e8, 3.0e8]},
        "execution": {"scheduler": "synchronous"},
    }
    c.update(copy.deepcopy(changes))
    return c


def coarse_file(path, dx=1e-3, n=300):
    """A 1 mm profile as a real one comes: header ``Distance_m,Profile_mm``."""
    x = np.arange(n) * dx
    rng = np.random.default_rng(1)
    z = 0.5e-3 * np.sin(2 * np.pi * x / 8e-3) + 0.2e-3 * rng.standard_normal(n)
    np.savetxt(path, np.column_stack([x, z * 1e3]), delimiter=",",
               header="Distance_m,Profile_mm", comments="")
    return path


# --- spacing: the ISO 13473-1 interval of a profile entry ----------------------------------

def test_spacing_key_sets_the_interval_and_the_file_records_it(tmp_path):
    coarse_file(tmp_path / "coarse.csv")
    c = config(tmp_path, profiles=[
        {"name": "auto", "surrogate": "E1", "length": 0.2, "dx": 1.0e-4, "seed": 1},
        {"name": "one_mm", "surrogate": "E1", "length": 0.2, "dx": 1.0e-4, "seed": 1,
         "spacing": "1 mm"},
        {"name": "coarse", "file": str(tmp_path / "coarse.csv")},
    ])
    ds = sweep.run(c)
    # automatic: 0.5 mm where the data allow it, 1.0 mm for a 1 mm profile; the key wins
    np.testing.assert_array_equal(ds.mpd_spacing.values, [0.5e-3, 1e-3, 1e-3])
    e1 = surrogate("E1", length=0.2, dx=1.0e-4, seed=1)
    assert ds.mpd.sel(profile="auto").item() == texture_measures(e1).mpd
    assert ds.mpd.sel(profile="one_mm").item() == texture_measures(e1, spacing=1e-3).mpd
    assert ds.mpd.sel(profile="auto").item() != ds.mpd.sel(profile="one_mm").item()
    assert np.isfinite(ds.mpd.sel(profile="coarse").item())
    assert ds.mpd_spacing.attrs["units"] == "m"
    on_disk = xr.open_dataset(tmp_path / "grid.nc")
    np.testing.assert_array_equal(on_disk.mpd_spacing.values, ds.mpd_spacing.values)
    assert "spacing: 0.001" in on_disk.attrs["config"]  # SI in the resolved config


def test_spacing_changes_the_key(tmp_path):
    base = config(tmp_path)
    other = config(tmp_path, profiles=[dict(base["profiles"][0], spacing=1e-3)])
    keys = [sweep.plan(sweep.load_config(c), probe=False).key for c in (base, other)]
    assert keys[0] != keys[1]


@pytest.mark.parametrize("spacing, match", [
    (0.5e-3, r"profiles\[0\]\.spacing \(coarse\): the profile was measured at a spacing of 1 mm, "
             r"coarser than the interval spacing: 0\.0005; set spacing: 0\.001 .* leave out "
             r"spacing: to choose it from the data"),
    ("-1 mm", r"profiles\[0\]\.spacing: Input should be greater than 0"),
    ("1 kg", r"profiles\[0\]\.spacing: spacing = '1 kg' has the dimension"),
])
def test_bad_spacing_is_a_config_error_in_yaml_words(tmp_path, spacing, match):
    coarse_file(tmp_path / "coarse.csv")
    c = config(tmp_path, profiles=[{"name": "coarse", "file": str(tmp_path / "coarse.csv"),
                                    "spacing": spacing}])
    with raises(ConfigError, match):
        sweep.plan(sweep.load_config(c), probe=False)


# --- preset: ---------------------------------------------------------------------------

def test_preset_fills_what_the_config_does_not_give(tmp_path):
    explicit = config(tmp_path)
    explicit["tire"]["load"] = 100.0
    explicit["rubber"] = {"C": 1.0e4}
    c = config(tmp_path, preset="ws_cone", tire={"load": 100.0})
    del c["rubber"], c["model"]  # K, C and mu_loc from the preset (K is swept)
    cfg = sweep.load_config(c)
    ws = rrm_fast.WS_CONE
    assert (cfg.tire.radius, cfg.tire.width, cfg.tire.speed) == (ws.radius, ws.width, ws.speed)
    assert cfg.tire.load == 100.0  # explicit keys win
    assert cfg.rubber.C == ws.C and cfg.model.mu_loc == ws.mu_loc
    assert cfg.rubber.K is None  # swept: the axis, not the preset
    a = sweep.plan(cfg, probe=False)
    b = sweep.plan(sweep.load_config(explicit), probe=False)
    assert a.key == b.key  # the key is the values, however they were given
    assert a.grid.fixed == b.grid.fixed
    ds = sweep.run(cfg)
    assert "preset: ws_cone" in ds.attrs["config"]


def test_preset_car_and_an_explicit_null(tmp_path):
    cfg = sweep.load_config(config(tmp_path, preset="car", tire={"load": WS["load"]}))
    assert cfg.tire.contact_length == rrm_fast.CAR.contact_length
    assert cfg.tire.radius == rrm_fast.CAR.radius and cfg.tire.load == WS["load"]
    cfg = sweep.load_config(config(tmp_path, preset="car", tire={"contact_length": None}))
    assert cfg.tire.contact_length is None  # an explicit null wins too: step 1 runs


def test_unknown_preset_lists_the_known_names(tmp_path):
    with raises(ConfigError, r"preset: unknown preset 'wscone': did you mean 'ws_cone'\? "
                             r"allowed: ws_cone, car"):
        sweep.load_config(config(tmp_path, preset="wscone"))
    with raises(ConfigError, "allowed: ws_cone, car"):
        sweep.load_config(config(tmp_path, preset=3))


# --- --dry-run against a tcp:// scheduler ------------------------------------------------

def test_dry_run_estimates_for_the_workers_the_scheduler_reports(tmp_path, capsys):
    from distributed import LocalCluster

    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(config(tmp_path, execution={}), sort_keys=False))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                      host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:
        code = main([str(path), "--dry-run", "--scheduler", cluster.scheduler_address,
                     "--workers", "7"])  # --workers sizes a local cluster, not this one
        out = capsys.readouterr().out
    assert code == 0
    assert_in(out, "s of compute on 1 worker(s) (as the scheduler reports)",
              "answers with 1 worker(s)", "dry run: nothing computed.")
    p = sweep.plan(sweep.load_config(config(tmp_path)), scheduler="tcp://127.0.0.1:1",
                   workers=7, probe=False)
    assert p.n_workers_estimate == 7
    seconds = p.estimated_seconds()
    p.use_scheduler_workers(1)
    assert p.n_workers_estimate == 1 and p.estimated_seconds() == pytest.approx(7 * seconds)
    p.use_scheduler_workers(0)  # none yet: estimated for one, and said so
    assert p.n_workers_estimate == 1
    assert_in(p.describe(), "on 1 worker(s) (the scheduler reports none yet)")


# --- an existing output of another config -------------------------------------------------

def changed_rubber(tmp_path):
    c = config(tmp_path)
    c["rubber"]["C"] = 2.0e4
    return c


def test_output_of_another_config_is_refused_unless_overwrite(tmp_path):
    first = sweep.run(config(tmp_path))
    again = sweep.run(config(tmp_path))  # the same config over its own output
    np.testing.assert_array_equal(first.crr.values, again.crr.values)
    other = changed_rubber(tmp_path)
    with raises(ConfigError, rf"the output '{tmp_path / 'grid.nc'}' exists and was written by "
                             r"another config \(rubber changed; .*\): pass overwrite=True to "
                             r"replace it, or fresh=True, or choose another output with "
                             "output="):
        sweep.run(other)
    assert (xr.open_dataset(tmp_path / "grid.nc").attrs["config_hash"]
            == first.attrs["config_hash"])
    assert not (tmp_path / "grid.nc.parts").exists()  # refused before anything was made
    # the dry run says so before anything runs
    assert_in(sweep.plan(sweep.load_config(other), probe=False).describe(),
              "written by another config",
              "a run refuses it unless overwrite=True or fresh=True")
    replaced = sweep.run(other, overwrite=True)
    assert replaced.C.item() == 2.0e4
    assert sweep.run(config(tmp_path), fresh=True).C.item() == 1.0e4  # --fresh replaces too


def test_a_file_that_is_not_a_sweep_result_is_refused(tmp_path):
    (tmp_path / "grid.nc").write_text("my notes, not a NetCDF file\n")
    with raises(ConfigError, "exists and is not a sweep result .* pass overwrite=True"):
        sweep.run(config(tmp_path))
    assert (tmp_path / "grid.nc").read_text().startswith("my notes")
    sweep.run(config(tmp_path), overwrite=True)
    assert "crr" in xr.open_dataset(tmp_path / "grid.nc")


# --- a checkpoint of another sweep names what changed ----------------------------------------

def partial_checkpoint(p, sections=True):
    """The first task of plan ``p`` saved as a checkpoint (a run that was stopped)."""
    ck = store.Checkpoint(p.output, p.key, p.sections if sections else None)
    ck.open()
    task = p.tasks_for(np.arange(p.grid.n_cells))[0]
    prof = p.grid.profiles[task.profile].profile
    ck.save(compute_cells(prof.z, prof.dx, p.grid.cell_params(task.cells), task.cells))
    return ck


@pytest.mark.parametrize("change, named", [
    (lambda c: (c["tire"].update(load=120.0), c["rubber"].update(C=2e4)), "tire, rubber"),
    (lambda c: c["sweep"].update(K=[2.0e8, 4.0e8]), "sweep"),
    (lambda c: c["profiles"][0].update(seed=2), "profiles, profile heights"),
])
def test_checkpoint_mismatch_names_the_changed_sections(tmp_path, change, named):
    p = sweep.plan(sweep.load_config(config(tmp_path)), probe=False)
    ck = partial_checkpoint(p)
    manifest = json.loads(ck.manifest.read_text())
    assert set(manifest["sections"]) == {"model", "tire", "rubber", "tread", "profiles",
                                         "sweep", "profile heights", "rrm_fast version"}
    c = config(tmp_path)
    change(c)
    with raises(ConfigError, rf"written by a different sweep \({named} changed; key "
                             r"\w+\.\.\., this one \w+\.\.\.\)\. Rerun with fresh=True"):
        sweep.run(c)
    assert ck.dir.exists()  # kept: finished work is not discarded without --fresh


def test_old_manifest_without_sections_keeps_the_old_message(tmp_path):
    p = sweep.plan(sweep.load_config(config(tmp_path)), probe=False)
    ck = partial_checkpoint(p, sections=False)
    assert "sections" not in json.loads(ck.manifest.read_text())
    with raises(ConfigError, r"written by a different sweep \(key \w+\.\.\., this one "
                             r"\w+\.\.\.: the config, the profiles or the rrm_fast version "
                             r"changed\)"):
        sweep.run(changed_rubber(tmp_path))


def test_the_result_file_holds_the_section_hashes(tmp_path):
    ds = sweep.run(config(tmp_path))
    p = sweep.plan(sweep.load_config(config(tmp_path)), probe=False)
    assert json.loads(ds.attrs["config_sections"]) == p.sections
    assert store.changed_sections(p.sections, p.sections) == []
