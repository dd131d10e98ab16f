"""The grid of a sweep: its profiles, axes and cells, and the tasks that batch the cells.

A *cell* is one kernel call: one profile and one value of every parameter except
``mu_loc``, which the kernel evaluates for all its values in the same pass. Cells are
numbered in C order over the grid dims ``(profile, *axes)``; a *task* is a run of
consecutive cells of one profile, batched until its estimated cost reaches a target, and
carries the profile heights themselves (no file paths), so a worker on another machine
needs no shared disk. :func:`compute_cells` is what a worker runs; it imports the
physics only.
"""

from __future__ import annotations

import dataclasses
import glob
import math
import typing
import warnings
from dataclasses import dataclass

import numpy as np

from rrm_fast import metadata
from rrm_fast.errors import ConfigError, ProfileError, RRMError
from rrm_fast.profiles.clean import CleaningOptions

__all__ = ["THROUGHPUT", "Axis", "CellError", "Grid", "SweepProfile", "Task", "build_grid",
           "compute_cells", "estimate_costs", "make_tasks", "resolve_profiles"]

# Element-steps per second of one kernel call on one core (steps x window slots, three
# mu_loc values, WS cone, a CAPTIF profile, on a 2-core x86 VM); the fallback when the
# plan cannot time a probe cell.
THROUGHPUT = 5e8

# Scalar results over cells (without mu_loc) and over (cell, mu_loc).
CELL_FLOATS = ("crr_moment", "contact_fraction", "delta_mean")
CELL_INTS = ("half_slots", "n_avg")
MU_FLOATS = ("crr", "crr_std", "crr_sem", "crr_dissipation")


class CellError(typing.NamedTuple):
    """Why a cell failed: the exception's class name and its message."""

    kind: str
    message: str

    @classmethod
    def of(cls, exc: BaseException) -> "CellError":
        return cls(type(exc).__name__, str(exc))

    def __str__(self):
        return f"{self.kind}: {self.message}"


@dataclass(frozen=True)
class SweepProfile:
    """A resolved profile of the sweep and the set it belongs to."""

    profile: object  # rrm_fast.profiles.Profile
    set: str
    spike_alpha: float | None = CleaningOptions.spike_alpha  # the cleaning's, used for MPD


@dataclass(frozen=True)
class Axis:
    """One grid dimension: ``dim`` and the values of each parameter along it.

    A sweep axis has one parameter named like the dim; the ``point`` axis of
    ``points:`` has one column per parameter.
    """

    dim: str
    params: dict

    def __len__(self):
        return len(next(iter(self.params.values())))


@dataclass(frozen=True)
class Task:
    """A batch of consecutive cells of one profile."""

    task_id: int
    profile: int
    cells: np.ndarray
    cost: float


@dataclass
class Grid:
    """Profiles x axes; ``mu_loc`` is an axis of the kernel call, not of the cells.

    Attributes
    ----------
    profiles : list of SweepProfile
    axes : list of Axis
        The cell axes in config order (sweep axes, then ``point``), without mu_loc.
    mu : list of float or None
        The mu_loc axis [1] when swept; None when fixed or a points column.
    fixed : dict
        Parameters neither swept nor in points: name -> SI value (None: computed).
    """

    profiles: list
    axes: list
    mu: list | None
    fixed: dict

    @property
    def dims(self) -> tuple:
        """Dims of the per-cell results, ``("profile", *axes)``."""
        return ("profile",) + tuple(a.dim for a in self.axes)

    @property
    def shape(self) -> tuple:
        return (len(self.profiles),) + tuple(len(a) for a in self.axes)

    @property
    def n_cells(self) -> int:
        return math.prod(self.shape)

    @property
    def n_mu(self) -> int:
        return len(self.mu) if self.mu is not None else 1

    def cell(self, index: int) -> tuple[int, dict]:
        """Profile index and the :func:`rrm_fast.model.compute` keywords of a cell."""
        idx = np.unravel_index(index, self.shape)
        params = dict(self.fixed)
        for axis, i in zip(self.axes, idx[1:]):
            for name, values in axis.params.items():
                params[name] = values[i]
        mu = params.get("mu_loc")
        params["mu_loc"] = list(self.mu) if self.mu is not None else [mu]
        return int(idx[0]), params


def resolve_profiles(config) -> list[SweepProfile]:
    """Load or synthesize every profile of ``config.profiles``, in order.

    Parameters
    ----------
    config : SweepConfig

    Returns
    -------
    list of SweepProfile
        One per surrogate or file entry, one per matching file of a set (sorted by path).

    Raises
    ------
    rrm_fast.errors.ProfileError
        A missing, unreadable or uncleanable file, an unknown surrogate.
    rrm_fast.errors.ConfigError
        A set whose glob matches nothing, or two profiles with the same name.
    """
    from rrm_fast.profiles import load_profile, surrogate

    out = []
    for i, entry in enumerate(config.profiles):
        where = f"profiles[{i}]"
        if entry.kind == "surrogate":
            kwargs = {k: v for k, v in (("length", entry.length), ("dx", entry.dx),
                                        ("seed", entry.seed)) if v is not None}
            p = surrogate(entry.surrogate, **kwargs)
            name = entry.name or entry.surrogate
            if p.name != name:
                p = dataclasses.replace(p, name=name)
            out.append(SweepProfile(p, entry.set or name))
        elif entry.kind == "file":
            path = config.path(entry.file)
            if not path.exists():
                raise ProfileError(
                    f"{where}: the profile file {str(path)!r} does not exist (paths are "
                    f"relative to the config file, {str(config.base_dir)!r}); fix 'file'."
                )
            p = load_profile(path, name=entry.name, **entry.cleaning())
            out.append(SweepProfile(p, entry.set or p.name,
                                    entry.options().texture_spike_alpha))
        else:
            pattern = str(config.path(entry.files))
            paths = sorted(glob.glob(pattern))
            if not paths:
                raise ConfigError(
                    f"{where}: the set {entry.set!r} matches no file ({pattern!r}); fix "
                    "'files' (a glob relative to the config file)."
                )
            for path in paths:
                out.append(SweepProfile(load_profile(path, **entry.cleaning()), entry.set,
                                        entry.options().texture_spike_alpha))
    seen = {}
    for sp in out:
        if sp.profile.name in seen:
            raise ConfigError(
                f"two profiles are named {sp.profile.name!r} ({seen[sp.profile.name]} and "
                f"{sp.profile.source or sp.set}): give one a 'name' so the profile "
                "coordinate is unique."
            )
        seen[sp.profile.name] = sp.profile.source or sp.set
    return out


def build_grid(config, profiles) -> Grid:
    """The grid of ``config`` over the resolved ``profiles``."""
    axes_cfg = config.axes()
    mu = axes_cfg.pop("mu_loc", None)
    axes = [Axis(name, {name: values}) for name, values in axes_cfg.items()]
    table = config.points_table()
    if table is not None:
        axes.append(Axis("point", {k: list(v) for k, v in table.items()}))
    return Grid(profiles=list(profiles), axes=axes, mu=mu, fixed=config.fixed())


def estimate_costs(grid: Grid) -> tuple[np.ndarray, dict]:
    """Element-steps (steps x window slots) of every cell, without running it.

    Step 1 runs once per distinct window (:func:`rrm_fast.model.plan_cell` with the
    window cached); the cell's other checks are arithmetic.

    Returns
    -------
    costs : numpy.ndarray
        Per cell [1]; 0 where the cell is rejected (it will fail fast).
    invalid : dict
        Cell index -> :class:`CellError` of the cells the model rejects.
    """
    from rrm_fast.model import check_heights, plan_cell, window_for, window_key

    for sp in grid.profiles:  # once here, so that the workers need not
        check_heights(sp.profile.z)
    costs = np.zeros(grid.n_cells)
    invalid = {}
    windows, cells = {}, {}
    for index in range(grid.n_cells):
        p, params = grid.cell(index)
        params = {k: v for k, v in params.items() if k != "mu_loc"}
        key = (p, tuple(sorted((k, str(v)) for k, v in params.items() if k != "kinematics")))
        if key not in cells:
            prof = grid.profiles[p].profile
            wkey = window_key(prof.dx, params)
            try:
                if wkey not in windows:
                    windows[wkey] = window_for(prof.dx, **{k: params[k] for k in (
                        "radius", "width", "load", "K", "K_static", "geometry",
                        "contact_length")})
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    window, _, _ = plan_cell(prof.z.size, prof.dx, params, windows[wkey])
                cells[key] = (float(window.n_steps(prof.z.size)) * window.n_slots, None)
            except RRMError as exc:
                cells[key] = (0.0, CellError.of(exc))
        costs[index], err = cells[key]
        if err is not None:
            invalid[index] = err
    return costs, invalid


def make_tasks(grid: Grid, cells, costs, target: float) -> list[Task]:
    """Batch ``cells`` (sorted flat indices) into tasks of about ``target`` element-steps.

    A task holds consecutive cells of one profile; a cell costing more than ``target``
    is a task alone. Task ids number the tasks of this call from 0.
    """
    tasks = []
    per_profile = math.prod(grid.shape[1:])
    current, cost, prof = [], 0.0, None
    # failing cells still cost a round trip; count them as a small fixed amount
    floor = 0.01 * target

    def flush():
        if current:
            tasks.append(Task(len(tasks), prof, np.array(current, dtype=np.int64), cost))

    for c in cells:
        p = int(c) // per_profile
        c_cost = max(float(costs[c]), floor)
        if current and (p != prof or cost + c_cost > target):
            flush()
            current, cost = [], 0.0
        prof = p
        current.append(int(c))
        cost += c_cost
    flush()
    return tasks


def warm_up() -> float:
    """Compile (or load from the numba cache) the kernel in this process; seconds taken."""
    import time

    from rrm_fast.model import compute

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        compute(np.zeros(64), 1e-3, radius=0.3, width=0.1, load=100.0, speed=1.0, K=1e8,
                C=0.0, mu_loc=[0.0], contact_length=6e-3)
    return time.perf_counter() - t0


def compute_cells(z, dx, params_list, cells) -> dict:
    """Run :func:`rrm_fast.model.compute` on each cell of a task (a worker's job).

    Parameters
    ----------
    z : numpy.ndarray
        Profile heights [m].
    dx : float
        Profile spacing [m].
    params_list : list of dict
        The compute keywords of each cell (``mu_loc`` a list).
    cells : numpy.ndarray of int
        The flat indices of the cells, returned with the results.

    Returns
    -------
    dict of numpy.ndarray
        ``cells``; ``crr``, ``crr_std``, ``crr_sem``, ``crr_dissipation``, ``locked_steps``,
        ``status`` over (cell, mu_loc);
        ``crr_moment``, ``contact_fraction``, ``delta_mean``, ``half_slots``, ``n_avg``,
        ``error`` (``"Class: message"``, empty when the cell ran) and ``error_type`` (the
        class name) over cells; ``warning`` (text of the
        first RRMWarning per cell); ``seconds`` (compute time of the task [s]),
        ``started``, ``finished`` (wall clock [s]) and ``worker`` (host:pid), from which
        the client measures the scheduling gaps between a worker's tasks.
        A cell that raises has status failed (2), NaN floats, -1 integers.
    """
    import os
    import socket
    import time

    from rrm_fast.model import prepare, run, window_key

    started = time.time()
    t0 = time.perf_counter()
    n = len(params_list)
    n_mu = len(params_list[0]["mu_loc"]) if n else 0
    out = {k: np.full((n, n_mu), np.nan) for k in MU_FLOATS}
    out["locked_steps"] = np.full((n, n_mu), -1, dtype=np.int64)
    out["status"] = np.full((n, n_mu), metadata.STATUS_FAILED, dtype=np.int8)
    out.update({k: np.full(n, np.nan) for k in CELL_FLOATS})
    out.update({k: np.full(n, -1, dtype=np.int64) for k in CELL_INTS})
    errors, kinds, warns = [""] * n, [""] * n, [""] * n
    windows = {}  # cells of a task often share step 1
    for i, params in enumerate(params_list):
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                key = window_key(dx, params)
                # the client checked the heights and every value (config, plan)
                setup = prepare(z, dx, checked=True, window=windows.get(key), **params)
                windows[key] = setup.window
                r = run(setup)
            if caught:
                warns[i] = str(caught[0].message)
        except Exception as exc:  # any failure is the cell's, recorded, never fatal
            err = CellError.of(exc)
            errors[i], kinds[i] = str(err), err.kind
            continue
        for k in MU_FLOATS + ("locked_steps", "status"):
            out[k][i] = getattr(r, k)
        for k in CELL_FLOATS + CELL_INTS:
            out[k][i] = getattr(r, k)
    out["error"] = np.array(errors, dtype=str)
    out["error_type"] = np.array(kinds, dtype=str)
    out["warning"] = np.array(warns, dtype=str)
    out["cells"] = np.asarray(cells, dtype=np.int64)
    out["seconds"] = np.array(time.perf_counter() - t0)
    out["started"], out["finished"] = np.array(started), np.array(time.time())
    out["worker"] = np.array(f"{socket.gethostname()}:{os.getpid()}")
    return out


def profile_length_check(grid: Grid, invalid: dict) -> None:
    """Raise if a profile is rejected by ``prepare`` for every one of its cells.

    A profile that no cell can use (too short for the tire, usually) is bad input, not a
    failed cell: the sweep stops before computing, naming the profile and the reason.
    """
    per_profile = math.prod(grid.shape[1:])
    for p, sp in enumerate(grid.profiles):
        first = p * per_profile
        errs = [invalid.get(c) for c in range(first, first + per_profile)]
        if all(e is not None and e.kind == "ProfileError" for e in errs):
            raise ProfileError(
                f"profile {sp.profile.name!r} ({sp.profile.length:.6g} m) cannot be used by "
                f"any cell of the grid: {errs[0].message}"
            )

