"""The batched kernel: every lane gives the one-cell kernel's bits, and the model's numbers.

A batch holds up to ``BATCH`` cells of one profile, window, tread, kinematics and mu list;
their K, C, speed and load may differ. ``run_batch`` must return exactly what ``run``
returns cell by cell (np.array_equal, NaN where NaN), and both must agree with the numpy
version to 1e-9 as tests/test_kernel.py requires of the one-cell kernel.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from rrm_fast import RRMError
from rrm_fast.kernel import (AUDIT_KEYS, BATCH, CELL_SUMS, CHUNK, MU_STRIDE,
                             run_batch_kernel, run_kernel, series_averages)
from rrm_fast.model import (MIN_BATCH, averaging_range, batch_groups, batch_steps, compute,
                            prepare, reduce_steps, run, run_batch)

from test_kernel import random_profile
from test_worked_example import CASES

OUTPUTS = ("crr", "delta", "load", "moment", "contact", "locked", "damped", "released",
           "stored", "slope")


def assert_same_steps(got, want, label=""):
    assert set(got) >= set(OUTPUTS)
    for key in OUTPUTS + (("averages",) if "averages" in want else ()):  # the sums the loop formed
        assert got[key].dtype == want[key].dtype, (label, key)
        assert got[key].shape == want[key].shape, (label, key)
        assert np.array_equal(got[key], want[key], equal_nan=True), (
            f"{label} {key}: max |diff| "
            f"{np.nanmax(np.abs(got[key].astype(float) - want[key].astype(float)))}")


def assert_same_result(got, want, label=""):
    for f in dataclasses.fields(want):
        if f.name == "steps":
            continue
        a, b = getattr(got, f.name), getattr(want, f.name)
        assert np.array_equal(a, b, equal_nan=True), (label, f.name, a, b)
    if want.steps is not None:
        for key in want.steps:
            assert np.array_equal(got.steps[key], want.steps[key], equal_nan=True), (label, key)


def run_kernel_of(setup, audit=True, series=True):
    w = setup.window
    start = w.delta0 if math.isfinite(w.delta0) else 0.0
    return run_kernel(setup.z, w.h, w.h_slope, setup.void, setup.mu, setup.dx, setup.rolling,
                      setup.beta, setup.area, setup.load, start, setup.n_steps, audit=audit,
                      averaging=averaging_range(setup.n_warm, setup.n_steps), series=series)


def one_cell(setup):
    return run_kernel_of(setup)


def batched(setups, chunk=CHUNK, series=True):
    s0 = setups[0]
    w = s0.window
    start = [s.window.delta0 if math.isfinite(s.window.delta0) else 0.0 for s in setups]
    return run_batch_kernel(s0.z, w.h, w.h_slope, s0.void, s0.mu, s0.dx, s0.rolling,
                            [s.beta for s in setups], [s.area for s in setups],
                            [s.load for s in setups], start, s0.n_steps, chunk=chunk,
                            averaging=[averaging_range(s.n_warm, s.n_steps) for s in setups],
                            series=series)


def audit_free(averages, n_mu):
    """An averaging row with the energy audit's sums zeroed (what audit=False leaves)."""
    out = averages.copy()
    out[n_mu * MU_STRIDE:(n_mu + 1) * MU_STRIDE] = 0.0  # S_n / W
    for name in ("damped", "released"):
        out[(n_mu + 1) * MU_STRIDE + CELL_SUMS.index(name)] = 0.0
    return out


# --- random batches ----------------------------------------------------------------------

def random_batch(seed, kinematics, geometry, grooves, given_length, n_cells, n_mu):
    """Setups of one profile and window with mixed K, C, speed, load (or None if invalid)."""
    rng = np.random.default_rng(seed)
    dx = float(rng.uniform(1e-4, 4e-4))
    radius = float(rng.uniform(0.02, 0.3))
    width = float(rng.uniform(0.02, 0.2))
    half = int(rng.integers(4, 30))
    K0 = float(10 ** rng.uniform(7.5, 9))
    base = dict(radius=radius, width=width, kinematics=kinematics, geometry=geometry,
                mu_loc=list(rng.uniform(0, 0.05, size=n_mu - 1)) + [0.0])
    if grooves:
        base["groove_pitch"] = dx * int(rng.integers(4, 20))
        base["groove_width"] = dx * int(rng.integers(1, 3))
    if given_length:
        base["contact_length"] = 2 * half * dx
    else:  # one step-1 window: K and load shared, K_static too
        a = half * dx
        base["K"] = K0
        base["load"] = 2.0 / 3.0 * K0 * width * a**3 / radius * float(rng.uniform(0.5, 1.5))
    cells = []
    for _ in range(n_cells):
        speed = float(rng.uniform(1, 30))
        K = float(10 ** rng.uniform(7.5, 9)) if given_length else K0
        damping = float(rng.choice([0.0, 0.3, 1.0, 3.0]))
        C = damping * K * dx / speed * float(rng.uniform(1, 10))
        cell = dict(base, speed=speed, C=C)
        if given_length:
            cell.update(K=K, load=float(rng.uniform(10, 3000)))
        cells.append(cell)
    warm = max(5 * c["C"] * c["speed"] / (c["K"] * dx) for c in cells)
    n = 6 * (2 * half + 1) + 60 + int(warm) + int(rng.integers(0, 200))
    z = random_profile(rng, n, dx, float(10 ** rng.uniform(-5, -3.3)))
    z += float(rng.uniform(-1e-3, 1e-3))  # an offset: the first solves start far off
    try:
        return [prepare(z, dx, **c) for c in cells]
    except RRMError:
        return None


@pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    kinematics=st.sampled_from(["patch", "rolling"]),
    geometry=st.sampled_from(["deformed", "circle"]),
    grooves=st.booleans(),
    given_length=st.booleans(),
    n_cells=st.integers(1, BATCH),
    n_mu=st.sampled_from([1, 2, 5, 10]),
)
def test_batched_kernel_gives_the_one_cell_bits(seed, kinematics, geometry, grooves,
                                                given_length, n_cells, n_mu):
    setups = random_batch(seed, kinematics, geometry, grooves, given_length, n_cells, n_mu)
    assume(setups is not None)
    assert len(batch_groups(setups)) == 1
    sums_only = batched(setups, series=False)
    for c, (got, setup) in enumerate(zip(batched(setups), setups)):
        assert_same_steps(got, one_cell(setup), f"cell {c}")
        # the sums formed in the loop are the sums of its stored series, in the same order,
        # and they do not depend on whether the series are stored
        averaging = averaging_range(setup.n_warm, setup.n_steps)
        assert np.array_equal(series_averages(got, averaging), got["averages"],
                              equal_nan=True), c
        assert set(sums_only[c]) == {"averages"}
        assert np.array_equal(sums_only[c]["averages"], got["averages"], equal_nan=True), c
        assert np.array_equal(run_kernel_of(setup, series=False)["averages"], got["averages"],
                              equal_nan=True), c


@pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")
@pytest.mark.parametrize("n_mu", range(1, 17))
def test_every_split_of_the_mu_list_gives_the_one_cell_bits(n_mu):
    # the Eq. 2 sums of mu 1.. run in passes of five and four mu and single dots for the
    # rest (AVX2) or four mu a pass (AVX-512): 1..16 mu meet every split
    setups = random_batch(11, "rolling", "deformed", False, True, BATCH, n_mu)
    for c, (got, setup) in enumerate(zip(batched(setups, chunk=37), setups)):
        assert_same_steps(got, one_cell(setup), f"{n_mu} mu, cell {c}")


@pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    kinematics=st.sampled_from(["patch", "rolling"]),
    geometry=st.sampled_from(["deformed", "circle"]),
    grooves=st.booleans(),
    given_length=st.booleans(),
)
def test_run_batch_returns_what_run_returns(seed, kinematics, geometry, grooves, given_length):
    setups = random_batch(seed, kinematics, geometry, grooves, given_length, BATCH, 3)
    assume(setups is not None)
    assert len({s.n_warm for s in setups}) >= 1
    for keep in (False, True):
        got = run_batch(setups, keep_steps=keep)
        for c, (r, setup) in enumerate(zip(got, setups)):
            assert_same_result(r, run(setup, keep_steps=keep), f"cell {c}")


@pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    kinematics=st.sampled_from(["patch", "rolling"]),
    geometry=st.sampled_from(["deformed", "circle"]),
    grooves=st.booleans(),
    given_length=st.booleans(),
)
def test_batched_kernel_matches_numpy_version(seed, kinematics, geometry, grooves,
                                              given_length):
    setups = random_batch(seed, kinematics, geometry, grooves, given_length, MIN_BATCH, 3)
    assume(setups is not None)
    for c, (got, setup) in enumerate(zip(batched(setups), setups)):
        slow = run(setup, keep_steps=True, engine="numpy").steps
        for key in ("crr", "delta", "load", "moment", "contact", "damped", "released",
                    "stored", "slope"):
            np.testing.assert_allclose(got[key], slow[key], rtol=1e-9,
                                       atol=1e-9 * np.nanmax(np.abs(slow[key])) + 1e-300,
                                       err_msg=f"cell {c} {key}")
        np.testing.assert_array_equal(got["locked"], slow["locked"])


# --- chosen cases ------------------------------------------------------------------------

@pytest.mark.parametrize("chunk", [1, 5, 333])
def test_factor_table_blocks_and_locks_in_a_batch(sine, ws, chunk):
    """Wedge locks, grooves, circle, L_c: block edges of the Eq. 2 table must not show."""
    z = sine.copy()
    z[2000:2004] += 0.6e-3
    kw = dict(ws, mu_loc=(0.0, 1e-3, 0.3, 0.5, 0.01), geometry="circle",
              contact_length=12e-3, groove_pitch=3e-3, groove_width=0.5e-3)
    setups = [prepare(z, 5e-5, **dict(kw, C=C, speed=V, K=K))
              for C, V, K in [(1e4, 4.31, 3e8), (0.0, 4.31, 3e8), (3e3, 10.0, 1e9),
                              (2e4, 1.0, 5e7), (1e4, 30.0, 3e8), (5e3, 4.31, 2e8)]]
    got = batched(setups, chunk=chunk)
    assert sum(g["locked"].sum() for g in got) > 0
    for c, setup in enumerate(setups):
        assert_same_steps(got[c], one_cell(setup), f"cell {c}")


def test_a_batch_of_one_and_of_every_width(sine, ws):
    setups = [prepare(sine, 5e-5, **dict(ws, mu_loc=(0.0, 1e-3), C=C, speed=V))
              for C, V in [(1e4, 4.31), (0.0, 4.31), (3e3, 2.0), (2e4, 10.0), (1e4, 1.0),
                           (5e3, 4.31), (1e3, 30.0), (8e3, 6.0)]]
    want = [one_cell(s) for s in setups]
    for n in (1, 2, BATCH - 1, BATCH):
        for c, got in enumerate(batched(setups[:n])):
            assert_same_steps(got, want[c], f"{n} cells, cell {c}")


def test_worked_example_through_the_batched_kernel(sine, ws):
    """MODEL.md's table, each case as lane 0 of a full batch of other speeds and C."""
    for case, (over, crr0, crr1, std0, frac, delta, moment) in CASES.items():
        kw = dict(ws, mu_loc=(0.0, 1e-3), **over)
        others = [dict(kw, speed=V, C=kw["C"] * f)
                  for V, f in [(2.0, 1.0), (10.0, 0.5), (1.0, 2.0), (30.0, 0.1), (6.0, 1.0),
                               (4.31, 3.0), (3.0, 0.0)]]
        setups = [prepare(sine, 5e-5, **c) for c in [kw] + others]
        results = run_batch(setups)
        r = results[0]
        assert (r.half_slots, r.n_warm, r.n_avg) == (
            (135, 271, 3457) if over.get("C") == 0.0 else (135, 286, 3442))
        for got, want in [(r.crr[0], crr0), (r.crr[1], crr1), (r.crr_std[0], std0),
                          (r.contact_fraction, frac), (r.delta_mean, delta),
                          (r.crr_moment, moment)]:
            assert got == pytest.approx(want, rel=1e-9, abs=1e-14), (case, got, want)
        for c, setup in enumerate(setups):
            assert_same_result(results[c], run(setup), f"{case}, cell {c}")


def test_worked_example_bump_case_through_the_batched_kernel(sine, ws):
    z = sine.copy()
    z[2000:2004] += 0.6e-3
    kw = dict(ws, mu_loc=(0.0, 1e-3, 0.3), geometry="circle", contact_length=12e-3,
              groove_pitch=3e-3, groove_width=0.5e-3)
    setups = [prepare(z, 5e-5, **dict(kw, speed=V)) for V in (4.31, 1.0, 2.0, 8.0, 16.0)]
    r = run_batch(setups)[0]
    assert (r.half_slots, r.n_warm, r.n_avg) == (120, 256, 3502)
    np.testing.assert_allclose(r.crr[:2], [1.3128472879e-02, 1.4250269318e-02], rtol=1e-9)
    assert r.crr_std[0] == pytest.approx(2.7998051072e-02, rel=1e-9)
    assert r.locked_steps.tolist() == [0, 0, 482]
    assert np.isnan(r.crr[2]) and r.status.tolist() == [0, 0, 1]
    assert_same_result(r, run(setups[0]))


def test_reduce_steps_is_run(sine, ws):
    setups = [prepare(sine, 5e-5, **dict(ws, mu_loc=1e-3, speed=V)) for V in range(1, 7)]
    steps = batch_steps(setups)
    for s, st_ in zip(setups, steps):
        assert_same_result(reduce_steps(s, st_, keep_steps=True), run(s, keep_steps=True))


def test_batch_results_match_compute(sine, ws):
    """The public path: compute() per cell equals run_batch() over the cells."""
    speeds = [1.0, 2.0, 4.31, 8.0, 16.0, 30.0]
    got = run_batch([prepare(sine, 5e-5, **dict(ws, mu_loc=1e-3, speed=V)) for V in speeds])
    for r, V in zip(got, speeds):
        assert_same_result(r, compute(sine, 5e-5, **dict(ws, mu_loc=1e-3, speed=V)))


@pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    kinematics=st.sampled_from(["patch", "rolling"]),
    geometry=st.sampled_from(["deformed", "circle"]),
    grooves=st.booleans(),
    given_length=st.booleans(),
    n_mu=st.sampled_from([1, 3, 10]),
)
def test_without_the_audit_every_other_output_keeps_its_bits(seed, kinematics, geometry,
                                                             grooves, given_length, n_mu):
    setups = random_batch(seed, kinematics, geometry, grooves, given_length, BATCH, n_mu)
    assume(setups is not None)
    plain = batch_steps(setups, audit=False)
    assert len(plain) == len(setups)
    for c, (got, setup) in enumerate(zip(plain, setups)):
        audited = one_cell(setup)
        alone = run_kernel_of(setup, audit=False)
        assert set(got) - {"audited"} == set(alone) == set(audited) - set(AUDIT_KEYS), c
        assert not got["audited"]
        audited["averages"] = audit_free(audited["averages"], setup.mu.size)
        for key in alone:
            assert np.array_equal(got[key], audited[key], equal_nan=True), (c, key)
            assert np.array_equal(alone[key], audited[key], equal_nan=True), (c, key)
    r = run_batch(setups, audit=False)[0]
    assert r.crr_dissipation is None
    assert np.array_equal(r.crr, run(setups[0]).crr, equal_nan=True)
