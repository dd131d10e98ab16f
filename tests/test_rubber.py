"""rrm_fast.rubber: the compound object, its shift laws, tables and presets."""

import math

import numpy as np
import pytest

from rrm_fast import ParameterError
from rrm_fast.reference import _phi1, _phi2, prony_step
from rrm_fast.rubber import GENERIC_TREAD, RUBBERS, WLF, WS_KV, Arrhenius, Rubber, check_prony

from helpers import raises


def test_wlf_is_one_at_the_reference_and_follows_the_formula():
    r = GENERIC_TREAD
    assert r.shift_factor(273.15) == 1.0
    T = 293.15
    want = 10 ** (-8.86 * 20.0 / (101.6 + 20.0))
    assert r.shift_factor(T) == pytest.approx(want, rel=1e-14)
    assert r.shift_factor(263.15) > 1.0 > r.shift_factor(303.15)  # colder is slower
    with raises(ParameterError, "WLF singularity"):
        r.shift_factor(273.15 - 101.6)


def test_arrhenius_shift():
    law = Arrhenius(E_a=2e5, T_ref=300.0)
    assert 10 ** law.log10_shift(300.0) == 1.0
    assert 10 ** law.log10_shift(310.0) == pytest.approx(
        math.exp(2e5 / 8.314462618 * (1 / 310 - 1 / 300)), rel=1e-12)


def test_at_shifts_dashpot_and_times_not_stiffnesses():
    r = Rubber("x", "test", K=3e8, C=2e4, prony=[(1e9, 1e-4), (2e9, 1e-6)],
               shift=WLF(8.86, 101.6, 273.15))
    a = r.shift_factor(300.0)
    s = r.at(300.0)
    assert s.K == r.K and s.C == pytest.approx(r.C * a, rel=1e-15)
    assert [k for k, _ in s.prony] == [k for k, _ in r.prony]
    np.testing.assert_allclose([t for _, t in s.prony], [1e-4 * a, 1e-6 * a], rtol=1e-15)
    assert s.shift is None
    assert r.at(273.15) == Rubber("x", "test", 3e8, 2e4, r.prony, None)
    kw = r.kwargs(300.0)
    assert kw["C"] == s.C and kw["prony"] == list(s.prony)
    assert WS_KV.kwargs() == {"K": 3e8, "C": 1e4, "prony": None}


def test_no_shift_law_means_no_temperature():
    with raises(ParameterError, "no shift law"):
        WS_KV.at(300.0)
    with raises(ParameterError, "absolute temperature"):
        GENERIC_TREAD.at(-5.0)


def test_prony_checks():
    assert check_prony(None) == ()
    assert check_prony([[1, 2]]) == ((1.0, 2.0),)
    with raises(ParameterError, r"prony\[1\] = \(1.0, 0.0\)"):
        check_prony([(1, 1), (1, 0)])
    with raises(ParameterError, r"not a sequence of \(K_i, tau_i\) pairs"):
        check_prony([1, 2, 3])


def test_tables(tmp_path):
    csv = tmp_path / "arms.csv"
    csv.write_text("K_i,tau_i\n1e9,1e-4\n2e9,1e-6\n")
    r = Rubber.from_table(csv, K=3e8, C=1e3)
    assert r.prony == ((1e9, 1e-4), (2e9, 1e-6)) and r.C == 1e3 and r.name == "arms"
    card = tmp_path / "card.inp"
    card.write_text("*VISCOELASTIC, TIME=PRONY\n0.5, 0.0, 1e-3\n0.25, 0.0, 1e-5\n")
    c = Rubber.from_table(card, K=1e8)
    k0 = 1e8 / 0.25  # g sum to 0.75: K is a quarter of the instantaneous stiffness
    np.testing.assert_allclose(c.prony, [(0.5 * k0, 1e-3), (0.25 * k0, 1e-5)], rtol=1e-15)
    with raises(ParameterError, "give K"):
        Rubber.from_table(card)
    (tmp_path / "bad.inp").write_text("0.7, 1e-3\n0.5, 1e-4\n")
    with raises(ParameterError, "sum to"):
        Rubber.from_table(tmp_path / "bad.inp", K=1e8)


ARMS = ((1e8, 1e-3), (2e8, 1e-5))


@pytest.mark.parametrize("text", [
    "K_i [N m-3],tau_i [s]\n1e8,1e-3\n2e8,1e-5\n",
    "\ufeffK_i,tau_i\n1e8,1e-3\n2e8,1e-5\n",  # a byte order mark, as spreadsheets write
    "k,tau\n1e8,1e-3\n2e8,1e-5\n",
    "K_I (N/m^3) ; Tau_i (s)\n1e8;1e-3\n2e8;1e-5\n",
    "K_i\ttau_i\n1e8\t1e-3\n2e8\t1e-5\n",
    '"i","tau_i [us]","K_i [MN m-3]"\n1,1000,100\n2,10,200\n',  # by name, converted
    "K_i [N/mm^3],tau_i [ms]\n0.1,1\n0.2,0.01\n",
])
def test_table_columns_are_found_by_name_and_their_units_converted(tmp_path, text):
    path = tmp_path / "arms.csv"
    path.write_text(text, encoding="utf-8")
    assert Rubber.from_table(path, K=3e8).prony == ARMS  # exactly: 10 us is 1e-5 s


@pytest.mark.parametrize("text, message", [
    ("stiffness,time\n1e8,1e-3\n",
     r"arms.csv' line 1: the header has no K_i column \(its columns: 'stiffness', 'time'\); "
     r"expected the columns K_i \(or k\) \[N m-3\] and tau_i \(or tau\) \[s\]"),
    ("K_i tau_i\n1e8 1e-3\n", "Separate the columns with a comma, a semicolon or a tab"),
    ("K_i,k,tau\n1e8,1e8,1e-3\n", "the header has more than one K_i column"),
    ("K_i,tau_i\n", "has a header and no arms"),
    ("K_i,tau_i [m]\n1e8,1e-3\n",
     r"line 1: column 'tau_i \[m\]': 'm' is not a unit of time \[s\]; give tau_i in s"),
    ("K_i [MPa],tau_i [s]\n1,1e-3\n",
     r"'MPa' is not a unit of layer stiffness \[N m-3\]: MPa is a unit of modulus, and "
     r"K_i = E_i / h"),
    ("E_i [MPa],tau_i [s]\n1,1e-3\n", r"no K_i column .* K_i = E_i / h for the tread depth"),
    ("g_i,tau_i\n0.5,1e-3\n", r"no K_i column .* read without a header line"),
    ("# two arms\nK_i,tau_i\n1e8,1e-3\n\n2e8,abc\n",
     "arms.csv' line 5: tau_i = 'abc' is not a number"),
    ("K_i;tau_i\n1,5e8;1e-3\n", r"line 2: K_i = '1,5e8' is not a number: write the decimal "
                                 r"point as '\.'"),
    ("K_i;tau_i\n1e8,1e-3\n", r"line 2: 1 field\(s\) where the header has 2: separate the "
                               "fields with ';'"),
    ("K_i,tau_i\n1e8,1e-3\n-1e8,1e-3\n",
     r"line 3: \(K_i, tau_i\) = \(-100000000.0, 0.001\): an arm needs"),
    ("*VISCOELASTIC, TIME=PRONY\n0.5, 0.0, 1e-3\n0.25, 0.0, 1e-5x\n",
     "arms.csv' line 3: tau_i = '1e-5x' is not a number"),
    ("0.5, 1e-3\n0.25\n", "line 2: expected 'g_i, tau_i'"),
    ("1e8,1e-3\n2e8,1e-5\n", "g_i sum to 300000000.0; .* a table of those needs a header"),
])
def test_table_errors_name_the_file_and_line(tmp_path, text, message):
    path = tmp_path / "arms.csv"
    path.write_text(text, encoding="utf-8")
    with raises(ParameterError, message):
        Rubber.from_table(path, K=3e8)


def test_a_table_that_is_not_utf8_is_refused(tmp_path):
    path = tmp_path / "arms.csv"
    path.write_bytes("K_i,tau_i\n1e8,1e-3\n".encode("utf-16"))
    with raises(ParameterError, "cannot read the Prony table .*arms.csv'.* give a UTF-8"):
        Rubber.from_table(path, K=3e8)


def test_generic_tread_is_documented_and_near_the_ws_rubber_at_room_temperature():
    g = GENERIC_TREAD
    assert "Williams, Landel, Ferry" in g.description and len(g.prony) == 9
    warm = g.at(293.15)
    # every arm faster than a WS step: they act as dashpots K_i tau_i
    dt = 5e-5 / 4.31
    assert max(t for _, t in warm.prony) < dt
    assert sum(k * t for k, t in warm.prony) == pytest.approx(1.28e4, rel=0.01)
    assert set(RUBBERS) == {"ws_kv", "generic_tread"}
    assert g.describe()["rubber_wlf"] == [8.86, 101.6, 273.15]


def test_arm_step_coefficients_and_stable_integrals():
    k, tau, alpha, gamma = prony_step([(2e9, 1e-5)], 1e-5)
    assert alpha[0] == pytest.approx(math.exp(-1.0)) and gamma[0] == pytest.approx(
        2e9 * (1 - math.exp(-1.0)))
    x = np.array([1e-12, 1e-6, 1e-3, 0.5, 30.0])
    np.testing.assert_allclose(_phi1(x), -np.expm1(-x) / x, rtol=1e-9)
    exact = [0.5 - 1e-12 / 6, 0.5 - 1e-6 / 6, 0.5 - 1e-3 / 6 + 1e-6 / 24 - 1e-9 / 120,
             (0.5 - 1 + math.exp(-0.5)) / 0.25, (30 - 1 + math.exp(-30)) / 900]
    np.testing.assert_allclose(_phi2(x), exact, rtol=1e-12)
