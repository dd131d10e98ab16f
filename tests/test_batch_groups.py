"""batch_groups: which prepared cells may share a batch, and in what order."""

import numpy as np
import pytest

from rrm_fast import ParameterError
from rrm_fast.kernel import BATCH
from rrm_fast.model import MIN_BATCH, batch_groups, batch_steps, prepare, run, run_batch

from helpers import raises
from model_cases import DX


@pytest.fixture(scope="module")
def road(sine):
    return sine[:2400]


def cell(z, ws, **over):
    return prepare(z, DX, **dict(ws, mu_loc=(0.0, 1e-3), **over))


def test_cells_differing_in_speed_c_k_and_load_share_a_batch(road, ws):
    setups = [cell(road, ws, C=C, speed=V) for C in (0.0, 1e4) for V in (1.0, 4.31, 10.0)]
    # K and load change step 1's window unless the contact length is given
    setups += [cell(road, ws, K=K, load=W, contact_length=12e-3)
               for K, W in [(1e8, 50.0), (1e9, 300.0)]]
    groups = batch_groups(setups)
    assert groups == [[0, 1, 2, 3, 4, 5], [6, 7]]


@pytest.mark.parametrize("over", [
    {"kinematics": "rolling"},
    {"geometry": "circle"},
    {"mu_loc": (0.0, 2e-3)},
    {"mu_loc": 0.0},
    {"groove_pitch": 4e-3, "groove_width": 1e-3},
    {"K": 1e9},  # a different step-1 window
    {"contact_length": 12e-3},
])
def test_incompatible_cells_are_split(road, ws, over):
    kw = dict(ws, mu_loc=(0.0, 1e-3))
    a = prepare(road, DX, **kw)
    b = prepare(road, DX, **dict(kw, **over))
    assert batch_groups([a, b, a]) == [[0, 2], [1]]
    with raises(ParameterError, "cannot share a batch"):
        batch_steps([a, b])


def test_another_profile_is_another_batch_but_an_equal_copy_is_not(road, ws):
    a = cell(road, ws)
    copy = cell(road.copy(), ws)
    other = cell(road + 1e-6 * np.arange(road.size) % 3, ws)
    shorter = cell(road[:-1], ws)
    assert copy.z is not a.z
    assert batch_groups([a, other, copy, shorter]) == [[0, 2], [1], [3]]


def test_large_sets_are_cut_in_order(road, ws):
    speeds = np.linspace(1.0, 20.0, 2 * BATCH + 3)
    setups = []
    for V in speeds:  # two interleaved compatible sets
        setups.append(cell(road, ws, speed=float(V)))
        setups.append(cell(road, ws, speed=float(V), kinematics="rolling"))
    groups = batch_groups(setups)
    patch = list(range(0, len(setups), 2))
    rolling = list(range(1, len(setups), 2))
    assert groups == [patch[:BATCH], rolling[:BATCH], patch[BATCH:2 * BATCH],
                      rolling[BATCH:2 * BATCH], patch[2 * BATCH:], rolling[2 * BATCH:]]
    assert sorted(i for g in groups for i in g) == list(range(len(setups)))
    assert batch_groups(setups[:6:2], width=2) == [[0, 1], [2]]


def test_width_is_checked(road, ws):
    with raises(ParameterError, "a batch holds 1 to"):
        batch_groups([cell(road, ws)], width=BATCH + 1)
    with raises(ParameterError, "a batch holds 1 to"):
        batch_steps([cell(road, ws)] * (BATCH + 1))


def test_run_batch_keeps_the_order_of_mixed_setups(road, ws):
    """Mixed compatible sets, some too small to batch: results in the input order."""
    setups = []
    for k, V in enumerate(np.linspace(1.0, 20.0, 11)):
        over = {"kinematics": "rolling"} if k % 4 == 3 else {}
        setups.append(cell(road, ws, speed=float(V), **over))
    setups.append(cell(road, ws, geometry="circle"))
    sizes = sorted(len(g) for g in batch_groups(setups))
    assert sizes[0] < MIN_BATCH <= sizes[-1]
    for got, s in zip(run_batch(setups), setups):
        want = run(s)
        assert np.array_equal(got.crr, want.crr) and got.delta_mean == want.delta_mean
        assert got.n_warm == s.n_warm
