"""The parameter registry is the one place a parameter's unit, bounds and choices live."""

import re
from pathlib import Path

import numpy as np
import pint
import pytest

from rrm_fast import ParameterError, metadata
from rrm_fast.model import check_parameters, prepare
from rrm_fast.params import PARAMETERS, REQUIRED, check, pint_unit
from rrm_fast.sweep import config as sweep_config

from helpers import raises, squash
from model_cases import DX

UREG = pint.UnitRegistry()
NUMERIC = [n for n, p in PARAMETERS.items() if not p.categorical]


def test_every_simulate_keyword_is_registered():
    import inspect

    import rrm_fast

    from rrm_fast.model import RUBBER_KEYS

    keywords = set(inspect.signature(rrm_fast.simulate).parameters) - {"z", "dx", "timeseries"}
    # the structured rubber arguments (a Prony list, a shift law) are checked by
    # rrm_fast.rubber; every scalar parameter (temperature too) is in the registry; audit
    # and self_heating are options of a run (rrm_fast.heating checks the latter)
    run_options = {"rubber", "audit", "self_heating"}
    assert keywords - (set(RUBBER_KEYS) - {"temperature"}) - run_options == set(PARAMETERS)


@pytest.mark.parametrize("name", list(PARAMETERS))
def test_metadata_takes_units_and_long_names_from_the_registry(name):
    p = PARAMETERS[name]
    assert metadata.VARIABLES[name] == (p.unit or "", p.long_name)


def test_every_long_name_fits_a_plot_label(sine, ws):
    """A plot labels its axis 'long_name [units]' (xarray's .plot()): 50 characters at
    most, the detail in the ``description`` attribute."""
    import rrm_fast

    assert metadata.LONG_NAME_MAX == 50
    too_long = {k: len(v[1]) for k, v in metadata.VARIABLES.items()
                if len(v[1]) > metadata.LONG_NAME_MAX}
    assert not too_long
    assert set(metadata.DESCRIPTIONS) <= set(metadata.VARIABLES)
    ds = rrm_fast.simulate(sine, DX, timeseries=True, **ws)
    for name, var in ds.variables.items():
        assert len(var.attrs.get("long_name", "")) <= metadata.LONG_NAME_MAX, name
        if name in metadata.DESCRIPTIONS:
            assert var.attrs["description"] == metadata.DESCRIPTIONS[name]
    assert "Eq. 4" in ds.crr.attrs["description"]  # what the short long_name leaves out


@pytest.mark.parametrize("name", NUMERIC)
def test_units_are_udunits_that_pint_reads(name):
    unit = PARAMETERS[name].unit
    assert re.fullmatch(r"1|[A-Za-z]+(-?\d+)?( [A-Za-z]+(-?\d+)?)*", unit)
    UREG.Unit(pint_unit(unit))  # raises on a spelling pint does not know


@pytest.mark.parametrize("name", list(PARAMETERS))
def test_config_schema_is_the_registry(name):
    p = PARAMETERS[name]
    section = getattr(sweep_config, p.section.capitalize() + "Section")
    assert name in section.model_fields
    others = [s for s in ("model", "tire", "rubber", "tread") if s != p.section]
    for other in others:
        assert name not in getattr(sweep_config, other.capitalize() + "Section").model_fields
    default = section.model_fields[name].default
    assert default == (None if p.default is REQUIRED else p.default)


def _bad_values(p):
    out = [float("nan"), float("inf"), -1.0]
    if p.bound == ">0":
        out.append(0.0)
    return out


@pytest.mark.parametrize("name", NUMERIC)
def test_bounds_are_the_registry_everywhere(name, ws, sine):
    """check(), the config and prepare() reject the same values with the same message."""
    p = PARAMETERS[name]
    full = dict(ws, mu_loc=1e-3, groove_pitch=None)
    for bad in _bad_values(p):
        with pytest.raises(ParameterError) as direct:
            check(name, bad)
        assert f"[{p.unit}]" in squash(direct.value)
        with pytest.raises(ParameterError) as model:
            prepare(sine, DX, **dict(full, **{name: bad}))
        assert squash(str(model.value)) == squash(str(direct.value))
        with pytest.raises(ValueError) as config:
            sweep_config.to_si(name, bad, "here")
        assert squash(str(config.value)) == squash(str(direct.value)).replace(
            f"{name} = ", "here = ", 1)
    edge = 0.0 if p.bound == ">=0" else 1e-300
    assert check(name, edge) == edge


@pytest.mark.parametrize("name", [n for n, p in PARAMETERS.items() if p.categorical])
def test_choices_are_the_registry_everywhere(name):
    p = PARAMETERS[name]
    for value in p.choices:
        assert check(name, value) == value
        assert sweep_config.to_si(name, value) == value
    with raises(ParameterError, "is not one of"):
        check(name, "nonsense")
    with raises(ValueError, "is not one of"):
        sweep_config.to_si(name, "nonsense")


def test_check_parameters_fills_defaults_and_names_missing_ones(ws):
    out = check_parameters(dict(ws, mu_loc=[0.0, 1e-3]))
    assert out["kinematics"] == "patch" and out["groove_width"] == 0.0
    assert np.array_equal(out["mu_loc"], [0.0, 1e-3])
    with raises(ParameterError, "K is missing"):
        check_parameters({k: v for k, v in dict(ws, mu_loc=0.0).items() if k != "K"})
    with raises(ParameterError, "unknown parameter"):
        check_parameters(dict(ws, mu_loc=0.0, Kay=1.0))


def test_no_unit_of_a_parameter_is_written_outside_the_registry():
    root = Path(__file__).resolve().parent.parent / "rrm_fast"
    spelled = ['"N m-3"', '"N s m-3"', '"m s-1"', "N/m^3", "N*s/m^3"]
    for path in root.rglob("*.py"):
        if path.name == "params.py":
            continue
        text = path.read_text()
        assert not [s for s in spelled if s in text], path


def test_simulate_records_its_inputs(ws, sine):
    import rrm_fast

    ds = rrm_fast.simulate(sine, DX, **dict(ws, mu_loc=1e-3, geometry="circle"))
    for name in ("radius", "width", "load", "speed", "K", "C", "groove_width"):
        assert ds.attrs[name] == ws.get(name, PARAMETERS[name].default)
    assert ds.attrs["geometry"] == "circle" and ds.attrs["kinematics"] == "patch"
    assert ds.attrs["K_static"] == ws["K"]  # filled in: what step 1 used
    assert "contact_length" not in ds.attrs and "groove_pitch" not in ds.attrs
