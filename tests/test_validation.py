"""Every validation branch of simulate(): one exception family, messages that name the fix."""

import warnings

import numpy as np
import pytest

import rrm_fast
from rrm_fast import ParameterError, ProfileError, RRMError, RRMWarning, simulate

from helpers import assert_search, raises, warns
from model_cases import DX


@pytest.fixture
def call(sine, ws):
    def run(z=None, dx=DX, **over):
        return simulate(sine if z is None else z, dx, **dict(ws, **over))
    return run


@pytest.mark.parametrize("name", ["radius", "width", "load", "speed", "K"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_parameters(call, name, bad):
    with raises(ParameterError, rf"{name} = .* must be > 0 and finite"):
        call(**{name: bad})


def test_non_positive_dx(call):
    with raises(ParameterError, r"dx = -5e-05 m is not allowed"):
        call(dx=-5e-5)


@pytest.mark.parametrize("name", ["C", "mu_loc"])
def test_negative_C_and_mu(call, name):
    with raises(ParameterError, rf"{name} = -0.1 is not allowed: {name} must be >= 0"):
        call(**{name: -0.1})
    with raises(ParameterError, rf"{name} = -0.1"):
        call(**{name: [0.0, -0.1] if name == "mu_loc" else -0.1})


def test_wrong_types(call):
    with raises(ParameterError, r"K = \[300000000.0\] is not a number"):
        call(K=[3e8])
    with raises(ParameterError, r"K = '3e8 m/s' has the dimension"):
        call(K="3e8 m/s")
    with raises(ParameterError, "mu_loc = \\[\\]"):
        call(mu_loc=[])
    with raises(ParameterError, "kinematics = 'roll' is not one of 'patch', 'rolling'"):
        call(kinematics="roll")
    with raises(ParameterError, "geometry = 'flat'"):
        call(geometry="flat")


def test_bad_profiles(call):
    z = np.ones(4000)
    z[17] = np.nan
    with raises(ProfileError, "non-finite heights \\(first at index 17"):
        call(z=z)
    with raises(ProfileError, "1-D array"):
        call(z=np.zeros((2, 10, 10)))
    with raises(ProfileError, "has 10 samples"):  # a 2-D z is an areal surface
        call(z=np.zeros((10, 10)))
    with raises(ProfileError, "2 samples"):
        call(z=[0.0, 0.0])
    with raises(ProfileError, "cannot be read"):
        call(z=["a", "b", "c"])


def test_profile_too_short_says_how_many_samples(call):
    # k_a = 135, n_warm = 286: needs 2*135 + 2 + 286 + 271 = 829 samples
    with raises(ProfileError, r"has 828 samples .* needs at least 829 \(0\.04145 m\)"):
        call(z=np.zeros(828))
    call(z=np.zeros(829))


def test_contact_too_short_and_warning(call):
    with raises(ParameterError, "at least 3 samples"):
        call(contact_length=0.5 * DX)
    with warns(RRMWarning, "k_a = 10"):
        call(contact_length=20 * DX)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        call(contact_length=40 * DX)


def test_contact_beyond_the_tire(call):
    with raises(ParameterError, "cannot reach beyond the tire"):
        call(z=np.zeros(5000), contact_length=0.06)
    with warnings.catch_warnings():  # said before the circle's heights beyond R are formed
        warnings.simplefilter("error")
        with raises(ParameterError, "cannot reach beyond the tire"):
            call(z=np.zeros(5000), contact_length=0.06, geometry="circle")
    with raises(ParameterError, "flattens the whole tire section"):
        call(load=1e6)


def test_grooves(call):
    with raises(ParameterError, "leaves no rubber"):
        call(groove_pitch=1e-3, groove_width=1e-3)
    with raises(ParameterError, "needs a groove_pitch"):
        call(groove_width=1e-3)
    with raises(ParameterError, "not narrower than the contact"):
        call(groove_pitch=40e-3, groove_width=20e-3)
    with raises(ParameterError, "groove_pitch = 1e-05 m is below half"):
        call(groove_pitch=1e-5)


def test_one_family():
    assert issubclass(ParameterError, RRMError) and issubclass(ProfileError, RRMError)
    assert issubclass(RRMError, ValueError)
    assert rrm_fast.RRMError is RRMError


def test_unit_strings_as_in_a_config(call, sine, ws):
    """simulate reads the same quantities with units a config does (pint)."""
    plain = simulate(sine, DX, **dict(ws, mu_loc=1e-3))
    texts = simulate(sine, DX, **dict(ws, mu_loc="1e-3", speed=f"{ws['speed'] * 3.6} km/h",
                                      radius="29 mm", K="3e8"))
    assert float(texts.crr[0]) == pytest.approx(float(plain.crr[0]), rel=1e-12)


def test_implausible_inputs_warn(ws, sine):
    """z in millimetres passed as metres: a warning on the heights and on the Crr."""
    from helpers import warns

    with warns(RRMWarning, "does not look like a road in metres"):
        simulate(sine * 1e3, DX, **dict(ws, mu_loc=1e-3, contact_length=0.02,
                                         radius=0.3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(sine, DX, **dict(ws, mu_loc=1e-3))


def test_crr_above_one_warns(ws, sine):
    """Plausible heights (3 mm, slope < 5) under a heavily damped tread: Crr = 1.7, which
    no tire has; simulate still returns it (status ok) and warns on the Crr alone."""
    with pytest.warns(RRMWarning) as record:
        ds = simulate(sine * 15, DX, **dict(ws, C=1e5, mu_loc=1e-3))
    crr = float(ds.crr[0])
    assert crr > rrm_fast.model.PLAUSIBLE_CRR and int(ds.status[0]) == 0
    messages = [str(w.message) for w in record if issubclass(w.category, RRMWarning)]
    assert len(messages) == 1, messages  # not the heights' warning
    assert_search(rf"^\|Crr\| = {crr:.3g} is above 1, beyond any measured tire: check the "
                  r"units of z, dx and the rubber", messages[0])


@pytest.mark.parametrize("bad", ["no", 1, None])
def test_audit_must_be_a_bool(call, bad):
    with raises(ParameterError, rf"audit = {bad!r}: give True or False"):
        call(mu_loc=1e-3, audit=bad)


def test_wlf_singularity_message_is_plain_and_hints_at_kelvin(call):
    with pytest.raises(ParameterError) as info:
        call(mu_loc=1e-3, temperature=20, wlf=(8.86, 101.6, 273.15))
    text = str(info.value)
    assert "T_ref - C2 = 171.55 K" in text, text
    assert "Temperatures are in K: did you mean '20 degC'?" in text


def test_self_heating_mu_list_is_written_as_plain_floats(call):
    with pytest.raises(ParameterError) as info:
        call(mu_loc=np.array([0.0, 1e-3]), temperature=293.15, wlf=(8.86, 101.6, 293.15),
             self_heating={"h_c": 0.5})
    assert "mu_loc = [0.0, 0.001]" in str(info.value)
    assert "np.float64" not in str(info.value)


def test_slow_arms_message_names_the_cap_and_the_profile(call, sine, ws):
    kw = {k: v for k, v in ws.items() if k not in ("K", "C")}
    with pytest.raises(ProfileError) as info:
        simulate(sine, DX, **dict(kw, mu_loc=1e-3, rubber="generic_tread", temperature=200.0))
    text = str(info.value)
    assert f"the 10000000 samples any profile may have (this one has {sine.size})" in text
    assert "m s-1" in text and "drop the arms with tau above" in text
    assert "slower than the test" not in text
