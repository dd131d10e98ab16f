"""Every validation branch of simulate(): one exception family, messages that name the fix."""

import warnings

import numpy as np
import pytest

import rrm_fast
from rrm_fast import ParameterError, ProfileError, RRMError, RRMWarning, simulate

from model_cases import DX


@pytest.fixture
def call(sine, ws):
    def run(z=None, dx=DX, **over):
        return simulate(sine if z is None else z, dx, **dict(ws, **over))
    return run


@pytest.mark.parametrize("name", ["radius", "width", "load", "speed", "K"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_parameters(call, name, bad):
    with pytest.raises(ParameterError, match=rf"{name} = .* must be finite and > 0"):
        call(**{name: bad})


def test_non_positive_dx(call):
    with pytest.raises(ParameterError, match=r"dx = -5e-05 m is not allowed"):
        call(dx=-5e-5)


@pytest.mark.parametrize("name", ["C", "mu_loc"])
def test_negative_C_and_mu(call, name):
    with pytest.raises(ParameterError, match=rf"{name} = -0.1 .* must be finite and >= 0"):
        call(**{name: -0.1})
    with pytest.raises(ParameterError, match=rf"{name} = -0.1"):
        call(**{name: [0.0, -0.1] if name == "mu_loc" else -0.1})


def test_wrong_types(call):
    with pytest.raises(ParameterError, match=r"K = '3e8' is not a number"):
        call(K="3e8")
    with pytest.raises(ParameterError, match="mu_loc = \\[\\]"):
        call(mu_loc=[])
    with pytest.raises(ParameterError, match="kinematics = 'roll' is not one of 'patch', 'rolling'"):
        call(kinematics="roll")
    with pytest.raises(ParameterError, match="geometry = 'flat'"):
        call(geometry="flat")


def test_bad_profiles(call):
    z = np.ones(4000)
    z[17] = np.nan
    with pytest.raises(ProfileError, match="non-finite heights \\(first at index 17"):
        call(z=z)
    with pytest.raises(ProfileError, match="1-D array"):
        call(z=np.zeros((10, 10)))
    with pytest.raises(ProfileError, match="2 samples"):
        call(z=[0.0, 0.0])
    with pytest.raises(ProfileError, match="cannot be read"):
        call(z=["a", "b", "c"])


def test_profile_too_short_says_how_many_samples(call):
    # k_a = 135, n_warm = 286: needs 2*135 + 2 + 286 + 271 = 829 samples
    with pytest.raises(ProfileError, match=r"has 828 samples .* needs at least 829 \(0\.04145 m\)"):
        call(z=np.zeros(828))
    call(z=np.zeros(829))


def test_contact_too_short_and_warning(call):
    with pytest.raises(ParameterError, match="at least 3 samples"):
        call(contact_length=0.5 * DX)
    with pytest.warns(RRMWarning, match="k_a = 10"):
        call(contact_length=20 * DX)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        call(contact_length=40 * DX)


def test_contact_beyond_the_tire(call):
    with pytest.raises(ParameterError, match="cannot reach beyond the tire"):
        call(z=np.zeros(5000), contact_length=0.06)
    with pytest.raises(ParameterError, match="flattens the whole tire section"):
        call(load=1e6)


def test_grooves(call):
    with pytest.raises(ParameterError, match="leaves no rubber"):
        call(groove_pitch=1e-3, groove_width=1e-3)
    with pytest.raises(ParameterError, match="needs a groove_pitch"):
        call(groove_width=1e-3)
    with pytest.raises(ParameterError, match="not narrower than the contact"):
        call(groove_pitch=40e-3, groove_width=20e-3)
    with pytest.raises(ParameterError, match="groove_pitch = 1e-05 m is below half"):
        call(groove_pitch=1e-5)


def test_one_family():
    assert issubclass(ParameterError, RRMError) and issubclass(ProfileError, RRMError)
    assert issubclass(RRMError, ValueError)
    assert rrm_fast.RRMError is RRMError
