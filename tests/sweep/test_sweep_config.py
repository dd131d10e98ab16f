"""The config schema: values, units, axes, points, and every validation branch."""

import copy

import numpy as np
import pytest

from rrm_fast.errors import ConfigError
from rrm_fast.sweep import load_config
from rrm_fast.sweep.config import to_si

from helpers import raises


def with_(config, **changes):
    c = copy.deepcopy(config)
    for key, value in changes.items():
        section, _, name = key.partition("__")
        if name:
            c.setdefault(section, {})[name] = value
        elif value is None:
            c.pop(section, None)
        else:
            c[section] = value
    return c


def test_axes_in_config_order_and_si(small_config, tmp_path):
    cfg = load_config(small_config, base_dir=tmp_path)
    axes = cfg.axes()
    assert list(axes) == ["K", "C", "mu_loc"]
    assert axes["C"] == [0.0, 1.0e4]
    assert cfg.fixed()["radius"] == 0.029 and "K" not in cfg.fixed()
    assert cfg.output_path == tmp_path / "out" / "grid.nc"


@pytest.mark.parametrize("text, name, expected", [
    ("15.5 km/h", "speed", 15.5 / 3.6),
    ("0.27 mm", "groove_width", 0.27e-3),
    ("3 MPa/m", "K", 3e6),
    ("1e-3", "mu_loc", 1e-3),  # YAML 1.1 reads 1e-3 as a string
    ("130 N", "load", 130.0),
])
def test_units(text, name, expected):
    assert to_si(name, text) == pytest.approx(expected, rel=1e-12)


def test_range_linear_and_log(small_config):
    c = with_(small_config, sweep={"speed": {"start": "1 m/s", "stop": "100 m/s", "num": 3,
                                             "spacing": "log"},
                                   "C": {"start": 0, "stop": 1e4, "num": 5}})
    axes = load_config(c).axes()
    np.testing.assert_allclose(axes["speed"], [1.0, 10.0, 100.0])
    assert axes["C"] == [0.0, 2500.0, 5000.0, 7500.0, 10000.0]


def test_categorical_axis_and_points(small_config):
    c = with_(small_config, sweep={"kinematics": ["patch", "rolling"], "mu_loc": [0.0]},
              points=[{"K": 2e8, "C": "1e4"}, {"K": "3e8 N/m^3", "C": 0}])
    cfg = load_config(c)
    assert cfg.axes()["kinematics"] == ["patch", "rolling"]
    assert cfg.points_table() == {"K": [2e8, 3e8], "C": [1e4, 0.0]}


def test_points_csv(small_config, write_config, tmp_path):
    (tmp_path / "pts.csv").write_text("K,C,speed\n2e8,0,4.31\n3e8,1e4,15.5 km/h\n")
    c = with_(small_config, sweep={"mu_loc": [0.0]}, points="pts.csv")
    cfg = load_config(write_config(c))
    assert cfg.points_table()["speed"] == [4.31, pytest.approx(15.5 / 3.6)]


@pytest.mark.parametrize("changes, match", [
    ({"rubbr": {"K": 1}}, r"unknown key 'rubbr': did you mean 'rubber'"),
    ({"tire__widht": 0.06}, r"tire.widht: unknown key 'widht': did you mean 'width'"),
    ({"sweep": {"Kk": [1e8]}}, r"sweep.Kk: unknown parameter 'Kk': did you mean 'K'"),
    ({"rubber__K": -3e8}, r"rubber.K = -300000000.0 is not allowed: K must be > 0"),
    ({"rubber__K": 0}, r"rubber.K = 0 is not allowed: K must be > 0"),
    ({"rubber__K": "three"}, r"rubber.K = 'three' cannot be read as a number"),
    ({"rubber__K": "3 m"}, r"rubber.K = '3 m' has the dimension \[length\]"),
    ({"rubber__K": [1e8, 3e8]}, r"to vary K, name it under sweep"),
    ({"sweep": {"K": []}}, r"sweep.K is an empty axis"),
    ({"sweep": {"K": [-1.0]}}, r"sweep.K\[0\] = -1.0 is not allowed"),
    ({"sweep": {"K": 3e8}}, r"sweep.K = 3.*an axis is a list of values"),
    ({"sweep": {"C": {"start": 0, "stop": 1}}}, r"sweep.C: a range is"),
    ({"sweep": {"kinematics": ["patch", "rollin"]}}, r"'rollin' is not one of 'patch'"),
    ({"execution": {"workers": "two"}}, r"execution.workers: Input should be a valid integer"),
    ({"execution": {"scheduler": "cluster"}}, r"scheduler = 'cluster' is not 'local'"),
    ({"tire": {"radius": 0.029}}, r"tire.width is missing"),
    ({"profiles": []}, r"profiles: .*at least 1"),
    ({"profiles": [{"surrogate": "E1", "file": "x.csv"}]}, r"exactly one of 'surrogate'"),
    ({"profiles": [{"files": "*.dat"}]}, r"needs a 'set' name"),
    ({"model__mu_loc": -0.1}, r"model.mu_loc = -0.1 is not allowed"),
    ({"model__audit": "no"}, r"model.audit = 'no': give true .* or false"),
    ({"model__audit": 0}, r"model.audit = 0: give true"),
])
def test_invalid(small_config, changes, match):
    with raises(ConfigError, match):
        load_config(with_(small_config, **changes))


def test_yaml_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("output: x.nc\ntire: {radius: 0.029\nrubber: {K: 1}\n")
    with raises(ConfigError, r"YAML syntax error at line 3"):
        load_config(path)


def test_a_key_given_twice_is_refused_naming_both_lines(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text("output: x.nc\nrubber:\n  K: 3.0e8\n  C: 1.0e4\n  K: 5.0e8\n")
    with raises(ConfigError, r"twice.yaml: line 5: the key 'K' is given twice in one mapping "
                             r"\(first at line 3\); YAML would keep the last value silently"):
        load_config(path)
    path.write_text("output: x.nc\nrubber: {K: 3.0e8, K: 5.0e8}\n")
    with raises(ConfigError, r"line 2: the key 'K' is given twice .*first at line 2"):
        load_config(path)
    # the same key in two mappings, and a merge key, are fine
    path.write_text("base: &b {K: 1}\nother: {<<: *b, K: 2}\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert "given twice" not in str(info.value)


def test_missing_config_file(tmp_path):
    with raises(ConfigError, "cannot read the config file"):
        load_config(tmp_path / "nope.yaml")


def test_yaml_reads_exponents_without_a_dot_or_sign(tmp_path):
    """PyYAML alone reads 3.0e8 and 1e-3 as strings (YAML 1.1); the config reads numbers."""
    from rrm_fast.sweep.config import _Loader

    import yaml

    data = yaml.load("a: [3.0e8, 1e-3, -2E5, 1.5, 10, 1.0e+8, 2e, e5]", Loader=_Loader)
    assert data["a"] == [3.0e8, 1e-3, -2e5, 1.5, 10, 1.0e8, "2e", "e5"]
    assert isinstance(data["a"][4], int)
