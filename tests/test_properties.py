"""Every property MODEL.md lists, plus index and sign checks of Eq. 2-4."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import rrm_fast
from rrm_fast.model import compute

from model_cases import DX, sine_profile

pytestmark = pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")

VARIANTS = [
    dict(kinematics=k, geometry=g) for k in ("patch", "rolling") for g in ("deformed", "circle")
]


def rough(seed, n=3000, dx=DX, rms=1e-4):
    rng = np.random.default_rng(seed)
    z = np.convolve(rng.standard_normal(n + 60), np.hanning(25), mode="same")[30:-30]
    return z * rms / z.std()


def results_equal(a, b, rtol):
    np.testing.assert_allclose(a.crr, b.crr, rtol=rtol, atol=1e-15)
    np.testing.assert_allclose(a.crr_std, b.crr_std, rtol=rtol, atol=1e-15)
    assert a.contact_fraction == pytest.approx(b.contact_fraction, rel=rtol)
    assert a.crr_moment == pytest.approx(b.crr_moment, rel=rtol, abs=1e-15)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("grooves", [{}, {"groove_pitch": 2e-3, "groove_width": 0.5e-3}])
def test_flat_road_gives_mu_exactly(ws, variant, grooves):
    mu = [0.0, 1e-3, 0.02, 0.7]
    r = compute(np.zeros(2000), DX, **dict(ws, mu_loc=mu, **variant, **grooves))
    np.testing.assert_allclose(r.crr, mu, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(r.crr_std, 0.0, atol=1e-13)


@pytest.mark.parametrize("variant", VARIANTS)
def test_offset_invariance_and_load_balance_every_step(ws, variant):
    z = rough(1)
    kw = dict(ws, mu_loc=[0.0, 0.01], **variant)
    a = compute(z, DX, timeseries=True, **kw)
    b = compute(z + 0.37, DX, timeseries=True, **kw)
    results_equal(a, b, rtol=1e-9)
    np.testing.assert_allclose(a.steps["load"], ws["load"], rtol=1e-9)
    np.testing.assert_allclose(b.delta_mean - a.delta_mean, -0.37, rtol=1e-9)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("s", [0.25, 7.0])
def test_scalings_leave_crr_unchanged(ws, variant, s):
    z = rough(2)
    kw = dict(ws, mu_loc=[0.0, 0.01], **variant)
    ref = compute(z, DX, **kw)
    # (K, C, W) -> (sK, sC, sW)
    results_equal(ref, compute(z, DX, **dict(kw, K=s * kw["K"], C=s * kw["C"], load=s * kw["load"])), 1e-9)
    # (l, W) -> (sl, sW)
    results_equal(ref, compute(z, DX, **dict(kw, width=s * kw["width"], load=s * kw["load"])), 1e-9)
    # (C, V) -> (sC, V / s)
    results_equal(ref, compute(z, DX, **dict(kw, C=s * kw["C"], speed=kw["speed"] / s)), 1e-9)


@pytest.mark.parametrize("geometry", ["deformed", "circle"])
def test_without_damping_patch_and_rolling_are_identical(ws, geometry):
    z = rough(3)
    kw = dict(ws, C=0.0, mu_loc=[0.0, 0.01], geometry=geometry)
    a = compute(z, DX, timeseries=True, kinematics="patch", **kw)
    b = compute(z, DX, timeseries=True, kinematics="rolling", **kw)
    np.testing.assert_array_equal(a.steps["crr"], b.steps["crr"])
    np.testing.assert_array_equal(a.crr, b.crr)


def test_damping_makes_patch_and_rolling_differ(ws, sine):
    a = compute(sine, DX, **dict(ws, kinematics="patch"))
    b = compute(sine, DX, **dict(ws, kinematics="rolling"))
    assert abs(a.crr[0] - b.crr[0]) > 1e-3


def test_elastic_mean_crr_vanishes_on_long_profiles(ws):
    """C = 0, mu = 0: no dissipation, so the mean tends to 0 like a random mean does.

    Crr_n is correlated over about one window N_w; with n_avg / N_w independent blocks the
    mean should lie within a few crr_std / sqrt(n_avg / N_w) of zero, a bound that shrinks
    with the profile length.
    """
    kw = dict(ws, C=0.0, mu_loc=0.0)
    bounds = []
    for n in (4000, 16000, 64000):
        r = compute(rough(4, n=n), DX, **kw)
        n_w = 2 * r.half_slots + 1
        bound = 4.0 * r.crr_std[0] / math.sqrt(r.n_avg / n_w)
        assert abs(r.crr[0]) < bound, (n, r.crr[0], bound)
        bounds.append(bound)
    assert bounds[-1] < 0.6 * bounds[0]
    # with damping the same road dissipates: the mean is far outside that bound
    r = compute(rough(4, n=64000), DX, **dict(kw, C=1e4))
    assert r.crr[0] > 5 * bounds[-1]


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 1000), variant=st.sampled_from(VARIANTS))
def test_crr_grows_with_mu(ws, seed, variant):
    mu = np.array([0.0, 1e-4, 1e-3, 1e-2, 0.05, 0.1])
    r = compute(rough(seed, n=1500), DX, **dict(ws, mu_loc=mu, **variant))
    assert np.all(np.diff(r.crr) > 0)


def test_uphill_ramp_gives_eq2_exactly(ws):
    """Constant slope b (road rising in the direction of travel): T = F (b + mu)/(1 - mu b)."""
    b = 0.02
    z = b * DX * np.arange(2000)
    mu = np.array([0.0, 0.01, 0.3])
    r = compute(z, DX, **dict(ws, mu_loc=mu))
    np.testing.assert_allclose(r.crr, (b + mu) / (1 - mu * b), rtol=1e-9)
    r = compute(-z, DX, **dict(ws, mu_loc=mu))
    np.testing.assert_allclose(r.crr, (-b + mu) / (1 + mu * b), rtol=1e-9)


def test_window_covers_the_samples_the_model_says(ws):
    """A bump at sample j0 is under the window exactly at steps j0 - 2 k_a - 1 .. j0 - 1."""
    j0 = 1500
    z = np.zeros(3000)
    z[j0] = 1e-5
    r = compute(z, DX, timeseries=True, **dict(ws, C=0.0))
    k_a = r.half_slots
    felt = np.flatnonzero(np.abs(r.steps["delta"] - r.steps["delta"][0]) > 1e-12)
    assert felt[0] == j0 - 2 * k_a - 1 and felt[-1] == j0 - 1
    # the tire-centre coordinate is c_n dx, c_n = k_a + 1 + n
    ds = rrm_fast.simulate(z, DX, timeseries=True, **dict(ws, C=0.0))
    assert float(ds.x[0]) == pytest.approx((k_a + 1) * DX)
    assert ds.sizes["step"] == z.size - 2 * k_a - 2


def test_averaging_drops_exactly_n_warm_steps(ws, sine):
    r = compute(sine, DX, timeseries=True, **dict(ws, mu_loc=[0.0, 1e-3]))
    # one window plus five relaxation times: ceil(5 C V / (K dx))
    assert r.n_warm == 2 * r.half_slots + 1 + math.ceil(5 * ws["C"] * ws["speed"] / (ws["K"] * DX))
    tail = r.steps["crr"][:, r.n_warm:]
    # the loop's running sums against numpy's pairwise ones: rounding apart, the same
    np.testing.assert_allclose(r.crr, tail.mean(axis=1), rtol=1e-14)
    np.testing.assert_allclose(r.crr_std, tail.std(axis=1), rtol=1e-12)
    assert r.delta_mean == pytest.approx(r.steps["delta"][r.n_warm:].mean(), rel=1e-14)
    assert r.n_avg == tail.shape[1]
    # one step more or less in the range would move the means by far more than that
    for n0 in (r.n_warm - 1, r.n_warm + 1):
        assert abs(r.crr[1] - r.steps["crr"][1, n0:].mean()) > 1e-12 * abs(r.crr[1])


def test_exact_integer_warmup_does_not_round_up(ws):
    # 5 C V / (K dx) = 10 exactly (up to rounding of the product)
    C = 10 * ws["K"] * DX / (5 * ws["speed"])
    r = compute(sine_profile(3000), DX, **dict(ws, C=C))
    assert r.n_warm == 2 * r.half_slots + 1 + 10


def test_grooves_follow_road_samples(ws):
    """Road sample j meets rubber iff (j mod P) >= G; contact fraction counts rubber only."""
    from rrm_fast.model import prepare

    s = prepare(np.zeros(2000), DX, **dict(ws, groove_pitch=4e-3, groove_width=1e-3))
    j = np.arange(2000)
    np.testing.assert_array_equal(s.void == 0.0, (j % 80) >= 20)
    r = compute(np.zeros(2000), DX, **dict(ws, groove_pitch=4e-3, groove_width=1e-3))
    assert r.contact_fraction == 1.0


def kelvin_voigt_cylinder(R, W_per_width, k, c, V):
    """MODEL.md's analytic rigid cylinder on a Kelvin-Voigt Winkler foundation: Crr."""
    tau = c / k

    def parts(a):
        zeta = V * tau / a
        beta = math.sqrt(1 + zeta**2) - zeta
        D = (1 + beta) - (1 + beta**3) / 3 + zeta * (1 - beta**2)
        N = (1 - beta**2) / 2 - (1 - beta**4) / 4 + (2 * zeta / 3) * (1 + beta**3)
        return D, N

    a = brentq(lambda a: k * a**3 / (2 * R) * parts(a)[0] - W_per_width, 1e-6, R)
    D, N = parts(a)
    return (a / R) * N / D


@pytest.mark.parametrize("zeta0", [0.1, 0.3, 1.0, 3.0])
def test_rolling_circle_matches_kelvin_voigt_cylinder(zeta0):
    R, width, W, K, V = 0.3, 0.06, 130.67, 3e8, 4.31
    a0 = (3 * R * (W / width) / (2 * K)) ** (1 / 3)
    dx = a0 / 120
    C = K * zeta0 * a0 / V
    kw = dict(radius=R, width=width, load=W, speed=V, K=K, C=C, mu_loc=0.0,
              kinematics="rolling", geometry="circle")
    k_a = compute(np.zeros(4000), dx, **dict(kw, C=0.0)).half_slots
    n = 4 * (2 * k_a + 1) + math.ceil(5 * C * V / (K * dx)) + 10
    r = compute(np.zeros(n), dx, **kw)
    assert r.half_slots >= 100
    want = kelvin_voigt_cylinder(R, W / width, K, C, V)
    assert r.crr_moment == pytest.approx(want, rel=0.015)
    assert r.crr[0] == pytest.approx(0.0, abs=1e-15)  # flat road: Crr = mu = 0
