"""simulate(..., self_heating=...): the lumped steady heat balance of MODEL.md "Self-heating".

P(T) = crr_dissipation(T) W V = h_c (T - T_a), solved by fixed-point steps to a bracket and
the Illinois method (rrm_fast.heating.solve_balance).
"""

import math

import numpy as np
import pytest
import xarray as xr
from scipy.optimize import brentq

import rrm_fast
from rrm_fast import ParameterError, RRMWarning
from rrm_fast.heating import check_self_heating, solve_balance

from helpers import raises, warns

DX = 5e-5
Z = 0.2e-3 * np.sin(2 * np.pi * np.arange(4000) * DX / 5e-3)  # the worked example's road
T_A = 293.15
# the WS-cone preset with a WLF shift at T_ref = T_a: at ambient it is the worked example
TIRE = dict(radius=0.029, width=0.060, load=392 / 3, speed=4.31, K=3e8, C=1e4, mu_loc=1e-3,
            wlf=(8.86, 101.6, T_A))
W_V = 392 / 3 * 4.31  # W V [N m s-1]
HEATING_KEYS = {"ambient_temperature", "self_heating_h_c", "self_heating_tol",
                "self_heating_power", "self_heating_residual", "self_heating_iterations",
                "self_heating_converged"}


def balance_error(ds):
    """T - T_a - crr_dissipation W V / h_c [K] from what the Dataset reports."""
    a = ds.attrs
    return a["temperature"] - T_A - ds.crr_dissipation.item() * W_V / a["self_heating_h_c"]


def test_off_by_default_is_bit_identical():
    plain = rrm_fast.simulate(Z, DX, temperature=T_A, **TIRE)
    off = rrm_fast.simulate(Z, DX, temperature=T_A, self_heating=None, **TIRE)
    xr.testing.assert_identical(plain, off)
    assert not HEATING_KEYS & set(off.attrs)
    assert off.crr.item() == pytest.approx(9.2356714256e-03, rel=1e-9)  # worked example


def test_infinite_conductance_is_the_ambient_result():
    plain = rrm_fast.simulate(Z, DX, temperature=T_A, **TIRE)
    iso = rrm_fast.simulate(Z, DX, temperature=T_A, self_heating={"h_c": math.inf}, **TIRE)
    xr.testing.assert_identical(plain.drop_attrs(), iso.drop_attrs())  # every value, bit for bit
    assert iso.attrs["temperature"] == T_A and iso.attrs["self_heating_iterations"] == 1
    assert iso.attrs["self_heating_converged"] == 1


def test_large_conductance_tends_to_ambient():
    p_ambient = rrm_fast.simulate(Z, DX, temperature=T_A, **TIRE).crr_dissipation.item() * W_V
    rises = []
    for h_c in (1e2, 1e3, 1e4):
        ds = rrm_fast.simulate(Z, DX, temperature=T_A,
                               self_heating={"h_c": h_c, "tol": 1e-9}, **TIRE)
        assert ds.attrs["self_heating_converged"] == 1
        rises.append((ds.attrs["temperature"] - T_A) * h_c)  # -> P(T_a) as h_c -> inf
    assert rises[0] < rises[1] < rises[2] < p_ambient
    assert rises[2] == pytest.approx(p_ambient, rel=2e-3)


@pytest.mark.parametrize("h_c", [1.0, 0.05])
def test_the_temperature_found_satisfies_the_balance(h_c):
    ds = rrm_fast.simulate(Z, DX, temperature=T_A, self_heating={"h_c": h_c}, **TIRE)
    a = ds.attrs
    assert a["self_heating_converged"] == 1 and a["self_heating_iterations"] <= 12
    assert a["temperature"] - T_A > 2.0  # a real rise, far above the tolerance
    assert abs(balance_error(ds)) <= 0.01 and a["self_heating_residual"] == pytest.approx(
        balance_error(ds), abs=1e-12)
    assert a["self_heating_power"] == pytest.approx(ds.crr_dissipation.item() * W_V, rel=1e-12)
    # the rubber of the result is the rubber at that temperature
    law = rrm_fast.rubber.WLF(*TIRE["wlf"])
    a_t = rrm_fast.rubber.shift_factor(law, a["temperature"])
    assert a["shift_factor"] == a_t and a["C"] == pytest.approx(1e4 * a_t, rel=1e-15)
    alone = rrm_fast.simulate(Z, DX, temperature=a["temperature"], **TIRE)
    # the same but for the warm-up (the ambient one, a few steps longer): close, not equal
    assert alone.n_warm < ds.n_warm == 286
    assert alone.crr_dissipation.item() == pytest.approx(ds.crr_dissipation.item(), rel=1e-2)


def test_a_compound_with_arms_and_a_string_temperature():
    ds = rrm_fast.simulate(Z, DX, radius=0.029, width=0.060, load=392 / 3, speed=4.31,
                           mu_loc=1e-3, rubber="generic_tread", temperature="20 degC",
                           self_heating={"h_c": 0.5})
    assert ds.attrs["ambient_temperature"] == pytest.approx(T_A)
    assert ds.attrs["self_heating_converged"] == 1 and ds.attrs["temperature"] > T_A + 1.0
    assert abs(balance_error(ds)) <= 0.01


def test_solver_on_steep_and_rising_powers():
    # steep: |g'| >> 1 at the root, where plain fixed-point steps oscillate away
    def steep(T):
        return 50.0 * math.exp(-(T - 300.0) / 2.0), None

    root = brentq(lambda T: T - 300.0 - steep(T)[0] / 0.1, 300.0, 1000.0, xtol=1e-12)
    b = solve_balance(steep, 300.0, 0.1, tol=1e-6)
    assert b.converged and b.temperature == pytest.approx(root, abs=1e-5) and b.iterations < 20
    g = lambda T: 300.0 + steep(T)[0] / 0.1  # noqa: E731
    T = 300.0
    for _ in range(20):
        T = g(T)
    assert abs(g(T) - T) > 100.0  # what the plain iteration does instead: a 2-cycle
    # rising (below the loss peak): fixed-point steps until the sign changes, then Illinois
    def rising(T):
        return 5.0 + 4.0 * math.tanh((T - 300.0) / 5.0), None

    b = solve_balance(rising, 300.0, 0.5, tol=1e-8)
    assert b.converged
    assert abs(b.temperature - 300.0 - rising(b.temperature)[0] / 0.5) <= 1e-8


def test_solver_reports_failure():
    nan = solve_balance(lambda T: (math.nan, "x"), 300.0, 1.0)
    assert not nan.converged and nan.iterations == 1 and nan.payload == "x"
    capped = solve_balance(lambda T: (50.0 * math.exp(-(T - 300.0) / 2.0), T), 300.0, 0.1,
                           max_iter=3)
    assert not capped.converged and capped.iterations == 3
    assert capped.payload == capped.temperature  # the evaluated T with the smallest |f|


def test_not_converging_warns_and_flags():
    with warns(RRMWarning, "self_heating did not converge"):
        ds = rrm_fast.simulate(Z, DX, temperature=T_A,
                               self_heating={"h_c": 0.05, "max_iter": 2}, **TIRE)
    assert ds.attrs["self_heating_converged"] == 0 and ds.attrs["self_heating_iterations"] == 2


def test_errors_name_what_is_missing():
    heat = {"h_c": 1.0}
    no_law = {k: v for k, v in TIRE.items() if k != "wlf"}
    with raises(ParameterError, "self_heating needs the ambient temperature="):
        rrm_fast.simulate(Z, DX, self_heating=heat, **TIRE)
    with raises(ParameterError, "and a shift law"):
        rrm_fast.simulate(Z, DX, temperature=T_A, self_heating=heat, **no_law)
    with raises(ParameterError, "one mu_loc value"):
        rrm_fast.simulate(Z, DX, temperature=T_A, self_heating=heat,
                          **dict(TIRE, mu_loc=[0.0, 1e-3]))
    with raises(ParameterError, "leave audit=True"):
        rrm_fast.simulate(Z, DX, temperature=T_A, self_heating=heat, audit=False, **TIRE)
    with raises(ParameterError, "areal model"):
        rrm_fast.simulate(np.vstack([Z, Z]), DX, self_heating=heat,
                          **{k: v for k, v in no_law.items()})
    with raises(ParameterError, r'self_heating\["h_c"\] = 0'):
        check_self_heating({"h_c": 0})
    with raises(ParameterError, "needs h_c"):
        check_self_heating({})
    with raises(ParameterError, "unknown key"):
        check_self_heating({"h_c": 1.0, "hc": 2.0})
    with raises(ParameterError, "give a dict"):
        check_self_heating(2.0)
    with raises(ParameterError, r'self_heating\["max_iter"\]'):
        check_self_heating({"h_c": 1.0, "max_iter": 0})
