"""The rubber model in sweeps (issue #14): presets, Prony arms, shift laws, temperature.

A cell with Maxwell arms and a temperature equals ``rrm_fast.simulate`` with the same
rubber exactly; temperature is an axis and a points column; ``prony: []`` is the
Kelvin-Voigt rubber bit for bit; every misuse is a ConfigError naming the key.
"""

import copy
import warnings

import numpy as np
import pytest
import yaml

import rrm_fast
import rrm_fast.sweep as sweep
from rrm_fast import analysis
from rrm_fast.errors import ConfigError
from rrm_fast.rubber import GENERIC_TREAD

from helpers import assert_in, raises, squash

WS = {"radius": 0.029, "width": 0.060, "load": 130.67, "speed": 4.31}
CELL_VARS = ("crr", "crr_std", "crr_sem", "crr_dissipation", "locked_steps", "status",
             "crr_moment", "contact_fraction", "delta_mean")
ARMS = [[2.0e8, 1.0e-5], [1.0e8, 3.0e-4]]


@pytest.fixture
def config(tmp_path):
    """One short surrogate, the generic tread, two mu_loc values, synchronous."""
    return {
        "output": str(tmp_path / "out" / "grid.nc"),
        "model": {"kinematics": "patch", "mu_loc": 1.0e-3},
        "tire": dict(WS),
        "rubber": {"preset": "generic_tread"},
        "profiles": [{"surrogate": "E1", "length": 0.12, "dx": 1.0e-4, "seed": 1}],
        "sweep": {"mu_loc": [0.0, 1.0e-3]},
        "execution": {"scheduler": "synchronous"},
    }


def with_rubber(config, sweep_=None, **rubber):
    c = copy.deepcopy(config)
    c["rubber"] = rubber
    if sweep_ is not None:
        c["sweep"] = sweep_
    return c


def run(config, tmp_path):
    with warnings.catch_warnings():  # short profiles: no crr_sem, as expected
        warnings.simplefilter("ignore", rrm_fast.RRMWarning)
        return sweep.run(sweep.load_config(config, base_dir=tmp_path), fresh=True)


def assert_cell_is(cell, ref):
    for var in CELL_VARS:
        np.testing.assert_array_equal(cell[var].values, ref[var].values, err_msg=var)


def test_a_cell_equals_simulate_with_the_same_rubber_and_temperature(config, tmp_path):
    c = copy.deepcopy(config)
    c["rubber"]["temperature"] = "20 degC"
    c["model"]["kinematics"] = "rolling"
    ds = run(c, tmp_path)
    z, dx = analysis.profile_heights(ds, "E1")
    ref = rrm_fast.simulate(z, dx, **WS, kinematics="rolling", rubber="generic_tread",
                            temperature=293.15, mu_loc=[0.0, 1.0e-3])
    assert ref.attrs["shift_factor"] != 1.0 and ref.attrs["prony_K"]
    assert_cell_is(ds.sel(profile="E1"), ref)
    assert float(ds["temperature"]) == 293.15  # a fixed temperature is a 0-d coordinate
    assert ds.attrs["rubber"] == "generic_tread"
    assert ds.attrs["rubber_description"] == GENERIC_TREAD.description
    np.testing.assert_array_equal(ds.attrs["rubber_prony_tau"],
                                  [t for _, t in GENERIC_TREAD.prony])  # at T_ref
    np.testing.assert_array_equal(ds.attrs["rubber_wlf"], [8.86, 101.6, 273.15])


def test_a_prony_table_and_an_arrhenius_law_equal_simulate(config, tmp_path):
    (tmp_path / "arms.csv").write_text("# two arms\nK_i,tau_i\n2.0e8,1.0e-5\n1.0e8,3.0e-4\n")
    c = with_rubber(config, {"temperature": [283.15, 303.15]}, K=3.0e8, C="5e3 N*s/m^3",
                    prony_file="arms.csv", arrhenius={"E_a": "60 kJ/mol", "T_ref": "20 degC"})
    ds = run(c, tmp_path)
    assert ds.attrs["rubber"] == "arms" and ds.attrs["rubber_source"].endswith("arms.csv")
    np.testing.assert_array_equal(ds.attrs["rubber_arrhenius"], [6.0e4, 293.15])
    z, dx = analysis.profile_heights(ds, "E1")
    for T in (283.15, 303.15):
        ref = rrm_fast.simulate(z, dx, **WS, K=3.0e8, C=5.0e3, prony=ARMS, temperature=T,
                                arrhenius=(6.0e4, 293.15), mu_loc=1.0e-3)
        assert_cell_is(ds.sel(profile="E1", temperature=T), ref)
    # the resolved config records the arms themselves, not only the file name
    assert "prony_file" not in ds.attrs["config"] and "0.0003" in ds.attrs["config"]
    # and the analysis re-simulates a cell from the file alone
    again = analysis.simulate_cell(ds, "E1", {"temperature": 303.15})
    np.testing.assert_array_equal(again["crr"].values,
                                  ds["crr"].sel(profile="E1", temperature=303.15).values)


def test_temperature_axis_runs_and_crr_falls_as_the_rubber_warms(config, tmp_path):
    c = with_rubber(config, {"temperature": {"start": "0 degC", "stop": "40 degC", "num": 3},
                             "mu_loc": [1.0e-3]}, preset="generic_tread")
    ds = run(c, tmp_path)
    np.testing.assert_allclose(ds["temperature"].values, [273.15, 293.15, 313.15])
    assert ds["temperature"].attrs["units"] == "K" and ds["crr"].dims[:2] == (
        "profile", "temperature")
    crr = ds["crr"].sel(profile="E1", mu_loc=1.0e-3).values
    assert (ds["status"] == 0).all()
    assert crr[0] > 2 * crr[1] > 4 * crr[2] > 0  # slower arms, more damping: colder is lossier


def test_temperature_as_a_points_column(config, tmp_path):
    c = with_rubber(config, {"mu_loc": [1.0e-3]}, preset="generic_tread")
    c["points"] = [{"temperature": 283.15, "speed": 4.31}, {"temperature": "30 degC",
                                                           "speed": 10.0}]
    ds = run(c, tmp_path)
    np.testing.assert_allclose(ds["temperature"].values, [283.15, 303.15])
    z, dx = analysis.profile_heights(ds, "E1")
    ref = rrm_fast.simulate(z, dx, **dict(WS, speed=10.0), rubber=GENERIC_TREAD,
                            temperature=303.15, mu_loc=1.0e-3)
    assert_cell_is(ds.sel(profile="E1").isel(point=1), ref)


def test_empty_prony_is_the_kelvin_voigt_rubber_bit_for_bit(config, tmp_path):
    base = with_rubber(config, K=3.0e8, C=1.0e4)
    plain = run(base, tmp_path)
    empty = run(with_rubber(config, K=3.0e8, C=1.0e4, prony=[]), tmp_path)
    for var in CELL_VARS:
        np.testing.assert_array_equal(empty[var].values, plain[var].values, err_msg=var)
    assert not [k for k in empty.attrs if k.startswith("rubber")]
    assert "temperature" not in plain.coords  # not an input without a shift law


def test_inline_prony_with_units_and_a_wlf_list(config, tmp_path):
    c = with_rubber(config, {"mu_loc": [1.0e-3]}, K=3.0e8, C=0.0,
                    prony=[["2e8 N/m^3", "10 us"], [1.0e8, "0.3 ms"]],
                    wlf=[8.86, "101.6 K", "0 degC"], temperature=283.15)
    ds = run(c, tmp_path)
    assert ds.attrs["rubber"] == "config"
    arms = analysis.rubber_parameters(ds)["prony"]  # pint's 10 us is 1e-5 within an ulp
    np.testing.assert_allclose(arms, ARMS, rtol=1e-15)
    z, dx = analysis.profile_heights(ds, "E1")
    ref = rrm_fast.simulate(z, dx, **WS, K=3.0e8, C=0.0, prony=arms,
                            wlf=(8.86, 101.6, 273.15), temperature=283.15, mu_loc=1.0e-3)
    assert_cell_is(ds.sel(profile="E1"), ref)


@pytest.mark.parametrize("rubber, sweep_, message", [
    ({"K": 3.0e8, "C": 1.0e4, "temperature": 293.15}, None,
     "rubber.temperature: a temperature needs a shift law"),
    ({"K": 3.0e8, "C": 1.0e4, "prony": ARMS}, {"temperature": [280.0, 290.0]},
     r"sweep.temperature\[0\]: a temperature needs a shift law .* rubber.wlf: \{C1, C2, T_ref\}"),
    ({"preset": "generic"}, None,
     "rubber.preset: unknown rubber preset 'generic': did you mean 'generic_tread'"),
    ({"K": 3.0e8, "C": 0.0, "prony": [[1.0e8, 1.0e-3], [5.0e7]]}, None,
     r"rubber.prony\[1\] = \[50000000.0\] is not a pair \[K_i, tau_i\]"),
    ({"K": 3.0e8, "C": 0.0, "prony": [[1.0e8, -1.0e-3]]}, None,
     r"rubber.prony\[0\] = \(100000000.0, -0.001\): an arm needs .* tau_i > 0"),
    ({"K": 3.0e8, "C": 0.0, "prony": [[1.0e8, "1 m"]]}, None,
     r"rubber.prony\[0\]\[1\] = '1 m' has the dimension \[length\]"),
    ({"K": 3.0e8, "C": 0.0, "prony": {"K_i": 1.0e8}}, None,
     "rubber.prony = .* give a list of \\[K_i, tau_i\\] pairs"),
    ({"K": 3.0e8, "C": 0.0, "prony": ARMS, "prony_file": "arms.csv"}, None,
     "give the Maxwell arms once"),
    ({"preset": "generic_tread", "arrhenius": {"E_a": 6e4, "T_ref": 293.15},
      "wlf": {"C1": 8.86, "C2": 101.6, "T_ref": 273.15}}, None, "give one shift law"),
    ({"K": 3.0e8, "C": 0.0, "wlf": {"C1": 8.86, "C3": 101.6, "T_ref": 273.15}}, None,
     "rubber.wlf.C2: required key is missing. rubber.wlf.C3: unknown key 'C3'"),
    ({"K": 3.0e8, "C": 0.0, "wlf": [8.86, 101.6]}, None,
     r"rubber.wlf = \[8.86, 101.6\]: give \{C1, C2, T_ref\}"),
    ({"K": 3.0e8, "C": 0.0, "wlf": {"C1": 8.86, "C2": -5.0, "T_ref": 273.15}}, None,
     r"rubber.wlf.C2 = -5.0: give a finite number > 0 \[K\]"),
    ({"preset": "generic_tread"}, {"temperature": [293.15, "-200 degC"]},
     r"sweep.temperature\[1\]: temperature = 73.1.* WLF singularity"),
    ({"preset": "generic_tread", "temperature": "20 m"}, None,
     "rubber.temperature = '20 m' has the dimension"),
])
def test_config_errors_name_the_key(config, rubber, sweep_, message):
    with raises(ConfigError, message):
        sweep.load_config(with_rubber(config, sweep_, **rubber))


def test_prony_file_errors(config, tmp_path):
    with raises(ConfigError, "rubber.prony_file: the Prony table .*missing.csv' does not exist"):
        sweep.load_config(with_rubber(config, K=3.0e8, C=0.0, prony_file="missing.csv"),
                          base_dir=tmp_path)
    (tmp_path / "bad.csv").write_text("K_i,tau_i\n1e8,abc\n")
    with raises(ConfigError, "rubber.prony_file: the Prony table .*bad.csv' line 2: tau_i = "
                             "'abc' is not a number"):
        sweep.load_config(with_rubber(config, K=3.0e8, C=0.0, prony_file="bad.csv"),
                          base_dir=tmp_path)
    # a relative (g_i, tau_i) card scales with K: it cannot follow a K axis
    (tmp_path / "card.txt").write_text("*VISCOELASTIC, TIME=PRONY\n0.3, 1e-4\n0.2, 1e-3\n")
    c = with_rubber(config, {"K": [2e8, 3e8]}, C=0.0, prony_file="card.txt")
    with raises(ConfigError, "relative .*card, scaled by the long-time stiffness K, and K is "
                             "varied"):
        sweep.load_config(c, base_dir=tmp_path)
    cfg = sweep.load_config(with_rubber(config, K=3e8, C=0.0, prony_file="card.txt"),
                            base_dir=tmp_path)
    np.testing.assert_allclose([k for k, _ in cfg.rubber_arms()], [3e8 * 0.3 / 0.5,
                                                                   3e8 * 0.2 / 0.5])


def test_a_bad_prony_table_is_a_config_error_on_the_command_line(config, tmp_path, capsys):
    """One paragraph on stderr and exit 2, not a traceback (the file and line named)."""
    from rrm_fast.sweep.__main__ import main

    (tmp_path / "arms.csv").write_text("\ufeffK_i [N m-3];tau_i [s]\n2e8;1e-5\n1e8;0,3e-3\n")
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(with_rubber(config, K=3.0e8, C=0.0, prony_file="arms.csv")))
    assert main([str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert squash(err).startswith("rrm_fast.sweep: error: rubber.prony_file: the Prony table ")
    assert_in(err, "arms.csv' line 3: tau_i = '0,3e-3' is not a number: write the decimal "
                   "point as '.'")
    assert "Traceback" not in err and "\n\n" not in err.strip()
