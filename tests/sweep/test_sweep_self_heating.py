"""Self-heating in sweeps (issue #14): ``rubber.self_heating: {h_c, tol, max_iter}``.

Each cell solves the heat balance of MODEL.md "Self-heating" at its ambient
``temperature`` and equals ``rrm_fast.simulate(..., self_heating=...)`` exactly; the
tread temperature, power, residual, iterations and converged flag are per-cell variables;
a balance that misses its tolerance is the cell's warning; without the key nothing
changes, bit for bit; every misuse is a ConfigError naming the key.
"""

import copy
import importlib
import itertools
import types
import warnings

import numpy as np
import pytest
import xarray as xr

import rrm_fast
import rrm_fast.sweep as sweep
from rrm_fast import analysis
from rrm_fast.errors import ConfigError
from rrm_fast.sweep import store
from rrm_fast.sweep.grid import HEATING_FLOATS, HEATING_INTS, HEATING_RUNS

from helpers import assert_in, raises

execute = importlib.import_module("rrm_fast.sweep.execute")  # (sweep.execute: a function)

WS = {"radius": 0.029, "width": 0.060, "load": 130.67, "speed": 4.31}
CELL_VARS = ("crr", "crr_std", "crr_sem", "crr_dissipation", "locked_steps", "status",
             "crr_moment", "contact_fraction", "delta_mean")
HEATING_VARS = HEATING_FLOATS + HEATING_INTS
AMBIENT = (283.15, 303.15)


@pytest.fixture
def config(tmp_path):
    """One short surrogate, the generic tread at two ambient temperatures, h_c 0.5 W/K."""
    return {
        "output": str(tmp_path / "out" / "grid.nc"),
        "model": {"kinematics": "patch", "mu_loc": 1.0e-3},
        "tire": dict(WS),
        "rubber": {"preset": "generic_tread", "self_heating": {"h_c": "0.5 W/K"}},
        "profiles": [{"surrogate": "E1", "length": 0.12, "dx": 1.0e-4, "seed": 1}],
        "sweep": {"temperature": ["10 degC", "30 degC"]},
        "execution": {"scheduler": "synchronous"},
    }


def run(config, tmp_path):
    with warnings.catch_warnings():  # short profiles may warn (no crr_sem): as expected
        warnings.simplefilter("ignore", rrm_fast.RRMWarning)
        return sweep.run(sweep.load_config(config, base_dir=tmp_path), fresh=True)


def simulate(ds, T, **kwargs):
    """rrm_fast.simulate on the sweep's profile with the fixture's tire and rubber."""
    z, dx = analysis.profile_heights(ds, "E1")
    kwargs = {**WS, "mu_loc": 1.0e-3, "rubber": "generic_tread", **kwargs}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rrm_fast.RRMWarning)
        return rrm_fast.simulate(z, dx, temperature=T, **kwargs)


def assert_cell_is(cell, ref):
    for var in CELL_VARS:  # a fixed mu_loc: 0-d in the sweep, (1,) in simulate
        np.testing.assert_array_equal(cell[var].values.reshape(-1),
                                      ref[var].values.reshape(-1), err_msg=var)


def test_a_cell_equals_simulate_with_self_heating(config, tmp_path):
    ds = run(config, tmp_path)
    for T in AMBIENT:
        cell = ds.sel(profile="E1", temperature=T)
        ref = simulate(ds, T, self_heating={"h_c": 0.5})
        assert ref.attrs["self_heating_converged"] == 1
        assert_cell_is(cell, ref)
        a = ref.attrs
        assert float(cell.tread_temperature) == a["temperature"] > T + 1.0  # a real rise
        assert float(cell.self_heating_power) == a["self_heating_power"]
        assert float(cell.self_heating_residual) == a["self_heating_residual"]
        assert int(cell.self_heating_iterations) == a["self_heating_iterations"] > 1
        assert int(cell.self_heating_converged) == 1 and str(cell.warning.values) == ""
        # not the plain run at ambient: the warmer tread loses less
        assert float(cell.crr) < simulate(ds, T).crr.item()
        # the file alone re-runs the balance
        again = analysis.simulate_cell(ds, "E1", {"temperature": T})
        assert_cell_is(cell, again)
        assert again.attrs["temperature"] == a["temperature"]
    assert ds["temperature"].values.tolist() == list(AMBIENT)  # the coordinate: ambient
    assert ds["tread_temperature"].dims == ("profile", "temperature")
    assert ds["tread_temperature"].attrs["units"] == "K"
    assert ds["self_heating_power"].attrs["units"] == "W"
    assert (ds.attrs["self_heating_h_c"], ds.attrs["self_heating_tol"],
            ds.attrs["self_heating_max_iter"]) == (0.5, 0.01, 20)
    assert "self_heating:\n    h_c: 0.5" in ds.attrs["config"]  # resolved, in SI


def test_off_by_default_changes_nothing(config, tmp_path):
    off = copy.deepcopy(config)
    del off["rubber"]["self_heating"]
    off["sweep"] = {"mu_loc": [0.0, 1.0e-3]}  # several mu_loc: fine without self-heating
    off["rubber"]["temperature"] = "20 degC"
    null = copy.deepcopy(off)
    null["rubber"]["self_heating"] = None
    plain, explicit = run(off, tmp_path), run(null, tmp_path)
    xr.testing.assert_identical(plain.drop_attrs(), explicit.drop_attrs())
    assert {k: v for k, v in plain.attrs.items() if k != "history"} == {
        k: v for k, v in explicit.attrs.items() if k != "history"}
    assert not [v for v in plain.variables if v in HEATING_VARS]
    assert not [k for k in plain.attrs if k.startswith("self_heating")]
    assert "self_heating" not in plain.attrs["config"]
    # and the cells are simulate's without self-heating
    assert_cell_is(plain.sel(profile="E1"), simulate(plain, 293.15, mu_loc=[0.0, 1.0e-3]))


def test_the_plan_counts_a_few_simulations_per_cell(config, tmp_path, monkeypatch):
    heated = sweep.plan(sweep.load_config(config, base_dir=tmp_path), probe=False)
    off = copy.deepcopy(config)
    del off["rubber"]["self_heating"]
    plain = sweep.plan(sweep.load_config(off, base_dir=tmp_path), probe=False)
    assert (plain.costs > 0).all()
    np.testing.assert_array_equal(heated.costs, HEATING_RUNS * plain.costs)
    assert_in(heated.describe(), f"x {HEATING_RUNS:g} simulations per cell for the "
                                 "self-heating balance")
    # the probe times one simulation: with a clock that ticks 1 s per reading, both
    # plans measure the same element-steps per second
    ticks = itertools.count()
    monkeypatch.setattr(execute, "time",
                        types.SimpleNamespace(perf_counter=lambda: float(next(ticks))))
    rates = [execute._probe(p.grid, p.costs, p.invalid) for p in (heated, plain)]
    assert rates[0] == rates[1] and rates[0][1] is True


def test_a_balance_that_does_not_converge_is_the_cell_warning(config, tmp_path):
    c = copy.deepcopy(config)
    c["rubber"]["self_heating"] = {"h_c": 0.05, "max_iter": 1}
    c["tire"]["contact_length"] = 1.5e-3  # k_a = 8: the coarse-window warning comes first
    ds = run(c, tmp_path)
    for T in AMBIENT:
        cell = ds.sel(profile="E1", temperature=T)
        assert int(cell.self_heating_converged) == 0 and int(cell.self_heating_iterations) == 1
        assert float(cell.tread_temperature) == T  # the only T evaluated
        assert int(cell.status) == 0 and str(cell.error.values) == ""  # it ran
        assert str(cell.warning.values).startswith("self_heating did not converge: after 1 "
                                                   "simulations")
        with pytest.warns(rrm_fast.RRMWarning) as record:
            ref = rrm_fast.simulate(*analysis.profile_heights(ds, "E1"), **WS,
                                    contact_length=1.5e-3, mu_loc=1.0e-3,
                                    rubber="generic_tread", temperature=T,
                                    self_heating={"h_c": 0.05, "max_iter": 1})
        messages = [str(w.message) for w in record]
        assert messages[0].startswith("the contact half window has only k_a = 8")
        # the texts simulate warns with, each once: the balance's first, then in order
        balance = [m for m in messages if m.startswith("self_heating did not converge")]
        others = [m for m in dict.fromkeys(messages) if m not in balance]
        assert str(cell.warning.values) == "; ".join(balance + others)
        assert_cell_is(cell, ref)


@pytest.mark.parametrize("scheduler", ["local", "tcp"])
def test_the_balance_is_the_same_on_threads_and_on_a_dask_cluster(config, tmp_path,
                                                                    scheduler):
    """local: a small sweep runs in threads of this process; tcp: the tasks (and the
    balance's options) travel pickled to the workers of a dask cluster."""
    serial = run(config, tmp_path)
    c = copy.deepcopy(config)
    c["output"] = str(tmp_path / "out" / f"{scheduler}.nc")
    c["execution"] = {"scheduler": "local", "workers": 2, "task_seconds": 1e-6}
    if scheduler == "local":
        ds = run(c, tmp_path)
    else:
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                          host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:
            c["execution"]["scheduler"] = cluster.scheduler_address
            ds = run(c, tmp_path)
    for var in CELL_VARS + HEATING_VARS + ("warning",):
        np.testing.assert_array_equal(ds[var].values, serial[var].values, err_msg=var)


def test_mu_loc_as_a_points_column_is_one_value_per_cell(config, tmp_path):
    c = copy.deepcopy(config)
    del c["sweep"]
    c["points"] = [{"temperature": 283.15, "mu_loc": 0.0}, {"temperature": "30 degC",
                                                          "mu_loc": 1.0e-3}]
    ds = run(c, tmp_path)
    assert ds["tread_temperature"].dims == ("profile", "point")
    cell = ds.sel(profile="E1").isel(point=0)
    z, dx = analysis.profile_heights(ds, "E1")
    ref = rrm_fast.simulate(z, dx, **WS, mu_loc=0.0, rubber="generic_tread",
                            temperature=283.15, self_heating={"h_c": 0.5})
    assert_cell_is(cell, ref)
    assert float(cell.tread_temperature) == ref.attrs["temperature"]


def test_an_interrupted_sweep_resumes_with_the_balance_of_its_saved_cells(config, tmp_path,
                                                                         monkeypatch):
    whole = run(config, tmp_path)
    c = copy.deepcopy(config)
    c["output"] = str(tmp_path / "out" / "resumed.nc")
    c["execution"]["task_seconds"] = 1e-6  # one cell per task
    save = store.Checkpoint.save

    def save_then_stop(self, result):  # Ctrl-C right after the first shard is saved
        save(self, result)
        raise KeyboardInterrupt

    monkeypatch.setattr(store.Checkpoint, "save", save_then_stop)
    with pytest.raises(KeyboardInterrupt):
        run(c, tmp_path)
    monkeypatch.setattr(store.Checkpoint, "save", save)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rrm_fast.RRMWarning)
        outcome = sweep.execute(sweep.plan(sweep.load_config(c, base_dir=tmp_path)))
    assert outcome.restored_cells == 1 and outcome.computed_cells == 1
    for var in CELL_VARS + HEATING_VARS + ("warning",):
        np.testing.assert_array_equal(outcome.dataset[var].values, whole[var].values,
                                      err_msg=var)


HEAT = {"h_c": 0.5}
TREAD = {"preset": "generic_tread"}


@pytest.mark.parametrize("rubber, sweep_, message", [
    ({"K": 3.0e8, "C": 1.0e4, "self_heating": HEAT}, {},
     r"rubber.self_heating needs a shift law .* rubber.wlf: \{C1, C2, T_ref\}"),
    (dict(TREAD, self_heating=HEAT), {},
     "rubber.self_heating needs the ambient temperature: give rubber.temperature"),
    (dict(TREAD, self_heating=HEAT), {"temperature": [283.15], "mu_loc": [0.0, 1.0e-3]},
     "sweep.mu_loc has 2 values, but rubber.self_heating balances the dissipation of one "
     "mu_loc value per cell"),
    (dict(TREAD, self_heating={"h_c": 0}), None,
     r"rubber.self_heating.h_c = 0: give a finite number > 0 \[W K-1\]"),
    (dict(TREAD, self_heating={"h_c": -1.0}), None,
     "rubber.self_heating.h_c = -1.0: give a finite number"),
    (dict(TREAD, self_heating={"h_c": float("inf")}), None,
     "rubber.self_heating.h_c = inf: .* for an isothermal tread leave rubber.self_heating out"),
    (dict(TREAD, self_heating={"h_c": True}), None,
     "rubber.self_heating.h_c = True: give a finite number"),
    (dict(TREAD, self_heating={"h_c": 10**400}), None,
     "rubber.self_heating.h_c = <an integer of 401 digits>: give a finite number"),
    (dict(TREAD, self_heating={"h_c": "2 m"}), None,
     "rubber.self_heating.h_c = '2 m' has the dimension"),
    (dict(TREAD, self_heating={"tol": 0.1}), None,
     "rubber.self_heating.h_c: required key is missing"),
    (dict(TREAD, self_heating={"h_c": 0.5, "tol": 0.0}), None,
     r"rubber.self_heating.tol = 0.0: give a finite number > 0 \[K\]"),
    (dict(TREAD, self_heating={"h_c": 0.5, "max_iter": 0}), None,
     "rubber.self_heating.max_iter = 0: give a whole number of simulations from 1 to 1000"),
    (dict(TREAD, self_heating={"h_c": 0.5, "max_iter": 2.5}), None,
     "rubber.self_heating.max_iter = 2.5: give a whole number"),
    (dict(TREAD, self_heating={"hc": 0.5}), None,
     "rubber.self_heating.hc: unknown key 'hc': did you mean 'h_c'"),
    (dict(TREAD, self_heating=2.0), None, "rubber.self_heating: expected a mapping"),
])
def test_config_errors_name_the_key(config, rubber, sweep_, message):
    c = copy.deepcopy(config)
    c["rubber"] = rubber
    if sweep_ is not None:
        c["sweep"] = sweep_
    with raises(ConfigError, message):
        sweep.load_config(c)


def test_areal_profiles_are_refused(config):
    c = copy.deepcopy(config)
    c["profiles"] = [{"name": "M1", "generate": {"kind": "surrogate", "name": "M1",
                                                 "length": 0.12, "breadth": 0.06,
                                                 "dy": 3.75e-3}, "rows": 4}]
    with raises(ConfigError, r"rubber.self_heating: profiles\[0\] is an areal surface"):
        sweep.load_config(c)


def test_model_audit_false_is_refused(config):
    c = copy.deepcopy(config)
    c.setdefault("model", {})["audit"] = False
    with raises(ConfigError, r"rubber.self_heating balances the dissipated power "
                             r"crr_dissipation W V, which model.audit: false leaves out"):
        sweep.load_config(c)
