"""A synchronous sweep: cell values equal rrm_fast.simulate exactly; layout and metadata."""

import copy
import itertools

import numpy as np
import pytest
import xarray as xr

import rrm_fast
import rrm_fast.sweep as sweep
from rrm_fast import metadata
from rrm_fast.profiles import load_profile, surrogate

from helpers import assert_in, squash

PER_CELL = ("crr_moment", "contact_fraction", "delta_mean", "half_slots", "n_warm", "n_avg",
            "sem_block")


@pytest.fixture
def result(small_config, tmp_path):
    return sweep.run(sweep.load_config(small_config, base_dir=tmp_path))


def test_cells_equal_simulate_exactly(result, tmp_path):
    ds = xr.open_dataset(tmp_path / "out" / "grid.nc")
    xr.testing.assert_equal(ds, result)  # the returned Dataset is the file
    profiles = {
        "E1": surrogate("E1", length=0.1, dx=1e-4, seed=1),
        "tile": surrogate("Tile", length=0.1, dx=1e-4, seed=2),
        "s0": load_profile(tmp_path / "profiles" / "s0.csv", units="mm"),
    }
    for name, K, C in itertools.product(ds.profile.values, ds.K.values, ds.C.values):
        p = profiles[name]
        ref = rrm_fast.simulate(p.z, p.dx, radius=0.029, width=0.060, load=130.67,
                                speed=4.31, K=float(K), C=float(C),
                                mu_loc=list(ds.mu_loc.values))
        cell = ds.sel(profile=name, K=K, C=C)
        for var in ("crr", "crr_std", "crr_sem", "crr_dissipation", "locked_steps", "status",
                    "crr_moment", "contact_fraction", "delta_mean"):
            np.testing.assert_array_equal(cell[var].values, ref[var].values, err_msg=var)
        for var in ("half_slots", "n_warm", "n_avg", "sem_block"):
            assert int(cell[var]) == ref.attrs[var], var
        assert str(cell.error.values) == ""
        # the stored heights redraw the cell
        n = int(cell.n_samples)
        np.testing.assert_array_equal(ds.z.sel(profile=name).values[:n], p.z)
        assert np.isnan(ds.z.sel(profile=name).values[n:]).all()
        assert str(ds.sha256.sel(profile=name).values) == p.sha256


def test_layout_and_metadata(result, tmp_path):
    ds = xr.open_dataset(tmp_path / "out" / "grid.nc")
    assert ds.crr.dims == ("profile", "K", "C", "mu_loc")
    for var in PER_CELL + ("error",):
        assert ds[var].dims == ("profile", "K", "C"), var
    for var in ("profile_set", "mpd", "etd", "rsk", "rms_slope", "dx", "length", "sha256"):
        assert ds[var].dims == ("profile",), var
    assert ds.z.dims == ("profile", "sample")
    # fixed parameters are 0-d coordinates
    assert ds.radius.ndim == 0 and float(ds.radius) == 0.029
    assert str(ds.kinematics.values) == "patch"
    assert np.isnan(float(ds.K_static))
    # SI units and long names from rrm_fast.metadata
    for name in ("crr", "K", "C", "mu_loc", "delta_mean", "mpd", "z", "radius"):
        units, long_name = metadata.VARIABLES[name]
        assert ds[name].attrs["units"] == units
        assert ds[name].attrs["long_name"] == long_name
    assert list(ds.status.attrs["flag_values"]) == [0, 1, 2]
    assert ds.status.attrs["flag_meanings"] == "ok wedge_locked failed"
    assert ds.attrs["Conventions"] == "CF-1.10"
    for key in ("history", "config", "config_hash", "rrm_fast_version",
                "dependency_versions"):
        assert ds.attrs[key]
    assert "numba" in ds.attrs["dependency_versions"]
    # mu = 5 locks on the sine flanks: NaN and status wedge_locked, not failed
    locked = ds.status.sel(mu_loc=5.0)
    assert (locked == metadata.STATUS_WEDGE_LOCKED).any()
    assert np.isnan(ds.crr.where(ds.status == 1)).all()
    # the checkpoint is gone once the file is written
    assert not (tmp_path / "out" / "grid.nc.parts").exists()
    assert ds.profile_set.values.tolist() == ["E1", "tile", "s0"]


def test_failed_cells_keep_their_message(small_config, tmp_path, capsys):
    c = copy.deepcopy(small_config)
    c["tread"] = {"groove_pitch": 1.0e-3}
    c["sweep"] = {"groove_width": [0.0, 2.0e-4, 1.0e-3], "mu_loc": [0.0, 1e-3]}
    c["execution"]["scheduler"] = "synchronous"
    path = tmp_path / "sweep.yaml"
    import yaml

    path.write_text(yaml.safe_dump(c))
    from rrm_fast.sweep.__main__ import main

    assert main([str(path), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert_in(err, "3 cell(s) FAILED", "leaves no rubber")
    ds = xr.open_dataset(tmp_path / "out" / "grid.nc")
    bad = ds.sel(groove_width=1e-3)
    assert (bad.status == metadata.STATUS_FAILED).all()
    assert np.isnan(bad.crr).all() and (bad.half_slots == -1).all()
    assert all("ParameterError: groove_width" in squash(e) for e in bad.error.values.ravel())
    good = ds.sel(groove_width=[0.0, 2e-4])
    assert (good.status == 0).all() and (good.error == "").all()


def test_points_dimension(small_config, tmp_path):
    c = copy.deepcopy(small_config)
    c["sweep"] = {"mu_loc": [0.0, 1e-3]}
    c["points"] = [{"K": 2e8, "C": 0.0, "speed": "15.5 km/h"}, {"K": 3e8, "C": 1e4,
                                                                "speed": 4.31}]
    ds = sweep.run(sweep.load_config(c, base_dir=tmp_path))
    assert ds.crr.dims == ("profile", "point", "mu_loc")
    assert ds.K.dims == ("point",) and ds.speed.dims == ("point",)
    p = surrogate("E1", length=0.1, dx=1e-4, seed=1)
    ref = rrm_fast.simulate(p.z, p.dx, radius=0.029, width=0.06, load=130.67,
                            speed=15.5 / 3.6, K=2e8, C=0.0, mu_loc=[0.0, 1e-3])
    np.testing.assert_array_equal(ds.crr.sel(profile="E1", point=0).values, ref.crr.values)


def test_fixed_mu_is_0d_and_csv(small_config, tmp_path):
    c = copy.deepcopy(small_config)
    c["sweep"] = {"K": [2e8, 3e8]}
    ds = sweep.run(sweep.load_config(c, base_dir=tmp_path))
    assert ds.crr.dims == ("profile", "K") and float(ds.mu_loc) == 1e-3
    path = sweep.to_csv(ds, tmp_path / "grid.csv")
    import pandas as pd

    frame = pd.read_csv(path)
    assert len(frame) == ds.crr.size
    assert {"profile", "K", "crr", "status", "error", "mpd", "mu_loc", "radius"} <= set(frame)
    np.testing.assert_array_equal(frame["crr"].to_numpy(), ds.crr.values.ravel())


def test_profile_set_from_glob(small_config, tmp_path):
    from conftest import write_text_profile

    d = tmp_path / "set"
    d.mkdir()
    for i in range(2):
        write_text_profile(d / f"p{i}.csv", amplitude=(i + 1) * 1e-4)
    c = copy.deepcopy(small_config)
    c["profiles"] = [{"set": "lab", "files": "set/*.csv", "units": "mm"},
                     {"surrogate": "E1", "length": 0.1, "dx": 1e-4}]
    c["sweep"] = {"mu_loc": [0.0]}
    ds = sweep.run(sweep.load_config(c, base_dir=tmp_path), output=tmp_path / "g.nc")
    assert ds.profile.values.tolist() == ["p0", "p1", "E1"]
    assert ds.profile_set.values.tolist() == ["lab", "lab", "E1"]
    assert (tmp_path / "g.nc").exists()


@pytest.mark.parametrize("alpha,valid", [(3.0, False), (6.0, True)])
def test_undefined_mpd_is_explained_not_silent(tmp_path, alpha, valid):
    """Chipseal at the default spike threshold has no valid ISO segment: say so."""
    from rrm_fast.profiles import captif_paths
    from rrm_fast.sweep.execute import execute, plan

    config = {
        "output": str(tmp_path / "c.nc"),
        "tire": {"radius": 0.029, "width": 0.060, "load": 130.67, "speed": 4.31},
        "rubber": {"K": 3e8, "C": 1e4},
        "model": {"mu_loc": 1e-3},
        "profiles": [{"file": str(captif_paths()["station_10"]), "dx": 2e-4,
                      "spike_alpha": alpha}],
        "execution": {"scheduler": "synchronous"},
    }
    outcome = execute(plan(config, probe=False), quiet=True)
    ds = outcome.dataset
    note = str(ds.texture_note.values[0])
    assert np.isfinite(float(ds.mpd[0])) == valid
    assert (note == "") == valid
    if not valid:
        # the texture module's reason: spikes (and dropouts), each with its fix
        assert_in(note, "MPD undefined: 0 of 18 segments valid: 16 have more than 5 % "
                        "spikes (alpha = 3)", "raise spike_alpha (spike_alpha: 6 for "
                        "chipseal)", "more than 10 % dropouts")
        assert_in(outcome.summary(), "station_10: MPD undefined")
    assert squash(ds.texture_note.attrs["long_name"]).startswith("why a profile")


def test_model_audit_false_leaves_out_crr_dissipation_and_keeps_every_other_bit(
        small_config, tmp_path, result):
    c = copy.deepcopy(small_config)
    c["model"]["audit"] = False
    c["output"] = "out/fast.nc"
    cfg = sweep.load_config(c, base_dir=tmp_path)
    fast = sweep.run(cfg)
    assert "crr_dissipation" not in fast and "crr_dissipation" in result
    assert np.isfinite(result.crr_dissipation.sel(mu_loc=[0.0, 1e-3])).all()
    for name in result.data_vars:
        if name != "crr_dissipation" and "time" not in name:
            np.testing.assert_array_equal(fast[name].values, result[name].values, name)
    # another config (its own key), while audit: true is the default config itself
    assert cfg.resolved()["model"]["audit"] is False
    c["model"]["audit"] = True
    c["output"] = small_config["output"]
    explicit = sweep.load_config(c, base_dir=tmp_path)
    assert "audit" not in explicit.resolved()["model"]
    assert explicit.resolved() == sweep.load_config(small_config, base_dir=tmp_path).resolved()
