"""Hostile and absurd inputs are answered within seconds, with a message, in bounded memory.

Each case runs the command line in a subprocess whose address space is capped (so a
regression fails fast instead of eating the machine) and reports its own run time and
peak resident memory: a YAML alias bomb, a radius of 1e300 m, a grid of 1e8 cells, a
range of 1e8 values, a 1e9-sample surrogate, a megabyte of text in a number; and a grid
of 1e6 cells, which is allowed, whose dry run must answer in seconds.
"""

import copy
import itertools
import re
import subprocess
import sys
import time

import numpy as np
import pytest

import rrm_fast
from rrm_fast import ParameterError, ProfileError, RRMError
from rrm_fast.contact import MAX_HALF_SLOTS, contact_window, static_indentation
from rrm_fast.model import MAX_PROFILE_SAMPLES, plan_cell, prepare
from rrm_fast.params import PARAMETERS, check
from rrm_fast.sweep import config as sweep_config
from rrm_fast.sweep.grid import estimate_costs, make_tasks

from helpers import assert_in, raises, squash

# Runs the CLI with the address space capped at 2 GB and prints "@@ seconds maxrss_kB" last.
MEASURED = """
import resource, sys, time
resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))
from rrm_fast.sweep.__main__ import main
t0 = time.perf_counter()
code = main(sys.argv[1:])
print(f"@@ {time.perf_counter() - t0:.3f} "
      f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}", file=sys.stderr)
sys.exit(code)
"""


def measured_cli(*args, timeout=120):
    """(exit status, stdout, stderr, seconds in main, peak RSS [bytes]) of the CLI."""
    proc = subprocess.run([sys.executable, "-c", MEASURED, *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)
    m = re.search(r"@@ (\S+) (\d+)\s*$", proc.stderr)
    assert m, proc.stderr[-3000:]
    return (proc.returncode, proc.stdout, proc.stderr[:m.start()], float(m.group(1)),
            int(m.group(2)) * 1024)


def assert_refused(code, err, seconds, rss, *parts):
    assert code == 2, err
    assert "Traceback" not in err and err.startswith("rrm_fast.sweep: error:"), err
    assert len(err) < 1500, f"a message of {len(err)} characters"
    assert seconds < 10, seconds
    assert rss < 1 << 30, rss
    assert_in(err, *parts)


def billion_laughs(field):
    """About 400 bytes of YAML whose alias ``*i`` expands to 9^9 strings, put in ``field``."""
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, 9):
        prev, cur = chr(ord("a") + i - 1), chr(ord("a") + i)
        lines.append(f"{cur}: &{cur} [" + ",".join([f"*{prev}"] * 9) + "]")
    return "\n".join(lines) + "\n" + field + "\n"


@pytest.mark.parametrize("field", ["output: *i", "tire: {radius: *i}", "sweep: {K: *i}",
                                   "profiles: *i", "points: *i"])
def test_alias_bomb_is_refused_at_once(tmp_path, field):
    path = tmp_path / "bomb.yaml"
    path.write_text(billion_laughs(field))
    assert path.stat().st_size < 1024
    code, out, err, seconds, rss = measured_cli(path)
    assert_refused(code, err, seconds, rss, "the YAML expands to more than 1,000,000 values",
                   "aliases")


@pytest.mark.parametrize("text, match", [
    ("a: &a [*a]\n", "a YAML alias refers to a node that contains it"),
    ("a: " + "[" * 3000 + "]" * 3000 + "\n", "nested too deeply"),
    ("tire: {radius: " + "1" * 5000 + "}\n", "a YAML value cannot be read"),
])
def test_recursive_deep_and_oversized_yaml(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with raises(RRMError, match):
        sweep_config.load_config(path)


def test_config_file_size_is_bounded(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_config, "MAX_CONFIG_BYTES", 100)
    path = tmp_path / "big.yaml"
    path.write_text("# " + "x" * 200 + "\n")
    with raises(RRMError, r"has 203 bytes, more than 100"):
        sweep_config.load_config(path)
    path.write_bytes(b"\xff\xfe\x00 not text")
    monkeypatch.setattr(sweep_config, "MAX_CONFIG_BYTES", 10**6)
    with raises(RRMError, "is not UTF-8 text"):
        sweep_config.load_config(path)


def test_messages_quote_only_an_excerpt(small_config):
    long = "9" * 100 + " furlongs" * 100_000  # a megabyte in a number field
    c = copy.deepcopy(small_config)
    c["tire"]["radius"] = long
    with pytest.raises(RRMError) as info:
        sweep_config.load_config(c)
    assert len(str(info.value)) < 600 and "characters long" in str(info.value)
    c = copy.deepcopy(small_config)
    c["model"]["kinematics"] = "x" * 1_000_000
    with pytest.raises(RRMError) as info:
        sweep_config.load_config(c)
    assert len(str(info.value)) < 600 and "is not one of 'patch'" in squash(info.value)
    c = copy.deepcopy(small_config)
    c["output"] = list(range(1_000_000))
    with pytest.raises(RRMError) as info:
        sweep_config.load_config(c)
    assert len(str(info.value)) < 600


@pytest.mark.parametrize("radius", ["1.0e300", "1.0e6"])
def test_huge_radius_cli(small_config, write_config, radius):
    c = copy.deepcopy(small_config)
    path = write_config(c)
    path.write_text(path.read_text().replace("radius: 0.029", f"radius: {radius}"))
    code, out, err, seconds, rss = measured_cli(path)
    assert_refused(code, err, seconds, rss, "tire.radius =", "must be <= 10 [m]")


@pytest.mark.parametrize("radius", [1e300, 1e6, 11.0])
def test_huge_radius_python(sine, ws, radius):
    t0 = time.perf_counter()
    with raises(ParameterError, r"radius = .* is not allowed: radius must be <= 10 \[m\]"):
        rrm_fast.simulate(sine, 5e-5, **dict(ws, radius=radius))
    assert time.perf_counter() - t0 < 2


def test_step1_never_loops_or_allocates_without_bound():
    """contact.py alone: a radius or a spacing the registry would refuse still ends."""
    for args in [(1e300, 0.06, 130.0, 3e8, 5e-5), (1e6, 0.06, 1e8, 1e3, 5e-5),
                 (10.0, 10.0, 1e8, 1e3, 1e-9)]:
        t0 = time.perf_counter()
        try:
            delta0, k_a = static_indentation(*args)
            assert k_a <= MAX_HALF_SLOTS
        except ParameterError as exc:
            assert_in(str(exc), "more than the limit of", "coarser profile spacing dx")
        assert time.perf_counter() - t0 < 5
    with raises(ParameterError, "shorter contact_length"):
        contact_window(0.3, 0.06, 100.0, 3e8, 1e-9, contact_length=1.0)
    # the prefix search gives the same step 1 as evaluating every slot up to R / dx
    delta0, k_a = static_indentation(0.029, 0.06, 392 / 3, 3e8, 5e-5)
    assert delta0 == pytest.approx(8.017345908662e-04, rel=1e-12) and k_a == 135


def test_every_upper_bound_is_the_registry_everywhere(sine, ws):
    """check(), the config and prepare() refuse a value above ``max`` with one message."""
    bounded = [n for n, p in PARAMETERS.items() if p.max is not None]
    assert {"radius", "width", "load", "speed", "K", "K_static", "contact_length"} <= set(
        bounded)
    for name in bounded:
        p = PARAMETERS[name]
        assert check(name, p.max) == p.max
        bad = p.max * 10
        with pytest.raises(ParameterError) as direct:
            check(name, bad)
        assert_in(str(direct.value), f"must be <= {p.max:g} [{p.unit}]")
        with pytest.raises(ParameterError) as model:
            prepare(sine, 5e-5, **dict(ws, mu_loc=1e-3, **{name: bad}))
        assert squash(model.value) == squash(direct.value)
        with pytest.raises(ValueError) as config:
            sweep_config.to_si(name, bad, "here")
        assert squash(config.value) == squash(direct.value).replace(f"{name} = ", "here = ", 1)


def test_profile_length_is_bounded(sine, ws):
    with raises(ProfileError, f"more than the limit of {MAX_PROFILE_SAMPLES}"):
        plan_cell(MAX_PROFILE_SAMPLES + 1, 5e-5, dict(ws, mu_loc=[0.0], kinematics="patch",
                                                      geometry="deformed", K_static=None,
                                                      contact_length=None, groove_pitch=None,
                                                      groove_width=0.0))
    # a warm-up longer than any profile (tiny K) is a message, not an OverflowError
    with raises(ProfileError, "the warm-up needs"):
        rrm_fast.simulate(sine, 5e-5, **dict(ws, K=1e-300, K_static=3e8))


def test_surrogate_length_and_spacing_are_bounded(small_config, write_config):
    c = copy.deepcopy(small_config)
    c["profiles"] = [{"surrogate": "E1", "length": 1.0e6, "dx": 5e-5}]
    code, out, err, seconds, rss = measured_cli(write_config(c))
    assert_refused(code, err, seconds, rss, "samples, more than the limit of 10000000")
    c["profiles"] = [{"surrogate": "E1", "length": 0.2, "dx": 1e-12}]
    with raises(RRMError, r"a profile spacing must be finite and >= 1e-07 m"):
        sweep_config.load_config(c)


def test_grid_of_1e8_cells_is_refused_at_once(small_config, write_config):
    c = copy.deepcopy(small_config)
    c["sweep"] = {"K": {"start": 1e8, "stop": 1e9, "num": 1000},
                  "C": {"start": 0.0, "stop": 1e5, "num": 1000},
                  "speed": {"start": 1.0, "stop": 30.0, "num": 100}, "mu_loc": [0.0]}
    code, out, err, seconds, rss = measured_cli(write_config(c), "--dry-run")
    assert_refused(code, err, seconds, rss, "the grid has 100,000,000 cells",
                   "more than the limit of 1,000,000", "--max-cells")
    c["sweep"] = {"C": {"start": 0.0, "stop": 1e5, "num": 100_000_000}}
    code, out, err, seconds, rss = measured_cli(write_config(c), "--dry-run")
    assert_refused(code, err, seconds, rss, "sweep.C: num = 100,000,000 values",
                   "--max-cells")


def test_max_cells_raises_and_lowers_the_limit(small_config, write_config, capsys):
    from rrm_fast.sweep.__main__ import main

    path = write_config(small_config)  # 3 profiles x 2 K x 2 C = 12 cells
    assert main([str(path), "--dry-run", "--max-cells", "12"]) == 0
    assert main([str(path), "--dry-run", "--max-cells", "11"]) == 2
    assert_in(capsys.readouterr().err, "the grid has 12 cells (profile 3 x K 2 x C 2)",
              "more than the limit of 11")
    c = copy.deepcopy(small_config)
    c["execution"]["max_cells"] = 5
    assert main([str(write_config(c)), "--dry-run"]) == 2
    assert main([str(write_config(c)), "--dry-run", "--max-cells", "100"]) == 0
    assert main([str(path), "--max-cells", "0"]) == 2
    # points from a CSV count too, and are not read beyond the limit
    (path.parent / "pts.csv").write_text("K,C\n" + "".join(f"{k}e8,0\n" for k in range(1, 30)))
    c = copy.deepcopy(small_config)
    c["sweep"] = {"mu_loc": [0.0]}
    c["points"] = "pts.csv"
    assert main([str(write_config(c)), "--dry-run", "--max-cells", "20"]) == 2
    assert_in(capsys.readouterr().err, "has more than 20 rows")


def test_output_ending_in_a_separator_is_refused(small_config, write_config, tmp_path,
                                                 capsys):
    from rrm_fast.sweep.__main__ import main

    path = write_config(small_config)
    assert main([str(path), "-o", str(tmp_path / "newdir") + "/"]) == 2
    assert_in(capsys.readouterr().err, "ends with a separator", "newdir/grid.nc")
    assert not (tmp_path / "newdir").exists()


def million_cells(small_config):
    c = copy.deepcopy(small_config)
    c["profiles"] = [{"surrogate": "E1", "length": 0.1, "dx": 1.0e-4, "seed": 1}]
    c["sweep"] = {"K": {"start": 1.0e8, "stop": 1.0e9, "num": 100},
                  "C": {"start": 0.0, "stop": 1.0e5, "num": 100},
                  "speed": {"start": 1.0, "stop": 30.0, "num": 100},
                  "mu_loc": [0.0, 1.0e-3, 1.0e-2]}
    c["execution"] = {"scheduler": "local"}
    return c


def test_dry_run_of_a_million_cells_answers_in_seconds(small_config, write_config):
    code, out, err, seconds, rss = measured_cli(write_config(million_cells(small_config)),
                                                "--dry-run", "--workers", "2")
    assert code == 0, err
    assert_in(out, "= 1000000 cells (3000000 Crr values)", "dry run: nothing computed.")
    tasks = int(re.search(r"tasks: (\d+)", out).group(1))
    assert 100 < tasks < 5000  # about 1 s each, not one per hundred cells
    assert seconds < 15, seconds  # (72 s before planning was vectorised)
    # the issue: under 1 GB (a cold numba cache compiles the probe cell: ~700 MB here)
    assert rss < 2**30, rss


# --- the vectorised planning equals the per-cell checks ----------------------------------

def scalar_costs(grid):
    """The plan of each cell by rrm_fast.model.plan_cell alone (the old per-cell loop),
    the rubber shifted to the cell's temperature first, as model.prepare does."""
    import warnings

    from rrm_fast.model import RUBBER_KEYS, shifted_rubber

    costs = np.zeros(grid.n_cells)
    kinds = [""] * grid.n_cells
    for i in range(grid.n_cells):
        p, params = grid.cell(i)
        prof = grid.profiles[p].profile
        params = {k: v for k, v in params.items() if k != "mu_loc"}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                taus = ()
                if any(params.get(k) is not None for k in RUBBER_KEYS):
                    params["C"], arms, _, _ = shifted_rubber(
                        params["C"], *(params.get(k) for k in RUBBER_KEYS))
                    taus = [t for _, t in arms]
                window, _, _ = plan_cell(prof.z.size, prof.dx, params, taus=taus)
            costs[i] = float(window.n_steps(prof.z.size)) * window.n_slots
        except RRMError as exc:
            kinds[i] = type(exc).__name__
    return costs, kinds


@pytest.mark.parametrize("case", ["axes", "grooves", "points", "contact", "rubber"])
def test_vectorised_plan_equals_plan_cell(small_config, tmp_path, case):
    c = copy.deepcopy(small_config)
    if case == "axes":  # some cells too short (C V / K), some fine
        c["sweep"] = {"K": [1e7, 3e8], "C": [0.0, 1e4, 3e5], "speed": [1.0, 30.0],
                      "kinematics": ["patch", "rolling"], "mu_loc": [0.0, 1e-3]}
    elif case == "grooves":
        c["tread"] = {"groove_pitch": 1.0e-3}
        c["sweep"] = {"groove_width": [0.0, 2e-4, 1e-3, 5e-3], "groove_pitch": [5e-5, 1e-3, 2e-3]}
    elif case == "points":
        c["sweep"] = {"mu_loc": [0.0]}
        c["points"] = [{"K": 2e8, "load": 50.0, "C": 0.0}, {"K": 3e8, "load": 1e5, "C": 1e4},
                       {"K": 3e8, "load": 130.0, "C": 1e7}]
    elif case == "rubber":  # C and the arms shifted by a_T: cold and fast is too short
        c["rubber"] = {"preset": "generic_tread", "C": 1.0e5}
        c["sweep"] = {"temperature": [263.15, 273.15, 293.15, 313.15], "speed": [1.0, 30.0],
                      "mu_loc": [0.0]}
    else:
        c["sweep"] = {"contact_length": [2e-4, 5e-3, 0.05, 0.5], "radius": [0.01, 0.3]}
    import rrm_fast.sweep as sweep

    grid = sweep.plan(sweep.load_config(c, base_dir=tmp_path), probe=False).grid \
        if case != "points" else None
    if grid is None:  # a points grid whose cells are all rejected for one profile is fine
        from rrm_fast.sweep.grid import build_grid, resolve_profiles

        cfg = sweep.load_config(c, base_dir=tmp_path)
        grid = build_grid(cfg, resolve_profiles(cfg))
    costs, rejected = estimate_costs(grid)
    want_costs, want_kinds = scalar_costs(grid)
    np.testing.assert_array_equal(costs, want_costs)
    assert [rejected.KINDS[k] for k in rejected.kind] == want_kinds
    assert len(rejected) == sum(bool(k) for k in want_kinds)
    assert any(want_kinds) and not all(want_kinds)
    for i in rejected.indices()[:5]:
        assert rejected.get(i).kind == want_kinds[i]
    # cell_params is cell()
    cells = np.arange(grid.n_cells)
    assert grid.cell_params(cells) == [grid.cell(int(i))[1] for i in cells]


def greedy_tasks(grid, cells, costs, target, overhead):
    """The original one-cell-at-a-time batching."""
    import math

    out, current, cost, prof = [], [], 0.0, None
    per_profile = math.prod(grid.shape[1:])
    for c in cells:
        p = int(c) // per_profile
        c_cost = costs[c] + overhead if costs[c] > 0 else max(0.01 * target, overhead)
        if current and (p != prof or cost + c_cost > target):
            out.append(current)
            current, cost = [], 0.0
        prof = p
        current.append(int(c))
        cost += c_cost
    if current:
        out.append(current)
    return out


def test_make_tasks_batches_as_the_greedy_loop(small_config, tmp_path):
    import rrm_fast.sweep as sweep

    c = copy.deepcopy(small_config)
    c["sweep"] = {"K": [1e7, 2e8, 3e8], "C": [0.0, 1e4, 3e5], "mu_loc": [0.0]}
    p = sweep.plan(sweep.load_config(c, base_dir=tmp_path), probe=False)
    rng = np.random.default_rng(3)
    for target in (1.0, 3e5, 1e6, 1e7, 1e12):
        for cells in (np.arange(p.grid.n_cells),
                      np.sort(rng.choice(p.grid.n_cells, 11, replace=False))):
            tasks = make_tasks(p.grid, cells, p.costs, target, 2e4)
            got = [t.cells.tolist() for t in tasks]
            assert got == greedy_tasks(p.grid, cells, p.costs, target, 2e4), target
            assert [t.task_id for t in tasks] == list(range(len(tasks)))


def test_tasks_take_the_lane_axes_innermost(small_config, tmp_path):
    """With C swept outside K, tasks take the cells K by K and C within (task_order), so
    the cells of one window, which can share a batch of the kernel, are neighbours; the
    tasks are the greedy loop's over that order, each task's cells ascending."""
    import rrm_fast.sweep as sweep
    from rrm_fast.sweep.grid import task_order

    c = copy.deepcopy(small_config)
    c["sweep"] = {"C": [0.0, 1e4, 3e5, 1e5], "K": [1e7, 2e8, 3e8], "mu_loc": [0.0]}
    p = sweep.plan(sweep.load_config(c, base_dir=tmp_path), probe=False)
    assert p.grid.dims == ("profile", "C", "K")
    cells = np.arange(p.grid.n_cells)
    order = task_order(p.grid, cells)
    prof, c_i, k_i = np.unravel_index(order, p.grid.shape)
    key = (prof * 3 + k_i) * 4 + c_i  # profile, then K, then C
    assert np.array_equal(key, np.arange(order.size))
    rng = np.random.default_rng(5)
    some = np.sort(rng.choice(p.grid.n_cells, 17, replace=False))
    assert np.array_equal(task_order(p.grid, some), order[np.isin(order, some)])
    for target in (1.0, 3e5, 1e7, 1e12):
        tasks = make_tasks(p.grid, cells, p.costs, target, 2e4)
        want = greedy_tasks(p.grid, order, p.costs, target, 2e4)
        assert [t.cells.tolist() for t in tasks] == [sorted(w) for w in want], target
    # C innermost already: the grid order itself
    c["sweep"] = {"K": [1e7, 2e8, 3e8], "C": [0.0, 1e4, 3e5, 1e5], "mu_loc": [0.0]}
    q = sweep.plan(sweep.load_config(c, base_dir=tmp_path), probe=False)
    assert np.array_equal(task_order(q.grid, cells), cells)


@pytest.mark.parametrize("given,value,inner,outer", [
    ("K_static", 3e8, "K", "load"), ("contact_length", 4e-3, "load", "radius"),
    ("contact_length", 4e-3, "K", "radius"), ("contact_length", 4e-3, "width", "radius")])
def test_an_axis_step_1_does_not_see_goes_inside(small_config, tmp_path, given, value,
                                                 inner, outer):
    """A given K_static takes K's place in step 1, a given contact_length that of the
    load, the width, K and K_static: the cells that differ only in that axis share a
    window, so it goes innermost and those cells share one batch. Not given, the grid
    order stays."""
    import rrm_fast.sweep as sweep
    from rrm_fast.model import batch_groups
    from rrm_fast.sweep.grid import prepare_cell, task_order

    c = copy.deepcopy(small_config)
    c["profiles"] = c["profiles"][:1]
    values = {"K": [1e8, 2e8, 3e8, 4e8, 5e8, 6e8], "load": [100.0, 120.0, 130.67, 150.0,
                                                             170.0, 200.0],
              "width": [0.04, 0.05, 0.06, 0.07, 0.08, 0.09], "radius": [0.029, 0.035]}
    c["sweep"] = {inner: values[inner], outer: values[outer][:2], "mu_loc": [0.0]}
    for fixed in (None, value):
        c["tire"][given] = fixed
        p = sweep.plan(sweep.load_config(c, base_dir=tmp_path), probe=False)
        assert p.grid.dims == ("profile", inner, outer)
        cells = np.arange(p.grid.n_cells)
        order = task_order(p.grid, cells)
        if fixed is None:
            assert np.array_equal(order, cells)
            continue
        _, i_in, i_out = np.unravel_index(order, p.grid.shape)
        assert np.array_equal(i_out * 6 + i_in, np.arange(order.size))
        prof = p.grid.profiles[0].profile
        setups = [prepare_cell(prof.z, prof.dx, params)
                  for params in p.grid.cell_params(order[:6])]  # one outer value
        assert batch_groups(setups) == [list(range(6))]


def test_cells_differing_in_width_load_and_k_under_a_contact_length_equal_simulate(
        small_config, tmp_path):
    """Under a given contact_length every cell of the profile shares one window, so that
    cells of different width, load and K step together as the lanes of one batch: each
    equals simulate, bit for bit."""
    import rrm_fast.sweep as sweep

    c = copy.deepcopy(small_config)
    c["profiles"] = c["profiles"][:1]
    c["tire"]["contact_length"] = 4e-3
    c["sweep"] = {"width": [0.04, 0.06, 0.09], "load": [100.0, 150.0], "K": [2e8, 4e8],
                  "mu_loc": [0.0, 1e-2]}
    ds = sweep.run(sweep.load_config(c, base_dir=tmp_path))
    prof = sweep.plan(sweep.load_config(c, base_dir=tmp_path), probe=False).grid.profiles[0]
    p = prof.profile
    for width, load, K in itertools.product(*(ds[d].values for d in ("width", "load", "K"))):
        tire = dict(c["tire"], width=float(width), load=float(load))
        ref = rrm_fast.simulate(p.z, p.dx, **tire, K=float(K), C=1e4, mu_loc=[0.0, 1e-2])
        cell = ds.sel(width=width, load=load, K=K).isel(profile=0)
        for var in ("crr", "crr_std", "crr_sem", "crr_dissipation", "contact_fraction"):
            np.testing.assert_array_equal(cell[var].values, ref[var].values, err_msg=var)


def test_a_field_does_not_depend_on_the_order_of_the_sweep_axes(small_config, tmp_path):
    """C outside K (cells reordered into tasks) and K outside C (grid order): the same
    numbers, bit for bit, cell by cell."""
    import rrm_fast.sweep as sweep

    fields = {}
    for name, axes in (("c_outer", ("C", "K")), ("k_outer", ("K", "C"))):
        c = copy.deepcopy(small_config)
        values = {"C": [0.0, 1e4, 3e5, 1e5, 2e3, 7e3], "K": [2e8, 3e8]}
        c["sweep"] = {a: values[a] for a in axes} | {"mu_loc": [0.0, 1e-2]}
        c["output"] = f"out/{name}.nc"
        c["execution"] = {"scheduler": "synchronous"}
        fields[name] = sweep.run(sweep.load_config(c, base_dir=tmp_path), fresh=True)
    a, b = fields["c_outer"], fields["k_outer"]
    for var in ("crr", "crr_sem", "delta_mean", "status"):
        assert np.array_equal(a[var].transpose(*b[var].dims).values, b[var].values,
                              equal_nan=var != "status"), var
