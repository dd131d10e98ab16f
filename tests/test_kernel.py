"""The compiled pieces alone, and the kernel against the numpy reference on random inputs."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from rrm_fast import RRMError
from rrm_fast.kernel import _friction_factors, _solve_load
from rrm_fast.reference import solve_load_sorted
from rrm_fast.model import compute


# --- the load-balance solve of one step (Eq. 3) ------------------------------------------

@settings(max_examples=200, deadline=None)
@given(
    a=st.lists(st.floats(-1e-3, 1e-3), min_size=1, max_size=60),
    target=st.floats(1e-9, 1e-2),
    start=st.floats(-2e-3, 5e-3),
)
def test_solve_load_is_the_exact_root(a, target, start):
    a = np.array(a)
    d = _solve_load(a, target, start)
    assert np.maximum(0.0, d - a).sum() == pytest.approx(target, rel=1e-12, abs=1e-18)
    assert d == pytest.approx(solve_load_sorted(a, target), rel=1e-12, abs=1e-18)


def test_solve_load_skips_void_slots():
    a = np.array([np.inf, 0.0, np.inf, 1.0])
    # only 0.0 is active at the root: d - 0 = 0.5
    assert _solve_load(a, 0.5, 10.0) == 0.5
    assert _solve_load(a, 0.5, -10.0) == 0.5  # no active element at the warm start
    assert _solve_load(a, 3.0, 0.2) == 2.0  # both active: 2 d - 1 = 3


# --- Eq. 2 factors ----------------------------------------------------------------------

def test_friction_factors_central_slope_and_locks():
    dx = 0.5
    z = np.array([0.0, 0.0, 1.0, 3.0, 3.0, 2.0])
    mu = np.array([0.0, 0.5])
    phi = np.empty((2, 6))
    locked = np.empty((2, 7), dtype=np.int64)
    _friction_factors(z, dx, mu, 0, phi, locked)
    s = np.array([0.0, 1.0, 3.0, 2.0, -1.0, 0.0])  # (z[j+1] - z[j-1]) / (2 dx), ends unused
    np.testing.assert_allclose(phi[0, 1:-1], s[1:-1])
    # mu = 0.5: 1 - mu s <= 0 at s = 3 and s = 2 (exactly 0): locked, phi 0
    with np.errstate(divide="ignore"):
        want = np.where(1 - 0.5 * s > 0, (s + 0.5) / (1 - 0.5 * s), 0.0)
    np.testing.assert_allclose(phi[1, 1:-1], want[1:-1])
    assert locked[1].tolist() == [0, 0, 0, 1, 2, 2, 2]
    assert locked[0].tolist() == [0] * 7


def test_friction_factors_of_a_block_start_anywhere():
    z = np.random.default_rng(3).normal(size=50)
    mu = np.array([0.0, 0.4])
    whole, whole_locked = np.empty((2, 50)), np.empty((2, 51), dtype=np.int64)
    _friction_factors(z, 0.5, mu, 0, whole, whole_locked)
    part, part_locked = np.empty((2, 20)), np.empty((2, 21), dtype=np.int64)
    _friction_factors(z, 0.5, mu, 37, part, part_locked)  # runs past the end: zeros
    np.testing.assert_array_equal(part[:, :12], whole[:, 37:49])
    assert not part[:, 12:].any()
    np.testing.assert_array_equal(part_locked[:, :13], whole_locked[:, 37:50] - whole_locked[:, 37:38])


@pytest.mark.parametrize("chunk", [1, 5, 333])
def test_factor_table_blocks_do_not_change_results(sine, ws, chunk):
    """The Eq. 2 table is built block by block; block edges must not show (locks too)."""
    from rrm_fast.kernel import CHUNK, run_kernel
    from rrm_fast.model import prepare

    z = sine.copy()
    z[2000:2004] += 0.6e-3
    s = prepare(z, 5e-5, **dict(ws, mu_loc=(0.0, 1e-3, 0.3, 0.5, 0.01), geometry="circle",
                                contact_length=12e-3, groove_pitch=3e-3, groove_width=0.5e-3))
    w = s.window
    args = (s.z, w.h, w.h_slope, s.void, s.mu, s.dx, s.rolling, s.beta, s.area, s.load, 0.0,
            s.n_steps)
    ref, got = run_kernel(*args, chunk=CHUNK), run_kernel(*args, chunk=chunk)
    assert ref["locked"].sum() > 0
    for key in ref:
        np.testing.assert_array_equal(got[key], ref[key], err_msg=key)


# --- the whole time loop against the numpy version --------------------------------------

def random_profile(rng, n, dx, roughness):
    """Smooth random road: filtered noise plus a few sharp features."""
    noise = rng.standard_normal(n + 40)
    kernel = np.hanning(int(rng.integers(3, 30)))
    z = np.convolve(noise, kernel / kernel.sum(), mode="same")[20:-20]
    z *= roughness / max(z.std(), 1e-30)
    spikes = rng.integers(0, n, size=3)
    z[spikes] += roughness * rng.uniform(-2, 2, size=3)
    return z


@pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    kinematics=st.sampled_from(["patch", "rolling"]),
    geometry=st.sampled_from(["deformed", "circle"]),
    grooves=st.booleans(),
    damping=st.sampled_from([0.0, 0.3, 1.0, 3.0]),
    given_length=st.booleans(),
)
def test_kernel_matches_numpy_version(seed, kinematics, geometry, grooves, damping, given_length):
    rng = np.random.default_rng(seed)
    dx = float(rng.uniform(1e-4, 4e-4))
    radius = float(rng.uniform(0.02, 0.3))
    K = float(10 ** rng.uniform(7.5, 9))
    speed = float(rng.uniform(1, 30))
    # C from the number of steps per relaxation time, so warm-up stays short
    C = damping * K * dx / speed * float(rng.uniform(1, 10))
    width = float(rng.uniform(0.02, 0.2))
    params = dict(radius=radius, width=width, speed=speed, K=K, C=C,
                  # 1-13 mu: every split of mu 1.. into the one-cell kernel's passes
                  mu_loc=list(rng.uniform(0, 0.05, size=int(rng.integers(0, 13)))) + [0.0],
                  kinematics=kinematics, geometry=geometry)
    half = int(rng.integers(4, 30))
    if given_length:
        params["contact_length"] = 2 * half * dx
        params["load"] = float(rng.uniform(10, 3000))
    else:
        # a load giving roughly `half` slots: W ~ (4/3) K l a^3 / (2 R) with a = half dx
        a = half * dx
        params["load"] = 2.0 / 3.0 * K * width * a**3 / radius * float(rng.uniform(0.5, 1.5))
    if grooves:
        params["groove_pitch"] = dx * int(rng.integers(4, 20))
        params["groove_width"] = dx * int(rng.integers(1, 3))
    roughness = float(10 ** rng.uniform(-5, -3.3))
    n = 6 * (2 * half + 1) + 60 + int(5 * C * speed / (K * dx)) + int(rng.integers(0, 200))
    z = random_profile(rng, n, dx, roughness)
    try:
        fast = compute(z, dx, timeseries=True, **params)
    except RRMError:  # a random draw may be invalid (too short, too coarse): draw again
        assume(False)
    slow = compute(z, dx, timeseries=True, engine="numpy", **params)
    for key in ("crr", "delta", "load", "moment", "contact"):
        np.testing.assert_allclose(fast.steps[key], slow.steps[key], rtol=1e-9,
                                   atol=1e-9 * np.nanmax(np.abs(slow.steps[key])) + 1e-300,
                                   err_msg=key)
    np.testing.assert_array_equal(fast.steps["locked"], slow.steps["locked"])
    np.testing.assert_allclose(fast.crr, slow.crr, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fast.crr_std, slow.crr_std, rtol=1e-9, atol=1e-12)
    assert fast.contact_fraction == pytest.approx(slow.contact_fraction, rel=1e-12)
    assert math.isclose(fast.delta_mean, slow.delta_mean, rel_tol=1e-9)
